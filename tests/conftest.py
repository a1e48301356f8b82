"""Shared test set-up: headless rendering, one thread per library (the CI has 2 cores), the maps
every layer's tests use (the bundled campus map and the real OSM extracts in ../shared/maps), and
`wait_until`, the one way a test waits for something another thread or process does.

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


REAL_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "maps"
REAL_MAPS = ("West-Oakland.osm.bz2", "MC_Rockville_campus.osm", "Berlin_Hbf_indoor.osm")
DATA_DIR = Path(__file__).resolve().parent / "data"
_CACHE: dict = {}


def committed_maps() -> list[tuple[str, Path | None]]:
    """(test id, path) of every real map the project keeps: the bundled campus (path None), the OSM files
    in tests/data and those in ../shared/maps (when that folder is there)."""
    found = [("bundled", None)]
    for folder in (DATA_DIR, REAL_DIR):
        if folder.is_dir():
            found += [(p.name.split(".")[0], p) for p in sorted(folder.glob("*.osm*"))]
    return found


def pytest_generate_tests(metafunc):
    """A test with a `committed_map` argument runs once per map of `committed_maps()` (its path, None:
    the bundled campus)."""
    if "committed_map" in metafunc.fixturenames:
        maps = committed_maps()
        metafunc.parametrize("committed_map", [p for _, p in maps], ids=[name for name, _ in maps])


@pytest.fixture(scope="session")
def load_committed():
    """A loader of a map of `committed_maps()` by path (None: the bundled campus), cached per session."""
    from maps import load_map

    def get(path):
        key = "campus" if path is None else path.name if path.parent == REAL_DIR else str(path)  # as `real_map`
        if key not in _CACHE:
            _CACHE[key] = load_map(path)
        return _CACHE[key]

    return get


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
    from stack.credentials import create_credentials

    path = tmp_path_factory.mktemp("bus") / "bus-credentials"
    create_credentials(path)
    os.environ["DECISION_NAV_CREDENTIALS"] = str(path)
    yield
    os.environ.pop("DECISION_NAV_CREDENTIALS", None)


@pytest.fixture(scope="session")
def campus():
    from maps import load_map

    if "campus" not in _CACHE:
        _CACHE["campus"] = load_map()
    return _CACHE["campus"]


@pytest.fixture(scope="session")
def real_map():
    """A loader of one real map by file name (skips with a reason when ../shared/maps lacks it)."""
    from maps import load_map

    def get(name: str):
        path = REAL_DIR / name
        if not path.exists():
            pytest.skip(f"real map {name} not found in {REAL_DIR} (the project keeps them in ../shared/maps)")
        if name not in _CACHE:
            _CACHE[name] = load_map(path)
        return _CACHE[name]

    return get
