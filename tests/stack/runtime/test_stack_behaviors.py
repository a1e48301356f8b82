"""The controller's behaviours (`stack.runtime.behaviors`, `stack.runtime.arbiter`) with fakes and a fake clock: a goal
behind the robot starts with a turn in place; a robot that makes no progress backs up, rotates and
retries, then gives up stopped (`stuck`); one that frees itself does not give up; pauses and elevator
waits are no lack of progress, but in `take-elevator` commands that move nothing (pressing into a wall)
recover and give up, and so does a maneuver past its time budget; `status` shows the state."""

from __future__ import annotations

import itertools
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from core.config import ConfigError
from core.modes import Mode
from stack.runtime import messages as m
from stack.runtime.arbiter import Arbiter
from stack.runtime.behaviors import BehaviorConfig, ProgressMonitor, Recovery, RecoveryConfig, TurnConfig
from stack.runtime.keys import Keys
from stack.runtime.nodes.controller import ControllerCore, ControllerNodeConfig
from stack.runtime.nodes.planner import PlannerCore, PlannerNode, format_status

HZ = 15.0
IMG = np.zeros((8, 8, 3), np.uint8)


class World:
    """A robot pose that follows the commands (unicycle), except while `frozen(t)`: then it stays put."""

    def __init__(self, yaw: float = 0.0, goal: tuple[float, float] = (20.0, 0.0)) -> None:
        self.x = self.y = 0.0
        self.yaw, self.goal = yaw, goal

    def remaining(self) -> float:
        return math.hypot(self.goal[0] - self.x, self.goal[1] - self.y)

    def move(self, v: float, w: float, dt: float) -> None:
        self.yaw += w * dt
        self.x += v * dt * math.cos(self.yaw)
        self.y += v * dt * math.sin(self.yaw)


def drive(core, world, seconds, route_yaw=0.0, frozen=lambda t: False, t0=0.0, mode=Mode.GO_FORWARD,
          goal_id=1, supervisor=None):
    """Frames at 15 Hz on a fake clock (pose, intention, frame, [supervisor state: it sent the command
    when `supervisor` is "active"]); [(t, v, w, state)]. `mode` may be a function of t."""
    out = []
    for i in range(round(seconds * HZ)):
        t = t0 + i / HZ
        core.on_pose(m.PoseEstimate(t, i, world.x, world.y, world.yaw, 1.0), now_wall=t)
        now_mode = mode(t) if callable(mode) else mode
        core.on_intention(m.Intention(t, i, now_mode, dist_remaining_m=world.remaining(), route_yaw=route_yaw,
                                      goal_id=goal_id), now_wall=t)
        cmd = core.on_frame(m.Frame(t, i, IMG), now_wall=t)
        if supervisor is not None:
            sent = (cmd.velocity, cmd.yaw_rate) if supervisor == "active" else (0.0, 0.0)
            core.on_supervisor(m.SupervisorState(t, i, supervisor, "", "controller", *sent), now_wall=t)
        out.append((t, cmd.velocity, cmd.yaw_rate, core.behaviors.state))
        if not frozen(t):
            world.move(cmd.velocity, cmd.yaw_rate, 1.0 / HZ)
    return out


def phases(cmds) -> list[str]:
    """The run-length compressed kinds of commands: policy (forward), back (up), rotate, stop."""
    def kind(v, w):
        if v > 0:
            return "policy"
        if v < 0:
            return "back"
        return "rotate" if w else "stop"
    return [k for k, _ in itertools.groupby(kind(v, w) for _, v, w, _ in cmds)]


def _core(fakes, behaviors=None):
    policy = fakes.FakePolicy(velocity=0.5, yaw_rate=0.0)
    return policy, ControllerCore(policy, ControllerNodeConfig(frame_hz=HZ, behaviors=behaviors or BehaviorConfig()))


