"""Shared test set-up: headless rendering, one thread per library (the CI has 2 cores), and the maps
every layer's tests use: the bundled campus map and the real OSM extracts in ../shared/maps."""

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("LP_NUM_THREADS", "0")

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
