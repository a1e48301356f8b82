"""A map's world built around the robot: `WindowConfig` and `MapSession` (a crop that follows the robot).

Every wall segment of a map world is a geom, and the renderer draws every static geom of the robot's
level in each frame: a whole 1.5 km campus is thousands of geoms (slow to build, slow to draw, and past
the renderer's scene buffer the frames came out black). A map that fits in one window (`size_m` square,
its busiest level at most `max_geoms` geoms) is built whole, as before (the bundled campus). Any other
map is built as the square of side `size_m` around the robot, merging only the corridors near it
(`CampusMap.corridors_within`), shrunk until its busiest level fits `max_geoms` (not below
`min_size_m`), and rebuilt around the robot (`SimSession.swap_world`: robot, time, odometry, cars and
objects carry over) once the robot is more than `recrop_m` from the square's centre along x or y. The
crop closes the corridors it cuts with a wall, at least `size_m / 2 - recrop_m` (100 m by default) from
the robot, beyond the camera's clip plane (150 m) or nearly so, and far past where 112x112 pixels
resolve a corridor's end. A window whose busiest level still has more than `limit_geoms` geoms at
`min_size_m` is beyond the renderer: a `SimError` says so in one line.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace

from sim.builder import static_geom_estimate
from sim.errors import SimError
from sim.mapbuild import world_from_map
from sim.session import SimSession
from sim.world import World

log = logging.getLogger(__name__)

WINDOW_MODES = ("auto", "whole", "window")


@dataclass(frozen=True)
class WindowConfig:
    """How much of a map's world a `MapSession` builds (see the module docstring).

    mode: `auto` (whole when the map fits one window, else a moving window), `whole` (always the whole
    map, however large), `window` (always a moving window)."""

    mode: str = "auto"
    size_m: float = 300.0
    min_size_m: float = 60.0
    recrop_m: float = 50.0
    max_geoms: int = 360
    """Static geoms of the busiest level a window aims at (the renderer's scene holds 400 by default;
    the rest is left to cabins, doors and people)."""
    limit_geoms: int = 4000
    """More than this in the smallest window: beyond the renderer (a `SimError`)."""
    shrink: float = 0.7

    def __post_init__(self) -> None:
        if self.mode not in WINDOW_MODES:
            raise SimError(f"WindowConfig.mode must be one of {', '.join(WINDOW_MODES)}, got {self.mode!r}")
        for name in ("size_m", "min_size_m", "recrop_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise SimError(f"WindowConfig.{name} must be a positive number of metres, got {v!r}")
        if self.min_size_m > self.size_m:
            raise SimError(f"WindowConfig.min_size_m ({self.min_size_m!r}) must be <= size_m ({self.size_m!r})")
        if self.min_size_m < 20.0:
            raise SimError(f"WindowConfig.min_size_m must be >= 20 m (a crop wall in view), got {self.min_size_m!r}")
        for name in ("max_geoms", "limit_geoms"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 50):
                raise SimError(f"WindowConfig.{name} must be an integer >= 50, got {v!r}")
        if self.limit_geoms < self.max_geoms:
            raise SimError(f"WindowConfig.limit_geoms ({self.limit_geoms}) must be >= max_geoms ({self.max_geoms})")
        if not (isinstance(self.shrink, int | float) and 0.3 <= self.shrink <= 0.9):
            raise SimError(f"WindowConfig.shrink must be in [0.3, 0.9], got {self.shrink!r}")

    def reach_m(self, size_m: float) -> float:
        """How far (along x or y) the robot may move from the centre of a window of `size_m` before it
        is re-cropped: `recrop_m`, at most a quarter of the window."""
        return min(self.recrop_m, size_m / 4.0)


def busiest_level_geoms(world: World) -> int:
    """The static geoms of the world's busiest level (`sim.builder.static_geom_estimate`)."""
    return max(static_geom_estimate(world, lv) for lv in world.levels)


def _fits_one_window(campus_map, size_m: float) -> bool:
    xmin, ymin, xmax, ymax = campus_map.bounds()
    return xmax - xmin <= size_m and ymax - ymin <= size_m