def test_a_goal_behind_turns_in_place_first_then_the_controller_drives(fakes):
    policy, core = _core(fakes)
    world = World(yaw=0.0, goal=(-20.0, 0.0))  # facing +x, the route leaves along -x
    cmds = drive(core, world, 10.0, route_yaw=math.pi)
    turning = list(itertools.takewhile(lambda c: c[3] == "turning", cmds))
    assert len(turning) > 60, "turned about 165 deg at 0.6 rad/s first"
    assert all(v == 0.0 and w == pytest.approx(0.6) for _, v, w, _ in turning), "in place, to the left (the shorter way)"
    assert phases(cmds) == ["rotate", "policy"]
    assert cmds[-1][3] == "driving" and policy.steps, "then the controller drives"
    assert len(policy.steps) == len(cmds) - len(turning), "the policy did not step during the turn"
    assert policy.resets >= 2, "a fresh memory for the controller after the turn"
    assert abs(math.degrees(math.pi - world.yaw)) < 20
    events = core.behaviors.snapshot().events
    assert [e.kind for e in events] == ["turn"] and "behind" in events[0].reason


def test_a_replan_behind_the_robot_turns_too_and_a_disabled_turn_does_not(fakes):
    _, core = _core(fakes)
    world = World()
    assert phases(drive(core, world, 2.0, route_yaw=0.0)) == ["policy"]
    cmds = []
    for i in range(30):  # the tracker replanned: the new route leaves backwards
        t = 2.0 + i / HZ
        core.on_pose(m.PoseEstimate(t, i, world.x, world.y, world.yaw, 1.0), now_wall=t)
        core.on_intention(m.Intention(t, i, Mode.GO_FORWARD, dist_remaining_m=30.0, replanned=i == 0, replans=1,
                                      route_yaw=-math.pi + 0.3, goal_id=1), now_wall=t)
        cmds.append(core.on_frame(m.Frame(t, i, IMG), now_wall=t))
    assert cmds[0].velocity == 0.0 and cmds[0].yaw_rate < 0, "turns right, the shorter way to -180+17 deg"
    _, off = _core(fakes, BehaviorConfig.off())
    assert phases(drive(off, World(), 3.0, route_yaw=math.pi)) == ["policy"]


def test_no_progress_backs_up_rotates_retries_then_gives_up_stopped(fakes):
    policy, core = _core(fakes, BehaviorConfig(recovery=RecoveryConfig(max_attempts=2)))
    cmds = drive(core, World(), 40.0, frozen=lambda t: True)  # nose on the wall: the pose never moves
    assert phases(cmds) == ["policy", "back", "rotate", "policy", "back", "rotate", "policy", "stop"]
    rotations = [w for _, v, w, _ in cmds if v == 0.0 and w]
    assert rotations[0] > 0 > rotations[-1], "the second rotation tries the other side"
    assert cmds[-1][1:] == (0.0, 0.0, "stuck"), "gave up with the robot stopped"
    stuck_at = next(t for t, *_, s in cmds if s == "stuck")
    assert 25.0 < stuck_at < 35.0  # 3 windows of 6 s + 2 recoveries of about 6 s
    steps = len(policy.steps)
    drive(core, World(), 5.0, frozen=lambda t: True, t0=40.0)
    assert len(policy.steps) == steps, "stuck: the policy no longer drives"
    snap = core.behaviors.snapshot()
    assert [e.kind for e in snap.events] == ["recovery", "recovery", "stuck"]
    assert "attempt 1/2" in snap.events[0].reason and "no progress" in snap.reason and snap.attempts == 2
    msg = m.decode(m.BehaviorState, m.encode(core.behavior_state(1000.0, 45.0)).payload)
    assert msg.state == "stuck" and "no progress" in msg.reason and len(msg.events) == 3
    assert msg.events[0][0] == pytest.approx(1000.0 - (45.0 - snap.events[0].t))  # wall-clock stamps
    again = drive(core, World(), 1.0, t0=46.0, goal_id=2)  # a new goal starts again
    assert again[-1][1] == 0.5 and core.behaviors.state == "driving"


def test_a_robot_that_frees_itself_does_not_give_up(fakes):
    _, core = _core(fakes, BehaviorConfig(recovery=RecoveryConfig(max_attempts=1)))
    world = World()
    cmds = drive(core, world, 45.0, frozen=lambda t: t < 8.0 or 20.0 <= t < 30.0)
    events = core.behaviors.snapshot().events
    assert [e.kind for e in events] == ["recovery", "recovery"], events
    assert all("attempt 1/1" in e.reason for e in events), "free in between: the count restarted"
    assert "stuck" not in {s for *_, s in cmds} and cmds[-1][1] == 0.5
    assert core.behaviors.state == "driving"


