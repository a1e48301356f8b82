"""The map layer: OSM XML -> walkable multi-level graph in metres, places, elevators, corridors.

Public API (other layers code against it): `load_map`, `bundled_map_path`, `CampusMap`, `Place`,
`Elevator`, `NearestPoint`, `MapConfig`, `MapError`, `WalkProfile` (which ways a walking robot may
use; named profiles in `WALK_PROFILES`), `LoadReport` (what a load used and could not: `map.report`). This package imports nothing else of ours.
Importing it is light: each name loads its module (networkx, shapely) at its first use.
"""

from core.lazy import lazy_exports

_LAZY = {
    "MapError": "maps.errors",
    "format_level": "maps.levels",
    "parse_levels": "maps.levels",
    "MapConfig": "maps.loader",
    "bundled_map_path": "maps.loader",
    "load_map": "maps.loader",
    "CampusMap": "maps.model",
    "Elevator": "maps.model",
    "NearestPoint": "maps.model",
    "Place": "maps.model",
    "LoadReport": "maps.report",
    "WALK_PROFILES": "maps.walk",
    "WalkProfile": "maps.walk",
    "get_walk_profile": "maps.walk",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
