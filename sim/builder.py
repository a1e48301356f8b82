"""Turn a `World` into a MuJoCo model with `mujoco.MjSpec` (walls, floors, ceilings, objects, elevators).

Walls are extruded from the boundary of each level's walkable area (so junctions and map
corridors need no special cases); floors and ceilings are slabs over the level's bounding box with
the elevator shafts cut out. Moving things (Spot, pedestrians, elevator cabins and doors) are mocap
bodies. Geoms take no part in contacts: collisions are computed in 2D by `sim.geometry`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient

from sim.builder_objects import (
    ALWAYS_GROUP,
    CABIN_HEIGHT_M,
    DOOR_HEIGHT_M,
    LEVEL_GROUPS,
    ROBOT_GROUP,
    ObjectsMixin,
    level_group,
)
from sim.config import CameraConfig, SpotBodyConfig
from sim.world import MaterialDesc, World

OBJECT_GEOMS = 3
"""Geoms of one floor object at most (a basket, box, bin or plant), for `static_geom_estimate`."""

__all__ = [
    "ALWAYS_GROUP",
    "CABIN_HEIGHT_M",
    "DOOR_HEIGHT_M",
    "LEVEL_GROUPS",
    "ROBOT_GROUP",
    "BuiltWorld",
    "build_world",
    "level_group",
    "static_geom_estimate",
    "walkable_polygon",
    "wall_segments",
]


@dataclass
class BuiltWorld:
    """A compiled world: model, data, and the mocap indices of its moving bodies."""

    world: World
    model: object  # mujoco.MjModel
    data: object  # mujoco.MjData
    mocap: dict[str, int] = field(default_factory=dict)  # body name -> mocap index
    camera_id: int = 0
    n_geoms: int = 0
    static_geoms: dict[float, np.ndarray] = field(default_factory=dict)  # level -> ids of its static geoms
    n_moving: int = 0  # geoms of moving things the camera sees (cabins, doors, people)

    def drawn_geoms(self, level: float) -> int:
        """Geoms drawn when the robot stands on `level`: the level's static geoms and the moving things
        (`SimSession.render` hides the static geoms of every other level)."""
        own = self.static_geoms.get(level)
        return (0 if own is None else int(own.size)) + self.n_moving

    def set_mocap(self, name: str, x: float, y: float, z: float, yaw: float) -> None:
        """Place a moving body (its frame origin) at (x, y, z) with heading yaw."""
        i = self.mocap[name]
        self.data.mocap_pos[i] = (x, y, z)
        self.data.mocap_quat[i] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _quat_yaw(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _camera_quat(pitch_deg: float) -> list[float]:
    import mujoco

    p = math.radians(pitch_deg)
    x_cam = (0.0, -1.0, 0.0)
    y_cam = (-math.sin(p), 0.0, math.cos(p))
    z_cam = (-math.cos(p), 0.0, -math.sin(p))
    mat = np.array([x_cam, y_cam, z_cam]).T.reshape(9)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat)
    return q.tolist()


class _Builder(ObjectsMixin):
    def __init__(self, world: World) -> None:
        import mujoco

        self.mj = mujoco
        self.world = world
        self.spec = mujoco.MjSpec()
        self.spec.modelname = "decision_nav_world"
        self.wb = self.spec.worldbody
        self.n_geoms = 0
        self.group = 0  # the group of static geoms being added
        self.level: float | None = None  # the level of the static geoms being added
        self.static: dict[float, list] = {}  # level -> its static geoms (specs; ids once compiled)
        self._legs: list[str] = []
        self._materials: dict[str, str] = {}

    # --- materials -------------------------------------------------------------------------
    def material(self, role: str, desc: MaterialDesc) -> str:
        mj = self.mj
        if role in self._materials:
            return self._materials[role]
        builtin = {
            "flat": mj.mjtBuiltin.mjBUILTIN_FLAT,
            "checker": mj.mjtBuiltin.mjBUILTIN_CHECKER,
            "gradient": mj.mjtBuiltin.mjBUILTIN_GRADIENT,
        }[desc.builtin]
        mark = {
            "none": mj.mjtMark.mjMARK_NONE,
            "edge": mj.mjtMark.mjMARK_EDGE,
            "cross": mj.mjtMark.mjMARK_CROSS,
            "random": mj.mjtMark.mjMARK_RANDOM,
        }[desc.mark]
        self.spec.add_texture(
            name=f"tex_{role}",
            type=mj.mjtTexture.mjTEXTURE_2D,
            builtin=builtin,
            rgb1=list(desc.rgb1),
            rgb2=list(desc.rgb2),
            mark=mark,
            markrgb=list(desc.markrgb),
            random=float(desc.random),
            width=64,
            height=64,
        )
        mat = self.spec.add_material(name=f"mat_{role}")
        mat.textures[mj.mjtTextureRole.mjTEXROLE_RGB] = f"tex_{role}"
        mat.texuniform = True
        mat.texrepeat = [desc.repeat_per_m, desc.repeat_per_m]
        mat.specular = 0.1
        mat.shininess = 0.1
        self._materials[role] = f"mat_{role}"
        return f"mat_{role}"

    def geom(self, body, kind: str, size, pos, *, quat=None, rgba=None, material=None, group=None, fromto=None):
        mj = self.mj
        types = {
            "box": mj.mjtGeom.mjGEOM_BOX,
            "cylinder": mj.mjtGeom.mjGEOM_CYLINDER,
            "capsule": mj.mjtGeom.mjGEOM_CAPSULE,
            "sphere": mj.mjtGeom.mjGEOM_SPHERE,
        }
        kw = {"type": types[kind], "size": list(size) + [0.0] * (3 - len(size)), "contype": 0, "conaffinity": 0}
        if group is None:
            group = self.group if body is self.wb else ALWAYS_GROUP
        kw["group"] = group
        if fromto is not None:
            kw["fromto"] = list(fromto)
        else:
            kw["pos"] = list(pos)
        if quat is not None:
            kw["quat"] = list(quat)
        if material is not None:
            kw["material"] = material
        if rgba is not None:
            kw["rgba"] = list(rgba)
        self.n_geoms += 1
        g = body.add_geom(**kw)
        if body is self.wb and self.level is not None:
            self.static.setdefault(self.level, []).append(g)
        return g

    # --- static structure -------------------------------------------------------------------
    def walls(self, level: float) -> None:
        w = self.world
        z0 = w.level_z(level)
        t = w.wall_thickness_m
        wall_mat = self.material("wall", w.appearance.wall)
        elev_mat = self.material("elevator", w.appearance.elevator)
        cabins = [e.interior().boundary for e in w.elevators if level in e.levels]
        for p, q, length in wall_segments(w, level):
            d = q - p
            out = np.array([d[1], -d[0]]) / length  # right of the direction: outside the area
            mid = (p + q) / 2 + out * t / 2
            yaw = math.atan2(d[1], d[0])
            on_cabin = any(c.distance(Point(*((p + q) / 2))) < 0.02 for c in cabins)
            self.geom(
                self.wb,
                "box",
                (length / 2, t / 2, w.level_height_m / 2),
                (mid[0], mid[1], z0 + w.level_height_m / 2),
                quat=_quat_yaw(yaw),
                material=elev_mat if on_cabin else wall_mat,
            )

    def slabs(self, level: float) -> None:
        """Floor and ceiling: boxes over the bounding box minus the shafts (a grid decomposition)."""
        w = self.world
        z0 = w.level_z(level)
        area = w.full_walkable(level)
        minx, miny, maxx, maxy = area.buffer(w.wall_thickness_m + 0.05).bounds
        holes = [e.shaft().bounds for e in w.elevators if level in e.levels]
        xs = sorted({minx, maxx, *(h[0] for h in holes), *(h[2] for h in holes)})
        ys = sorted({miny, maxy, *(h[1] for h in holes), *(h[3] for h in holes)})
        floor_mat = self.material("floor", w.appearance.floor)
        ceil_mat = self.material("ceiling", w.appearance.ceiling)
        for j in range(len(ys) - 1):
            # merge consecutive cells of a row that are not holes
            run_start = None
            for i in range(len(xs)):
                inside = False
                if i < len(xs) - 1:
                    cx, cy = (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2
                    inside = any(h[0] <= cx <= h[2] and h[1] <= cy <= h[3] for h in holes)
                    if not inside and run_start is None:
                        run_start = i
                if (inside or i == len(xs) - 1) and run_start is not None:
                    x0, x1, y0, y1 = xs[run_start], xs[i], ys[j], ys[j + 1]
                    hx, hy = (x1 - x0) / 2, (y1 - y0) / 2
                    if hx > 1e-4 and hy > 1e-4:
                        c = ((x0 + x1) / 2, (y0 + y1) / 2)
                        self.geom(self.wb, "box", (hx, hy, 0.05), (c[0], c[1], z0 - 0.05), material=floor_mat)
                        self.geom(
                            self.wb, "box", (hx, hy, 0.05), (c[0], c[1], z0 + w.ceiling_m + 0.05), material=ceil_mat
                        )
                    run_start = None

    def spot(self, spot: SpotBodyConfig, cam: CameraConfig) -> int:
        body = self.wb.add_body(name="spot", mocap=True, pos=[0, 0, 0])
        self.geom(
            body,
            "box",
            (spot.length_m / 2, spot.width_m / 2, 0.12),
            (0, 0, 0.5),
            rgba=(0.95, 0.8, 0.1, 1),
            group=ROBOT_GROUP,
        )
        body.add_camera(name="front", pos=[cam.x_m, 0.0, cam.z_m], quat=_camera_quat(cam.pitch_deg), fovy=cam.vfov_deg)
        return 0

    def lighting(self) -> None:
        mj = self.mj
        lit = self.world.lighting
        tint = np.asarray(lit.tint)
        hl = self.spec.visual.headlight
        hl.ambient = (tint * lit.ambient).tolist()
        hl.diffuse = (tint * lit.headlight).tolist()
        hl.specular = [0.0, 0.0, 0.0]
        for i, (direction, intensity) in enumerate(lit.directional):
            self.wb.add_light(
                name=f"sun{i}",
                type=mj.mjtLightType.mjLIGHT_DIRECTIONAL,
                dir=list(direction),
                diffuse=(tint * intensity).tolist(),
                specular=[0.0, 0.0, 0.0],
                castshadow=False,
            )


def build_world(world: World, spot: SpotBodyConfig | None = None, camera: CameraConfig | None = None) -> BuiltWorld:
    """Compile a `World` (plus Spot and its front camera) into a MuJoCo model and data."""
    import mujoco

    spot = spot or SpotBodyConfig()
    camera = camera or CameraConfig()
    b = _Builder(world)
    b.spec.visual.quality.offsamples = 0  # no multisampling
    # coarser tessellation: at 112x112 it looks the same and renders ~2.7x faster on llvmpipe
    # (default 28 slices, 16 stacks, 4 quads per box face)
    b.spec.visual.quality.numslices = 12
    b.spec.visual.quality.numstacks = 6
    b.spec.visual.quality.numquads = 1
    b.spec.visual.global_.offwidth = max(camera.width, 64)
    b.spec.visual.global_.offheight = max(camera.height, 64)
    b.lighting()
    for level in world.levels:
        b.group, b.level = level_group(world.levels, level), level
        b.walls(level)
        b.slabs(level)
    for d in world.doors:
        b.group, b.level = level_group(world.levels, d.level), d.level
        b.door(d)
    dynamic = []
    for o in world.obstacles:
        b.group, b.level = level_group(world.levels, o.level), o.level
        name = b.obstacle(o)
        if name:
            dynamic.append(name)
    b.level = None
    for e in world.elevators:
        dynamic += b.elevator(e)
    b.spot(spot, camera)
    dynamic.append("spot")
    dynamic += b._legs
    model = b.spec.compile()
    # clip planes in metres (MuJoCo scales them by the model extent, which is large for map worlds)
    extent = max(float(model.stat.extent), 1e-3)
    model.vis.map.znear = 0.03 / extent
    model.vis.map.zfar = 150.0 / extent
    data = mujoco.MjData(model)
    mocap = {name: int(model.body(name).mocapid[0]) for name in dynamic}
    static = {lv: np.array([g.id for g in gs], dtype=np.int64) for lv, gs in b.static.items()}
    is_static = np.zeros(model.ngeom, dtype=bool)
    for ids in static.values():
        is_static[ids] = True
    n_moving = int(np.count_nonzero(~is_static & (model.geom_group != ROBOT_GROUP)))
    built = BuiltWorld(world, model, data, mocap, camera_id=model.camera("front").id, n_geoms=b.n_geoms,
                       static_geoms=static, n_moving=n_moving)
    mujoco.mj_kinematics(model, data)
    return built


def wall_segments(world: World, level: float) -> Iterator[tuple[np.ndarray, np.ndarray, float]]:
    """The wall segments (p, q, length) of a level: the boundary of its walkable area (cabins included),
    walkable area on the left of p -> q. One wall geom each."""
    area = orient(world.full_walkable(level).buffer(0), 1.0)
    polys = list(area.geoms) if hasattr(area, "geoms") else [area]
    for poly in polys:
        poly = orient(poly.simplify(0.02), 1.0)
        for ring in (poly.exterior, *poly.interiors):
            pts = np.asarray(ring.coords)
            for p, q in itertools.pairwise(pts):
                length = float(np.hypot(*(q - p)))
                if length >= 1e-3:
                    yield p, q, length


def static_geom_estimate(world: World, level: float) -> int:
    """About how many static geoms `build_world` makes for one level (drawn together when the robot is
    there): its walls, floor and ceiling slabs, doors and objects. Cheap (no MuJoCo): sizes a map window."""
    walls = sum(1 for _ in wall_segments(world, level))
    shafts = sum(1 for e in world.elevators if level in e.levels)
    doors = sum(1 for d in world.doors if d.level == level)
    objects = sum(1 for o in world.obstacles if o.level == level)
    return walls + 2 * (1 + 4 * shafts) + 2 * doors + OBJECT_GEOMS * objects


def walkable_polygon(world: World, level: float) -> Polygon:
    """The walkable area of a level including cabins (for collision checks and plots)."""
    return world.full_walkable(level)
