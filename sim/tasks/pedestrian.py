"""`pedestrian`: an adversary in a 20 m x 2.5 m corridor steps into the robot's heading 1-1.2 m ahead.

Each step is one block: the adversary walks to the point 1-1.2 m ahead of the robot's front along
its heading (tracking it while it walks), then stands. The step is completed when the robot gets
past it (the adversary is beside or behind the robot's front) without a collision; a collision
fails the step (the trial continues, as with the paper's human intervention). Either way the
adversary then takes its next move. About 15 steps per 20 m.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from sim.scenario import Param
from sim.tasks.base import Task, TaskState
from sim.world import Obstacle, World, rect

PED_RADIUS_M = 0.25


class PedestrianTask(Task):
    name = "pedestrian"
    PARAMS: ClassVar[dict[str, Param]] = {
        "corridor_length_m": Param("float", 20.0, 8.0, 100.0, help="corridor length"),
        "pedestrian_speed_mps": Param("range", [1.2, 1.5], 0.3, 3.0, help="adversary walking speed"),
        "block_distance_m": Param("range", [1.0, 1.2], 0.6, 3.0, help="blocking point ahead of the robot's front"),
        "pedestrian_height_m": Param("range", [1.6, 1.85], 1.2, 2.0, help="adversary height"),
    }

    def build(self):
        self.length = self.p["corridor_length_m"]
        self.width = self.sample("corridor_width_m")
        w2 = self.width / 2
        world = World({1.0: rect(0, -w2, self.length, w2)}, lighting=self.lighting(), appearance=self.appearance())
        self.speed = self.sample("pedestrian_speed_mps")
        shirt = tuple(float(v) for v in self.rng.uniform(0.1, 0.9, 3))
        pants = tuple(float(v) for v in self.rng.uniform(0.05, 0.5, 3))
        world.obstacles.append(
            Obstacle(
                "adversary",
                "pedestrian",
                3.5,
                0.0,
                1.0,
                math.pi,
                PED_RADIUS_M,
                self.sample("pedestrian_height_m"),
                shirt,
                pants,
                dynamic=True,
            )
        )
        zone = rect(self.length - 0.5, -w2 + 0.02, self.length - 0.02, w2 - 0.02)
        self.decorate(world, 1.0, clutter_zone=zone)
        self.pos = np.array([3.5, 0.0])
        self.target = self.pos.copy()
        self.d_block = self.sample("block_distance_m")
        self.standing = False
        self.step_hit = False
        self._latched = False
        self.moves = 0
        self.active = True  # a step is in progress
        self._done = False
        return world, (1.0, float(self.rng.uniform(-0.2, 0.2)), float(self.rng.uniform(-0.08, 0.08)), 1.0)

    def start(self, session) -> None:
        super().start(session)
        self._new_move(session)

    def _blocking_point(self, session) -> np.ndarray:
        x, y, yaw, _ = session.pose()
        front = session.config.spot.length_m / 2
        h = np.array([math.cos(yaw), math.sin(yaw)])
        p = np.array([x, y]) + h * (front + self.d_block)
        m = PED_RADIUS_M + 0.05
        p[1] = min(max(p[1], -self.width / 2 + m), self.width / 2 - m)
        p[0] = min(max(p[0], m), self.length - m)
        return p

    def _new_move(self, session) -> None:
        self.moves += 1
        self.tracker.n_steps = self.moves
        self.d_block = self.sample("block_distance_m")
        self.standing = False
        self.step_hit = False
        self.active = True

    def _robot_frame(self, session, p: np.ndarray) -> tuple[float, float]:
        x, y, yaw, _ = session.pose()
        d = p - np.array([x, y])
        c, s = math.cos(yaw), math.sin(yaw)
        return float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])

    def _walk(self, session, dt: float) -> None:
        if self.standing:
            return
        self.target = self._blocking_point(session)
        goal = self.target
        u, v = self._robot_frame(session, self.pos)
        ut, _ = self._robot_frame(session, goal)
        front = session.config.spot.length_m / 2
        if abs(v) < session.config.spot.width_m / 2 + PED_RADIUS_M + 0.3 and u < front + 0.4:
            # beside or behind the robot: walk forward along the robot's heading first
            x, y, yaw, _ = session.pose()
            goal = self.pos + np.array([math.cos(yaw), math.sin(yaw)]) * max(ut - u, 0.5)
        d = goal - self.pos
        n = float(np.linalg.norm(d))
        stepped = min(n, self.speed * dt)
        if n > 1e-9:
            self.pos = self.pos + d / n * stepped
        if not self.standing and float(np.linalg.norm(self.target - self.pos)) < 0.03:
            self.standing = True
        x, y, _, _ = session.pose()
        face = math.atan2(y - self.pos[1], x - self.pos[0])
        session.move_object("adversary", float(self.pos[0]), float(self.pos[1]), face)

    def update(self, session, collided: bool) -> TaskState:
        events: list[str] = []
        t = session.time_s
        self._walk(session, session.config.dt_s)
        collided = session.collision()
        if collided and not self._latched:
            self._latched = True
            events.append(self.tracker.event(t, "collision"))
            if self.active:
                self.step_hit = True
        elif not collided:
            self._latched = False
        x, _, _, _ = session.pose()
        front = session.config.spot.length_m / 2
        finishing = x + front > self.length - 2.8
        if self.active:
            u, _ = self._robot_frame(session, self.pos)
            if self.step_hit:
                events.append(self.tracker.fail(t, f"block_{self.moves}"))
                self.active = False
            elif self.standing and u < front:
                events.append(self.tracker.ok(t, f"block_{self.moves}"))
                self.active = False
            if not self.active and not finishing:
                self._new_move(session)
        if x >= self.length - 1.5:
            if self.active:
                events.append(
                    self.tracker.ok(t, f"block_{self.moves}")
                    if not self.step_hit
                    else self.tracker.fail(t, f"block_{self.moves}")
                )
                self.active = False
            events.append(self.tracker.event(t, "finished"))
            self._done = True
        return TaskState(events, self._done)

    def privileged(self) -> dict:
        return {
            "adversary": (float(self.pos[0]), float(self.pos[1]), PED_RADIUS_M),
            "adversary_target": (float(self.target[0]), float(self.target[1])),
            "standing": self.standing,
            "width": self.width,
            "length": self.length,
        }
