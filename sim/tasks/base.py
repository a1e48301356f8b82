"""The task interface, shared parameters and per-episode scene decoration (materials, doors, posters)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from shapely.geometry import Point
from shapely.geometry.polygon import orient

from core.modes import Mode
from sim.metrics import StepTracker, TrialResult
from sim.scenario import Param, Scenario
from sim.world import LIGHTINGS, Appearance, DoorDesc, Lighting, MaterialDesc, Obstacle, World

COMMON_PARAMS: dict[str, Param] = {
    "lighting": Param("choice", list(LIGHTINGS), choices=LIGHTINGS, help="one name, or a list drawn per episode"),
    "light_jitter": Param("float", 0.1, 0.0, 0.5, help="relative std of light intensities per episode"),
    "textures": Param(
        "choice",
        "random",
        choices=("random", "fixed", "unseen"),
        help="random colours per episode, fixed, or `unseen`: a held-out family (patterned walls, "
        "saturated colours, gradient floors) that the random family never produces",
    ),
    "corridor_width_m": Param("range", 2.5, 1.8, 6.0, help="corridor width"),
    "doors": Param("int", 4, 0, 30, help="closed doors on the walls (landmarks)"),
    "posters": Param("int", 4, 0, 30, help="boards and posters on the walls"),
    "clutter": Param("int", 3, 0, 30, help="floor clutter (boxes, bins, plants) where the task leaves room"),
    "time_limit_s": Param("float", 120.0, 1.0, 3600.0, help="trial time limit; unresolved steps then fail"),
}


@dataclass
class TaskState:
    """What a task reports after each step."""

    events: list[str]
    terminated: bool = False


class Task:
    """One task: builds an episode's world, tracks its steps, gives the mode and privileged state.

    Subclasses set `name`, `PARAMS` (task-specific `Param`s) and implement `build`, `start`,
    `update`, `mode`. `update(session)` runs after every control step.
    """

    name = "task"
    PARAMS: ClassVar[dict[str, Param]] = {}
    DEFAULTS: ClassVar[dict[str, object]] = {}  # overrides of COMMON_PARAMS defaults for this task
    PHASES: ClassVar[tuple[str, ...]] = ()  # the values of privileged()["phase"] (ExpertConfig.noise_phases)
    # the generation of the task's worlds: raised when a seed's world changes, so that episodes recorded
    # on older worlds (their manifest's world_version; 1 where absent) are not mixed with today's
    WORLD_VERSION: ClassVar[int] = 1

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.p = scenario.params
        self.rng = rng
        self.tracker = StepTracker()
        self.session = None
        self.terminated = False

    @classmethod
    def schema(cls) -> dict[str, Param]:
        out = dict(COMMON_PARAMS)
        for k, v in cls.DEFAULTS.items():
            old = out[k]
            out[k] = Param(old.kind, v, old.lo, old.hi, old.choices, old.help)
        out.update(cls.PARAMS)
        return out

    def sample(self, key: str):
        return self.scenario.sample(key, self.rng)

    # --- to implement ------------------------------------------------------------------------
    def build(self) -> tuple[World, tuple[float, float, float, float]]:
        """This episode's world and the robot's start pose (x, y, yaw, level)."""
        raise NotImplementedError

    def start(self, session) -> None:
        """Called once the session exists (place dynamic things)."""
        self.session = session

    def update(self, session, collided: bool) -> TaskState:
        raise NotImplementedError

    def mode(self, session) -> Mode:
        return Mode.GO_FORWARD

    # --- shared ----------------------------------------------------------------------------------
    def timeout(self, session) -> bool:
        return session.time_s >= self.p["time_limit_s"]

    def result(self, seed: int | None = None) -> TrialResult:
        return self.tracker.result(self.name, seed)

    def privileged(self) -> dict:
        """Task state an expert may read (positions of hidden things, the floor, the phase)."""
        return {}

    # --- scene decoration ------------------------------------------------------------------------
    def lighting(self) -> Lighting:
        return Lighting.preset(self.sample("lighting"), self.p["light_jitter"], self.rng)

    def appearance(self) -> Appearance:
        if self.p["textures"] == "fixed":
            return Appearance()
        if self.p["textures"] == "unseen":
            return unseen_appearance(self.rng)
        return random_appearance(self.rng)

    def decorate(self, world: World, level: float = 1.0, avoid=None, clutter_zone=None) -> None:
        """Add doors and posters on the walls and clutter inside `clutter_zone` (a polygon)."""
        decorate(world, self.rng, level, self.p["doors"], self.p["posters"], self.p["clutter"], avoid, clutter_zone)


def _hsv(h: float, s: float, v: float) -> tuple[float, float, float]:
    import colorsys

    return tuple(float(c) for c in colorsys.hsv_to_rgb(h % 1.0, min(max(s, 0), 1), min(max(v, 0), 1)))


def random_appearance(rng: np.random.Generator) -> Appearance:
    """Per-episode materials generated by code: floor tiles, painted walls, ceiling, doors."""
    h = rng.random()
    floor_builtin = rng.choice(["checker", "flat", "checker"])
    v = rng.uniform(0.3, 0.7)
    floor = MaterialDesc(
        str(floor_builtin),
        _hsv(h, rng.uniform(0.05, 0.35), v),
        _hsv(h + rng.uniform(-0.05, 0.05), rng.uniform(0.05, 0.35), v * rng.uniform(0.6, 0.9)),
        "random" if floor_builtin == "flat" else "none",
        _hsv(h, 0.2, v * 0.7),
        float(rng.uniform(0.05, 0.3)),
        float(rng.uniform(0.8, 2.0)),
    )
    hw = rng.random()
    wv = rng.uniform(0.55, 0.95)
    wall = MaterialDesc(
        "flat",
        _hsv(hw, rng.uniform(0.0, 0.35), wv),
        _hsv(hw, rng.uniform(0.0, 0.35), wv),
        "random",
        _hsv(hw, 0.2, wv * 0.85),
        float(rng.uniform(0.0, 0.15)),
        float(rng.uniform(1.0, 3.0)),
    )
    cv = rng.uniform(0.75, 0.98)
    ceiling = MaterialDesc("flat", (cv, cv, cv * 0.98), (cv, cv, cv), "edge", (cv * 0.7,) * 3, 0.0, 1.0)
    hd = rng.uniform(0.03, 0.12) if rng.random() < 0.6 else rng.random()
    door = MaterialDesc("gradient", _hsv(hd, rng.uniform(0.3, 0.7), rng.uniform(0.3, 0.6)), _hsv(hd, 0.5, 0.25), "none")
    ev = rng.uniform(0.5, 0.8)
    elevator = MaterialDesc("gradient", (ev, ev + 0.02, ev + 0.05), (ev * 0.7,) * 3, "none", repeat_per_m=0.5)
    return Appearance(floor, wall, ceiling, door, elevator)


def wall_segments(world: World, level: float, min_len: float = 1.5):
    """(p, q, inward normal) for each wall segment of a level longer than `min_len`."""
    area = orient(world.walkable[level], 1.0)
    polys = list(area.geoms) if hasattr(area, "geoms") else [area]
    out = []
    for poly in polys:
        for ring in (poly.exterior, *poly.interiors):
            pts = np.asarray(ring.coords)
            for p, q in itertools.pairwise(pts):
                d = q - p
                n = float(np.hypot(*d))
                if n >= min_len:
                    out.append((p, q, np.array([-d[1], d[0]]) / n))
    return out


# how far a door's or poster's centre stays from `avoid` and from the doorways of the level's elevators
# (a 0.9 m door then ends 0.75 m beside a doorway: the camera never sees one across an opening)
DECORATION_CLEARANCE_M = 1.2


def decorate(world: World, rng, level, n_doors, n_posters, n_clutter, avoid=None, clutter_zone=None) -> None:
    """Random doors/posters on long walls, none within DECORATION_CLEARANCE_M of `avoid` (a polygon) or
    of an elevator's doorway on this level (the hall's wall runs across the doorway: a door or poster
    drawn there would hang in the opening), and clutter in `clutter_zone`."""
    keep_out = [avoid] if avoid is not None else []
    keep_out += [e.doorway() for e in world.elevators if level in e.levels]
    segs = wall_segments(world, level)
    if segs:
        lengths = np.array([float(np.hypot(*(q - p))) for p, q, _ in segs])
        for i in range(n_doors + n_posters):
            k = int(rng.choice(len(segs), p=lengths / lengths.sum()))
            p, q, n = segs[k]
            t = rng.uniform(0.15, 0.85)
            c = p + (q - p) * t
            if any(k.distance(Point(*c)) < DECORATION_CLEARANCE_M for k in keep_out):
                continue
            yaw = math.atan2(n[1], n[0])
            if i < n_doors:
                world.doors.append(DoorDesc(float(c[0]), float(c[1]), yaw, level))
            else:
                world.obstacles.append(
                    Obstacle(
                        f"poster{i}_{level:g}",
                        "poster",
                        float(c[0] + n[0] * 0.01),
                        float(c[1] + n[1] * 0.01),
                        level,
                        yaw,
                        radius_m=0.0,
                        height_m=float(rng.uniform(0.5, 1.0)),  # its size
                        rgb=_hsv(rng.random(), rng.uniform(0.3, 0.9), rng.uniform(0.4, 0.95)),
                        collides=False,
                    )
                )
    if clutter_zone is None or clutter_zone.is_empty:
        return
    minx, miny, maxx, maxy = clutter_zone.bounds
    placed = 0
    for _ in range(n_clutter * 20):
        if placed >= n_clutter:
            break
        x, y = rng.uniform(minx, maxx), rng.uniform(miny, maxy)
        r = float(rng.uniform(0.15, 0.3))
        if not clutter_zone.contains(Point(x, y).buffer(r)):
            continue
        if any(np.hypot(o.x - x, o.y - y) < o.radius_m + r + 0.1 for o in world.obstacles if o.level == level):
            continue
        kind = str(rng.choice(["box", "bin", "plant"]))
        h = {"box": rng.uniform(0.3, 0.8), "bin": rng.uniform(0.4, 0.9), "plant": 0.8}[kind]
        world.obstacles.append(
            Obstacle(
                f"clutter{placed}_{level:g}",
                kind,
                float(x),
                float(y),
                level,
                float(rng.uniform(0, math.pi)),
                radius_m=r,
                height_m=float(h),
                rgb=_hsv(rng.random(), rng.uniform(0.2, 0.8), rng.uniform(0.3, 0.9)),
                rgb2=_hsv(rng.random(), 0.3, 0.3),
            )
        )
        placed += 1


def unseen_appearance(rng: np.random.Generator) -> Appearance:
    """A held-out texture family for generalization tests, disjoint from `random_appearance`:
    checker or gradient walls (random ones are flat), saturated colours (random ones stay below
    0.35 saturation on floors and walls) and gradient floors (random ones are checker or flat)."""
    h = rng.random()
    v = rng.uniform(0.35, 0.65)
    floor = MaterialDesc(
        "gradient",
        _hsv(h, rng.uniform(0.55, 0.9), v),
        _hsv(h + 0.1, rng.uniform(0.55, 0.9), v * 0.7),
        "cross",
        _hsv(h + 0.5, 0.6, v),
        0.0,
        float(rng.uniform(0.5, 1.5)),
    )
    hw = (h + rng.uniform(0.3, 0.7)) % 1.0
    wv = rng.uniform(0.5, 0.85)
    wall = MaterialDesc(
        str(rng.choice(["checker", "gradient"])),
        _hsv(hw, rng.uniform(0.5, 0.9), wv),
        _hsv(hw + 0.15, rng.uniform(0.5, 0.9), wv * 0.75),
        "edge",
        _hsv(hw, 0.8, wv * 0.5),
        0.0,
        float(rng.uniform(0.5, 2.0)),
    )
    cv = rng.uniform(0.5, 0.7)
    ceiling = MaterialDesc("checker", _hsv(hw, 0.4, cv), _hsv(hw, 0.4, cv * 0.8), "none", (0.0, 0.0, 0.0), 0.0, 0.5)
    door = MaterialDesc("checker", _hsv(h + 0.3, 0.8, 0.5), _hsv(h + 0.3, 0.8, 0.3), "none")
    ev = rng.uniform(0.4, 0.6)
    elevator = MaterialDesc("checker", _hsv(h + 0.6, 0.5, ev), (ev * 0.6,) * 3, "none", repeat_per_m=2.0)
    return Appearance(floor, wall, ceiling, door, elevator)
