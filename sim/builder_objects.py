"""Object parts of the world builder: doors, obstacles (baskets, clutter, posters), people, elevators.

A mixin of `sim.builder._Builder` (split out to keep files short); it uses the builder's `geom`,
`material`, `world` and `wb` (the world body).
"""

from __future__ import annotations

import math

from sim.world import ElevatorDesc, Obstacle

CABIN_HEIGHT_M = 2.4
DOOR_HEIGHT_M = 2.1
ROBOT_GROUP = 3  # geom group of the robot's own body: hidden from its camera
ALWAYS_GROUP = 2  # moving things and levels past the fourth: always drawn
LEVEL_GROUPS = (0, 1, 4, 5)  # static geoms of the 1st..4th level: only the robot's level is drawn


def level_group(levels: tuple[float, ...], level: float) -> int:
    """The geom group of a level's static geoms."""
    i = levels.index(level)
    return LEVEL_GROUPS[i] if i < len(LEVEL_GROUPS) else ALWAYS_GROUP


def _quat_yaw(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


class ObjectsMixin:
    """Adds doors, obstacles, people and elevator cabins to the spec being built."""

    def door(self, d) -> None:
        w = self.world
        z0 = w.level_z(d.level)
        mat = self.material("door", w.appearance.door)
        fx, fy = math.cos(d.yaw), math.sin(d.yaw)
        yaw = d.yaw + math.pi / 2
        self.geom(
            self.wb,
            "box",
            (d.width_m / 2, 0.02, d.height_m / 2),
            (d.x + fx * 0.01, d.y + fy * 0.01, z0 + d.height_m / 2),
            quat=_quat_yaw(yaw),
            material=mat,
        )
        hx, hy = d.x + fx * 0.04 - fy * d.width_m * 0.38, d.y + fy * 0.04 + fx * d.width_m * 0.38
        self.geom(
            self.wb, "box", (0.05, 0.02, 0.015), (hx, hy, z0 + 1.0), quat=_quat_yaw(yaw), rgba=(0.8, 0.8, 0.75, 1)
        )

    # --- objects ------------------------------------------------------------------------------
    def obstacle(self, o: Obstacle) -> str | None:
        w = self.world
        z0 = w.level_z(o.level)
        rgba = (*o.rgb, 1.0)
        rgba2 = (*o.rgb2, 1.0)
        if o.kind == "pedestrian":
            body = self.wb.add_body(name=o.name, mocap=True, pos=[o.x, o.y, z0], quat=_quat_yaw(o.yaw))
            self.person(body, o.height_m, rgba, rgba2)
            s = o.height_m / 1.75
            for side in ("l", "r"):  # legs: separate bodies hinged at the hip, swung while walking
                leg = self.wb.add_body(name=f"{o.name}_leg_{side}", mocap=True, pos=[o.x, o.y, z0 + 0.85 * s])
                self.geom(leg, "capsule", (0.07 * s,), None, fromto=(0, 0, 0, 0, 0, -0.77 * s), rgba=rgba2)
                self._legs.append(f"{o.name}_leg_{side}")
            return o.name
        parent = self.wb
        pos0 = (0.0, 0.0, 0.0)
        if o.dynamic:
            parent = self.wb.add_body(name=o.name, mocap=True, pos=[o.x, o.y, z0], quat=_quat_yaw(o.yaw))
        else:
            pos0 = (o.x, o.y, z0)
        q = None if o.dynamic else _quat_yaw(o.yaw)
        if o.kind == "basket":
            self.geom(
                parent,
                "cylinder",
                (o.radius_m, o.height_m / 2),
                (pos0[0], pos0[1], pos0[2] + o.height_m / 2),
                rgba=rgba,
            )
            self.geom(
                parent, "cylinder", (o.radius_m * 0.85, 0.004), (pos0[0], pos0[1], pos0[2] + o.height_m), rgba=rgba2
            )
        elif o.kind == "box":
            s = o.radius_m / math.sqrt(2)
            self.geom(
                parent, "box", (s, s, o.height_m / 2), (pos0[0], pos0[1], pos0[2] + o.height_m / 2), quat=q, rgba=rgba
            )
        elif o.kind == "poster":
            self.geom(
                parent,
                "box",
                (0.01, o.height_m / 2, o.height_m * 0.35),
                (pos0[0], pos0[1], pos0[2] + 1.45),
                quat=q,
                rgba=rgba,
            )
        elif o.kind == "bin":
            self.geom(
                parent,
                "cylinder",
                (o.radius_m, o.height_m / 2),
                (pos0[0], pos0[1], pos0[2] + o.height_m / 2),
                rgba=rgba,
            )
        elif o.kind == "plant":
            self.geom(parent, "cylinder", (o.radius_m * 0.7, 0.2), (pos0[0], pos0[1], pos0[2] + 0.2), rgba=rgba2)
            self.geom(
                parent,
                "sphere",
                (o.radius_m,),
                (pos0[0], pos0[1], pos0[2] + 0.4 + o.radius_m * 0.8),
                rgba=(0.15, 0.45, 0.15, 1),
            )
        else:
            raise ValueError(f"unknown obstacle kind {o.kind!r}")
        return o.name if o.dynamic else None

    def person(self, body, height: float, shirt, pants) -> None:
        """A person of `height` m made of capsules (legs, torso, arms) and a head, facing +x."""
        s = height / 1.75
        skin = (0.85, 0.68, 0.55, 1.0)
        for side in (-1, 1):
            self.geom(
                body,
                "capsule",
                (0.045 * s,),
                None,
                fromto=(0, 0.24 * side * s, 1.42 * s, 0.03, 0.27 * side * s, 0.85 * s),
                rgba=shirt,
            )
        self.geom(body, "capsule", (0.17 * s,), None, fromto=(0, 0, 1.0 * s, 0, 0, 1.35 * s), rgba=shirt)
        self.geom(body, "sphere", (0.11 * s,), (0, 0, 1.63 * s), rgba=skin)

    def elevator(self, e: ElevatorDesc) -> list[str]:
        w = self.world
        mat = self.material("elevator", w.appearance.elevator)
        z0 = w.level_z(e.levels[0])
        cabin = self.wb.add_body(name=f"{e.name}_cabin", mocap=True, pos=[e.x, e.y, z0], quat=_quat_yaw(e.yaw))
        h = e.inner_m / 2
        self.geom(cabin, "box", (h, h, 0.03), (0, 0, -0.03), material=mat)
        self.geom(cabin, "box", (h, h, 0.03), (0, 0, CABIN_HEIGHT_M + 0.03), rgba=(0.95, 0.95, 0.9, 1))
        names = [f"{e.name}_cabin"]
        door_mat = self.material("elevator", w.appearance.elevator)
        for side in ("l", "r"):
            name = f"{e.name}_door_{side}"
            body = self.wb.add_body(name=name, mocap=True, pos=[e.x, e.y, z0], quat=_quat_yaw(e.yaw))
            self.geom(
                body,
                "box",
                (0.02, e.door_width_m / 4 + 0.01, DOOR_HEIGHT_M / 2),
                (0, 0, DOOR_HEIGHT_M / 2),
                material=door_mat,
                rgba=(0.6, 0.62, 0.66, 1),
            )
            names.append(name)
        # lintels above the doorway on every level served
        for level in e.levels:
            self.group = level_group(w.levels, level)
            zl = w.level_z(level)
            top = w.level_height_m - DOOR_HEIGHT_M
            cx, cy = e.to_world(e.door_line_u(), 0.0)
            self.geom(
                self.wb,
                "box",
                (e.wall_m / 2 + 0.01, e.door_width_m / 2 + 0.02, top / 2),
                (cx, cy, zl + DOOR_HEIGHT_M + top / 2),
                quat=_quat_yaw(e.yaw),
                material=mat,
            )
        return names
