"""A planned route: polyline, per-segment edges and levels, cumulative distance and time, maneuvers
(and `merge_close_turns`, which smooths turns closer than a distance into one move or none)."""

from __future__ import annotations

import bisect
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from core.modes import Mode
from maps import format_level
from planner.places import Endpoint

log = logging.getLogger(__name__)
TURNS = (Mode.TURN_LEFT, Mode.TURN_RIGHT)


@dataclass(frozen=True)
class Maneuver:
    """An intention event along the route.

    mode: TURN_LEFT / TURN_RIGHT at a junction, TAKE_ELEVATOR at an elevator (GO_FORWARD elsewhere).
    at_m: distance along the route of the junction or the elevator entry; node: that graph node;
    level: its level. turn_deg: signed route turn (left positive). end_m / to_level / exit_node: where
    an elevator ride ends, or the last junction of a merged turn (`merge_close_turns`); equal to
    at_m / level / node for a single turn.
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
            note = f"turn {abs(self.turn_deg):.0f} deg {'left' if self.turn_deg > 0 else 'right'}"
            return note + (f" (to node {self.exit_node} at {self.end_m:.1f} m)" if self.end_m > self.at_m else "")
        return ""


def merge_close_turns(maneuvers: Sequence[Maneuver], merge_m: float, min_turn_deg: float) -> list[Maneuver]:
    """The maneuvers with turns closer than `merge_m` to each other merged into one move or none.

    A sidewalk that jogs across a street gives a turn and its opposite a few metres apart, each
    announced ahead of its junction: two contradicting modes within a second. A run of turns whose
    consecutive junctions are less than `merge_m` apart (a take-elevator ends a run; it is never
    merged or moved) is judged by its net heading change, the sum of its signed turns (the headings
    between the junctions telescope) wrapped to (-180, 180]: turns of 90, 100 and 88 deg left net
    an 82 deg right, not a 278 deg left. Below `min_turn_deg` the run is dropped: a jog (left then
    right, or right then left) is driven in go-forward. Otherwise it becomes one turn in the net
    direction that starts (`at_m`, `node`) at the run's first turn of that direction (for a
    same-direction pair, the first: the robot starts turning there) and ends (`end_m`, `exit_node`)
    at the run's last junction, so the intention lasts until the robot is out of it. Consecutive
    turns of the result are at least `merge_m` apart (next `at_m` - previous `end_m`), unless an
    elevator ride lies between them. `merge_m <= 0` keeps every maneuver.
    """
    ordered = sorted(maneuvers, key=lambda m: m.at_m)
    if merge_m <= 0:
        return ordered
    out: list[Maneuver] = []
    run: list[Maneuver] = []
    for m in [*ordered, None]:
        is_turn = m is not None and m.mode in TURNS
        if run and (not is_turn or m.at_m - run[-1].end_m >= merge_m):
            out.extend(_merge_run(run, min_turn_deg))
            run = []
        if is_turn:
            run.append(m)
        elif m is not None:
            out.append(m)
    return out


def wrap_deg(deg: float) -> float:
    """`deg` wrapped to (-180, 180]: 278 -> -82 (left positive)."""
    out = math.fmod(deg, 360.0)
    if out > 180.0:
        out -= 360.0
    elif out <= -180.0:
        out += 360.0
    return out


def _merge_run(run: list[Maneuver], min_turn_deg: float) -> list[Maneuver]:
    if len(run) == 1:
        return run
    net = wrap_deg(sum(m.turn_deg for m in run))
    where = ", ".join(f"{m.mode.label} at {m.at_m:.1f} m" for m in run)
    if abs(net) < min_turn_deg:
        log.debug("turns %s merged into go-forward (net %.0f deg)", where, net)
        return []
    # the run's first turn in the net direction (three 100 deg lefts net a 60 deg right: none; then the first)
    first = next((m for m in run if (m.turn_deg > 0) == (net > 0)), run[0])
    last = run[-1]
    mode = Mode.TURN_LEFT if net > 0 else Mode.TURN_RIGHT
    log.debug("turns %s merged into one %s (net %.0f deg)", where, mode.label, net)
    return [Maneuver(mode, first.at_m, first.node, first.level, net, last.end_m, last.to_level, last.exit_node)]


@dataclass
class Route:
    """A route from `origin` to `destination`.

    polyline: [(x, y, level)] vertices in metres; cum_m[i]: distance along the route of vertex i;
    cum_s[i]: planned time to reach it (s); seg_edge[i]: graph edge (u, v, key) of segment i (i -> i+1);
    seg_kind[i]: "walk" | "stairs" | "elevator"; seg_levels[i]: (lowest, highest) level of segment i.
    nodes: graph node ids passed, node_m: their distances along the route, node_vertex: their
    polyline vertex indices. maneuvers: turn and elevator
    events (go-forward everywhere else). length_m: horizontal length; eta_s: planned time.
    seg_highway[i]: the OSM `highway` value of segment i's edge ("" where unknown).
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
    seg_highway: list[str] = field(default_factory=list)

    def metres_by_highway(self) -> dict[str, float]:
        """Horizontal metres per `highway` value of the edges used, longest first ("unknown" if untagged)."""
        out: dict[str, float] = {}
        for hw, a, b in zip(self.seg_highway, self.cum_m, self.cum_m[1:]):
            if b - a > 0:
                key = hw or "unknown"
                out[key] = out.get(key, 0.0) + (b - a)
        return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))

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
        """`{"length_m", "eta_s", "maneuvers", "path", "from", "to", "nodes", "levels", "avoid_stairs",
        "metres_by_highway"}`."""
        return {
            "from": self.origin.to_json(),
            "to": self.destination.to_json(),
            "length_m": round(self.length_m, 2),
            "eta_s": round(self.eta_s, 1),
            "avoid_stairs": self.avoid_stairs,
            "levels": list(self.levels),
            "metres_by_highway": {k: round(v, 2) for k, v in self.metres_by_highway().items()},
            "maneuvers": [m.to_json() for m in self.maneuvers],
            "nodes": list(self.nodes),
            "path": [[round(x, 3), round(y, 3), lv] for x, y, lv in self.polyline],
        }
