"""The whole stack over a real zenoh bus (in-process, fake robot/policy/planner): goal, kill, restart.

Nothing here assumes how fast the machine is: waits poll (`fakes.wait_until`), and what a dead node
may still make the robot do is bounded by the end times the supervisor gave the robot, which come
from the stamps of its inputs, not from when it got round to sending.
"""

from __future__ import annotations

import time

import pytest

from stack.runtime import messages as m


def _go(h, fakes):
    reply = h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    assert reply["ok"] is True and reply["destination"] == "COM2-204"
    fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive ({h.sup_core.gate.state})")


def test_goal_drives_and_status_reports(harness, fakes):
    h = harness
    assert not h.robot.moving()
    _go(h, fakes)
    status = h.bus.query(h.bus.keys.status)
    assert status["ok"] and status["robot"] == "testbot"
    assert status["route"]["destination"] == "COM2-204"
    assert status["route"]["intention"]["mode"] in ("go-forward", "turn-left")
    fakes.wait_until(lambda: h.bus.query(h.bus.keys.status).get("supervisor", {}).get("state") == "active",
                     what=lambda: f"the supervisor's active state in the status ({h.gate.state})")
    assert h.policy.steps, "the controller ran the policy"
    v_sent = [v for _, v, _ in h.robot.log if v]
    assert v_sent and max(v_sent) <= 0.5 + 1e-9


def test_status_reports_the_controllers_behaviours(harness, fakes):
    from stack.runtime.nodes.planner import format_status

    h = harness
    _go(h, fakes)
    def driving() -> bool:  # the first status may come before the controller's first frame
        return h.bus.query(h.bus.keys.status).get("behavior", {}).get("state") == "driving"

    fakes.wait_until(driving, what=lambda: f"behaviour driving ({h.bus.query(h.bus.keys.status).get('behavior')})")
    status = h.bus.query(h.bus.keys.status)
    assert status["behavior"]["state"] == "driving" and status["behavior"]["events"] == [], status["behavior"]
    assert "behaviour driving" in format_status(status)


def _motion_bound_s(h, victim: str) -> float:
    """How long after `victim` died the robot may still move, by construction: a command carries its
    frame's stamp and the robot is given an end time no later than that stamp plus the command limit
    (controller or camera dead: no newer stamps); with localization dead the supervisor forwards a
    command only while the last pose is younger than its limit, and the command's stamp is then at most
    the tick time (plus the tolerance for clocks a little ahead)."""
    cfg = h.gate.config
    if victim == "localization":
        return cfg.pose_timeout_s + cfg.future_tolerance_s + cfg.command_timeout_s
    return cfg.command_timeout_s


@pytest.mark.parametrize("victim,why", [("controller", "command"), ("camera", ""), ("localization", "pose")])
def test_killing_a_node_stops_the_robot_by_its_end_time_and_restart_resumes(harness, fakes, victim, why):
    """How soon after a node dies the supervisor sends its stop is a question of speed
    (`test_killing_a_node_stops_the_robot_within_half_a_second`, slow); this holds on any machine."""
    h = harness
    _go(h, fakes)
    h.kill(victim)
    t_dead = time.monotonic()

    def stopped_for_it() -> bool:  # (a loaded machine may make other inputs late for a moment too)
        st = h.gate.state
        return not h.robot.moving() and st.state.value == "stopped" and "stale" in st.reason and why in st.reason

    fakes.wait_until(stopped_for_it, what=lambda: f"a stop for the {victim}'s stale input ({h.gate.state})")
    late = h.robot.moves_until() - t_dead
    assert late <= _motion_bound_s(h, victim) + 0.01, f"the robot was let move {late:.3f} s after the {victim} died"
    ticks = h.gate.state.counters["ticks"]
    fakes.wait_until(lambda: h.gate.state.counters["ticks"] >= ticks + 5, what="5 more supervisor ticks")
    assert not h.robot.moving() and h.gate.state.state.value == "stopped", h.gate.state
    h.start(victim)
    fakes.wait_until(h.robot.moving, what=lambda: f"the robot to resume after restarting the {victim}: {h.gate.state}")


@pytest.mark.slow
@pytest.mark.parametrize("victim", ["controller", "camera", "localization"])
def test_killing_a_node_stops_the_robot_within_half_a_second(harness, fakes, victim):
    """The speed claim (an idle machine): the supervisor's explicit stop follows a node's death within 0.5 s."""
    h = harness
    _go(h, fakes)
    time.sleep(0.3)
    t_kill = time.monotonic()
    h.kill(victim)
    fakes.wait_until(lambda: h.robot.last_stop_after(t_kill) is not None, what="a stop")
    stopped = h.robot.last_stop_after(t_kill) - t_kill
    assert stopped < 0.5, f"robot still moving {stopped:.3f} s after the {victim} died"


