"""Worlds from the campus map (maps.CampusMap): corridors from its geometry, elevators at its elevators.

`world_from_map(m)` gives a `World` whose levels are the map's levels, each level's walkable area
the map's `corridors(level)` (simplified), and one elevator cabin per map elevator, placed beside
the elevator's node with its door facing the corridor. `map_session(m, node)` opens a SimSession
with the robot at a graph node and the elevators on automatic (`AutoElevators`); on a map larger
than one window its world is a crop that follows the robot (`sim.mapwindow`).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from sim.errors import SimError
from sim.geometry import footprint
from sim.world import Appearance, ElevatorDesc, Lighting, Obstacle, World

log = logging.getLogger(__name__)


def _door_yaw(area, x: float, y: float, probe_m: float) -> float:
    """The axis direction (0, 90, 180, 270 deg) in which the corridor around (x, y) extends farthest."""
    best, best_len = 0.0, -1.0
    for k in range(4):
        yaw = k * math.pi / 2
        d = np.array([math.cos(yaw), math.sin(yaw)])
        length = sum(area.contains(Point(x + d[0] * s, y + d[1] * s)) for s in np.linspace(0.2, probe_m, 12))
        if length > best_len:
            best, best_len = yaw, length
    return best


def door_approach(e: ElevatorDesc, depth_m: float) -> Polygon:
    """The floor in front of a cabin's doorway: door-wide, from the front wall's outer face `depth_m` out."""
    h, w = e.front_u(), e.door_width_m / 2
    return Polygon([e.to_world(u, v) for u, v in ((h, -w), (h + depth_m, -w), (h + depth_m, w), (h, w))])


def world_from_map(
    campus_map,
    *,
    levels=None,
    bounds=None,
    simplify_m: float = 0.15,
    lighting: Lighting | None = None,
    appearance: Appearance | None = None,
    inner_m: float = 2.0,
    obstacles: tuple[Obstacle, ...] | list[Obstacle] = (),
    local_union: bool = False,
) -> World:
    """A `World` from a `maps.CampusMap`.

    levels: the levels to build (default: every level with walkable area, within `bounds` if given; a
    level of the map with none, such as one made of elevator stubs, is left out); bounds: (minx, miny,
    maxx, maxy) metres to crop to (a whole campus renders slower: every wall segment is a geom).
    local_union: merge only the map's corridors near `bounds` (`CampusMap.corridors_within`: the cost
    follows the crop, not the map; what `sim.mapwindow` uses) instead of clipping the merged level
    (the same area up to the last bits of the vertices). Each elevator's cabin sits behind its
    node (the node is the hall point in front of the door), the door facing along the corridor that
    leaves the node; corridor area under the cabin is cut away, and the floor between the doorway and
    the node is made walkable (`door_approach`: a simplified corridor end may leave a notch there that
    blocks the door). obstacles: extra `Obstacle`s
    (clutter, pedestrians with `dynamic=True`, moved with `session.move_object`) added as given.
    """
    chosen = levels is not None
    levels = tuple(float(v) for v in (levels or campus_map.levels))
    walkable = {}
    clip = box(*bounds) if bounds is not None else None
    for lv in levels:
        if local_union and bounds is not None:
            area = campus_map.corridors_within(lv, bounds)
        else:
            area = campus_map.corridors(lv)
            if clip is not None:
                area = area.intersection(clip)
        area = area.simplify(simplify_m).buffer(0)
        if area.is_empty:
            if chosen:
                raise SimError(f"map {campus_map.name}: no walkable area on level {lv:g} within {bounds}")
            log.debug("map %s: level %g has no walkable area within %s; left out", campus_map.name, lv, bounds)
            continue
        walkable[lv] = area
    if not walkable:
        where = "" if bounds is None else f" within {tuple(round(b, 1) for b in bounds)}"
        raise SimError(f"map {campus_map.name}: no walkable area on any level{where}")
    elevators = []
    hall_m = 0.6  # the node stands this far in front of the cabin's front wall
    for e in campus_map.elevators:
        served = tuple(lv for lv in e.levels if lv in walkable)
        if len(served) < 2:
            continue
        if clip is not None and not clip.contains(Point(e.x, e.y)):
            continue
        yaw = _door_yaw(walkable[served[0]], e.x, e.y, 4.0)
        back = inner_m / 2 + 0.15 + hall_m  # cabin centre behind the node: the node stays in the hall
        cx, cy = e.x - math.cos(yaw) * back, e.y - math.sin(yaw) * back
        name = "".join(c if c.isalnum() else "_" for c in str(e.id))
        desc = ElevatorDesc(f"lift_{name}", cx, cy, yaw, served, inner_m=inner_m)
        elevators.append(desc)
        approach = door_approach(desc, hall_m)
        for lv in served:
            walkable[lv] = unary_union([walkable[lv], approach]).buffer(0)
    return World(
        walkable,
        obstacles=list(obstacles),
        elevators=elevators,
        lighting=lighting or Lighting.preset("day"),
        appearance=appearance or Appearance(),
    )


class AutoElevators:
    """Runs a session's elevators on their own: a car comes and opens when the robot waits at its door,
    and rides to `targets[name]` (default: the next level served) once the robot is inside and the
    doors have closed. Call `update()` after every `session.advance()`.

    The doors behave like a real car's with a light curtain: they close once they have been open
    `hold_s` and the doorway has been clear for `clear_s` (clear: the robot wholly on the cabin floor,
    or no part of its footprint within `curtain_m` of the doorway), so a robot standing wholly in the
    cabin, however close to the door, does not hold them open (the
    default `clear_s` is the `elevator` task's shortest close delay after entering)."""

    def __init__(self, session, hold_s: float = 8.0, call_radius_m: float = 2.5, curtain_m: float = 0.05,
                 clear_s: float = 5.0) -> None:
        self.session = session
        self.hold_s = hold_s
        self.call_radius_m = call_radius_m
        self.curtain_m = curtain_m
        self.clear_s = clear_s
        self.targets: dict[str, float] = {}
        self._close_at: dict[str, float] = {}  # open cars: when their doors may close
        self._curtains = {name: car.desc.doorway().buffer(curtain_m) for name, car in session.cars.items()}
        self._curtain_descs = {name: car.desc for name, car in session.cars.items()}

    def curtain(self, name: str):
        """The light curtain of car `name`: its doorway grown by `curtain_m` (remade when a re-cropped map
        window brings a car of another description under that name)."""
        desc = self.session.cars[name].desc
        if self._curtain_descs.get(name) is not desc:
            self._curtains[name] = desc.doorway().buffer(self.curtain_m)
            self._curtain_descs[name] = desc
        return self._curtains[name]

    def update(self) -> None:
        s = self.session
        x, y, yaw, level = s.pose()
        foot = None  # the robot's footprint, made once an open car needs it
        for name, car in s.cars.items():
            e = car.desc
            hall = e.to_world(e.front_u() + 1.2, 0.0)
            near = level in e.levels and math.hypot(x - hall[0], y - hall[1]) < self.call_radius_m
            inside = s.inside_cabin(name) and car.level == level
            if car.moving or car.target_level != car.level:
                continue
            if near and car.level != level and car.door == 0.0:
                car.go_to(level)
                continue
            if (near or inside) and car.level == level and car.door_target == 0.0 and name not in self._close_at:
                car.open()
                self._close_at[name] = s.time_s + self.hold_s
            if name not in self._close_at:
                continue
            # the light curtain is broken by a footprint in the doorway; one wholly on the cabin floor
            # is out of the panels' path even within curtain_m of the door (it never holds them)
            if car.level == level and not inside:
                if foot is None:
                    foot = footprint(x, y, yaw, s.config.spot.length_m, s.config.spot.width_m)
                if self.curtain(name).intersects(foot):
                    self._close_at[name] = max(self._close_at[name], s.time_s + self.clear_s)
                    continue
            if s.time_s > self._close_at[name]:
                car.close()
                del self._close_at[name]
                if inside:
                    i = e.levels.index(car.level)
                    car.go_to(self.targets.get(name, e.levels[(i + 1) % len(e.levels)]))


def map_session(
    campus_map,
    node,
    *,
    heading: float | None = None,
    pose: tuple[float, float, float, float] | None = None,
    config=None,
    render: bool = True,
    seed: int | None = None,
    window=None,
    **world_kw,
):
    """A `sim.mapwindow.MapSession` on the map's world with the robot at graph node `node` (facing along
    an edge, or `heading`), or at `pose` (x, y, yaw, level) when given (a world restarted where its robot
    was), plus its `AutoElevators` (returned as `session.auto_elevators`). `window`: a
    `sim.mapwindow.WindowConfig` (default: the whole map when it fits one window, else a window that
    follows the robot); `world_kw`: `world_from_map` options."""
    from sim.mapwindow import MapSession

    if pose is None:
        x, y, yaw, level = campus_map.node_pose(node)
        pose = (x, y, yaw if heading is None else heading, level)
    s = MapSession(campus_map, tuple(float(v) for v in pose), window=window, config=config,
                   seed=seed, render=render, **world_kw)
    s.auto_elevators = AutoElevators(s)
    return s
