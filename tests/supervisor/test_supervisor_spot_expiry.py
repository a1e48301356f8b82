"""The end time of every velocity command sent to Spot derives from the command's own expiry.

A fake robot command client and a fake clock in the backend's module: no robot, no emulator.
"""

from __future__ import annotations

import pytest

pytest.importorskip("bosdyn.client")

from supervisor.backends import spot


@pytest.fixture
def clock(fake_spot):
    return fake_spot[0]


@pytest.fixture
def backend(fake_spot):
    return fake_spot[1]


def test_end_time_is_bounded_by_the_commands_expiry(backend, clock):
    assert backend.send_velocity(1.0, 0.0, 0.5, expires_at=clock.mono + 0.05)
    assert backend._cmd.calls == [("velocity", pytest.approx(clock.mono + 0.05 + clock.offset, abs=1e-6))]


def test_a_late_call_cannot_extend_the_command(backend, clock):
    expires = clock.mono + 0.3
    clock.mono += 0.25  # the call reaches the backend 0.25 s late (a stalled supervisor)
    assert backend.send_velocity(1.0, 0.0, 0.5, expires_at=expires)
    (_, end), = backend._cmd.calls
    assert end == pytest.approx(expires + clock.offset, abs=1e-6)


def test_without_an_expiry_the_duration_and_the_cap_bound_it(backend, clock):
    backend.send_velocity(1.0, 0.0, 5.0)
    backend.send_velocity(1.0, 0.0, 0.2, expires_at=clock.mono + 1.0)
    ends = [end - clock.offset - clock.mono for _, end in backend._cmd.calls]
    assert ends == pytest.approx([spot.MAX_END_TIME_S, 0.2], abs=1e-6)


def test_an_expired_command_becomes_a_stop(backend, clock):
    assert backend.send_velocity(1.0, 0.0, 0.5, expires_at=clock.mono - 0.01)
    assert backend._cmd.calls == [("stop", None)]
    assert not backend.send_velocity(1.0, 0.0, 0.5, expires_at=float("nan"))
    assert backend._cmd.calls == [("stop", None)] and backend.sent == 0
