"""Tasks along a polyline route: `blindspot` (baskets in a corridor), `loop` (4 turns), `corridor` (training).

A route is a polyline of waypoints; each interior waypoint is a junction (a turn, with a dead-end
stub straight ahead so that going straight is possible and wrong). Baskets sit on the segments.
Steps: every basket (avoided = ok; a collision fails it and a "human" puts the robot past it) and
every turn (taken = ok; missed = fail, the robot is put into the right corridor).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from shapely.geometry import LineString
from shapely.ops import unary_union

from core.modes import Mode
from sim.scenario import Param
from sim.tasks.base import Task, TaskState
from sim.world import Obstacle, World, corridor_polygon

BASKET_RADIUS_M = 0.13
BASKET_HEIGHT_M = 0.2


@dataclass
class Basket:
    name: str
    seg: int
    along: float  # metres from the segment start
    lateral: float  # metres to the left of the centreline
    x: float
    y: float
    resolved: bool = False
    hit: bool = False


class RouteTask(Task):
    """Shared machinery: route geometry, progress, junction and basket steps, the mode signal."""

    closed_loop = False

    def route(self) -> list[tuple[float, float]]:
        raise NotImplementedError

    def basket_specs(self, seg_lengths: list[float]) -> list[tuple[int, float, float]]:
        """(segment, along, lateral) of each basket."""
        return []

    def build(self):
        w = self.sample("corridor_width_m")
        self.width = w
        pts = [np.asarray(p, float) for p in self.route()]
        w = self.width = self.route_width(w)
        self.pts = pts
        self.dirs = [(b - a) / np.linalg.norm(b - a) for a, b in itertools.pairwise(pts)]
        self.lens = [float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(pts)]
        stub_len = self.p.get("stub_length_m", 3.0)
        world = self.make_world(pts, w, stub_len)
        lv = self.level
        self.baskets = []
        for i, (seg, along, lat) in enumerate(self.basket_specs(self.lens)):
            n = np.array([-self.dirs[seg][1], self.dirs[seg][0]])
            c = pts[seg] + self.dirs[seg] * along + n * lat
            self.baskets.append(Basket(f"basket_{i}", seg, along, lat, float(c[0]), float(c[1])))
            world.obstacles.append(
                Obstacle(
                    f"basket_{i}",
                    "basket",
                    float(c[0]),
                    float(c[1]),
                    lv,
                    0.0,
                    BASKET_RADIUS_M,
                    BASKET_HEIGHT_M,
                    rgb=tuple(float(v) for v in self.rng.uniform(0.1, 0.9, 3)),
                    rgb2=(0.1, 0.1, 0.12),
                )
            )
        zone = unary_union(
            [
                LineString(
                    [
                        tuple(pts[k] + self.dirs[k - 1] * (w / 2 + 1.2)),
                        tuple(pts[k] + self.dirs[k - 1] * (w / 2 + stub_len)),
                    ]
                ).buffer(w / 2 - 0.05, cap_style="flat")
                for k in range(1, len(pts) - 1)
                if stub_len > 1.6 and self.stubs
            ]
            + ([self.end_zone()] if self.end_zone() is not None else [])
        )
        self.decorate(world, lv, avoid=None, clutter_zone=zone)
        self.k = 0  # current segment
        self.n_turns = len(pts) - 2
        self.tracker.n_steps = self.n_turns + len(self.baskets)
        self.turn_signs = []
        for k in range(1, len(pts) - 1):
            a, b = self.dirs[k - 1], self.dirs[k]
            self.turn_signs.append(1 if a[0] * b[1] - a[1] * b[0] > 0 else -1)
        self._hit_latched = False
        self._terminated = False
        yaw = math.atan2(self.dirs[0][1], self.dirs[0][0])
        start = pts[0] + self.dirs[0] * self.start_along()
        return world, (float(start[0]), float(start[1]), yaw, lv)

    level = 1.0
    """The level the route is on."""
    stubs = True
    """Junctions get a dead-end stub straight ahead (the synthetic corridors; a map has its own)."""

    def route_width(self, sampled: float) -> float:
        """The corridor width of the episode, given the sampled `corridor_width_m` (after `route()`)."""
        return sampled

    def make_world(self, pts: list[np.ndarray], width: float, stub_len: float) -> World:
        """The episode's world around the route: the corridor along `pts` plus a dead-end stub at each junction."""
        parts = [corridor_polygon([tuple(p) for p in pts], width)]
        for k in range(1, len(pts) - 1):
            d = self.dirs[k - 1]
            parts.append(
                LineString([tuple(pts[k]), tuple(pts[k] + d * (width / 2 + stub_len))]).buffer(
                    width / 2, cap_style="flat"
                )
            )
        area = unary_union(parts).buffer(0)
        return World({self.level: area}, lighting=self.lighting(), appearance=self.appearance())

    def start_along(self) -> float:
        return 1.0

    def end_zone(self):
        """Where floor clutter may go at the route's end (None: nowhere)."""
        if self.closed_loop:
            return None
        e, d = self.pts[-1], self.dirs[-1]
        return LineString([tuple(e - d * 0.6), tuple(e)]).buffer(self.width / 2 - 0.02, cap_style="flat")

    # --- progress -------------------------------------------------------------------------------
    def local(self, x: float, y: float, k: int | None = None) -> tuple[float, float]:
        """(along, lateral) of a point relative to segment k (default: the current one)."""
        k = self.k if k is None else k
        d = self.dirs[k]
        r = np.array([x, y]) - self.pts[k]
        return float(r @ d), float(-r[0] * d[1] + r[1] * d[0])

    def update(self, session, collided: bool) -> TaskState:
        events: list[str] = []
        t = session.time_s
        x, y, _, _ = session.pose()
        length = session.config.spot.length_m
        cl = session.clearance()
        if collided and not self._hit_latched:
            self._hit_latched = True
            events.append(
                self.tracker.event(t, f"collision:{cl.obstacle_name if cl.obstacle_m < cl.wall_m else 'wall'}")
            )
            target = self._pending_basket(x, y, prefer=cl.obstacle_name)
            if target is not None:
                target.hit = True
        elif not collided:
            self._hit_latched = False
        # baskets on the current segment
        for b in self.baskets:
            if b.resolved or b.seg != self.k:
                continue
            s, _ = self.local(x, y)
            if b.hit:
                b.resolved = True
                events.append(self.tracker.fail(t, b.name))
                p = self.pts[b.seg] + self.dirs[b.seg] * (b.along + BASKET_RADIUS_M + 0.45 + length / 2)
                session.teleport(float(p[0]), float(p[1]), math.atan2(self.dirs[b.seg][1], self.dirs[b.seg][0]))
                events.append(self.tracker.event(t, f"intervention:{b.name}"))
                x, y, _yaw, _ = session.pose()
            elif s - length / 2 > b.along + BASKET_RADIUS_M:
                b.resolved = True
                events.append(self.tracker.ok(t, b.name))
        # junction at the end of the current segment
        if self.k < len(self.dirs) - 1:
            s, _lat = self.local(x, y)
            s2, lat2 = self.local(x, y, self.k + 1)
            name = f"turn_{self.k}"
            if s2 > self.width / 2 + 0.8 and abs(lat2) < self.width / 2:
                events.append(self.tracker.ok(t, name))
                self._advance_segment()
            elif s - self.lens[self.k] > self.width / 2 + 0.6 or s2 < -(self.width / 2 + 0.6):
                events.append(self.tracker.fail(t, name))
                k1 = self.k + 1
                p = self.pts[k1] + self.dirs[k1] * (self.width / 2 + 1.0)
                session.teleport(float(p[0]), float(p[1]), math.atan2(self.dirs[k1][1], self.dirs[k1][0]))
                events.append(self.tracker.event(t, f"intervention:{name}"))
                self._advance_segment()
        else:
            s, _ = self.local(x, y)
            if s >= self.lens[self.k] - self.finish_margin():
                # every basket passed on the last segment is resolved above; any left are failures
                for b in self.baskets:
                    if not b.resolved:
                        b.resolved = True
                        events.append(self.tracker.fail(t, b.name))
                events.append(self.tracker.event(t, "finished"))
                self._terminated = True
        return TaskState(events, self._terminated)

    def finish_margin(self) -> float:
        return 0.0 if self.closed_loop else 1.5

    def _advance_segment(self) -> None:
        for b in self.baskets:
            if b.seg == self.k and not b.resolved:
                b.resolved = True
                self.tracker.fail(self.session.time_s if self.session else 0.0, b.name)
        self.k += 1

    def _pending_basket(self, x: float, y: float, prefer: str | None) -> Basket | None:
        for b in self.baskets:
            if b.name == prefer and not b.resolved:
                return b
        return None

    def mode(self, session) -> Mode:
        if self.k >= len(self.dirs) - 1:
            return Mode.GO_FORWARD
        x, y, _, _ = session.pose()
        s, _ = self.local(x, y)
        if s >= self.lens[self.k] - self.p.get("turn_announce_m", 3.0) - self.width / 2:
            return Mode.TURN_LEFT if self.turn_signs[self.k] > 0 else Mode.TURN_RIGHT
        return Mode.GO_FORWARD

    def privileged(self) -> dict:
        return {
            "route": [tuple(p) for p in self.pts],
            "segment": self.k,
            "width": self.width,
            "baskets": [(b.x, b.y, BASKET_RADIUS_M) for b in self.baskets],
        }


