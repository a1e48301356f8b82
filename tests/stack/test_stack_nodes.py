"""The whole stack over a real zenoh bus (in-process, fake robot/policy/planner): goal, kill, restart."""

from __future__ import annotations

import time

import pytest

from stack import messages as m


def _go(h, fakes):
    reply = h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    assert reply["ok"] is True and reply["destination"] == "COM2-204"
    assert fakes.wait_until(h.robot.moving, 5.0), h.sup_core.gate.state


def test_goal_drives_and_status_reports(harness, fakes):
    h = harness
    assert not h.robot.moving()
    _go(h, fakes)
    status = h.bus.query(h.bus.keys.status)
    assert status["ok"] and status["robot"] == "testbot"
    assert status["route"]["destination"] == "COM2-204"
    assert status["route"]["intention"]["mode"] in ("go-forward", "turn-left")
    assert fakes.wait_until(lambda: "supervisor" in h.bus.query(h.bus.keys.status), 2.0)
    assert h.bus.query(h.bus.keys.status)["supervisor"]["state"] == "active"
    assert h.policy.steps, "the controller ran the policy"
    v_sent = [v for _, v, _ in h.robot.log if v]
    assert v_sent and max(v_sent) <= 0.5 + 1e-9


def test_status_reports_the_controllers_behaviours(harness, fakes):
    from stack.nodes.planner import format_status

    h = harness
    _go(h, fakes)
    def driving() -> bool:  # the first status may come before the controller's first frame
        return h.bus.query(h.bus.keys.status).get("behavior", {}).get("state") == "driving"

    assert fakes.wait_until(driving, 30.0), h.bus.query(h.bus.keys.status).get("behavior")
    status = h.bus.query(h.bus.keys.status)
    assert status["behavior"]["state"] == "driving" and status["behavior"]["events"] == [], status["behavior"]
    assert "behaviour driving" in format_status(status)


@pytest.mark.parametrize("victim,why", [("controller", "command"), ("camera", ""), ("localization", "pose")])
def test_killing_a_node_stops_the_robot_within_half_a_second_and_restart_resumes(harness, fakes, victim, why):
    h = harness
    _go(h, fakes)
    time.sleep(0.3)
    t_kill = time.monotonic()
    h.kill(victim)
    assert fakes.wait_until(lambda: h.robot.last_stop_after(t_kill) is not None, 1.0)
    stopped = h.robot.last_stop_after(t_kill) - t_kill
    assert stopped < 0.5, f"robot still moving {stopped:.3f} s after the {victim} died"
    time.sleep(0.2)
    assert not h.robot.moving()
    state = h.gate.state
    assert state.state.value == "stopped"
    assert "stale" in state.reason and why in state.reason, state.reason
    h.start(victim)
    assert fakes.wait_until(h.robot.moving, 3.0), f"no resume after restarting the {victim}: {h.gate.state}"


def test_cancel_stops_and_unknown_place_is_a_clear_error(harness, fakes):
    h = harness
    _go(h, fakes)
    reply = h.bus.query(h.bus.keys.goal, {"cancel": True})
    assert reply == {"ok": True, "cancelled": "COM2-204"}
    t0 = time.monotonic()
    assert fakes.wait_until(lambda: not h.robot.moving(), 1.5)
    assert time.monotonic() - t0 < 1.5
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
    fakes.wait_until(lambda: False, 0.3)
    h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    for _ in range(20):
        rogue.put(m.Command(time.time(), 0, "rogue", 1.0, 0.5))
        spoof.put(m.Command(time.time(), 0, "rogue", 1.0, 0.5))
        time.sleep(0.02)
    time.sleep(0.1)
    assert not any(v or w for _, v, w in h.robot.log)
    assert h.nodes["supervisor"].drops.snapshot().get("source_mismatch", 0) >= 10


def test_teleop_has_priority_over_the_controller(harness, fakes):
    h = harness
    _go(h, fakes)
    tele = h.bus.publisher(h.bus.keys.cmd("teleop"))
    for _ in range(10):
        tele.put(m.Command(time.time(), 0, "teleop", -0.2, 0.0))
        time.sleep(0.05)
    assert h.gate.state.state.value == "teleop"
    assert h.robot.log[-1][1] < 0  # backing up on teleop, not the controller's +0.5


def test_estop_over_the_control_queryable(harness, fakes):
    h = harness
    _go(h, fakes)
    reply = h.bus.query(h.bus.keys.supervisor_control, {"action": "estop"})
    assert reply["ok"] and reply["state"] == "estop"
    time.sleep(0.2)
    assert not h.robot.moving()
    assert h.bus.query(h.bus.keys.supervisor_control, {"action": "dance"})["ok"] is False
    h.bus.query(h.bus.keys.supervisor_control, {"action": "release"})
    assert fakes.wait_until(h.robot.moving, 2.0)


def test_backend_failure_latches_a_stop(harness, fakes):
    h = harness
    _go(h, fakes)
    h.robot.fail_next = True
    assert fakes.wait_until(lambda: "fault" in h.gate.state.reason, 1.0)
    assert not h.robot.moving()
