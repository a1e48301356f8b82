"""The planner layer: route search on the map, maneuvers (intentions), route tracking and replanning.

Public API: `Planner(campus_map, PlannerConfig).plan(origin, destination, avoid_stairs=False) -> Route`,
`RouteTracker(campus_map, route, TrackerConfig).update(PoseInput) -> RouteStatus`, the error types.
Imports maps and stack.modes only.
"""

from planner.errors import (
    AmbiguousPlaceError,
    OffMapError,
    PlaceError,
    PlanError,
    UnknownPlaceError,
    UnreachableError,
)
from planner.places import Endpoint, PlaceResolver
from planner.planner import Planner, PlannerConfig
from planner.route import Maneuver, Route
from planner.tracker import PoseInput, RouteStatus, RouteTracker, TrackerConfig

__all__ = [
    "AmbiguousPlaceError",
    "Endpoint",
    "Maneuver",
    "OffMapError",
    "PlaceError",
    "PlaceResolver",
    "PlanError",
    "Planner",
    "PlannerConfig",
    "PoseInput",
    "Route",
    "RouteStatus",
    "RouteTracker",
    "TrackerConfig",
    "UnknownPlaceError",
    "UnreachableError",
]
