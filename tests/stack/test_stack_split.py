"""A node in its own process: SIGKILL stops the robot within 0.5 s; a new process resumes the route."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

SCRIPT = Path(__file__).with_name("proc_controller.py")


def _spawn(endpoint: str) -> subprocess.Popen:
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.Popen([sys.executable, str(SCRIPT), endpoint, "testbot"], stdout=subprocess.PIPE, text=True, env=env)
    assert p.stdout.readline().strip() == "ready"
    return p


def test_kill_the_controller_process(harness, fakes, endpoint):
    h = harness
    h.kill("controller")
    h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    proc = _spawn(endpoint)
    try:
        assert fakes.wait_until(h.robot.moving, 5.0), h.gate.state
        time.sleep(0.3)
        t_kill = time.monotonic()
        proc.kill()
        proc.wait(5)
        assert fakes.wait_until(lambda: h.robot.last_stop_after(t_kill) is not None, 1.0)
        assert h.robot.last_stop_after(t_kill) - t_kill < 0.5
        time.sleep(0.2)
        assert not h.robot.moving()
        assert "stale" in h.gate.state.reason
        proc = _spawn(endpoint)
        assert fakes.wait_until(h.robot.moving, 5.0), h.gate.state
    finally:
        proc.kill()
        proc.wait(5)
