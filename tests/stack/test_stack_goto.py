"""`goto` with a bad destination: a one-line error, and the robot keeps driving to its current goal."""

from __future__ import annotations

import argparse
import time

import pytest

from stack import commands
from stack import messages as m
from stack.errors import UserError
from stack.nodes.planner import PlannerCore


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
    assert fakes.wait_until(h.robot.moving, 5.0), h.sup_core.gate.state
    parser = argparse.ArgumentParser(prog="decision-nav")
    commands.register(parser.add_subparsers())
    args = parser.parse_args(["goto", "nowhere", "--connect", endpoint, "--name", "testbot", "--no-bus-auth"])
    with pytest.raises(UserError, match=r"goal refused: .*nowhere") as err:
        args.func(args)
    assert "\n" not in str(err.value)
    assert h.bus.query(h.bus.keys.status)["route"]["destination"] == "COM2-204"
    # a dropped goal would stop the robot once its last intention is older than the controller's 1 s timeout
    assert not fakes.wait_until(lambda: not h.robot.moving(), 2.5), "the robot stopped after a bad goto"
