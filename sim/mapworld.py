"""Worlds from the campus map (maps.CampusMap): corridors from its geometry, elevators at its elevators.

`world_from_map(m)` (built in `sim.mapbuild`, which `sim.mapwindow` imports too) gives a `World` whose
levels are the map's levels, each level's walkable area
the map's `corridors(level)` (simplified), and one elevator cabin per map elevator, placed beside
the elevator's node with its door facing the corridor. `map_session(m, node)` opens a SimSession
with the robot at a graph node and the elevators on automatic (`AutoElevators`); on a map larger
than one window its world is a crop that follows the robot (`sim.mapwindow`).
"""

from __future__ import annotations

import math

from sim.geometry import footprint
from sim.mapbuild import door_approach, world_from_map
from sim.mapwindow import MapSession

__all__ = ["AutoElevators", "door_approach", "map_session", "world_from_map"]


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
    if pose is None:
        x, y, yaw, level = campus_map.node_pose(node)
        pose = (x, y, yaw if heading is None else heading, level)
    s = MapSession(campus_map, tuple(float(v) for v in pose), window=window, config=config,
                   seed=seed, render=render, **world_kw)
    s.auto_elevators = AutoElevators(s)
    return s
