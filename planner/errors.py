"""User-facing planner errors: each message says what was wrong and what would work."""

from __future__ import annotations


class PlanError(Exception):
    """Base of the planner's user errors (the CLI prints them as one line)."""


class PlaceError(PlanError):
    """An origin or destination that cannot be understood: unknown, ambiguous, or malformed."""


class UnknownPlaceError(PlaceError):
    """No place, node or coordinate matches; the message lists close matches."""


class AmbiguousPlaceError(PlaceError):
    """Several places match; the message lists them with their refs and levels."""


class OffMapError(PlaceError):
    """A coordinate farther from any walkable way than the snapping limit."""


class UnreachableError(PlanError):
    """No route joins the origin and the destination (under the options given)."""
