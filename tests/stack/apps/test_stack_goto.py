"""`goto` with a bad destination: a one-line error, and the robot keeps driving to its current goal."""

from __future__ import annotations

import argparse
import time

import pytest

from core.errors import UserError
from stack.apps import commands
from stack.runtime import messages as m
from stack.runtime.nodes.planner import PlannerCore


def test_a_bad_destination_leaves_the_current_goal_and_route(fakes):
    planner = fakes.FakePlanner()
    core = PlannerCore(planner, lambda r: fakes.FakeTracker(r), fakes.make_pose)
    pose = m.PoseEstimate(time.time(), 0, 1.0, 0.0, 0.0, 1.0)
    core.on_pose(pose)
    core.set_goal("COM2-204")
    route, tracker = core.route, core.tracker
    with pytest.raises(ValueError, match="nowhere"):
        core.set_goal("nowhere")
    assert (core.destination, core.route, core.tracker) == ("COM2-204", route, tracker)
    out = core.on_pose(pose)
    assert isinstance(out, m.Intention) and not out.arrived and out.reason != "cancelled"
    assert [dest for _, dest in planner.calls] == ["COM2-204"]


def test_goto_a_mistyped_place_while_driving(harness, fakes, endpoint):
    h = harness
    assert h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})["ok"] is True
    fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive ({h.sup_core.gate.state})")
    parser = argparse.ArgumentParser(prog="decision-nav")
    commands.register(parser.add_subparsers())
    args = parser.parse_args(["goto", "nowhere", "--connect", endpoint, "--name", "testbot", "--timeout", "30", "--no-bus-auth"])
    with pytest.raises(UserError, match=r"goal refused: .*nowhere") as err:
        args.func(args)
    assert "\n" not in str(err.value)
    assert h.bus.query(h.bus.keys.status)["route"]["destination"] == "COM2-204"
    # a dropped goal ends the planner's intentions (a cancelled one says so once) and stops the robot for
    # good once the last is older than the controller's 1 s timeout: past that, the planner still sends
    # intentions for this goal and the robot drives on them
    later = time.monotonic() + 1.5
    fresh: list[m.Intention] = []
    h.bus.subscribe(h.bus.keys.intention, m.Intention,
                    lambda i: fresh.append(i) if time.monotonic() > later else None, max_age_s=None)
    fakes.wait_until(lambda: len(fresh) >= 3 and h.robot.moving(),
                     what=lambda: f"intentions for the goal 1.5 s on and a driving robot ({h.gate.state})")
    assert all(not i.arrived and i.reason != "cancelled" for i in fresh), fresh
    assert h.bus.query(h.bus.keys.status)["route"]["destination"] == "COM2-204"
