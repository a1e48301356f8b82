"""Every run is recorded (rosbag2/MCAP) and can be rendered or played back through the nodes."""

from __future__ import annotations

import time

import pytest

from stack.apps.replay import play, render
from stack.runtime import messages as m
from stack.runtime.record import Recorder, read_bag


def test_record_render_and_play_back(harness, fakes, tmp_path):
    h = harness
    bag = tmp_path / "run"
    k = h.bus.keys
    wanted = {k.camera_rgb, k.odom, k.pose, k.intention, k.cmd("controller"), k.cmd_safe, k.supervisor_state,
              k.sim_truth}
    keys_seen: set[str] = set()
    with Recorder(h.bus, bag) as rec:
        h.bus.subscribe_raw(k.all, lambda key, *_: keys_seen.add(key))  # after the recorder's: it got them too
        n_log = len(h.robot.log)
        truth = h.bus.publisher(k.sim_truth)  # as the camera node does in simulation
        for _ in range(3):
            truth.put(m.PoseEstimate(time.time(), 0, 5000.0, 0.0, 0.0, 1.0, frame_id="truth"))
        h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})

        def recorded_enough() -> bool:  # every kind of message, and some driving, in the recording
            moving = sum(1 for _, v, w in h.robot.log[n_log:] if v or w)
            return rec.count > 20 and moving >= 10 and wanted <= keys_seen

        fakes.wait_until(recorded_enough, what=lambda: f"a recording of the robot driving ({rec.count} messages, "
                                                       f"keys {sorted(keys_seen)}, {h.gate.state})")
    assert rec.count > 20
    assert (bag / "metadata.yaml").exists() and list(bag.glob("*.mcap"))
    msgs = list(read_bag(bag))
    kinds = {type(r.msg) for r in msgs}
    assert {m.Frame, m.Odometry, m.PoseEstimate, m.Intention, m.Command, m.SafeCommand, m.SupervisorState} <= kinds
    assert all(r.key.startswith("decision/testbot/") for r in msgs)
    assert [r.t_ns for r in msgs] == sorted(r.t_ns for r in msgs)

    truth = [r for r in msgs if r.key == k.sim_truth]
    assert truth and all(isinstance(r.msg, m.PoseEstimate) and r.msg.x == 5000.0 for r in truth)
    from stack.apps.replay import tracks

    poses = tracks(bag)[0]
    assert poses and all(x != 5000.0 for x, *_ in poses)  # the true pose is no estimate on the path

    pngs = render(bag, tmp_path / "png")
    assert {p.name for p in pngs} == {"path.png", "frames.png"}
    assert all(p.stat().st_size > 1000 for p in pngs)

    from stack.apps.replay import through_nodes

    report = through_nodes(bag, fakes.FakePolicy())
    assert report["controller_compared"] > 5 and report["controller_max_diff"] < 1e-9
    assert report["safe_commands"] > 5 and report["safe_moving_replayed"] > 0

    h.kill("camera")  # the replayed frames and odometry stand in for the camera node
    frames_before = h.gate.state.counters["frames"]
    sent = play(h.bus, bag, speed=4.0)
    assert sent > 10
    fakes.wait_until(lambda: h.gate.state.counters["frames"] > frames_before, what="the supervisor to get played frames")


def test_recorder_refuses_an_existing_path(bus, tmp_path):
    import pytest

    from stack.runtime.record import RecordingError

    (tmp_path / "x").mkdir()
    with pytest.raises(RecordingError, match="already exists"):
        Recorder(bus, tmp_path / "x")
    with pytest.raises(RecordingError, match="no recording"):
        list(read_bag(tmp_path / "missing"))


def test_check_bag_accepts_a_recording_and_names_what_is_not_one(bus, tmp_path):
    """`decision-nav replay` checks its bag first (issue 29: a missing one read as a bus failure)."""
    from stack.runtime.record import RecordingError, check_bag

    bag = tmp_path / "run"
    with Recorder(bus, bag):
        pass
    assert check_bag(bag) == bag
    (tmp_path / "a-file").write_text("not a bag")
    (tmp_path / "a-dir").mkdir()
    for path, why in ((tmp_path / "nope", "no such bag"), (tmp_path / "a-file", "not a bag"),
                      (tmp_path / "a-dir", "not a bag")):
        with pytest.raises(RecordingError, match=why) as err:
            check_bag(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value)
