"""A stranger process against a stack on an authenticated bus (real zenoh sessions on loopback).

The stack (fake robot, policy, planner, localizer; the real gate) runs behind a hub that checks
logins: in one process, or split like `--split` (the robot side and the controller as clients of the
hub, logged in as `robot` and `controller`). `proc_stranger.py` has no credentials: it cannot connect
without a login or with a guessed password; as the public guest it is refused every command (signed
as guest, unsigned, forged; stamped ahead while the real controller drives, whose commands are still
accepted), goal, cancel, e-stop release and resume, its fake pose and its fake `supervisor/control`
never reach anyone, and its e-stop request is honoured. Every refusal is in
`decision-nav status`; the operator then releases the e-stop and the robot drives again, and
`decision-nav estop` does the same from the command line (`--guest` stops, only the operator releases).
Its `intention`, put while the stack has no goal, never reaches the controller: the robot stays still.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from core.errors import UserError
from stack.apps import commands
from stack.runtime import messages as m
from stack.runtime.bus import Bus, BusConfig, BusError, free_endpoint
from stack.runtime.busauth import BusAuth
from stack.runtime.credentials import create_credentials
from stack.runtime.nodes.controller import ControllerCore, ControllerNode

pytestmark = pytest.mark.timeout(300)
ROBOT = "testbot"
STRANGER = Path(__file__).with_name("proc_stranger.py")


def _client(endpoint: str, creds, user: str) -> BusConfig:
    return BusConfig(mode="client", connect=(endpoint,), auth=BusAuth(creds, user))


def _query(bus: Bus, key: str, request: dict) -> dict | None:
    try:
        return bus.query(key, request, timeout_s=2.0)
    except BusError:
        return None


def _cli(capsys, *argv: str) -> str:
    parser = argparse.ArgumentParser(prog="decision-nav")
    commands.register(parser.add_subparsers())
    args = parser.parse_args(list(argv))
    capsys.readouterr()
    args.func(args)
    return capsys.readouterr().out


class Stranger:
    """The stranger's process; `steps` fills with its JSON lines as they come."""

    def __init__(self, endpoint: str, *mode: str) -> None:
        root = Path(__file__).resolve().parents[3]
        env = {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        env.pop("DECISION_NAV_CREDENTIALS", None)  # a stranger has none
        self.proc = subprocess.Popen([sys.executable, str(STRANGER), endpoint, ROBOT, *mode], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, env=env)
        self.steps: dict[str, dict] = {}
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            step = json.loads(line)
            self.steps[step["step"]] = step

    def close(self) -> int:
        with contextlib.suppress(OSError):
            self.proc.stdin.close()
        try:
            return self.proc.wait(30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


@pytest.mark.parametrize("split", [False, True], ids=["one-process", "split"])
def test_a_stranger_is_refused_everything_but_stopping(tmp_path, fakes, capsys, split):
    creds = create_credentials(tmp_path / "bus-credentials")
    endpoint = free_endpoint()
    wait_until = fakes.wait_until
    with contextlib.ExitStack() as stack:
        hub = stack.enter_context(Bus.open(BusConfig(listen=(endpoint,), auth=BusAuth(creds, "robot", serve=True)),
                                           ROBOT, "hub"))
        robot_bus = stack.enter_context(Bus.open(_client(endpoint, creds, "robot"), ROBOT, "robot")) if split else hub
        ctl_bus = stack.enter_context(Bus.open(_client(endpoint, creds, "controller"), ROBOT, "ctl")) if split else hub
        h = fakes.Harness(robot_bus)
        stack.callback(h.close)
        for name in ("supervisor", "camera", "localization", "planner"):
            h.start(name)
        h.nodes["controller"] = ControllerNode(ctl_bus, ControllerCore(h.policy)).start()
        op = stack.enter_context(Bus.open(_client(endpoint, creds, "operator"), ROBOT, "operator"))
        states: list[m.SupervisorState] = []
        op.subscribe(op.keys.supervisor_state, m.SupervisorState, states.append)
        assert wait_until(lambda: (_query(op, op.keys.goal, {"place": "COM2-204"}) or {}).get("ok"), 30.0)
        assert wait_until(h.robot.moving, 30.0), h.gate.state

        stranger = Stranger(endpoint)
        try:
            assert wait_until(lambda: "done" in stranger.steps or stranger.proc.poll() is not None, 240.0)
            s = stranger.steps
            assert "done" in s, s
            # no login, or a guessed password: zenoh refuses the connection
            assert s["no-login"]["connected"] is False and s["wrong-password"]["connected"] is False
            # commands stamped 45 ms ahead on cmd/controller while the real controller drives: refused, and
            # the real controller's still accepted, none as out of order (issue 29: 96 % of the ticks
            # followed the stranger's)
            ahead = s["ahead"]
            assert ahead["states"] > 1 and "controller" in ahead["sources"], ahead
            assert set(ahead["sources"]) <= {"controller", ""} and ahead["min_velocity"] >= 0.0, ahead
            assert ahead["accepted"] > 0 and ahead["out_of_order"] == 0, ahead
            # as the guest: no goal, no cancel, no release, no resume; the e-stop is honoured
            for step in ("goal", "cancel", "release", "resume"):
                reply = s[step]["reply"]
                assert reply is not None and reply["ok"] is False and "refused" in reply["error"], (step, reply)
                assert "from guest" in reply["error"] and "only the operator" in reply["error"], reply
            assert s["estop"]["reply"]["ok"] is True and s["estop"]["reply"]["state"] == "estop", s["estop"]
            assert s["status"]["reply"]["ok"] is True  # a guest may read the status
            assert h.gate.estopped and "requested from guest" in h.gate.state.reason
            assert wait_until(lambda: not h.robot.moving(), 5.0)
            # the robot never followed a stranger's command, and teleop never took over
            assert all(v >= 0.0 for _, v, _ in h.robot.log), "the robot followed a stranger's command"
            assert all(st.state != "teleop" for st in states) and h.gate.state.counters["overridden_by_teleop"] == 0

            status = json.loads(_cli(capsys, "status", "--json", "--connect", endpoint, "--name", ROBOT,
                                     "--credentials", creds.path))
            refused = status["refused"]
            for kind in ("cmd/controller from guest", "cmd/teleop from guest", "cmd/teleop from unsigned",
                         "cmd/teleop from forged:operator", "goal from guest", "cancel from guest",
                         "release from guest", "resume from guest"):
                assert refused.get(kind, 0) >= 1, (kind, refused)
            assert status["bus"]["authenticated"] is True
            assert status["route"]["destination"] == "COM2-204"  # the stranger's goal and cancel changed nothing
            assert abs(status["route"]["pose"]["x"]) < 100  # its fake pose (x = 999) never arrived
            assert status["supervisor"]["state"] == "estop"
            text = _cli(capsys, "status", "--connect", endpoint, "--name", ROBOT, "--credentials", creds.path)
            assert "refused (" in text and "release from guest" in text and "bus: authenticated" in text

            # the operator releases the e-stop: only the real supervisor answers (the stranger's fake
            # supervisor/control is not served to anyone), and the robot drives again
            request = json.dumps({"action": "release"}).encode()
            key = op.keys.supervisor_control
            replies = [json.loads(r.ok.payload.to_bytes()) for r in op.session.get(
                key, payload=request, attachment=op.signer.query_attachment(key, request), timeout=30.0,
                target=zenoh.QueryTarget.ALL, consolidation=zenoh.ConsolidationMode.NONE)  # every reply there is
                if r.ok is not None]
            assert [r.get("state") for r in replies if r.get("state") == "fake"] == [] and len(replies) == 1, replies
            assert replies[0]["ok"] is True
            assert wait_until(h.robot.moving, 30.0), h.gate.state
            # the same from the command line: a guest may stop the robot, not release it; an operator may
            bus_opts = ("--connect", endpoint, "--name", ROBOT)
            assert "supervisor estop" in _cli(capsys, "estop", "--guest", *bus_opts)
            with pytest.raises(UserError, match="release refused: refused releasing the e-stop from guest"):
                _cli(capsys, "estop", "--release", "--guest", *bus_opts)
            assert h.gate.estopped
            _cli(capsys, "estop", "--release", "--credentials", creds.path, *bus_opts)
            assert not h.gate.estopped and wait_until(h.robot.moving, 30.0), h.gate.state
        finally:
            assert stranger.close() == 0


def test_a_strangers_intention_without_a_goal_does_not_move_the_robot(tmp_path, fakes):
    """Issue 29: an `intention` put by a stranger while no goal is set drove the robot. The hub's access
    control drops it (only robot logins put data): the controller never gets one and the robot stays
    still; the operator's goal then drives it (the stack could move)."""
    creds = create_credentials(tmp_path / "bus-credentials")
    endpoint = free_endpoint()
    with contextlib.ExitStack() as stack:
        hub = stack.enter_context(Bus.open(BusConfig(listen=(endpoint,), auth=BusAuth(creds, "robot", serve=True)),
                                           ROBOT, "hub"))
        h = fakes.Harness(hub)
        stack.callback(h.close)
        for name in ("supervisor", "camera", "localization", "planner"):
            h.start(name)
        ctl = h.nodes["controller"] = ControllerNode(hub, ControllerCore(h.policy)).start()
        stranger = Stranger(endpoint, "intention")
        try:
            assert fakes.wait_until(lambda: "done" in stranger.steps or stranger.proc.poll() is not None, 120.0)
            assert "intention" in stranger.steps, stranger.steps
            time.sleep(0.5)  # anything still in flight
            assert ctl.core.intention is None, ctl.core.intention
            assert not any(v or w for _, v, w in h.robot.log), "the robot followed a stranger's intention"
        finally:
            assert stranger.close() == 0
        op = stack.enter_context(Bus.open(_client(endpoint, creds, "operator"), ROBOT, "operator"))
        assert fakes.wait_until(lambda: (_query(op, op.keys.goal, {"place": "COM2-204"}) or {}).get("ok"), 30.0)
        assert fakes.wait_until(h.robot.moving, 30.0), h.gate.state
