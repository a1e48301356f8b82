"""A supervisor that dies or stalls cannot extend an old command on Spot: each tick's end time is the
followed command's stamp plus the staleness limit at the latest (fake command client, fake clock)."""

from __future__ import annotations

import pytest

pytest.importorskip("bosdyn.client")

from stack.runtime import messages as m
from stack.runtime.components import stack_supervisor_config
from stack.runtime.nodes.supervisor import SupervisorCore
from supervisor.core import Supervisor


@pytest.fixture
def rig(fake_spot):
    clock, backend = fake_spot
    gate = Supervisor(stack_supervisor_config(require_frames=False, require_pose=False))
    return clock, backend, SupervisorCore(gate, backend, send_duration_s=0.5), gate.config.command_timeout_s


def _tick(core, clock):
    return core.tick(clock.monotonic(), clock.time())


def _velocity_calls(backend):
    return [end for kind, end in backend._cmd.calls if kind == "velocity"]


def test_each_end_time_is_at_most_stamp_plus_limit(rig):
    clock, backend, core, limit = rig
    _tick(core, clock)  # the rate limiter's first tick
    clock.mono += 0.05
    stamp = clock.time() - 0.25  # a command 0.25 s old when the supervisor ticks
    assert core.on_command("controller", m.Command(stamp, 1, "controller", 0.8, 0.0), clock.monotonic(), clock.time())
    out, state = _tick(core, clock)
    assert out.velocity > 0, state
    (end,) = _velocity_calls(backend)
    assert end == pytest.approx(stamp + limit, abs=1e-6)  # was now + 0.5 = stamp + 0.75
    for _ in range(3):  # the supervisor keeps ticking on this one command: no extension
        clock.mono += 0.02
        _tick(core, clock)
    moving = _velocity_calls(backend)
    assert len(moving) == 3 and max(moving) <= stamp + limit + 1e-6
    assert backend._cmd.calls[-1] == ("stop", None)  # 0.31 s old: stale, a stop


def test_a_fresh_command_ends_within_the_limit_of_its_stamp(rig):
    clock, backend, core, limit = rig
    _tick(core, clock)
    clock.mono += 0.05
    for i in range(5):  # a live controller at 20 Hz: every end time within the limit of its own stamp
        stamp = clock.time()
        core.on_command("controller", m.Command(stamp, i, "controller", 0.8, 0.0), clock.monotonic(), clock.time())
        _tick(core, clock)
        kind, end = backend._cmd.calls[-1]
        assert kind == "velocity" and end == pytest.approx(stamp + min(limit, 0.5), abs=1e-6)
        clock.mono += 0.05
    # the supervisor dies here: the robot's last end time is the last stamp + the limit
    assert backend._cmd.calls[-1][1] - clock.offset <= clock.mono - 0.05 + limit + 1e-6
