"""Shared test set-up: headless rendering, one thread per library (the CI has 2 cores), the maps
every layer's tests use (the bundled campus map and the real OSM extracts committed in tests/data, their
sources and attribution in tests/data/README.md; ../shared/maps, when there, adds any other extract it
holds), and `wait_until`, the one way a test waits for something another thread or process does.

No test may depend on a wall-clock deadline: on a loaded 2-core machine (load average 5-11) a
thread can sleep for hundreds of milliseconds. A test polls for the condition it claims with a
generous limit (`wait_until`), bounds what happened by the clocks the code itself uses, and leaves
"how fast" to the benchmarks (`decision-nav bench ...`).
"""

import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("LP_NUM_THREADS", "0")

try:  # hypothesis: no per-example deadline, and no "data generation too slow" health check (wall-clock both)
    from hypothesis import HealthCheck, settings

    settings.register_profile("loaded-machine", deadline=None, suppress_health_check=[HealthCheck.too_slow])
    settings.load_profile("loaded-machine")
except ImportError:  # the property tests skip themselves
    pass

WAIT_LIMIT_S = 30.0
"""How long `wait_until` polls by default: a hang guard for a loaded machine, never a claim about speed."""


def wait_until(cond: Callable[[], object], limit_s: float = WAIT_LIMIT_S, what: str | Callable[[], object] = "",
               period_s: float = 0.02):
    """Poll `cond()` until it is truthy and return that value; after `limit_s` seconds fail the test
    with an AssertionError saying what was awaited (`what`: text, or a function giving it at failure)."""
    deadline = time.monotonic() + limit_s
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() >= deadline:
            detail = what() if callable(what) else what
            name = getattr(cond, "__name__", "<lambda>")
            name = "" if name == "<lambda>" else f"{name}()"
            raise AssertionError(f"still waiting after {limit_s:g} s for {detail or name or 'the condition'}")
        time.sleep(period_s)


@pytest.fixture(name="wait_until")
def _wait_until_fixture():
    """`wait_until` (above) for tests in every folder."""
    return wait_until


DATA_DIR = Path(__file__).resolve().parent / "data"
REAL_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "maps"  # optional extras, never required
_CACHE: dict = {}


def _map_name(path: Path) -> str:
    """A map file's name as the loader names the map: `MC_Rockville_campus.osm.bz2` -> `MC_Rockville_campus`."""
    return path.name.split(".")[0]


def real_maps() -> list[Path]:
    """Every real OSM map the tests use: the ones committed in tests/data, then those of ../shared/maps
    (when that folder is there) that tests/data does not have under the same map name."""
    found = sorted(DATA_DIR.glob("*.osm*"))
    names = {_map_name(p) for p in found}
    if REAL_DIR.is_dir():
        found += [p for p in sorted(REAL_DIR.glob("*.osm*")) if _map_name(p) not in names]
    return found


def committed_maps() -> list[tuple[str, Path | None]]:
    """(test id, path) of every map the project keeps: the bundled campus (path None), then `real_maps()`."""
    return [("bundled", None)] + [(_map_name(p), p) for p in real_maps()]


def pytest_generate_tests(metafunc):
    """A test with a `committed_map` argument runs once per map of `committed_maps()` (its path, None:
    the bundled campus); one with a `real_map_path` argument once per file of `real_maps()`."""
    if "committed_map" in metafunc.fixturenames:
        maps = committed_maps()
        metafunc.parametrize("committed_map", [p for _, p in maps], ids=[name for name, _ in maps])
    if "real_map_path" in metafunc.fixturenames:
        paths = real_maps()
        metafunc.parametrize("real_map_path", paths, ids=[_map_name(p) for p in paths])


def _load_cached(path: Path | None):
    from maps.loader import load_map  # the loader itself: tests replace `maps.load_map` by this cache

    key = "campus" if path is None else str(path.resolve())
    if key not in _CACHE:
        _CACHE[key] = load_map(path)
    return _CACHE[key]


@pytest.fixture(scope="session")
def load_committed():
    """A loader of a map of `committed_maps()` by path (None: the bundled campus), cached per session."""
    return _load_cached


@pytest.fixture(scope="session", autouse=True)
def _frame_cache(tmp_path_factory):
    """Training's frame caches in a folder of this session, not the user's ~/.cache (subprocesses inherit it)."""
    if os.environ.get("DECISION_NAV_CACHE"):
        yield
        return
    os.environ["DECISION_NAV_CACHE"] = str(tmp_path_factory.mktemp("frame-cache"))
    yield
    os.environ.pop("DECISION_NAV_CACHE", None)


@pytest.fixture(scope="session", autouse=True)
def _bus_credentials(tmp_path_factory):
    """Bus credentials of this session (`decision-nav run`, `goto`, `status` log in by default; subprocesses
    inherit the variable), never the user's own file."""
    if os.environ.get("DECISION_NAV_CREDENTIALS"):
        yield
        return
    from stack.runtime.credentials import create_credentials

    path = tmp_path_factory.mktemp("bus") / "bus-credentials"
    create_credentials(path)
    os.environ["DECISION_NAV_CREDENTIALS"] = str(path)
    yield
    os.environ.pop("DECISION_NAV_CREDENTIALS", None)


@pytest.fixture(scope="session")
def campus():
    return _load_cached(None)


@pytest.fixture(scope="session")
def real_map():
    """A loader of one real map of `real_maps()` by its file or map name (`MC_Rockville_campus.osm` finds
    tests/data/MC_Rockville_campus.osm.bz2), cached per session. A name that is in neither folder skips,
    with the reason; every map the tests name by file is committed in tests/data."""

    def get(name: str):
        want = name.split(".")[0]
        path = next((p for p in real_maps() if _map_name(p) == want), None)
        if path is None:
            pytest.skip(f"real map {name} not found in {DATA_DIR} (nor in {REAL_DIR})")
        return _load_cached(path)

    return get


class FakeSpotTime:
    """`time.monotonic()` and `time.time()` of the Spot backend's module, moved by hand (`mono`);
    the wall clock is `offset` ahead of the monotonic one."""

    offset = 1.7e9

    def __init__(self, mono: float = 100.0) -> None:
        self.mono = mono

    def monotonic(self) -> float:
        return self.mono

    def time(self) -> float:
        return self.mono + self.offset


class FakeCommandClient:
    """Records what `RobotCommandClient.robot_command` is asked to do: ("stop" | "velocity", end time)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, float | None]] = []

    def robot_command(self, command, end_time_secs=None, timeout=None, **kw):
        kind = "stop" if command.full_body_command.HasField("stop_request") else "velocity"
        self.calls.append((kind, end_time_secs))
        return "cmd-id"


@pytest.fixture
def fake_spot(monkeypatch):
    """(clock, backend): a connected `SpotBackend` whose command client is a `FakeCommandClient` and whose
    module's clock is a `FakeSpotTime` (no robot, no emulator); skips without bosdyn-client."""
    pytest.importorskip("bosdyn.client")
    from supervisor.backends import spot

    clock = FakeSpotTime()
    monkeypatch.setattr(spot, "time", clock)
    backend = spot.SpotBackend(spot.SpotConfig("127.0.0.1"))
    backend._cmd, backend._connected = FakeCommandClient(), True
    return clock, backend
