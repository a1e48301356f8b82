"""Unit tests of the supervisor's gating core (pure: no bus, no threads, `now` passed in)."""

from __future__ import annotations

import math

import pytest

from supervisor.config import SupervisorConfig, SupervisorConfigError
from supervisor.core import Status, Supervisor

CFG = SupervisorConfig()


def ready(sup: Supervisor, now: float, confidence: float = 0.9) -> None:
    """Fresh frame and pose at `now`."""
    sup.on_frame(now)
    sup.on_pose(confidence, now)


def drive(sup: Supervisor, v: float, w: float, t0: float, t1: float, dt: float = 0.05, **kw):
    """Send the same command and fresh sensors every dt from t0 to t1; return the last tick."""
    t = t0
    out = None
    while t <= t1 + 1e-9:
        ready(sup, t)
        sup.on_command("controller", v, w, t, t, **kw)
        out = sup.tick(t)
        t += dt
    return out


def test_starts_stopped_with_reason():
    sup = Supervisor()
    cmd, st = sup.tick(0.0)
    assert cmd.is_stop
    assert st.state == Status.STOPPED
    assert "no command" in st.reason


def test_accelerates_within_limit_and_reaches_target():
    sup = Supervisor()
    cmd, st = drive(sup, 1.0, 0.0, 0.0, 0.2)
    assert st.state == Status.ACTIVE
    assert 0.0 < cmd.velocity <= CFG.max_accel * 0.2 + 1e-9
    cmd, _ = drive(sup, 1.0, 0.0, 0.25, 2.0)
    assert cmd.velocity == pytest.approx(1.0)


def test_clamps_to_limits():
    sup = Supervisor()
    cmd, _ = drive(sup, 5.0, 9.0, 0.0, 3.0)
    assert cmd.velocity == pytest.approx(CFG.max_velocity)
    assert cmd.yaw_rate == pytest.approx(CFG.max_yaw_rate)
    sup2 = Supervisor()
    cmd, _ = drive(sup2, -5.0, -9.0, 0.0, 3.0)
    assert cmd.velocity == pytest.approx(CFG.min_velocity)
    assert cmd.yaw_rate == pytest.approx(-CFG.max_yaw_rate)
    assert sup2.state.counters["clamped"] > 0


def test_decelerates_within_limit_when_commanded_slower():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 2.0)
    ready(sup, 2.05)
    sup.on_command("controller", 0.0, 0.0, 2.05, 2.05)
    cmd, _ = sup.tick(2.05)
    assert cmd.velocity == pytest.approx(1.0 - CFG.max_decel * 0.05)


def test_stale_command_stops_immediately_with_reason():
    sup = Supervisor()
    drive(sup, 1.0, 0.5, 0.0, 2.0)
    ready(sup, 2.5)
    cmd, st = sup.tick(2.5)  # last command at 2.0, timeout 0.3
    assert cmd.is_stop
    assert st.state == Status.STOPPED
    assert "stale" in st.reason and "controller" in st.reason


@pytest.mark.parametrize("what", ["frame", "pose"])
def test_stale_sensor_stops(what):
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 2.0)
    t = 3.5
    if what == "frame":
        sup.on_pose(0.9, t)
    else:
        sup.on_frame(t)
    sup.on_command("controller", 1.0, 0.0, t, t)
    cmd, st = sup.tick(t)
    assert cmd.is_stop
    assert ("camera" if what == "frame" else "pose") in st.reason


def test_needs_frame_and_pose_before_driving():
    sup = Supervisor()
    sup.on_command("controller", 1.0, 0.0, 0.0, 0.0)
    cmd, st = sup.tick(0.0)
    assert cmd.is_stop and "frame" in st.reason
    sup.on_frame(0.0)
    cmd, st = sup.tick(0.01)
    assert cmd.is_stop and "pose" in st.reason


def test_sensor_watchdogs_can_be_disabled():
    sup = Supervisor(SupervisorConfig(require_frames=False, require_pose=False))
    for i in range(10):
        t = i * 0.05
        sup.on_command("controller", 1.0, 0.0, t, t)
        cmd, st = sup.tick(t)
    assert st.state == Status.ACTIVE and cmd.velocity > 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_rejected_and_latches_stop(bad):
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 1.0)
    ready(sup, 1.05)
    assert not sup.on_command("controller", bad, 0.0, 1.05, 1.05)
    cmd, st = sup.tick(1.05)
    assert cmd.is_stop
    assert "non-finite" in st.reason
    assert st.counters["rejected_invalid"] == 1
    # the next valid command restarts (from zero, within the acceleration limit)
    ready(sup, 1.1)
    assert sup.on_command("controller", 1.0, 0.0, 1.1, 1.1)
    cmd, st = sup.tick(1.1)
    assert st.state == Status.ACTIVE and 0 < cmd.velocity <= CFG.max_accel * 0.05 + 1e-9


