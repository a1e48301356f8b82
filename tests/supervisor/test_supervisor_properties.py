"""Property tests of the gating core: no input sequence yields a bad command; stale inputs give zero."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor.config import SupervisorConfig
from supervisor.core import Status, Supervisor

CFG = SupervisorConfig()
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
NUM = st.one_of(st.floats(-5, 5), ANY_FLOAT)
SOURCES = st.sampled_from(["controller", "teleop", "intruder", ""])

event = st.one_of(
    st.tuples(st.just("cmd"), SOURCES, NUM, NUM, st.floats(-0.5, 0.1) | ANY_FLOAT, st.floats(0, 0.6) | ANY_FLOAT),
    st.tuples(st.just("frame"), st.floats(-0.2, 0.05) | ANY_FLOAT),
    st.tuples(st.just("pose"), st.floats(-0.2, 1.2) | ANY_FLOAT, st.floats(-0.2, 0.05)),
    st.tuples(st.just("op"), st.sampled_from(["estop", "release", "pause", "resume", "fault", "clear"])),
    st.tuples(st.just("tick"), st.floats(-0.05, 0.6) | ANY_FLOAT),
)


def _apply(sup: Supervisor, clock: float, ev) -> tuple[float, float, object]:
    """Apply one event at `clock` (events carry offsets to it); return (clock, tick time, tick result)."""
    kind = ev[0]
    if kind == "cmd":
        _, src, v, w, stamp_off, std = ev
        sup.on_command(src, v, w, clock + stamp_off, clock, velocity_std=std, yaw_rate_std=0.0)
    elif kind == "frame":
        sup.on_frame(clock + ev[1])
    elif kind == "pose":
        sup.on_pose(ev[1], clock + ev[2])
    elif kind == "op":
        {
            "estop": sup.estop,
            "release": sup.release_estop,
            "pause": sup.pause,
            "resume": sup.resume,
            "fault": lambda: sup.fault("robot", "test"),
            "clear": lambda: sup.clear_fault("robot"),
        }[ev[1]]()
    else:
        dt = ev[1]
        now = clock + dt if math.isfinite(dt) else dt
        if math.isfinite(now):
            clock = max(clock, now)
        return clock, now, sup.tick(now)
    return clock, math.nan, None


def _ok(cmd) -> bool:
    return (
        math.isfinite(cmd.velocity)
        and math.isfinite(cmd.yaw_rate)
        and CFG.min_velocity <= cmd.velocity <= CFG.max_velocity
        and -CFG.max_yaw_rate <= cmd.yaw_rate <= CFG.max_yaw_rate
    )


@settings(max_examples=300, deadline=None)
@given(st.lists(event, max_size=60))
def test_no_sequence_yields_non_finite_or_out_of_limit(events):
    sup = Supervisor(CFG)
    clock = 0.0
    prev = None  # the previous tick's output
    last_valid = None  # the clock of the last tick the supervisor accepted
    for ev in events:
        clock, now, res = _apply(sup, clock, ev)
        if res is None:
            continue
        cmd, state = res
        assert _ok(cmd), (cmd, state)
        assert state.reason
        if state.state in (Status.ESTOP, Status.PAUSED, Status.STOPPED):
            assert cmd.is_stop
        valid = math.isfinite(now) and (last_valid is None or now >= last_valid)
        if valid and prev is not None and last_valid is not None and not cmd.is_stop:
            dt = min(now - last_valid, CFG.max_tick_dt)
            assert abs(cmd.velocity - prev.velocity) <= max(CFG.max_accel, CFG.max_decel) * dt + 1e-9
            assert abs(cmd.yaw_rate - prev.yaw_rate) <= CFG.max_yaw_accel * dt + 1e-9
        if valid:
            last_valid = now
        prev = cmd


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=1, max_size=30),
    st.sampled_from(["command", "frame", "pose"]),
    st.floats(0.01, 10.0),
)
def test_stale_inputs_always_give_zero(cmds, which, extra):
    sup = Supervisor(CFG)
    t = 0.0
    for v, w in cmds:  # a healthy run first
        sup.on_frame(t)
        sup.on_pose(0.9, t)
        sup.on_command("controller", v, w, t, t)
        sup.tick(t)
        t += 0.05
    timeout = {"command": CFG.command_timeout_s, "frame": CFG.frame_timeout_s, "pose": CFG.pose_timeout_s}
    now = t + timeout[which] + extra
    # everything but the chosen input stays fresh
    if which != "frame":
        sup.on_frame(now)
    if which != "pose":
        sup.on_pose(0.9, now)
    if which != "command":
        sup.on_command("controller", 1.0, 0.5, now, now)
    cmd, state = sup.tick(now)
    assert cmd.is_stop
    assert state.state == Status.STOPPED
    assert "stale" in state.reason