def test_cancel_stops_and_unknown_place_is_a_clear_error(harness, fakes):
    h = harness
    _go(h, fakes)
    reply = h.bus.query(h.bus.keys.goal, {"cancel": True})
    assert reply == {"ok": True, "cancelled": "COM2-204"}
    fakes.wait_until(lambda: not h.robot.moving(), what="the robot to stop after the cancel")
    bad = h.bus.query(h.bus.keys.goal, {"place": "nowhere"})
    assert bad["ok"] is False and "nowhere" in bad["error"]
    assert h.bus.query(h.bus.keys.status)["route"]["destination"] is None
    assert not h.robot.moving()
    assert h.bus.query(h.bus.keys.goal, {"bogus": 1})["ok"] is False


def test_only_configured_sources_are_obeyed(harness, fakes):
    h = harness
    h.kill("controller")
    rogue = h.bus.publisher("decision/testbot/cmd/rogue")
    spoof = h.bus.publisher(h.bus.keys.cmd("controller"))
    h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    for _ in range(20):
        rogue.put(m.Command(time.time(), 0, "rogue", 1.0, 0.5))
        spoof.put(m.Command(time.time(), 0, "rogue", 1.0, 0.5))
        time.sleep(0.02)
    drops = h.nodes["supervisor"].drops
    fakes.wait_until(lambda: drops.snapshot().get("source_mismatch", 0) >= 20,
                     what=lambda: f"the 20 spoofed commands to be dropped ({drops.snapshot()})")
    assert not any(v or w for _, v, w in h.robot.log)


def test_teleop_has_priority_over_the_controller(harness, fakes):
    h = harness
    _go(h, fakes)
    tele = h.bus.publisher(h.bus.keys.cmd("teleop"))

    def backing_up() -> bool:  # on teleop, fresh at 20 Hz, not on the controller's +0.5
        tele.put(m.Command(time.time(), 0, "teleop", -0.2, 0.0))
        return h.gate.state.state.value == "teleop" and h.robot.log[-1][1] < 0

    fakes.wait_until(backing_up, what=lambda: f"the robot to back up on teleop ({h.gate.state})", period_s=0.05)


def test_estop_over_the_control_queryable(harness, fakes):
    h = harness
    _go(h, fakes)
    reply = h.bus.query(h.bus.keys.supervisor_control, {"action": "estop"})
    assert reply["ok"] and reply["state"] == "estop"
    assert not h.robot.moving()  # stopped before the reply
    ticks = h.gate.state.counters["ticks"]
    fakes.wait_until(lambda: h.gate.state.counters["ticks"] >= ticks + 5, what="5 more supervisor ticks")
    assert not h.robot.moving() and h.gate.state.state.value == "estop"
    assert h.bus.query(h.bus.keys.supervisor_control, {"action": "dance"})["ok"] is False
    h.bus.query(h.bus.keys.supervisor_control, {"action": "release"})
    fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive after the release ({h.gate.state})")


def test_backend_failure_latches_a_stop(harness, fakes):
    h = harness
    _go(h, fakes)
    h.robot.fail_next = True
    fakes.wait_until(lambda: "fault" in h.gate.state.reason and not h.robot.moving(),
                     what=lambda: f"a robot fault and a stop ({h.gate.state})")
    ticks = h.gate.state.counters["ticks"]
    fakes.wait_until(lambda: h.gate.state.counters["ticks"] >= ticks + 5, what="5 more supervisor ticks")
    assert "fault" in h.gate.state.reason and not h.robot.moving(), h.gate.state  # latched


def test_the_camera_core_publishes_every_new_frame_even_when_its_id_is_reused():
    """New frames are told from repeats by identity; a frame freed and replaced by a fresh array can
    get the same id(), so the core holds the last one instead of remembering its id."""
    import numpy as np

    from stack.runtime.nodes.camera import CameraCore

    fresh = CameraCore(lambda: np.zeros((4, 4, 3), np.uint8))  # a new array every read, the last one freed
    assert [fresh.frame(float(i)) is not None for i in range(6)] == [True] * 6
    same = np.ones((4, 4, 3), np.uint8)
    repeat = CameraCore(lambda: same)
    assert [repeat.frame(float(i)) is not None for i in range(3)] == [True, False, False]


def test_a_tick_that_waited_for_a_control_request_is_no_clock_fault(harness, fakes):
    """The loop's tick reads its time before it takes the lock; a control request that ticked in
    between left it an earlier time than the core's last (was: `stopped: clock went backwards`)."""
    h = harness
    _go(h, fakes)
    node = h.nodes["supervisor"]
    stale = time.monotonic()
    h.bus.query(h.bus.keys.supervisor_control, {"action": "pause"})  # ticks the core later than `stale`
    node._tick(stale)
    assert h.gate.state.counters["clock_errors"] == 0 and h.gate.state.state.value != "stopped"