class BlindspotTask(RouteTask):
    """Five 20 cm baskets 5 m apart in a 20 m x 2.5 m corridor (n = 5 steps)."""

    name = "blindspot"
    PARAMS: ClassVar[dict[str, Param]] = {
        "corridor_length_m": Param("float", 26.0, 8.0, 100.0, help="corridor length (5 baskets 5 m apart need 26 m)"),
        "n_baskets": Param("int", 5, 1, 20, help="baskets (steps)"),
        "basket_spacing_m": Param("float", 5.0, 2.5, 20.0, help="distance between baskets"),
        "first_basket_m": Param("float", 3.0, 2.5, 20.0, help="first basket from the corridor start"),
        "basket_lateral_m": Param("range", [-0.3, 0.3], -0.6, 0.6, help="basket offset from the centreline"),
    }

    def route(self):
        return [(0.0, 0.0), (self.p["corridor_length_m"], 0.0)]

    def basket_specs(self, seg_lengths):
        out = []
        for i in range(self.p["n_baskets"]):
            a = self.p["first_basket_m"] + i * self.p["basket_spacing_m"]
            if a > seg_lengths[0] - 2.5:
                break
            out.append((0, a, self.sample("basket_lateral_m")))
        return out


class LoopTask(RouteTask):
    """A building loop with 4 turns, each announced by the intention at its junction (n = 4 steps)."""

    name = "loop"
    closed_loop = True
    DEFAULTS: ClassVar[dict[str, object]] = {"time_limit_s": 180.0}
    PARAMS: ClassVar[dict[str, Param]] = {
        "loop_length_m": Param("range", [14.0, 18.0], 8.0, 60.0, help="loop size along x (centrelines)"),
        "loop_width_m": Param("range", [10.0, 13.0], 8.0, 60.0, help="loop size along y (centrelines)"),
        "turn_direction": Param("choice", ["left", "right"], choices=("left", "right"), help="turn side"),
        "stub_length_m": Param("float", 3.0, 1.0, 10.0, help="dead end straight ahead at each junction"),
        "turn_announce_m": Param("float", 3.0, 0.5, 10.0, help="the turn mode starts this far before a junction"),
    }

    def route(self):
        a, b = self.sample("loop_length_m"), self.sample("loop_width_m")
        corners = [(a / 2, 0.0), (a, 0.0), (a, b), (0.0, b), (0.0, 0.0), (a / 2, 0.0)]
        if self.sample("turn_direction") == "right":
            corners = [(x, -y) for x, y in corners]
        return corners

    def start_along(self) -> float:
        return 0.0


