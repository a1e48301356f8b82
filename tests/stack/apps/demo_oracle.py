"""A PRIVILEGED route-following oracle for the demo tests (not a learned controller).

It reads the simulator's true pose, the elevator cars and the planner's route, and obeys the mode
it is given: pure pursuit along the route on the current level, and for `take-elevator` it waits
at the hall, enters when the door is open, turns to face the door, rides, and leaves. It proves the
stack pipeline (planner -> intention -> controller core -> supervisor gate -> sim) drives a whole
route, elevator included; it says nothing about the trained DECISION controller.
"""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

from core.modes import Mode


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _cmd(v: float, w: float):
    return SimpleNamespace(velocity=v, yaw_rate=max(-1.0, min(1.0, w)), velocity_std=0.0, yaw_rate_std=0.0)


class RouteOracle:
    """`attach(stack)` gives it the running LockstepStack (with `.session`, `.planner.route`)."""

    privileged = True

    def __init__(self) -> None:
        self.stack = None
        self.modes: list[Mode] = []
        self.ride_from: float | None = None
        self.rode = False

    def attach(self, stack) -> None:
        self.stack = stack

    def reset(self) -> None:
        pass

    def _pursue(self, pose, target, v_max: float):
        x, y, yaw, _ = pose
        err = _wrap(math.atan2(target[1] - y, target[0] - x) - yaw)
        v = v_max if abs(err) < 0.4 else (0.15 if abs(err) < 0.9 else 0.0)
        return _cmd(v, 2.0 * err)

    def _follow_route(self, pose):
        x, y, _, level = pose
        pts = [(px, py) for px, py, lv in self.stack.planner.route.polyline if lv == level]
        if len(pts) < 2:
            return _cmd(0.0, 0.0)
        dense = []
        for (x0, y0), (x1, y1) in itertools.pairwise(pts):
            n = max(1, int(math.hypot(x1 - x0, y1 - y0) / 0.25))
            dense += [(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n) for i in range(n)]
        dense.append(pts[-1])
        i = min(range(len(dense)), key=lambda k: math.hypot(dense[k][0] - x, dense[k][1] - y))
        return self._pursue(pose, dense[min(i + 5, len(dense) - 1)], 0.8)

    def _elevator(self, pose):
        s = self.stack.session
        x, y, yaw, level = pose
        name, car = min(s.cars.items(), key=lambda kv: math.hypot(kv[1].desc.x - x, kv[1].desc.y - y))
        e = car.desc
        centre = e.to_world(0.0, 0.0)
        hall = e.to_world(e.inner_m / 2 + e.wall_m + 0.9, 0.0)
        inside = s.inside_cabin(name)
        if self.ride_from is None:
            self.ride_from = level
        if level != self.ride_from:  # the ride is over: leave the cabin
            self.rode = True
            if car.door < 1.0:
                return _cmd(0.0, 2.0 * _wrap(e.yaw - yaw))
            return self._pursue(pose, e.to_world(e.inner_m / 2 + e.wall_m + 2.0, 0.0), 0.5)
        u = (x - centre[0]) * math.cos(e.yaw) + (y - centre[1]) * math.sin(e.yaw)  # along the door facing
        if inside and u < 0.0:
            return _cmd(0.0, 2.0 * _wrap(e.yaw - yaw))  # clear of the doorway: face the door, wait for the ride
        if car.door >= 1.0 and car.level == level:
            return self._pursue(pose, e.to_world(-0.4, 0.0), 0.45)
        if math.hypot(x - hall[0], y - hall[1]) > 0.3:
            return self._pursue(pose, hall, 0.5)
        return _cmd(0.0, 2.0 * _wrap(e.yaw + math.pi - yaw))  # at the hall: face the door

    def step(self, frame, mode):
        mode = Mode(mode)
        self.modes.append(mode)
        s = self.stack.session
        pose = s.pose()
        in_cabin = any(s.inside_cabin(name) for name in s.cars)
        if self.rode and not in_cabin:
            if mode != Mode.TAKE_ELEVATOR:  # the planner has moved on: ready for another ride
                self.ride_from, self.rode = None, False
            return self._follow_route(pose)  # out of the cabin on the new level: follow the route
        if mode == Mode.TAKE_ELEVATOR or self.ride_from is not None:
            return self._elevator(pose)
        return self._follow_route(pose)
