"""ControllerCore steps the policy at the rate it was trained at (`policy.step_hz`) and re-sends the held
command on the frames in between."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from core.modes import Mode
from stack.runtime import messages as m
from stack.runtime.nodes.controller import ControllerCore, ControllerNodeConfig


class CountingPolicy:
    def __init__(self, step_hz=None) -> None:
        if step_hz is not None:
            self.step_hz = step_hz
        self.calls: list[Mode] = []

    def reset(self) -> None:
        pass

    def step(self, frame, mode):
        self.calls.append(Mode(mode))
        return SimpleNamespace(velocity=0.1 * len(self.calls), yaw_rate=0.0, velocity_std=0.0, yaw_rate_std=0.0)


def _drive(core: ControllerCore, modes: list[Mode]) -> list[m.Command]:
    img = np.zeros((8, 8, 3), np.uint8)
    out = []
    for i, mode in enumerate(modes):
        t = 100.0 + i / 15.0
        core.on_intention(m.Intention(t, i, mode), now_wall=t)
        out.append(core.on_frame(m.Frame(t, i, img), now_wall=t))
    return out


def test_policy_steps_every_second_frame_at_7_5_hz_and_holds_between():
    policy = CountingPolicy(step_hz=7.5)
    core = ControllerCore(policy, ControllerNodeConfig(frame_hz=15.0))
    assert core.every == 2
    cmds = _drive(core, [Mode.GO_FORWARD] * 6)
    assert len(policy.calls) == 3
    assert [round(c.velocity, 3) for c in cmds] == [0.1, 0.1, 0.2, 0.2, 0.3, 0.3]
    assert [c.stamp for c in cmds] == sorted(c.stamp for c in cmds) and len({c.stamp for c in cmds}) == 6


def test_a_mode_change_steps_at_once_and_no_step_hz_steps_every_frame():
    policy = CountingPolicy(step_hz=7.5)
    core = ControllerCore(policy, ControllerNodeConfig(frame_hz=15.0))
    _drive(core, [Mode.GO_FORWARD, Mode.TURN_LEFT, Mode.TURN_LEFT])
    assert policy.calls == [Mode.GO_FORWARD, Mode.TURN_LEFT]
    plain = CountingPolicy()
    core = ControllerCore(plain)
    assert core.every == 1
    _drive(core, [Mode.GO_FORWARD] * 4)
    assert len(plain.calls) == 4