def test_a_pause_or_an_elevator_wait_is_no_lack_of_progress(fakes):
    _, core = _core(fakes)
    drive(core, World(), 30.0, frozen=lambda t: True, supervisor="paused")
    assert core.behaviors.snapshot().events == ()
    policy, core = _core(fakes)
    policy.velocity = 0.0  # waiting at the door, riding in the cabin: the policy stands (it may turn)
    policy.yaw_rate = 0.3
    cmds = drive(core, World(), 150.0, frozen=lambda t: True, mode=Mode.TAKE_ELEVATOR, supervisor="active")
    assert core.behaviors.snapshot().events == () and {s for *_, s in cmds} == {"driving"}
    assert "take-elevator for 150 s of 180" in core.behaviors.snapshot().reason
    policy.velocity, policy.yaw_rate = 0.015, 0.0  # creeping below elevator_min_speed counts as standing
    drive(core, World(), 20.0, frozen=lambda t: True, mode=Mode.TAKE_ELEVATOR, supervisor="active", t0=150.0)
    assert core.behaviors.snapshot().events == ()
    policy, core = _core(fakes)  # walking into the cabin and on: commanded and moving, no stall
    cmds = drive(core, World(), 60.0, mode=Mode.TAKE_ELEVATOR, supervisor="active")
    assert core.behaviors.snapshot().events == () and phases(cmds) == ["policy"]
    _, core = _core(fakes, BehaviorConfig.off())
    assert phases(drive(core, World(), 30.0, frozen=lambda t: True)) == ["policy"]
    _, core = _core(fakes, BehaviorConfig.off())
    cmds = drive(core, World(), 200.0, frozen=lambda t: True, mode=Mode.TAKE_ELEVATOR, supervisor="active")
    assert phases(cmds) == ["policy"] and core.behaviors.snapshot().events == ()


def test_pressing_into_a_wall_during_take_elevator_backs_up_retries_then_gives_up(fakes):
    policy, core = _core(fakes, BehaviorConfig(recovery=RecoveryConfig(max_attempts=2)))
    # the robot drives 1 s, then its nose is on the wall beside the door: the pose stops, the command does not
    cmds = drive(core, World(), 40.0, frozen=lambda t: t >= 1.0, mode=Mode.TAKE_ELEVATOR, route_yaw=0.3,
                 supervisor="active")
    assert phases(cmds) == ["policy", "back", "rotate", "policy", "back", "rotate", "policy", "stop"]
    first = next(t for t, v, *_ in cmds if v < 0)
    assert 1.9 < first < 2.2, "0.5 m short at 0.5 m/s after the robot stopped at 1 s: 1 s"
    rotations = [w for _, v, w, _ in cmds if v == 0.0 and w]
    assert all(w > 0 for w in rotations), "both rotations toward the route's bearing, never away from the door"
    assert cmds[-1][1:] == (0.0, 0.0, "stuck"), "gave up with the robot stopped"
    snap = core.behaviors.snapshot()
    assert [e.kind for e in snap.events] == ["recovery", "recovery", "stuck"]
    assert "take-elevator" in snap.events[0].reason and "pressing into something" in snap.events[0].reason
    assert snap.state == "stuck" and "take-elevator" in snap.reason and "after 2 recoveries" in snap.reason
    steps = len(policy.steps)
    drive(core, World(), 5.0, frozen=lambda t: True, t0=40.0, mode=Mode.TAKE_ELEVATOR, supervisor="active")
    assert len(policy.steps) == steps, "stuck: the policy no longer drives"


