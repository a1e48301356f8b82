"""Teleop key handling and demonstrations in the simulator's dataset format."""

from __future__ import annotations

import json

import numpy as np

from core.modes import Mode
from stack.apps.demos import DemoWriter, Episode
from stack.apps.teleop import TeleopConfig, TeleopCore


def test_keys_drive_and_decay():
    core = TeleopCore(TeleopConfig(velocity_step=0.2, yaw_rate_step=0.3, hold_s=0.5))
    core.key("w", 0.0)
    core.key("w", 0.1)
    core.key("a", 0.1)
    assert core.command(0.2) == (0.4, 0.3)
    core.key("d", 0.2)
    core.key("d", 0.2)
    assert core.command(0.3) == (0.4, -0.3)
    assert core.command(0.8) == (0.0, 0.0)  # no key for hold_s: stop
    core.key("s", 1.0)
    assert core.command(1.0)[0] < 0
    core.key(" ", 1.1)
    assert core.command(1.1) == (0.0, 0.0)
    for _ in range(20):
        core.key("w", 2.0)
    assert core.command(2.0)[0] == core.config.max_velocity


def test_intention_typed_or_from_the_planner():
    core = TeleopCore()
    assert core.mode == Mode.GO_FORWARD
    core.planner_mode = Mode.TURN_RIGHT
    assert core.mode == Mode.TURN_RIGHT
    core.key("4", 0.0)
    assert core.mode == Mode.TAKE_ELEVATOR
    core.key("p", 0.0)
    assert core.mode == Mode.TURN_RIGHT
    core.key("q", 0.0)
    assert core.quit


def test_demo_writer_follows_the_dataset_format(tmp_path):
    w = DemoWriter(tmp_path / "ds", image_size=(32, 48))
    ep = Episode()
    rng = np.random.default_rng(0)
    for t in range(5):
        w.add_step(
            ep,
            rng.integers(0, 255, (60, 80, 3), dtype=np.uint8),
            Mode.TURN_LEFT,
            (0.5, 0.2),
            (0.4, 0.2),
            (1.0, 2.0, 0.1, 1.0),
            0.1 * t,
        )
    path = w.write(ep)
    assert path.name == "episode_000000.npz"
    meta = json.loads((tmp_path / "ds" / "dataset.json").read_text())
    assert meta["format"] == "decision-nav-sim-dataset" and meta["image_size"] == [32, 48]
    line = json.loads((tmp_path / "ds" / "manifest.jsonl").read_text().splitlines()[0])
    assert line["file"] == "episodes/episode_000000.npz" and line["n_frames"] == 5
    with np.load(path) as z:
        assert z["frames"].shape == (5, 32, 48, 3) and z["frames"].dtype == np.uint8
        assert z["modes"].dtype == np.int8 and set(z["modes"]) == {int(Mode.TURN_LEFT)}
        assert z["actions"].shape == (5, 2) and z["actions"].dtype == np.float32
        assert z["executed"].shape == (5, 2) and z["poses"].shape == (5, 4)
        assert z["time"].dtype == np.float64 and z["expert_driving"].all()
    assert DemoWriter(tmp_path / "ds").next_index == 1  # appends after the last listed episode
    assert w.write(Episode()) is None


def test_teleop_session_drives_over_the_controller_and_records(harness, fakes, tmp_path):
    from stack.apps.teleop import TeleopSession

    h = harness
    h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive ({h.gate.state})")
    # the keys hold for the whole test (how long a key holds is test_keys_drive_and_decay's, on a fake clock)
    s = TeleopSession(h.bus, TeleopConfig(hold_s=600.0), record_dir=str(tmp_path / "demos"))
    s.key("3")  # intention typed by the operator: turn-right
    s.key("r")
    for ch in ("s", "s", "a"):
        s.key(ch)

    def backing_up_and_recorded() -> bool:  # the operator's ticks at about 15 Hz
        s.tick()
        return (h.gate.state.state.value == "teleop" and h.robot.log[-1][1] < 0 and h.robot.log[-1][2] > 0
                and len(s.episode) >= 5)  # backing up and turning left, as keyed, with 5 frames recorded

    fakes.wait_until(backing_up_and_recorded, period_s=1 / 15,
                     what=lambda: f"teleop to drive and record ({h.gate.state}, {len(s.episode)} frames)")
    s.key("r")
    assert len(s.saved) == 1
    with np.load(s.saved[0]) as z:
        assert len(z["frames"]) >= 5
        assert set(z["modes"]) == {int(Mode.TURN_RIGHT)}
        assert np.allclose(z["actions"][-1], (-0.4, 0.3))
        assert (z["executed"][:, 0] <= 0.5 + 1e-6).all()
    s.close()
