"""`decision-nav run` end to end in simulation on the campus map: it drives, answers status, records,
and Ctrl-C stops the robot first and exits cleanly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from stack import messages as m
from stack.bus import free_endpoint
from stack.record import read_bag


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch = pytest.importorskip("torch")
    from controller import build_model
    from controller.checkpoint import save_checkpoint

    torch.manual_seed(0)
    net = build_model("decision")
    net.eval()
    return str(save_checkpoint(tmp_path_factory.mktemp("ckpt"), net, "decision"))


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "stack.cli", *args], capture_output=True, text=True, **kw)


def test_run_sim_status_goto_and_sigint(checkpoint, tmp_path):
    ep = free_endpoint()
    bag = tmp_path / "bag"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen([sys.executable, "-m", "stack.cli", "run", "--robot", "sim", "--start", "COM1 Lobby",
                             "--goal", "AdaComp Lab", "--checkpoint", checkpoint, "--record", str(bag),
                             "--listen", ep, "--name", "runbot"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline, status = time.monotonic() + 90, {}
        while time.monotonic() < deadline:
            r = _cli("status", "--json", "--connect", ep, "--name", "runbot", timeout=30)
            if r.returncode == 0:
                status = json.loads(r.stdout)
                if status.get("supervisor", {}).get("state") == "active":
                    break
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            time.sleep(1.0)
        assert status.get("supervisor", {}).get("state") == "active", status
        assert status["route"]["destination"] == "AdaComp Lab" and status["route"]["planned"]
        r = _cli("goto", "Atlantis", "--connect", ep, "--name", "runbot", timeout=30)
        assert r.returncode == 2 and "Atlantis" in r.stderr
        r = _cli("goto", "--cancel", "--json", "--connect", ep, "--name", "runbot", timeout=30)
        assert json.loads(r.stdout)["ok"] is True
        r = _cli("goto", "COM1-02-P1", "--connect", ep, "--name", "runbot", timeout=30)
        assert r.returncode == 0 and "COM1-02-P1" in r.stdout
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-2000:]
    assert "recorded" in out
    msgs = list(read_bag(bag))
    safe = [r.msg for r in msgs if isinstance(r.msg, m.SafeCommand)]
    states = [r.msg for r in msgs if isinstance(r.msg, m.SupervisorState)]
    assert any(s.velocity != 0.0 or s.yaw_rate != 0.0 for s in safe), "the robot never moved"
    assert safe[-1].velocity == 0.0 and safe[-1].yaw_rate == 0.0
    assert "shutting down" in states[-1].reason
    assert {type(r.msg) for r in msgs} >= {m.Frame, m.Odometry, m.PoseEstimate, m.Intention, m.Command}
