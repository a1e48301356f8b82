"""A world description: walkable areas per level, obstacles, elevators, doors, lighting, materials.

Everything a scene needs is plain data here; `sim.builder` turns it into a MuJoCo model with
`mujoco.MjSpec`. Coordinates are metres in a world frame (x, y on the floor, z up); level L's floor
is at z = (L - min_level) * level_height_m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from sim.errors import SimError

LIGHTINGS = ("day", "dim", "night")


@dataclass
class MaterialDesc:
    """A procedurally generated material: a MuJoCo builtin texture with colours."""

    builtin: str = "flat"  # flat | checker | gradient
    rgb1: tuple[float, float, float] = (0.7, 0.7, 0.7)
    rgb2: tuple[float, float, float] = (0.5, 0.5, 0.5)
    mark: str = "none"  # none | edge | cross | random
    markrgb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    random: float = 0.0  # fraction of random dots (mark=random)
    repeat_per_m: float = 1.0  # texture repeats per metre


@dataclass
class Appearance:
    """Materials of the surfaces of a world."""

    floor: MaterialDesc = field(default_factory=lambda: MaterialDesc("checker", (0.55, 0.5, 0.45), (0.4, 0.38, 0.35)))
    wall: MaterialDesc = field(default_factory=lambda: MaterialDesc("flat", (0.8, 0.78, 0.72), (0.8, 0.78, 0.72)))
    ceiling: MaterialDesc = field(default_factory=lambda: MaterialDesc("flat", (0.9, 0.9, 0.9), (0.9, 0.9, 0.9)))
    door: MaterialDesc = field(default_factory=lambda: MaterialDesc("gradient", (0.45, 0.3, 0.18), (0.3, 0.2, 0.1)))
    elevator: MaterialDesc = field(
        default_factory=lambda: MaterialDesc("gradient", (0.75, 0.77, 0.8), (0.55, 0.57, 0.6))
    )


@dataclass
class Lighting:
    """A headlight (ambient + diffuse, moves with the camera) and directional lights.

    Only directional lights are used so that two identical halls on different floors render
    identically (MuJoCo lights do not cast shadows here, so point lights would leak across floors).
    """

    name: str = "day"
    ambient: float = 0.35
    headlight: float = 0.35
    directional: tuple[tuple[tuple[float, float, float], float], ...] = (
        ((0.3, 0.2, -1.0), 0.45),
        ((-0.4, -0.3, -1.0), 0.25),
    )
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @staticmethod
    def preset(name: str, jitter: float = 0.0, rng: np.random.Generator | None = None) -> Lighting:
        """A named preset (day, dim, night), optionally with relative intensity jitter."""
        if name == "day":
            sun = (((0.35, 0.55, -0.75), 0.4), ((-0.45, -0.5, -0.75), 0.35))  # 2 lights: a 3rd costs ~40 %
            lit = Lighting("day", 0.45, 0.4, sun, (1.0, 0.98, 0.94))
        elif name == "dim":
            lit = Lighting(
                "dim", 0.22, 0.25, (((0.35, 0.55, -0.75), 0.18), ((-0.35, -0.55, -0.75), 0.12)), (1.0, 0.9, 0.75)
            )
        elif name == "night":
            lit = Lighting("night", 0.1, 0.3, (((0.2, -0.3, -1.0), 0.05),), (0.75, 0.82, 1.0))
        else:
            raise SimError(f"lighting = {name!r}: unknown; valid: {', '.join(LIGHTINGS)}")
        if jitter > 0 and rng is not None:
            s = float(np.clip(1.0 + rng.normal(0.0, jitter), 0.5, 1.5))
            lit.ambient *= s
            lit.headlight *= s
            lit.directional = tuple((d, i * s) for d, i in lit.directional)
        return lit


@dataclass
class Obstacle:
    """A static or moving object. kind: basket | box | bin | plant | pedestrian.

    `radius_m` is its collision radius (a disc on the floor); `size` kind-specific visual sizes.
    Moving objects (`dynamic=True`, pedestrians) become mocap bodies named `name`.
    """

    name: str
    kind: str
    x: float
    y: float
    level: float = 1.0
    yaw: float = 0.0
    radius_m: float = 0.13
    height_m: float = 0.2
    rgb: tuple[float, float, float] = (0.2, 0.35, 0.7)
    rgb2: tuple[float, float, float] = (0.2, 0.2, 0.25)
    dynamic: bool = False
    collides: bool = True


@dataclass
class DoorDesc:
    """A closed door on a wall (decoration and a visual landmark): centre on the wall line, facing `yaw`."""

    x: float
    y: float
    yaw: float  # direction from the door into the walkable area
    level: float = 1.0
    width_m: float = 0.9
    height_m: float = 2.1


@dataclass
class ElevatorDesc:
    """An elevator: a cabin (inner size) whose door faces `yaw` (0, 90, 180 or 270 deg in radians).

    (x, y) is the cabin centre. The doorway is a gap in the front wall of thickness `wall_m`.
    """

    name: str
    x: float
    y: float
    yaw: float
    levels: tuple[float, ...] = (1.0, 2.0)
    inner_m: float = 2.0
    door_width_m: float = 1.1
    wall_m: float = 0.15

    def __post_init__(self) -> None:
        quarter = self.yaw / (math.pi / 2)
        if abs(quarter - round(quarter)) > 1e-6:
            raise SimError(f"elevator {self.name}: yaw = {self.yaw!r} must be a multiple of pi/2")
        if len(self.levels) < 2:
            raise SimError(f"elevator {self.name}: levels = {self.levels!r} needs at least two levels")

    @property
    def facing(self) -> np.ndarray:
        """Unit vector from the cabin centre out through the door."""
        return np.array([math.cos(self.yaw), math.sin(self.yaw)])

    def to_world(self, u: float, v: float) -> tuple[float, float]:
        """Cabin-local (u along the door facing, v to its left) to world (x, y)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * u - s * v, self.y + s * u + c * v

    def interior(self) -> Polygon:
        """The cabin floor (walkable)."""
        h = self.inner_m / 2
        return Polygon([self.to_world(u, v) for u, v in ((-h, -h), (h, -h), (h, h), (-h, h))])

    def doorway(self) -> Polygon:
        """The gap in the front wall (walkable when the door is open)."""
        h, w = self.inner_m / 2, self.door_width_m / 2
        pts = ((h - 0.01, -w), (h + self.wall_m + 0.01, -w), (h + self.wall_m + 0.01, w), (h - 0.01, w))
        return Polygon([self.to_world(u, v) for u, v in pts])

    def outer(self) -> Polygon:
        """The cabin with its walls (corridor area overlapping it is cut away)."""
        h = self.front_u()
        return Polygon([self.to_world(u, v) for u, v in ((-h, -h), (h, -h), (h, h), (-h, h))])

    def shaft(self) -> Polygon:
        """The cabin footprint (floor and ceiling slabs are cut here)."""
        return self.interior()

    def front_u(self) -> float:
        """Cabin-local u of the front wall's outer face (the door plane seen from the hall)."""
        return self.inner_m / 2 + self.wall_m

    def door_line_u(self) -> float:
        """Cabin-local u of the door panels (middle of the front wall)."""
        return self.inner_m / 2 + self.wall_m / 2