class CorridorTask(RouteTask):
    """Training data: a random corridor with turns (junctions with dead ends) and baskets."""

    name = "corridor"
    DEFAULTS: ClassVar[dict[str, object]] = {"time_limit_s": 240.0}
    PARAMS: ClassVar[dict[str, Param]] = {
        "n_turns": Param("int", 3, 0, 8, help="turns (left/right drawn at random)"),
        "segment_length_m": Param("range", [7.0, 12.0], 5.0, 40.0, help="length of each straight segment"),
        "baskets_per_segment": Param("int", 1, 0, 4, help="baskets on each segment (placed away from junctions)"),
        "basket_lateral_m": Param("range", [-0.4, 0.4], -0.6, 0.6, help="basket offset from the centreline"),
        "stub_length_m": Param("float", 3.0, 1.0, 10.0, help="dead end straight ahead at each junction"),
        "turn_announce_m": Param("float", 3.0, 0.5, 10.0, help="the turn mode starts this far before a junction"),
    }

    def route(self):
        for _ in range(100):
            pts = [np.zeros(2)]
            heading = 0.0
            for i in range(self.p["n_turns"] + 1):
                length = self.sample("segment_length_m")
                pts.append(pts[-1] + length * np.array([math.cos(heading), math.sin(heading)]))
                if i < self.p["n_turns"]:
                    heading += math.pi / 2 * (1 if self.rng.random() < 0.5 else -1)
            if LineString([tuple(p) for p in pts]).buffer(5.0, cap_style="flat").is_valid and _no_overlap(pts, 6.0):
                return [tuple(p) for p in pts]
        raise RuntimeError("could not draw a non-overlapping corridor")

    def basket_specs(self, seg_lengths):
        out = []
        for k, length in enumerate(seg_lengths):
            room = [(3.5, length - 4.0)]
            lo, hi = room[0]
            n = self.p["baskets_per_segment"]
            if hi - lo < 2.0 or n == 0:
                continue
            positions = np.sort(self.rng.uniform(lo, hi, n))
            for a in positions:
                if out and out[-1][0] == k and a - out[-1][1] < 3.0:
                    continue
                out.append((k, float(a), self.sample("basket_lateral_m")))
        return out


def _no_overlap(pts, clearance: float) -> bool:
    segs = [LineString([tuple(a), tuple(b)]) for a, b in itertools.pairwise(pts)]
    for i in range(len(segs)):
        for j in range(i + 2, len(segs)):
            if segs[i].distance(segs[j]) < clearance:
                return False
    return True