def plan_world(campus_map, x: float, y: float, level: float, cfg: WindowConfig,
               world_kw: dict) -> tuple[World, tuple[float, float, float, float] | None]:
    """(world, bounds): the map's world for a robot at (x, y) on `level`, whole (bounds None) or the
    window around it (see the module docstring). `world_kw`: `world_from_map` options (a `bounds`
    there fixes the crop: no window). SimError when the robot's level has no walkable area there, or
    when the smallest window exceeds `cfg.limit_geoms`."""
    whole = cfg.mode == "whole" or world_kw.get("bounds") is not None
    if whole or (cfg.mode == "auto" and _fits_one_window(campus_map, cfg.size_m)):
        world = world_from_map(campus_map, **world_kw)
        if whole or busiest_level_geoms(world) <= cfg.max_geoms:
            _check_level(campus_map, world, x, y, level)
            return world, None
    kw = dict(world_kw)
    obstacles = kw.pop("obstacles", ())
    size = cfg.size_m
    while True:
        b = (x - size / 2, y - size / 2, x + size / 2, y + size / 2)
        near = [o for o in obstacles if o.dynamic or (b[0] <= o.x <= b[2] and b[1] <= o.y <= b[3])]
        world = world_from_map(campus_map, bounds=b, local_union=True, obstacles=near, **kw)
        n = busiest_level_geoms(world)
        if n <= cfg.max_geoms or size <= cfg.min_size_m:
            break
        size = max(cfg.min_size_m, size * cfg.shrink)
    if n > cfg.limit_geoms:
        raise SimError(f"map {campus_map.name}: {n} wall geoms on one level within {size:.0f} m of ({x:.1f}, {y:.1f}), "
                       f"more than the renderer's limit of {cfg.limit_geoms}; simplify the map there or raise "
                       "WindowConfig.limit_geoms")
    if n > cfg.max_geoms:
        log.warning("map %s: %d geoms on the busiest level of the %.0f m window at (%.1f, %.1f) (aim: %d); "
                    "frames render slower here", campus_map.name, n, size, x, y, cfg.max_geoms)
    _check_level(campus_map, world, x, y, level)
    return world, b


def _check_level(campus_map, world: World, x: float, y: float, level: float) -> None:
    if float(level) not in world.walkable:
        raise SimError(f"map {campus_map.name}: level {level:g} has no walkable area around ({x:.1f}, {y:.1f}); "
                       "start at a node of a walkable way")


class MapSession(SimSession):
    """A `SimSession` on a map's world that follows the robot (see the module docstring).

    `bounds` is the current window (None: the whole map, never re-cropped); `recrops` counts the
    rebuilds. `advance` and `teleport` re-crop when the robot has left the window's middle (never while
    it rides an elevator)."""

    def __init__(self, campus_map, start: tuple[float, float, float, float], *, window: WindowConfig | None = None,
                 config=None, seed: int | None = None, render: bool = True, renderer=None, **world_kw) -> None:
        if window is not None and not isinstance(window, WindowConfig):
            raise SimError(f"MapSession window must be a WindowConfig, got {window!r}")
        self.campus_map = campus_map
        self.window_config = window or WindowConfig()
        self._world_kw = world_kw
        self.recrops = 0
        self.last_recrop_s: float | None = None
        world, self.bounds = plan_world(campus_map, start[0], start[1], start[3], self.window_config, world_kw)
        self._recrop_config = replace(self.window_config, mode="window")  # once windowed, always
        super().__init__(world, config, start=start, seed=seed, render=render, renderer=renderer)

    def advance(self, dt: float | None = None) -> None:
        super().advance(dt)
        self._follow()

    def teleport(self, x: float, y: float, yaw: float, level: float | None = None) -> None:
        super().teleport(x, y, yaw, level)
        self._follow()

    def _follow(self) -> None:
        """Re-crop around the robot once it is more than `reach_m` from the window's centre (or on a
        level the window has no floor of)."""
        b = self.bounds
        if b is None or self._riding is not None:
            return
        x, y = self.spot.x, self.spot.y
        cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
        reach = self.window_config.reach_m(b[2] - b[0])
        if max(abs(x - cx), abs(y - cy)) <= reach and self.level in self.world.walkable:
            return
        t0 = time.perf_counter()
        world, self.bounds = plan_world(self.campus_map, x, y, self.level, self._recrop_config, self._world_kw)
        self.swap_world(world)
        self.recrops += 1
        self.last_recrop_s = time.perf_counter() - t0
        nb = self.bounds
        log.debug("map window re-cropped around (%.1f, %.1f): %.0f m, %d geoms, %.2f s", x, y,
                  nb[2] - nb[0], self.built.n_geoms, self.last_recrop_s)
