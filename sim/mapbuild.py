"""`world_from_map(m)`: the `World` of a campus map (its levels, corridors and elevator cabins; see
`sim.mapworld`). Its own module so that `sim.mapwindow` (which builds a window of it) and `sim.mapworld`
(`map_session`, which opens a `sim.mapwindow.MapSession`) both import it, one way.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from sim.errors import SimError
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
