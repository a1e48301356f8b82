"""`decision-nav run --robot sim` starts on every committed real map: the robot group (supervisor and
camera: the real-time sim backend on the map's world, what `run --split` runs in its robot process) comes
up at the map's first place and serves camera frames and odometry, and the robot moves when told to."""

import math
import time
from pathlib import Path

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("maps")


def test_run_robot_sim_starts_on_every_committed_map(committed_map, load_committed, monkeypatch):
    import maps
    from stack.runtime.launch import RunConfig, build

    monkeypatch.setattr(maps, "load_map", lambda path=None, config=None: load_committed(
        None if path is None else Path(path)))  # each map is loaded once per test session
    cfg = RunConfig(robot="sim", map_path=None if committed_map is None else str(committed_map))
    c = build(cfg, ("supervisor", "camera"))
    try:
        assert c.start_node == c.campus_map.places[0].node
        frame = None
        for _ in range(3000):  # a hang guard, not a deadline
            frame = c.backend.latest_frame()
            if frame is not None:
                break
            time.sleep(0.1)
        assert frame is not None, "the sim backend rendered no frame"
        assert frame.mean() > 20 and frame.std() > 5, (float(frame.mean()), float(frame.std()))
        start = c.backend.odometry()
        moved = 0.0
        for _ in range(3000):
            c.backend.send_velocity(0.3, 0.0, 0.5)
            odom = c.backend.odometry()
            moved = math.hypot(odom.x - start.x, odom.y - start.y)
            if moved > 0.05:
                break
            time.sleep(0.1)
        assert moved > 0.05, "the simulated robot did not move"
    finally:
        c.close()
