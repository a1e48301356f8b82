"""A node in its own process: after a SIGKILL the robot stops, moving no longer than the end time of the
last command (its frame's stamp plus the command limit); a new process resumes the route."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

SCRIPT = Path(__file__).with_name("proc_controller.py")


def _spawn(endpoint: str) -> subprocess.Popen:
    root = Path(__file__).resolve().parents[3]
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
        fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive on the process's commands ({h.gate.state})")
        proc.kill()
        proc.wait(30)
        t_dead = time.monotonic()
        fakes.wait_until(lambda: not h.robot.moving() and "stale" in h.gate.state.reason,
                         what=lambda: f"a stop for stale commands ({h.gate.state})")
        late = h.robot.moves_until() - t_dead
        assert late <= h.gate.config.command_timeout_s + 0.01, f"the robot was let move {late:.3f} s after the kill"
        ticks = h.gate.state.counters["ticks"]
        fakes.wait_until(lambda: h.gate.state.counters["ticks"] >= ticks + 5, what="5 more supervisor ticks")
        assert not h.robot.moving() and "stale" in h.gate.state.reason, h.gate.state
        proc = _spawn(endpoint)
        fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive on the new process ({h.gate.state})")
    finally:
        proc.kill()
        proc.wait(30)