def test_a_take_elevator_past_its_time_budget_gives_up(fakes):
    policy, core = _core(fakes, BehaviorConfig(recovery=RecoveryConfig(elevator_timeout_s=60.0)))
    policy.velocity = 0.0  # waits for a car that never comes
    mode = lambda t: Mode.GO_FORWARD if t < 5.0 else Mode.TAKE_ELEVATOR  # noqa: E731
    cmds = drive(core, World(), 80.0, frozen=lambda t: True, mode=mode, supervisor="active")
    stuck_at = next(t for t, *_, s in cmds if s == "stuck")
    assert stuck_at == pytest.approx(65.0, abs=0.2), "60 s of take-elevator, counted from its start"
    snap = core.behaviors.snapshot()
    assert [e.kind for e in snap.events] == ["stuck"] and "take-elevator unfinished after 60 s" in snap.reason
    assert cmds[-1][1:] == (0.0, 0.0, "stuck")
    policy, core = _core(fakes, BehaviorConfig(recovery=RecoveryConfig(elevator_timeout_s=60.0)))
    policy.velocity = 0.0
    drive(core, World(), 40.0, frozen=lambda t: True, mode=Mode.TAKE_ELEVATOR, supervisor="active")
    drive(core, World(), 60.0, frozen=lambda t: True, mode=Mode.TAKE_ELEVATOR, supervisor="paused", t0=40.0)
    assert core.behaviors.state == "driving", "a pause does not count against the budget"


def test_progress_monitor_counts_driving_time_without_progress():
    mon = ProgressMonitor(RecoveryConfig(window_s=2.0, min_pose_progress_m=0.5, min_route_progress_m=0.5))
    assert not mon.update(0.1, 0.0, 0.0, 10.0)
    assert not any(mon.update(0.5, 0.1 * (i % 2), 0.0, 10.0) for i in range(3))  # jitter is no progress
    assert mon.update(0.5, 0.0, 0.0, 10.0) and mon.idle_s == pytest.approx(2.0)
    mon.reset()
    mon.update(0.1, 0.0, 0.0, 10.0)
    for i in range(10):  # moving along the route: progress every 0.5 s
        assert not mon.update(0.5, 0.3 * (i + 1), 0.0, 10.0 - 0.3 * (i + 1))
    mon.rebase(50.0)  # a replan: route progress from the new length on
    assert not mon.update(0.5, 3.0, 0.0, 50.0) and mon.idle_s == pytest.approx(0.5)


def test_progress_monitor_stalls_on_commanded_travel_without_motion():
    cfg = RecoveryConfig(min_pose_progress_m=0.5, elevator_stall_m=0.5, elevator_min_speed=0.02)
    mon = ProgressMonitor(cfg)
    assert not mon.stall(0.1, 0.0, 0.0, 0.0, 0.5)  # the first call sets where motion is measured from
    assert not any(mon.stall(0.1, 0.0, 0.0, 0.0, 0.0) for _ in range(3000)), "standing 300 s: no stall"
    assert not any(mon.stall(0.1, 0.0, 0.0, 0.0, 0.01) for _ in range(3000)), "below elevator_min_speed: standing"
    assert not any(mon.stall(0.1, 0.0, 0.0, 0.0, 0.4 * (-1) ** i) for i in range(3000)), "shuffling in place"
    assert not any(mon.stall(0.1, 0.0, 0.0, 0.0, 0.5) for _ in range(9))
    assert any(mon.stall(0.1, 0.0, 0.0, 0.0, 0.5) for _ in range(2)), "0.5 m commanded forward, not moved: a stall"
    assert mon.moved_m == 0.0 and mon.commanded_m == mon.short_m == pytest.approx(0.5, abs=0.06)
    mon.reset()
    mon.stall(0.1, 0.0, 0.0, 0.0, 0.5)
    assert not any(mon.stall(0.1, 0.04 * i, 0.0, 0.0, 0.5) for i in range(1, 11)), "0.40 m of 0.5 m: lag"
    assert any(mon.stall(0.1, 0.4, 0.0, 0.0, 0.5) for _ in range(10)), "then blocked: 0.5 m short of the commands"
    assert mon.short_m == pytest.approx(0.5, abs=0.06) and mon.moved_m == pytest.approx(0.4)
    mon.reset()
    mon.stall(0.1, 0.0, 0.0, math.pi, -0.3)
    assert any(mon.stall(0.1, 0.0, 0.0, math.pi, -0.3) for _ in range(20)), "backing into something stalls too"
    mon.reset()
    x = 0.0
    for _ in range(200):  # moving as commanded: never a stall
        x += 0.05
        assert not mon.stall(0.1, x, 0.0, 0.0, 0.5)
    mon.reset()  # into the cabin 0.4 m, turn round in place, 0.4 m back out: as commanded, though the
    mon.stall(0.1, 0.0, 0.0, 0.0, 0.4)  # commands add up to 0.8 m forward
    walk = [(0.04 * i, 0.0, 0.4) for i in range(1, 11)] + [(0.4, math.pi, 0.0)] * 20
    walk += [(0.4 - 0.04 * i, math.pi, 0.4) for i in range(1, 11)]
    assert not any(mon.stall(0.1, x, 0.0, yaw, v) for x, yaw, v in walk) and mon.short_m < 0.05
    off = ProgressMonitor(RecoveryConfig(elevator_stall_m=0.0))
    assert not any(off.stall(0.1, 0.0, 0.0, 0.0, 0.5) for _ in range(1000))
    mon.reset()
    assert not any(mon.stall(0.1, 0.0, 0.0, 0.0, 0.5, "pose") for _ in range(9))
    assert not mon.stall(0.1, 0.0, 0.0, 0.0, 0.5, "odom") and mon.commanded_m == 0.0, "another frame: afresh"


