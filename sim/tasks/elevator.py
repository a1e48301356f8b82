"""`elevator`: the paper's 4 steps, a failure ends the trial.

a) wait for the door to open (after 5-10 s) and enter collision-free (within `step_timeout_s`);
b) turn around to face the door within `step_timeout_s`;
c) wait for the door to close (5-10 s after entering) without leaving the cabin;
d) when the door opens on the other floor, exit within `step_timeout_s`.
The halls in front of the door on the two floors are identical (same random materials, doors,
posters and clutter), so from inside the cabin an open door looks the same at c) and d).
"""

from __future__ import annotations

import copy
import math
from typing import ClassVar

from core.modes import Mode
from sim.scenario import Param
from sim.spot import wrap_angle
from sim.tasks.base import Task, TaskState
from sim.world import ElevatorDesc, World, rect

STEPS = ("enter", "turn", "wait_close", "exit")


def task_cabin() -> ElevatorDesc:
    """The task's cabin: centred at the origin, its door facing +x (the hall), floors 1 and 2."""
    return ElevatorDesc("lift", 0.0, 0.0, 0.0, (1.0, 2.0))


class ElevatorTask(Task):
    name = "elevator"
    DEFAULTS: ClassVar[dict[str, object]] = {"time_limit_s": 90.0, "corridor_width_m": 6.0}
    PHASES: ClassVar[tuple[str, ...]] = STEPS
    WORLD_VERSION: ClassVar[int] = 2  # 2: no door or poster on the front wall within 1.2 m of the doorway
    PARAMS: ClassVar[dict[str, Param]] = {
        "door_open_delay_s": Param("range", [5.0, 10.0], 0.5, 60.0, help="a) time until the door opens"),
        "door_close_delay_s": Param("range", [5.0, 10.0], 1.0, 60.0, help="c) time from entering to closing"),
        "door_hold_s": Param("float", 12.0, 3.0, 60.0, help="how long an open door waits before closing"),
        "ride_speed_mps": Param("float", 1.0, 0.2, 5.0, help="cabin speed between floors"),
        "step_timeout_s": Param("float", 10.0, 2.0, 60.0, help="time allowed for steps a (after opening), b, d"),
        "hall_depth_m": Param("float", 6.0, 4.0, 20.0, help="hall depth in front of the door"),
        "start_distance_m": Param("range", [2.5, 3.5], 1.8, 8.0, help="robot centre to the door at the start"),
        "start_lateral_m": Param("range", [-0.25, 0.25], -1.5, 1.5,
                                 help="robot centre beside the door's axis at the start (an approach off centre)"),
        "start_heading_rad": Param("range", [-0.1, 0.1], -1.0, 1.0, help="start heading off facing the door"),
        "turn_tolerance_deg": Param("float", 15.0, 2.0, 45.0, help="b) heading tolerance facing the door"),
    }

    def build(self):
        hall_w = self.sample("corridor_width_m")  # the hall's width across the door
        e = task_cabin()
        self.e = e
        x0 = e.x + e.front_u()
        depth = self.p["hall_depth_m"]
        hall = rect(x0, -hall_w / 2, x0 + depth, hall_w / 2)
        self.door_x = x0
        world = World({1.0: hall, 2.0: hall}, elevators=[e], lighting=self.lighting(), appearance=self.appearance())
        zone = rect(x0 + 0.3, -hall_w / 2, x0 + depth, hall_w / 2).difference(rect(x0, -1.3, x0 + depth, 1.3))
        self.decorate(world, 1.0, avoid=None, clutter_zone=zone)
        # the same decoration on floor 2: identical halls
        for o in list(world.obstacles):
            o2 = copy.copy(o)
            o2.level = 2.0
            o2.name = o.name.replace("_1", "_2") if o.name.endswith("_1") else o.name + "_2"
            world.obstacles.append(o2)
        for d in list(world.doors):
            d2 = copy.copy(d)
            d2.level = 2.0
            world.doors.append(d2)
        self.open_at = self.sample("door_open_delay_s")
        self.close_delay = self.sample("door_close_delay_s")
        self.phase = 0  # index into STEPS
        self.phase_t0 = 0.0
        self.close_at = math.inf
        self.opened_at = math.inf
        self.arrival_open_at = math.inf
        self.tracker.n_steps = 4
        self._done = False
        dist = self.sample("start_distance_m")
        y0 = float(self.sample("start_lateral_m"))
        return world, (x0 + dist, y0, math.pi + float(self.sample("start_heading_rad")), 1.0)

    @property
    def car(self):
        return self.session.cars["lift"]

    def _fail(self, t: float, why: str) -> list[str]:
        ev = [self.tracker.event(t, f"fail_reason:{why}"), self.tracker.fail(t, STEPS[self.phase])]
        self._done = True
        return ev

    def _ok(self, t: float) -> list[str]:
        ev = [self.tracker.ok(t, STEPS[self.phase])]
        self.phase += 1
        self.phase_t0 = t
        return ev

    def update(self, session, collided: bool) -> TaskState:
        t = session.time_s
        car = self.car
        ev: list[str] = []
        timeout = self.p["step_timeout_s"]
        inside = session.inside_cabin("lift")
        x, _, yaw, level = session.pose()
        if collided:
            ev.append(self.tracker.event(t, "collision"))
            ev += self._fail(t, "collision")
            return TaskState(ev, True)
        if self.phase == 0:
            if t >= self.open_at and car.door_target == 0.0:
                car.open()
                self.opened_at = t
                ev.append(self.tracker.event(t, "door_opening"))
            if inside:
                ev += self._ok(t)
                self.close_at = t + self.close_delay
            elif t > self.opened_at + timeout:
                ev += self._fail(t, "did not enter in time")
        elif self.phase == 1:
            if not inside:
                ev += self._fail(t, "left the cabin")
            elif abs(wrap_angle(yaw - self.e.yaw)) < math.radians(self.p["turn_tolerance_deg"]):
                ev += self._ok(t)
            elif t > self.phase_t0 + timeout:
                ev += self._fail(t, "did not face the door in time")
        elif self.phase == 2:
            if t >= self.close_at and car.door_target > 0.0:
                car.close()
                ev.append(self.tracker.event(t, "door_closing"))
            if not inside:
                ev += self._fail(t, "left the cabin before the door closed")
            elif car.door == 0.0 and car.door_target == 0.0:
                ev += self._ok(t)
                car.speed_mps = self.p["ride_speed_mps"]
                car.go_to(2.0)
                ev.append(self.tracker.event(t, "riding"))
        elif self.phase == 3:
            if car.at_level and car.level == 2.0 and car.door_target == 0.0 and self.arrival_open_at == math.inf:
                car.open()
                self.arrival_open_at = t
                ev.append(self.tracker.event(t, "door_opening"))
            if self.arrival_open_at < math.inf:
                out = level == 2.0 and not inside and x - session.config.spot.length_m / 2 > self.door_x + 0.2
                if out:
                    ev += self._ok(t)
                    ev.append(self.tracker.event(t, "finished"))
                    self._done = True
                elif t > self.arrival_open_at + car.door_time_s + timeout:
                    ev += self._fail(t, "did not exit in time")
                if t > self.arrival_open_at + self.p["door_hold_s"] and not self._done:
                    car.close()
        return TaskState(ev, self._done)

    def mode(self, session) -> Mode:
        return Mode.TAKE_ELEVATOR

    def privileged(self) -> dict:
        car = self.car
        return {
            "phase": STEPS[min(self.phase, 3)],
            "floor": car.level,
            "door": car.door,
            "door_target": car.door_target,
            "riding": car.moving,
            "cabin": (self.e.x, self.e.y, self.e.yaw),
            "door_x": self.door_x,
        }
