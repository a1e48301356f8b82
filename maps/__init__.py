"""The map layer: OSM XML -> walkable multi-level graph in metres, places, elevators, corridors.

Public API (other layers code against it): `load_map`, `bundled_map_path`, `CampusMap`, `Place`,
`Elevator`, `NearestPoint`, `MapConfig`, `MapError`, `WalkProfile` (which ways a walking robot may
use; named profiles in `WALK_PROFILES`), `LoadReport` (what a load used and could not: `map.report`). This package imports nothing else of ours.
"""

from maps.errors import MapError
from maps.levels import format_level, parse_levels
from maps.loader import MapConfig, bundled_map_path, load_map
from maps.model import CampusMap, Elevator, NearestPoint, Place
from maps.report import LoadReport
from maps.walk import WALK_PROFILES, WalkProfile, get_walk_profile

__all__ = [
    "WALK_PROFILES",
    "CampusMap",
    "Elevator",
    "LoadReport",
    "MapConfig",
    "MapError",
    "NearestPoint",
    "Place",
    "WalkProfile",
    "bundled_map_path",
    "format_level",
    "get_walk_profile",
    "load_map",
    "parse_levels",
]