@dataclass
class World:
    """The static description of one world (one episode's scene)."""

    walkable: dict[float, Polygon]  # per level, without elevator cabins (they are added)
    obstacles: list[Obstacle] = field(default_factory=list)
    elevators: list[ElevatorDesc] = field(default_factory=list)
    doors: list[DoorDesc] = field(default_factory=list)
    lighting: Lighting = field(default_factory=Lighting)
    appearance: Appearance = field(default_factory=Appearance)
    level_height_m: float = 3.5
    ceiling_m: float = 2.6
    wall_thickness_m: float = 0.1

    def __post_init__(self) -> None:
        if not self.walkable:
            raise SimError("world: no walkable area")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise SimError(f"world: obstacle names must be unique, got {names}")

    @property
    def levels(self) -> tuple[float, ...]:
        return tuple(sorted(self.walkable))

    def level_z(self, level: float) -> float:
        """The floor height of a level."""
        return (level - min(self.levels)) * self.level_height_m

    def full_walkable(self, level: float) -> Polygon:
        """The walkable area of a level including elevator cabins and doorways serving it."""
        area = self.walkable[level]
        parts = []
        for e in self.elevators:
            if level in e.levels:
                area = area.difference(e.outer())
                parts += [e.interior(), e.doorway()]
        return unary_union([area, *parts])


def corridor_polygon(points: list[tuple[float, float]], width_m: float) -> Polygon:
    """A corridor of `width_m` along a polyline, with square ends and mitred corners."""
    from shapely.geometry import LineString

    return LineString(points).buffer(width_m / 2, cap_style="flat", join_style="mitre")


def rect(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    """An axis-aligned rectangle."""
    return box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))
