"""`SimSession`: one world + kinematic Spot + camera, the low-level handle for the stack and emulator.

Not thread-safe (callers lock). `NavEnv` and the tasks are built on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.prepared import prep

from sim.builder import BuiltWorld, build_world
from sim.config import SessionConfig
from sim.elevator import ElevatorCar
from sim.errors import SimError
from sim.geometry import footprint, rect_point_distance
from sim.spot import FixSource, KinematicSpot, Odometry, wrap_angle
from sim.world import World


@dataclass
class Clearance:
    """Distances from the footprint: nearest obstacle (name, m) and walls (m)."""

    obstacle_name: str | None
    obstacle_m: float
    wall_m: float


class SimSession:
    """Owns one compiled world, the kinematic Spot, its camera, odometry and fixes.

    start: (x, y, yaw, level). `render=False` skips all OpenGL (headless experts and tests).
    `swap_world` replaces the static world under a running session (a map window re-cropped around the
    robot, `sim.mapwindow`).
    """

    def __init__(
        self,
        world: World,
        config: SessionConfig | None = None,
        *,
        start: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
        seed: int | None = None,
        render: bool = True,
        renderer=None,
    ) -> None:
        self.config = config or SessionConfig()
        self.rng = np.random.default_rng(seed)
        self.spot = KinematicSpot(self.config.spot, start[0], start[1], start[2])
        self.level = float(start[3])
        self.time_s = 0.0
        self.odom = Odometry(self.config.odometry, self.rng, start[0], start[1], start[2])
        self.fixes = FixSource(self.config.fix, self.rng)
        self.blocked = False
        self.cars: dict[str, ElevatorCar] = {}
        self._riding: str | None = None
        # dynamic obstacle state: name -> [x, y, level, radius, collides]
        self.objects: dict[str, list] = {}
        self._yaws: dict[str, float] = {}  # last heading of each moved object
        self._gait: dict[str, float] = {}
        self._shown_level: float | None = None  # the level whose static geoms `render` last showed
        self._load(world)
        self._owns_renderer = False
        self.renderer = None
        if render:
            if renderer is None:
                from sim.gl import Renderer

                renderer = Renderer(self.config.camera.width, self.config.camera.height)
                self._owns_renderer = True
            self.renderer = renderer
            self.renderer.set_model(self.built.model)
            self._model_shown = True
        self._sync()

    def _load(self, world: World) -> None:
        """Compile `world` and index its walkable areas, cabins and objects; cars and objects already
        known (by name) keep their state."""
        self.world = world
        self.built: BuiltWorld = build_world(world, self.config.spot, self.config.camera)
        self._model_shown = False  # the renderer gets the new model at the next `render`
        self._shown_level = None
        cars = {}
        for e in world.elevators:
            old = self.cars.get(e.name)
            cars[e.name] = old if old is not None and old.desc == e else ElevatorCar(e, e.levels[0])
        self.cars = cars
        for o in world.obstacles:
            self.objects.setdefault(o.name, [o.x, o.y, o.level, o.radius_m, o.collides])
        self._areas = {}
        for level in world.levels:
            area = world.full_walkable(level)
            self._areas[level] = (area, prep(area), area.boundary)
        self._clearance: Clearance | None = None
        self._cabins = {e.name: prep(e.interior().buffer(1e-6)) for e in world.elevators}
        self._inside_cache: tuple = (None, False)

    def swap_world(self, world: World) -> None:
        """Replace the static world (a map world re-cropped around the robot, `sim.mapwindow`) and keep
        everything that moves: the robot, time, odometry, fixes, elevator cars of the same name and
        description, and the objects' positions. The robot's level must be one of the new world's."""
        if self.level not in world.walkable:
            raise SimError(f"swap_world: the new world has no level {self.level:g} (the robot's)")
        self._load(world)
        for name, obj in self.objects.items():
            if name in self.built.mocap:
                self.built.set_mocap(name, obj[0], obj[1], self.world.level_z(obj[2]), self._yaws.get(name, 0.0))
        self._sync()

    # --- commands and time -----------------------------------------------------------------
    def apply_command(self, v: float, yaw_rate: float) -> tuple[float, float]:
        """Set the (velocity m/s, yaw rate rad/s) command; returns it clipped to the Spot limits."""
        return self.spot.command(v, yaw_rate)

    def advance(self, dt: float | None = None) -> None:
        """Move the world forward by dt seconds (default: the control period).

        The motion is integrated in substeps; walls are checked at the end of the period and, only
        when the robot would touch one, substep by substep (it stops at the last free pose).
        """
        dt = self.config.dt_s if dt is None else float(dt)
        n = max(1, math.ceil(dt / self.config.spot.substep_s - 1e-9))
        h = dt / n
        self.blocked = False
        self._clearance = None
        sp = self.spot
        saved = (sp.x, sp.y, sp.yaw, sp.v, sp.w)
        path = []
        for _ in range(n):
            sp.velocity_step(h)
            sp.x, sp.y, sp.yaw = sp.pose_after(h)
            path.append((sp.v, sp.w))
        if not self._pose_free(sp.x, sp.y, sp.yaw):
            sp.x, sp.y, sp.yaw, sp.v, sp.w = saved
            path = []
            for _ in range(n):
                sp.velocity_step(h)
                x, y, yaw = sp.pose_after(h)
                if self._pose_free(x, y, yaw):
                    sp.x, sp.y, sp.yaw = x, y, yaw
                    path.append((sp.v, sp.w))
                else:
                    sp.stop()
                    self.blocked = True
                    path.append((0.0, 0.0))
        for v, w in path:
            self.odom.integrate(v, w, h, self.config.dt_s)
            self._update_cars(h)
            self.time_s += h
        self._sync()

    def _update_cars(self, h: float) -> None:
        for name, car in self.cars.items():
            inside = car.at_level and car.level == self.level and (car.moving or car.target_level != car.level)
            inside = inside and self.inside_cabin(name)  # only needed when a ride starts
            arrived = car.update(h, self.world.level_z)
            if car.moving and (self._riding == name or inside):
                self._riding = name
            if arrived and self._riding == name:
                self.level = car.level
                self._riding = None

    def _pose_free(self, x: float, y: float, yaw: float) -> bool:
        c = self.config.spot
        foot = footprint(x, y, yaw, c.length_m, c.width_m)
        area, prepared, _ = self._areas[self.level]
        if not prepared.contains(foot):
            # a robot placed partly inside a wall may still move out of it (never further in)
            now = footprint(self.spot.x, self.spot.y, self.spot.yaw, c.length_m, c.width_m)
            if prepared.contains(now):
                return False
            return foot.difference(area).area <= now.difference(area).area - 1e-9
        return not any(b.intersects(foot) for b in self.barriers())

    def barriers(self):
        """Closed-door segments on the robot's level (they block like walls)."""
        out = []
        for car in self.cars.values():
            if car.at_level and car.level == self.level:
                out += car.barriers()
            elif self.level in car.desc.levels and self._riding != car.desc.name:
                out += _closed(car)
        return out

    # --- state ---------------------------------------------------------------------------------
    def pose(self) -> tuple[float, float, float, float]:
        """True pose (x m, y m, yaw rad, level)."""
        return (self.spot.x, self.spot.y, self.spot.yaw, self.level)

    def odometry(self) -> tuple[float, float, float]:
        """Drifting odometry (x, y, yaw) in the world frame (equal to the truth at the start)."""
        return (self.odom.x, self.odom.y, self.odom.yaw)

    def altitude(self) -> float:
        """Height of the robot's floor (m, world frame): its level's, or the cabin's while it rides one.
        An altimeter's reading (a barometer's, say): exact here, as the simulator has no weather."""
        lz = self.world.level_z
        return float(self.cars[self._riding].z(lz)) if self._riding is not None else float(lz(self.level))

    def velocity(self) -> tuple[float, float]:
        """Actual body velocities (m/s, rad/s)."""
        return (self.spot.v, self.spot.w)

    def poll_fix(self) -> tuple[float, float] | None:
        """A coarse position fix if one is due now."""
        return self.fixes.poll(self.time_s, self.spot.x, self.spot.y)

    def teleport(self, x: float, y: float, yaw: float, level: float | None = None) -> None:
        """Put the robot somewhere else (a human intervention); odometry gets the same displacement."""
        self.odom.shift(x - self.spot.x, y - self.spot.y, wrap_angle(yaw - self.spot.yaw))
        self.spot.x, self.spot.y, self.spot.yaw = float(x), float(y), float(yaw)
        self.spot.stop()
        if level is not None:
            self.level = float(level)
        self._sync()

    def move_object(self, name: str, x: float, y: float, yaw: float = 0.0) -> None:
        """Move a dynamic object (a pedestrian) on its level."""
        obj = self.objects[name]
        moved = math.hypot(float(x) - obj[0], float(y) - obj[1])
        obj[0], obj[1] = float(x), float(y)
        self._yaws[name] = float(yaw)
        self._clearance = None
        z = self.world.level_z(obj[2])
        if name in self.built.mocap:
            self.built.set_mocap(name, x, y, z, yaw)
        if f"{name}_leg_l" in self.built.mocap:
            self._swing_legs(name, x, y, z, yaw, moved)

    def _swing_legs(self, name: str, x: float, y: float, z: float, yaw: float, moved: float) -> None:
        """Walking animation: legs swing about the hip with the distance walked (a stride of ~0.7 m)."""
        height = next(o.height_m for o in self.world.obstacles if o.name == name)
        s = height / 1.75
        phase = self._gait.get(name, 0.0) + moved / 0.7 * 2 * math.pi
        amp = 0.35 if moved > 1e-4 else 0.0
        self._gait[name] = phase
        c, sn = math.cos(yaw), math.sin(yaw)
        for side, sign in (("l", 1.0), ("r", -1.0)):
            hx, hy = x - sn * 0.1 * s * sign, y + c * 0.1 * s * sign
            swing = amp * math.sin(phase) * sign
            i = self.built.mocap[f"{name}_leg_{side}"]
            self.built.data.mocap_pos[i] = (hx, hy, z + 0.85 * s)
            # yaw about z, then swing (pitch) about the body's y axis
            qy = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
            qp = (math.cos(swing / 2), 0.0, math.sin(swing / 2), 0.0)
            self.built.data.mocap_quat[i] = _qmul(qy, qp)

    def inside_cabin(self, name: str) -> bool:
        """Whether the whole footprint is on the cabin floor of elevator `name`."""
        c = self.config.spot
        key = (self.spot.x, self.spot.y, self.spot.yaw, name)
        if self._inside_cache[0] != key:
            foot = footprint(self.spot.x, self.spot.y, self.spot.yaw, c.length_m, c.width_m)
            self._inside_cache = (key, self._cabins[name].contains(foot))
        return self._inside_cache[1]

    def clearance(self) -> Clearance:
        """Distances from the footprint to the nearest colliding object and to the walls/doors.

        Cached until the world changes (advance, teleport, move_object).
        """
        if self._clearance is None:
            self._clearance = self._compute_clearance()
        return self._clearance

    def _compute_clearance(self) -> Clearance:
        c = self.config.spot
        x, y, yaw = self.spot.x, self.spot.y, self.spot.yaw
        best, best_d = None, math.inf
        names = [n for n, o in self.objects.items() if o[4] and o[2] == self.level]
        if names:
            arr = np.array([self.objects[n][:4] for n in names], dtype=float)
            d = rect_point_distance(x, y, yaw, c.length_m, c.width_m, arr[:, 0], arr[:, 1]) - arr[:, 3]
            i = int(np.argmin(d))
            best, best_d = names[i], float(d[i])
        foot = footprint(x, y, yaw, c.length_m, c.width_m)
        _, _, boundary = self._areas[self.level]
        wall = float(shapely.distance(boundary, foot))
        for b in self.barriers():
            wall = min(wall, float(shapely.distance(b, foot)))
        return Clearance(best, best_d, wall)

    def collision(self) -> bool:
        """Closer than the collision distances to an object or a wall."""
        cl = self.clearance()
        return cl.obstacle_m < self.config.collision_distance_m or cl.wall_m < self.config.wall_collision_distance_m

    # --- rendering -------------------------------------------------------------------------------
    def _sync(self) -> None:
        """Push robot, cabins and doors into the MuJoCo state and update kinematics."""
        import mujoco

        self._clearance = None
        b = self.built
        lz = self.world.level_z
        z = lz(self.level)
        if self._riding is not None:
            z = self.cars[self._riding].z(lz)
        b.set_mocap("spot", self.spot.x, self.spot.y, z, self.spot.yaw)
        for name, car in self.cars.items():
            e = car.desc
            cz = car.z(lz)
            b.set_mocap(f"{name}_cabin", e.x, e.y, cz, e.yaw)
            (l0, l1), (r0, r1) = car.panel_spans()
            u = e.door_line_u()
            for side, (v0, v1) in (("l", (l0, l1)), ("r", (r0, r1))):
                px, py = e.to_world(u, (v0 + v1) / 2)
                b.set_mocap(f"{name}_door_{side}", px, py, cz, e.yaw)
        mujoco.mj_kinematics(b.model, b.data)
        mujoco.mj_camlight(b.model, b.data)

    def render(self) -> np.ndarray:
        """The front camera frame: (H, W, 3) uint8."""
        if self.renderer is None:
            raise RuntimeError("this session was made with render=False")
        from sim.builder import ALWAYS_GROUP, LEVEL_GROUPS, level_group

        if not self._model_shown:
            self.renderer.set_model(self.built.model)
            self._model_shown = True
        if self._riding is not None:
            groups = {*LEVEL_GROUPS, ALWAYS_GROUP}
        else:
            groups = {level_group(self.world.levels, self.level), ALWAYS_GROUP}
        if len(self.world.levels) > len(LEVEL_GROUPS) and self._shown_level != self.level:
            self._show_extra_levels()
        self.renderer.set_visible_groups(groups)
        return self.renderer.render(self.built.data, self.built.camera_id)

    def _show_extra_levels(self) -> None:
        """Worlds of more than four levels share one geom group for the levels past the fourth: show the
        static geoms of the robot's level among them and hide the others (the robot's own group 3 is never
        drawn), so that a frame draws one level's walls whatever the number of levels."""
        from sim.builder import ALWAYS_GROUP, LEVEL_GROUPS, ROBOT_GROUP

        groups = self.built.model.geom_group
        for lv in self.world.levels[len(LEVEL_GROUPS):]:
            ids = self.built.static_geoms.get(lv)
            if ids is not None:
                groups[ids] = ALWAYS_GROUP if lv == self.level else ROBOT_GROUP
        self._shown_level = self.level

    def close(self) -> None:
        """Free the renderer if this session made it."""
        if self._owns_renderer and self.renderer is not None:
            self.renderer.close()
        self.renderer = None


def _qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def _closed(car: ElevatorCar):
    """The doorway of a level the cabin is not at: closed."""
    from shapely.geometry import LineString

    e = car.desc
    w = e.door_width_m / 2 + 0.05
    u = e.door_line_u()
    return [LineString([e.to_world(u, -w), e.to_world(u, w)])]
