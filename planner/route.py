"""A planned route: polyline, per-segment edges and levels, cumulative distance and time, maneuvers."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

from maps import format_level
from planner.places import Endpoint
from stack.modes import Mode


@dataclass(frozen=True)
class Maneuver:
    """An intention event along the route.

    mode: TURN_LEFT / TURN_RIGHT at a junction, TAKE_ELEVATOR at an elevator (GO_FORWARD elsewhere).
    at_m: distance along the route of the junction or the elevator entry; node: that graph node;
    level: its level. turn_deg: signed route turn (left positive). end_m / to_level / exit_node: where
    an elevator ride ends (equal to at_m / level / node for turns).
    """

    mode: Mode
    at_m: float
    node: int
    level: float
    turn_deg: float = 0.0
    end_m: float = 0.0
    to_level: float = 0.0
    exit_node: int = 0

    def to_json(self) -> dict:
        """`{"mode", "at_m", "node", "level", ...}` with the mode's label."""
        out = {"mode": self.mode.label, "at_m": round(self.at_m, 2), "node": self.node, "level": self.level}
        if self.mode in (Mode.TURN_LEFT, Mode.TURN_RIGHT):
            out["turn_deg"] = round(self.turn_deg, 1)
        if self.mode == Mode.TAKE_ELEVATOR:
            out.update(end_m=round(self.end_m, 2), to_level=self.to_level, exit_node=self.exit_node)
        return out

    def describe(self) -> str:
        """A short note for tables: `turn 90 deg left`, `ride to level 2`."""
        if self.mode == Mode.TAKE_ELEVATOR:
            return f"ride to level {format_level(self.to_level)} (exit node {self.exit_node})"
        if self.mode in (Mode.TURN_LEFT, Mode.TURN_RIGHT):
            return f"turn {abs(self.turn_deg):.0f} deg {'left' if self.turn_deg > 0 else 'right'}"
        return ""


@dataclass
class Route:
    """A route from `origin` to `destination`.

    polyline: [(x, y, level)] vertices in metres; cum_m[i]: distance along the route of vertex i;
    cum_s[i]: planned time to reach it (s); seg_edge[i]: graph edge (u, v, key) of segment i (i -> i+1);
    seg_kind[i]: "walk" | "stairs" | "elevator"; seg_levels[i]: (lowest, highest) level of segment i.
    nodes: graph node ids passed, node_m: their distances along the route, node_vertex: their
    polyline vertex indices. maneuvers: turn and elevator
    events (go-forward everywhere else). length_m: horizontal length; eta_s: planned time.
    """

    origin: Endpoint
    destination: Endpoint
    polyline: list[tuple[float, float, float]]
    cum_m: list[float]
    cum_s: list[float]
    seg_edge: list[tuple[int, int, int]]
    seg_kind: list[str]
    seg_levels: list[tuple[float, float]]
    nodes: list[int]
    node_m: list[float]
    maneuvers: list[Maneuver] = field(default_factory=list)
    avoid_stairs: bool = False
    node_vertex: list[int] = field(default_factory=list)

    @property
    def length_m(self) -> float:
        """Horizontal length, metres."""
        return self.cum_m[-1] if self.cum_m else 0.0

    @property
    def eta_s(self) -> float:
        """Planned time from origin to destination, seconds."""
        return self.cum_s[-1] if self.cum_s else 0.0

    @property
    def levels(self) -> tuple[float, ...]:
        """The levels the route touches, sorted."""
        return tuple(sorted({p[2] for p in self.polyline}))

    def point_at(self, s: float) -> tuple[float, float]:
        """The (x, y) at distance `s` along the route (clamped to its ends)."""
        cm = self.cum_m
        if s <= 0 or len(cm) < 2:
            return self.polyline[0][0], self.polyline[0][1]
        if s >= cm[-1]:
            return self.polyline[-1][0], self.polyline[-1][1]
        i = max(0, min(bisect.bisect_right(cm, s) - 1, len(cm) - 2))
        while i < len(cm) - 2 and cm[i + 1] - cm[i] <= 1e-12:
            i += 1
        seg = cm[i + 1] - cm[i]
        t = 0.0 if seg <= 1e-12 else (s - cm[i]) / seg
        (x0, y0, _), (x1, y1, _) = self.polyline[i], self.polyline[i + 1]
        return x0 + t * (x1 - x0), y0 + t * (y1 - y0)

    def time_at(self, s: float) -> float:
        """Planned time (s) to reach distance `s` along the route."""
        cm = self.cum_m
        if s <= 0 or len(cm) < 2:
            return 0.0
        if s >= cm[-1]:
            return self.cum_s[-1]
        i = max(0, min(bisect.bisect_right(cm, s) - 1, len(cm) - 2))
        seg = cm[i + 1] - cm[i]
        t = 0.0 if seg <= 1e-12 else (s - cm[i]) / seg
        return self.cum_s[i] + t * (self.cum_s[i + 1] - self.cum_s[i])

    def heading_between(self, s0: float, s1: float) -> float | None:
        """Heading (rad, x east = 0, counter-clockwise) from point s0 to point s1; None if too close."""
        x0, y0 = self.point_at(s0)
        x1, y1 = self.point_at(s1)
        if math.hypot(x1 - x0, y1 - y0) < 0.25:
            return None
        return math.atan2(y1 - y0, x1 - x0)

    def to_json(self) -> dict:
        """`{"length_m", "eta_s", "maneuvers", "path", "from", "to", "nodes", "levels", "avoid_stairs"}`."""
        return {
            "from": self.origin.to_json(),
            "to": self.destination.to_json(),
            "length_m": round(self.length_m, 2),
            "eta_s": round(self.eta_s, 1),
            "avoid_stairs": self.avoid_stairs,
            "levels": list(self.levels),
            "maneuvers": [m.to_json() for m in self.maneuvers],
            "nodes": list(self.nodes),
            "path": [[round(x, 3), round(y, 3), lv] for x, y, lv in self.polyline],
        }
