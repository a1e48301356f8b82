"""The demo's scene: clutter and walking pedestrians placed along the planned route in the map world.

`place_scene(campus_map, polyline, config, seed)` puts static clutter (boxes, bins, plants) against a
wall of the route's long straight segments and one walking pedestrian per chosen segment, in the
lane on the other side, walking back and forth along it (so it comes towards the robot and passes
it). The objects are `sim.world.Obstacle`s for `sim.mapworld.map_session(..., obstacles=...)`;
`DemoWorld` (a `stack.runtime.robots.MapWorld`) moves the pedestrians after every `advance`.
Nothing is placed within `end_margin_m` of a segment's ends (junctions, elevator halls).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point

from core.config import check
from stack.runtime.robots import MapWorld

PED_RADIUS_M = 0.25


@dataclass(frozen=True)
class SceneConfig:
    """`clutter_per_segment` static objects per 8 m of each straight of at least `min_segment_m`; `pedestrians`
    walkers on the longest straights, at `pedestrian_speed_mps`; `wall_gap_m` left between an object
    and the wall; `end_margin_m` kept free at both ends of a straight."""

    clutter_per_segment: int = 1
    pedestrians: int = 1
    min_segment_m: float = 6.0
    pedestrian_speed_mps: float = 0.7
    wall_gap_m: float = 0.12
    end_margin_m: float = 2.5

    def __post_init__(self) -> None:
        for name in ("clutter_per_segment", "pedestrians"):
            v = getattr(self, name)
            check(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 10, "SceneConfig", name, v,
                  "expected an int in [0, 10]")
        for name in ("min_segment_m", "pedestrian_speed_mps", "wall_gap_m", "end_margin_m"):
            v = getattr(self, name)
            check(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                  "SceneConfig", name, v, "expected a finite number > 0")


@dataclass
class Walker:
    """A pedestrian walking back and forth between `a` and `b` (x, y) on `level` at `speed` m/s."""

    name: str
    a: tuple[float, float]
    b: tuple[float, float]
    level: float
    speed: float
    s: float = 0.0  # distance walked from a towards b
    forward: bool = True
    trace: list[tuple[float, float, float]] = field(default_factory=list)  # (t, x, y)

    @property
    def length(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])

    def position(self) -> tuple[float, float, float]:
        """(x, y, yaw) now."""
        f = self.s / max(self.length, 1e-9)
        x = self.a[0] + (self.b[0] - self.a[0]) * f
        y = self.a[1] + (self.b[1] - self.a[1]) * f
        yaw = math.atan2(self.b[1] - self.a[1], self.b[0] - self.a[0]) + (0.0 if self.forward else math.pi)
        return x, y, yaw

    def update(self, dt: float) -> None:
        self.s += (1.0 if self.forward else -1.0) * self.speed * dt
        if self.s >= self.length:
            self.s, self.forward = self.length, False
        elif self.s <= 0.0:
            self.s, self.forward = 0.0, True


@dataclass
class Scene:
    """The placed objects (`obstacles`, including the pedestrians' bodies) and the `walkers`."""

    obstacles: list = field(default_factory=list)
    walkers: list[Walker] = field(default_factory=list)

    def clutter(self) -> list:
        return [o for o in self.obstacles if not o.dynamic]


def _half_width(area, p: np.ndarray, n: np.ndarray, limit: float = 3.0) -> float:
    """How far the walkable `area` extends from p along the unit normal n (0.05 m steps)."""
    d = 0.0
    while d < limit and area.contains(Point(*(p + n * (d + 0.05)))):
        d += 0.05
    return d


def _straights(polyline, min_len: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """The route's straights at least `min_len` long: (start, end, level); collinear same-level segments
    (a straight through a junction) are merged."""
    merged: list[list] = []
    for (x0, y0, l0), (x1, y1, l1) in itertools.pairwise(polyline):
        if l0 != l1 or math.hypot(x1 - x0, y1 - y0) < 1e-6:
            merged.append(None)
            continue
        heading = math.atan2(y1 - y0, x1 - x0)
        last = merged[-1] if merged else None
        if last is not None and last[2] == l0 and abs(math.remainder(heading - last[3], 2 * math.pi)) < 0.05:
            last[1] = (x1, y1)
        else:
            merged.append([(x0, y0), (x1, y1), float(l0), heading])
    return [(np.array(a, float), np.array(b, float), lv) for a, b, lv, _ in filter(None, merged)
            if math.dist(a, b) >= min_len]


def place_scene(campus_map, polyline, config: SceneConfig | None = None, seed: int = 0) -> Scene:
    """Clutter and pedestrians along the route `polyline` [(x, y, level)] (see the module docstring)."""
    from sim.world import Obstacle

    cfg = config or SceneConfig()
    rng = np.random.default_rng(seed)
    scene = Scene()
    segs = _straights(polyline, cfg.min_segment_m)
    walker_segs = {i for i in sorted(range(len(segs)), key=lambda i: -np.linalg.norm(segs[i][1] - segs[i][0]))
                   [:cfg.pedestrians]}
    for k, (p0, p1, level) in enumerate(segs):
        area = campus_map.corridors(level)
        length = float(np.linalg.norm(p1 - p0))
        u = (p1 - p0) / length
        n = np.array([-u[1], u[0]])
        side = 1.0 if k % 2 == 0 else -1.0
        usable = length - 2 * cfg.end_margin_m
        n_clutter = cfg.clutter_per_segment * max(1, round(usable / 8.0))  # about one per 8 m of straight
        for j in range(n_clutter):
            r = float(rng.uniform(0.15, 0.22))
            f = (j + 0.5) / n_clutter
            p = p0 + u * (cfg.end_margin_m + usable * float(np.clip(f + rng.uniform(-0.1, 0.1), 0.05, 0.95)))
            off = _half_width(area, p, n * side) - r - cfg.wall_gap_m
            if off - r < 0.55:  # too narrow: the robot could not pass on the route's centre line
                continue
            q = p + n * side * off
            kind = ("box", "bin", "plant")[int(rng.integers(3))]
            height = {"box": 0.6, "bin": 0.8, "plant": 0.8}[kind]
            rgb = tuple(float(c) for c in rng.uniform(0.15, 0.85, 3))
            scene.obstacles.append(Obstacle(f"clutter{k}_{j}", kind, float(q[0]), float(q[1]), level,
                                            float(rng.uniform(0, math.pi)), r, height, rgb))
        if k in walker_segs and usable > 2.0:
            mid = (p0 + p1) / 2
            off = _half_width(area, mid, -n * side) - PED_RADIUS_M - cfg.wall_gap_m
            if off - PED_RADIUS_M < 0.5:
                continue
            lane = -n * side * off
            a, b = p1 - u * cfg.end_margin_m + lane, p0 + u * cfg.end_margin_m + lane  # walks towards the robot
            name = f"pedestrian{k}"
            w = Walker(name, (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), level, cfg.pedestrian_speed_mps)
            x, y, yaw = w.position()
            shirt = tuple(float(c) for c in rng.uniform(0.1, 0.9, 3))
            scene.obstacles.append(Obstacle(name, "pedestrian", x, y, level, yaw, PED_RADIUS_M, 1.75, shirt,
                                            (0.15, 0.15, 0.3), dynamic=True))
            scene.walkers.append(w)
    return scene


class DemoWorld(MapWorld):
    """A map session with the scene's pedestrians walking (moved after every `advance`)."""

    def __init__(self, session, scene: Scene, release_gl: bool = True) -> None:
        super().__init__(session, release_gl=release_gl)
        self.scene = scene

    def advance(self, dt: float) -> None:
        super().advance(dt)
        for w in self.scene.walkers:
            w.update(dt)
            x, y, yaw = w.position()
            self.session.move_object(w.name, x, y, yaw)
            w.trace.append((self.session.time_s, x, y))


__all__ = ["DemoWorld", "Scene", "SceneConfig", "Walker", "place_scene"]
