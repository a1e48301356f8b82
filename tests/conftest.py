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
_CACHE: dict = {}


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