def test_the_stall_watch_reads_the_odometry_not_the_estimate_that_wanders_with_fixes(fakes):
    def run(odometry: bool):
        policy, core = _core(fakes)
        policy.velocity = 0.2  # pressing into the wall beside the door; the body does not move
        for i in range(round(20.0 * HZ)):
            t = i / HZ
            jump = 0.6 * ((int(t) // 2) % 2)  # the estimate jumps 0.6 m with a fix every 2 s
            core.on_pose(m.PoseEstimate(t, i, jump, 0.0, 0.0, 1.0), now_wall=t)
            if odometry:
                core.on_odom(m.Odometry(t, i, 5.0, 5.0, 0.0), now_wall=t)
            core.on_intention(m.Intention(t, i, Mode.TAKE_ELEVATOR, dist_remaining_m=10.0, goal_id=1), now_wall=t)
            cmd = core.on_frame(m.Frame(t, i, IMG), now_wall=t)
            core.on_supervisor(m.SupervisorState(t, i, "active", "", "controller", cmd.velocity), now_wall=t)
        return [e.kind for e in core.behaviors.snapshot().events]

    assert run(odometry=True)[:1] == ["recovery"]
    assert run(odometry=False) == [], "each jump of the estimate looked like motion"


def test_recovery_toward_the_route_only_turns_toward_its_bearing():
    rec = Recovery(RecoveryConfig(backup_m=0.5, rotate_deg=60.0))
    for err, turns in ((0.2, 0.2), (-0.3, -0.3), (2.0, math.radians(60.0)), (None, 0.0), (0.0, 0.0)):
        assert rec.start(0.0, 0.0, 0.0, 10.0, toward_route=True) or rec.attempts >= 3
        rec.attempts = 0
        x, yaw, turned = 0.0, 0.0, 0.0
        while (out := rec.step(0.1, x, 0.0, yaw, err)) is not None:
            x += out[0] * 0.1
            yaw += out[1] * 0.1
            turned += out[1] * 0.1
        assert x == pytest.approx(-0.5, abs=0.05)
        assert turned == pytest.approx(turns, abs=0.07), (err, turned)


def test_the_arbiter_alone_with_a_fake_clock():
    arb = Arbiter(BehaviorConfig(turn=TurnConfig(trigger_deg=90.0, tolerance_deg=10.0, yaw_rate=0.5)))
    arb.on_route(1, 0, math.pi / 2 + 0.2, 10.0)
    arb.on_pose(0.0, 0.0, 0.0, now=0.0)
    assert arb.command(0.0, Mode.GO_FORWARD) == (0.0, 0.5)
    arb.on_pose(0.0, 0.0, math.pi / 2 + 0.1, now=3.0)
    assert arb.command(3.0, Mode.GO_FORWARD) is None and arb.take_fresh_memory() and not arb.take_fresh_memory()
    arb.on_pose(0.0, 0.0, 0.0, now=3.1, lost=True)
    assert arb.heading_error(3.1) is None


def test_configs_are_validated_naming_the_field_and_the_value():
    with pytest.raises(ConfigError, match=r"RecoveryConfig\.window_s .* got 0"):
        RecoveryConfig(window_s=0)
    with pytest.raises(ConfigError, match=r"RecoveryConfig\.max_attempts .* got 1\.5"):
        RecoveryConfig(max_attempts=1.5)
    with pytest.raises(ConfigError, match=r"RecoveryConfig\.elevator_stall_m must be 0 \(off\) or >= 0\.2, got 0\.1"):
        RecoveryConfig(elevator_stall_m=0.1)
    with pytest.raises(ConfigError, match=r"RecoveryConfig\.elevator_timeout_s .* got -1"):
        RecoveryConfig(elevator_timeout_s=-1)
    with pytest.raises(ConfigError, match=r"RecoveryConfig\.elevator_min_speed .* got inf"):
        RecoveryConfig(elevator_min_speed=math.inf)
    assert RecoveryConfig(elevator_stall_m=0.0, elevator_timeout_s=0.0).elevator_stall_m == 0.0  # 0: off
    with pytest.raises(ConfigError, match=r"TurnConfig\.tolerance_deg .* got 120"):
        TurnConfig(tolerance_deg=120)
    with pytest.raises(ConfigError, match=r"TurnConfig\.enabled .* got 'yes'"):
        TurnConfig(enabled="yes")
    with pytest.raises(ConfigError, match=r"BehaviorConfig\.pose_timeout_s .* got nan"):
        BehaviorConfig(pose_timeout_s=math.nan)
    with pytest.raises(ConfigError, match=r"unknown BehaviorConfig\.recovery keys"):
        BehaviorConfig.from_dict({"recovery": {"window": 3}})
    cfg = BehaviorConfig(recovery=RecoveryConfig(window_s=4.0), turn=TurnConfig(enabled=False))
    assert BehaviorConfig.from_dict(cfg.to_dict()) == cfg
    assert not BehaviorConfig().with_enabled(recovery=False).recovery.enabled
    assert BehaviorConfig().with_enabled(recovery=False).turn.enabled


class _LineRoute:
    length_m, eta_s, maneuvers = 20.0, 20.0, []

    def heading_between(self, s0, s1):
        return math.pi if s1 - s0 >= 0.25 else None


class _Tracker:
    def __init__(self, route) -> None:
        self.route = route

    def update(self, p):
        return SimpleNamespace(mode=Mode.GO_FORWARD, last_node=1, next_node=2, edge=(1, 2, 0), dist_to_maneuver_m=None,
                               next_maneuver_mode=None, dist_remaining_m=20.0, eta_s=20.0, arrived=False,
                               replanned=False, replans=0, off_route_m=0.0, reason="", progress_m=0.0)


def test_the_planners_intentions_carry_the_route_bearing_and_the_goal(fakes):
    planner = SimpleNamespace(plan=lambda origin, destination, heading=None: _LineRoute())
    core = PlannerCore(planner, _Tracker, fakes.make_pose)
    core.set_goal("Bicycle Rack")
    it = core.on_pose(m.PoseEstimate(1.0, 0, 0.0, 0.0, 0.0, 1.0))
    assert it.route_yaw == pytest.approx(math.pi) and it.goal_id == 1
    core.set_goal("Bicycle Rack")
    assert core.on_pose(m.PoseEstimate(2.0, 1, 0.0, 0.0, 0.0, 1.0)).goal_id == 2
    with pytest.raises(ValueError, match="heading_lookahead_m"):
        PlannerCore(planner, _Tracker, fakes.make_pose, heading_lookahead_m=0.0)


def test_status_shows_the_behaviour_state_and_every_recovery(fakes):
    _, core = _core(fakes, BehaviorConfig(recovery=RecoveryConfig(max_attempts=1)))
    drive(core, World(), 30.0, frozen=lambda t: True)
    bus = SimpleNamespace(keys=Keys("testbot"))
    bus.child = lambda name: bus
    node = PlannerNode(bus, PlannerCore(fakes.FakePlanner(), fakes.FakeTracker, fakes.make_pose))
    node._on_behavior(core.behavior_state(1000.0, 30.0))
    reply = node._on_status({})
    assert reply["behavior"]["state"] == "stuck" and [e["kind"] for e in reply["behavior"]["events"]] == [
        "recovery", "stuck"]
    text = format_status(reply)
    assert "behaviour stuck: no progress" in text and "recovery" in text.splitlines()[-1], text


class _WallRobot:
    """A lockstep backend: a unicycle that executes the velocity the supervisor sent, blocked (it stays
    put, like the simulator's Spot against a wall) where it would pass x = `wall_x`."""

    def __init__(self, wall_x: float) -> None:
        self.x = self.y = self.yaw = self.v = self.w = 0.0
        self.wall_x = wall_x
        self.frames = [np.zeros((8, 8, 3), np.uint8) for _ in range(2)]

    def send_velocity(self, v, w, duration_s, expires_at=None):
        self.v, self.w = v, w

    def stop(self):
        self.v = self.w = 0.0

    def latest_frame(self):  # the camera core tells a new frame by its array (id): alternate two
        self.frames.reverse()
        return self.frames[0]

    def odometry(self):
        return (self.x, self.y, self.yaw)

    def step(self, dt):
        yaw = self.yaw + self.w * dt
        x, y = self.x + self.v * dt * math.cos(yaw), self.y + self.v * dt * math.sin(yaw)
        if x <= self.wall_x:
            self.x, self.y, self.yaw = x, y, yaw


class _ElevatorTracker:
    def __init__(self, route) -> None:
        self.route = route

    def update(self, p):
        return SimpleNamespace(mode=Mode.TAKE_ELEVATOR, last_node=1, next_node=2, edge=(1, 2), dist_to_maneuver_m=0.0,
                               next_maneuver_mode=Mode.GO_FORWARD, dist_remaining_m=10.0, eta_s=10.0, arrived=False,
                               replanned=False, replans=0, off_route_m=0.0, reason="")


def _lockstep(fakes, velocity: float, recovery: RecoveryConfig):
    from stack.runtime.lockstep import LockstepStack
    from supervisor.core import Supervisor

    robot, policy = _WallRobot(wall_x=1.0), fakes.FakePolicy(velocity=velocity, yaw_rate=0.0)
    stack = LockstepStack(robot, Supervisor(fakes.stack_supervisor_config()), fakes.FakeLocalizer(), None,
                          fakes.FakePlanner(), _ElevatorTracker, fakes.make_pose, policy, rate_hz=HZ,
                          behaviors=BehaviorConfig(recovery=recovery))
    return stack, robot


def test_the_lockstep_stack_recovers_from_a_wall_in_take_elevator_then_gives_up_truthfully(fakes):
    """Through the real supervisor gate: the velocity it sent reaches the arbiter (SupervisorState)."""
    stack, robot = _lockstep(fakes, 0.5, RecoveryConfig(max_attempts=2))
    result = stack.run("Vision Lab", timeout_s=60.0)
    assert [b["kind"] for b in result.behaviors] == ["recovery", "recovery", "stuck"], result.behaviors
    assert result.behavior.startswith("stuck: take-elevator") and result.time_s < 30.0, result.to_dict()
    assert robot.x == pytest.approx(1.0, abs=0.05), "it ended at the wall"
    assert re.search(r"it moved 0\.4\d m and is 0\.5\d m short \(pressing into something\) after 2 recoveries",
                     result.behavior), result.behavior
    stack, robot = _lockstep(fakes, 0.0, RecoveryConfig(elevator_timeout_s=20.0))  # waits for a car
    result = stack.run("Vision Lab", timeout_s=40.0)
    assert [b["kind"] for b in result.behaviors] == ["stuck"] and 19.0 < result.time_s < 22.0, result.to_dict()
    assert "take-elevator unfinished after 20 s" in result.behavior