def test_invalid_uncertainty_and_future_stamp_rejected():
    sup = Supervisor()
    assert not sup.on_command("controller", 0.5, 0.0, 0.0, 0.0, velocity_std=-1.0)
    assert not sup.on_command("controller", 0.5, 0.0, 0.0, 0.0, yaw_rate_std=math.nan)
    assert not sup.on_command("controller", 0.5, 0.0, 5.0, 0.0)
    assert sup.state.counters["rejected_invalid"] == 0  # counters appear in the state after a tick
    _, st = sup.tick(0.0)
    assert st.counters["rejected_invalid"] == 3
    assert "future" in st.last_rejection


def test_unknown_source_rejected_counted_and_ignored():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 2.0)
    ready(sup, 2.05)
    sup.on_command("controller", 1.0, 0.0, 2.05, 2.05)
    assert not sup.on_command("intruder", -0.5, 1.0, 2.05, 2.05)
    cmd, st = sup.tick(2.05)
    assert st.counters["rejected_unknown_source"] == 1
    assert "intruder" in st.last_rejection
    assert cmd.velocity == pytest.approx(1.0)  # the intruder changed nothing
    assert st.active_source == "controller"


def test_out_of_order_and_stale_arrivals_dropped():
    sup = Supervisor()
    assert sup.on_command("controller", 0.5, 0.0, 1.0, 1.0)
    assert not sup.on_command("controller", 0.7, 0.0, 0.9, 1.0)
    assert not sup.on_command("teleop", 0.7, 0.0, 0.2, 1.1)
    _, st = sup.tick(1.1)
    assert st.counters["rejected_out_of_order"] == 1
    assert st.counters["rejected_stale"] == 1


def test_estop_latches_until_release_and_fresh_command():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 2.0)
    sup.estop("big red button")
    ready(sup, 2.05)
    sup.on_command("controller", 1.0, 0.0, 2.05, 2.05)
    cmd, st = sup.tick(2.05)
    assert cmd.is_stop and st.state == Status.ESTOP and "big red button" in st.reason
    sup.release_estop()
    cmd, st = sup.tick(2.1)  # the command from before the release is forgotten
    assert cmd.is_stop and st.state == Status.STOPPED
    ready(sup, 2.15)
    sup.on_command("controller", 1.0, 0.0, 2.15, 2.15)
    cmd, st = sup.tick(2.15)
    assert st.state == Status.ACTIVE and cmd.velocity > 0


def test_pause_and_resume():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 1.0)
    sup.pause()
    ready(sup, 1.05)
    sup.on_command("controller", 1.0, 0.0, 1.05, 1.05)
    cmd, st = sup.tick(1.05)
    assert cmd.is_stop and st.state == Status.PAUSED
    sup.resume()
    cmd, st = sup.tick(1.1)
    assert cmd.is_stop
    cmd, st = drive(sup, 1.0, 0.0, 1.15, 1.3)
    assert st.state == Status.ACTIVE and cmd.velocity > 0


def test_named_fault_stops_until_cleared():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 1.0)
    sup.fault("robot", "lease revoked")
    cmd, st = drive(sup, 1.0, 0.0, 1.05, 1.1)
    assert cmd.is_stop and "lease revoked" in st.reason
    sup.clear_fault("robot")
    cmd, st = drive(sup, 1.0, 0.0, 1.15, 1.3)
    assert st.state == Status.ACTIVE and cmd.velocity > 0


def test_teleop_has_priority_then_holds_then_releases():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 2.0)
    t = 2.05
    ready(sup, t)
    sup.on_command("controller", 1.0, 0.0, t, t)
    sup.on_command("teleop", 0.0, 0.5, t, t)
    cmd, st = sup.tick(t)
    assert st.state == Status.TELEOP and st.active_source == "teleop"
    assert cmd.yaw_rate > 0 and cmd.velocity < 1.0
    # teleop silent but within hold: the robot holds still even though the controller keeps sending
    t = 2.05 + CFG.command_timeout_s + 0.1
    ready(sup, t)
    sup.on_command("controller", 1.0, 0.0, t, t)
    cmd, st = sup.tick(t)
    assert cmd.is_stop and st.state == Status.TELEOP and "holding" in st.reason
    assert st.counters["overridden_by_teleop"] == 1
    # past the hold time the controller drives again
    t = 2.05 + CFG.teleop_hold_s + 0.1
    ready(sup, t)
    sup.on_command("controller", 1.0, 0.0, t, t)
    cmd, st = sup.tick(t)
    assert st.state == Status.ACTIVE and st.active_source == "controller"


def test_teleop_not_gated_by_sensors_nor_slowed():
    sup = Supervisor()
    for i in range(40):
        t = i * 0.05
        sup.on_command("teleop", 1.0, 0.0, t, t)
        cmd, st = sup.tick(t)
    assert st.state == Status.TELEOP and cmd.velocity == pytest.approx(1.0)


def test_uncertainty_slows_then_stops():
    sup = Supervisor()
    cmd_ok, _ = drive(sup, 1.0, 0.0, 0.0, 3.0)
    sup2 = Supervisor()
    cmd_slow, st = drive(sup2, 1.0, 0.0, 0.0, 3.0, velocity_std=0.25)
    assert st.state == Status.ACTIVE and "uncertainty" in st.reason
    assert 0 < cmd_slow.velocity < cmd_ok.velocity
    assert st.speed_factor == pytest.approx(cmd_slow.velocity)
    cmd, st = drive(sup2, 1.0, 0.0, 3.05, 3.1, velocity_std=0.5)
    assert cmd.is_stop and "uncertainty" in st.reason


