"""The whole stack in lockstep with the simulator on the campus map: a route with a left and a right turn
is driven to the end through the real localizer, planner, tracker and gate (the policy is a route-following
oracle that reads the true pose: the test is about the stack, not the learned controller)."""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import pytest

from core.modes import Mode

maps = pytest.importorskip("maps")


class PursuitPolicy:
    """Pure pursuit along the planner's route polyline from the simulator's true pose."""

    def __init__(self) -> None:
        self.stack = None
        self.modes: list[Mode] = []

    def reset(self) -> None:
        pass

    def step(self, frame, mode):
        self.modes.append(Mode(mode))
        x, y, yaw, level = self.stack.session.pose()
        pts = [(px, py) for px, py, lv in self.stack.planner.route.polyline if lv == level]
        dense = []
        for (x0, y0), (x1, y1) in itertools.pairwise(pts):
            n = max(1, int(math.hypot(x1 - x0, y1 - y0) / 0.25))
            dense += [(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n) for i in range(n)]
        dense.append(pts[-1])
        i = min(range(len(dense)), key=lambda k: math.hypot(dense[k][0] - x, dense[k][1] - y))
        tx, ty = dense[min(i + 6, len(dense) - 1)]
        err = (math.atan2(ty - y, tx - x) - yaw + math.pi) % (2 * math.pi) - math.pi
        v = 0.8 if abs(err) < 0.5 else 0.2
        return SimpleNamespace(velocity=v, yaw_rate=max(-1.0, min(1.0, 2.0 * err)), velocity_std=0.0,
                               yaw_rate_std=0.0)


def test_lockstep_drives_a_route_with_two_turns():
    from stack.runtime.lockstep import from_map

    campus = maps.load_map()
    policy = PursuitPolicy()
    stack = from_map(campus, "COM1 Lobby", policy, seed=0)
    policy.stack = stack
    result = stack.run("Bicycle Rack", timeout_s=150.0)
    print(result.to_dict())
    assert result.reached, (result.to_dict(), stack.last_state, stack.last_intention)
    assert "turn-left" in result.intentions and "turn-right" in result.intentions
    assert {Mode.TURN_LEFT, Mode.TURN_RIGHT} <= set(policy.modes)
    assert result.collisions == 0
    assert 40.0 < result.distance_m < 80.0
    assert result.time_s < 150.0
    # the robot starts at COM1 Lobby facing away from this route (issue 25): the stack turns it round first
    kinds = [b["kind"] for b in result.behaviors]
    assert kinds[:1] == ["turn"] and "stuck" not in kinds, result.behaviors
