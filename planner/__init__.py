"""The planner layer: route search on the map, maneuvers (intentions), route tracking and replanning.

Public API: `Planner(campus_map, PlannerConfig).plan(origin, destination, avoid_stairs=False) -> Route`,
`RouteTracker(campus_map, route, TrackerConfig).update(PoseInput) -> RouteStatus`, the error types.
Imports maps and core.modes only. Importing the package is light: each name loads its module
(networkx, pyproj) at its first use.
"""

from core.lazy import lazy_exports

_LAZY = {
    "AmbiguousPlaceError": "planner.errors",
    "OffMapError": "planner.errors",
    "PlaceError": "planner.errors",
    "PlanError": "planner.errors",
    "UnknownPlaceError": "planner.errors",
    "UnreachableError": "planner.errors",
    "Endpoint": "planner.places",
    "PlaceResolver": "planner.places",
    "Planner": "planner.planner",
    "PlannerConfig": "planner.planner",
    "Maneuver": "planner.route",
    "Route": "planner.route",
    "PoseInput": "planner.tracker",
    "RouteStatus": "planner.tracker",
    "RouteTracker": "planner.tracker",
    "TrackerConfig": "planner.tracker",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