def test_low_confidence_slows_then_stops():
    sup = Supervisor()
    drive(sup, 1.0, 0.5, 0.0, 3.0)
    t = 3.05
    sup.on_frame(t)
    sup.on_pose(0.3, t)
    sup.on_command("controller", 1.0, 0.5, t, t)
    cmd, st = sup.tick(t)
    assert st.state == Status.ACTIVE and "confidence" in st.reason
    assert st.speed_factor < 1.0
    for i in range(1, 40):
        t = 3.05 + 0.05 * i
        sup.on_frame(t)
        sup.on_pose(0.3, t)
        sup.on_command("controller", 1.0, 0.5, t, t)
        cmd, st = sup.tick(t)
    # both velocity and yaw rate are scaled alike: the path's curvature is kept
    assert cmd.yaw_rate / cmd.velocity == pytest.approx(0.5, rel=1e-6)
    sup.on_pose(0.05, t + 0.05)
    sup.on_frame(t + 0.05)
    sup.on_command("controller", 1.0, 0.5, t + 0.05, t + 0.05)
    cmd, st = sup.tick(t + 0.05)
    assert cmd.is_stop and "confidence" in st.reason


def test_older_pose_does_not_overwrite_confidence():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 1.0)
    t = 1.05
    sup.on_frame(t)
    sup.on_pose(0.9, t)
    sup.on_pose(0.05, t - 0.5)  # a late, older estimate
    sup.on_command("controller", 1.0, 0.0, t, t)
    cmd, st = sup.tick(t)
    assert st.state == Status.ACTIVE and cmd.velocity > 0


def test_invalid_pose_and_frame_rejected():
    sup = Supervisor()
    assert not sup.on_pose(1.5, 0.0)
    assert not sup.on_pose(math.nan, 0.0)
    assert not sup.on_frame(math.inf)
    _, st = sup.tick(0.0)
    assert st.counters["poses_rejected"] == 2 and st.counters["frames_rejected"] == 1


def test_clock_backwards_or_nan_stops():
    sup = Supervisor()
    drive(sup, 1.0, 0.0, 0.0, 1.0)
    cmd, st = sup.tick(0.5)
    assert cmd.is_stop and "backwards" in st.reason
    cmd, st = sup.tick(math.nan)
    assert cmd.is_stop and "clock" in st.reason


def test_state_to_dict_is_json_ready():
    import json

    sup = Supervisor()
    _, st = sup.tick(0.0)
    d = json.loads(json.dumps(st.to_dict()))
    assert d["state"] == "stopped" and "counters" in d


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_velocity": -1.0},
        {"min_velocity": 0.5},
        {"max_accel": 0.0},
        {"command_timeout_s": math.nan},
        {"uncertainty_slow_std": 0.5, "uncertainty_stop_std": 0.4},
        {"confidence_slow": 0.1, "confidence_stop": 0.2},
        {"controller_sources": ("a",), "teleop_sources": ("a",)},
        {"controller_sources": "controller"},
        {"min_slow_factor": 0.0},
    ],
)
def test_config_validation_names_field(kwargs):
    with pytest.raises(SupervisorConfigError) as err:
        SupervisorConfig(**kwargs)
    assert any(k in str(err.value) for k in kwargs)


def test_config_from_dict_rejects_unknown_keys():
    cfg = SupervisorConfig.from_dict({"max_velocity": 0.8, "teleop_sources": ["op1", "op2"]})
    assert cfg.max_velocity == 0.8 and cfg.teleop_sources == ("op1", "op2")
    with pytest.raises(SupervisorConfigError, match="max_speed"):
        SupervisorConfig.from_dict({"max_speed": 1.0})


def test_expires_at_is_the_followed_commands_stamp_plus_the_staleness_limit():
    sup = Supervisor()
    assert sup.expires_at is None
    drive(sup, 1.0, 0.0, 0.0, 1.0)
    assert sup.expires_at == pytest.approx(1.0 + CFG.command_timeout_s)
    ready(sup, 1.05)
    sup.on_command("controller", 1.0, 0.0, 0.9, 1.05)  # older than the last one: rejected, nothing changes
    out, _ = sup.tick(1.05)
    assert not out.is_stop and sup.expires_at == pytest.approx(1.0 + CFG.command_timeout_s)
    ready(sup, 1.0 + CFG.command_timeout_s + 0.01)
    out, st = sup.tick(1.0 + CFG.command_timeout_s + 0.01)  # stale: a stop, and nothing to expire
    assert out.is_stop and "stale" in st.reason and sup.expires_at is None
    drive(sup, 0.5, 0.0, 1.4, 1.5)
    sup.estop("test")
    out, _ = sup.tick(1.55)
    assert out.is_stop and sup.expires_at is None
