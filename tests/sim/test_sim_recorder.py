"""The recorder: format, reader, and surviving a killed collection."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from sim.recorder import DatasetWriter, EpisodeBuffer, iter_episodes, read_dataset


def _buf(n, value):
    b = EpisodeBuffer()
    for t in range(n):
        b.add(np.full((8, 8, 3), value, np.uint8), 1, [0.5, 0.1], [0.5, 0.2], [t, 0, 0, 1], t / 15, True)
    return b


def test_writer_and_reader_roundtrip_and_torn_manifest(tmp_path):
    w = DatasetWriter(tmp_path / "ds", fps=15.0, image_size=(8, 8))
    w.write(
        0, _buf(5, 10), {"task": "blindspot", "seed": 0, "success": True, "sr_steps": 5, "n_steps": 5, "events": []}
    )
    w.write(
        1,
        _buf(3, 20),
        {"task": "blindspot", "seed": 1, "success": False, "sr_steps": 2, "n_steps": 5, "events": ["1.00:collision"]},
    )
    with open(tmp_path / "ds" / "manifest.jsonl", "a") as f:
        f.write('{"file": "episodes/episode_000002.npz", "epis')  # a torn line from a crash
    (tmp_path / "ds" / "episodes" / "episode_000003.npz.tmp").write_bytes(b"partial")
    ds = read_dataset(tmp_path / "ds")
    assert ds.meta["action_units"] == "velocity m/s, yaw_rate rad/s" and ds.meta["image_size"] == [8, 8]
    assert [e.episode for e in ds.episodes] == [0, 1]
    eps = list(iter_episodes(tmp_path / "ds"))
    assert eps[0].frames.shape == (5, 8, 8, 3) and eps[0].frames.dtype == np.uint8
    assert eps[1].modes.dtype == np.int8 and eps[1].actions.dtype == np.float32
    assert eps[1].poses.shape == (3, 4) and eps[1].time.dtype == np.float64 and eps[1].expert_driving.all()
    # appending after a torn line still gives parseable lines
    w2 = DatasetWriter(tmp_path / "ds", fps=15.0, image_size=(8, 8), resume=True)
    assert w2.next_index() == 2
    w2.write(
        2, _buf(2, 30), {"task": "blindspot", "seed": 2, "success": True, "sr_steps": 5, "n_steps": 5, "events": []}
    )
    assert [e.episode for e in read_dataset(tmp_path / "ds").episodes] == [0, 1, 2]


def test_recorder_survives_a_killed_collection(tmp_path, wait_until):
    out = tmp_path / "ds"
    env = dict(os.environ, LP_NUM_THREADS="0", OMP_NUM_THREADS="1")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "stack.cli",
            "sim",
            "collect",
            "--task",
            "blindspot",
            "--episodes",
            "50",
            "--out",
            str(out),
            "--scenario",
            str(Path(__file__).parent / "short_blindspot.yaml"),
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=Path(__file__).parents[2],
    )
    manifest = out / "manifest.jsonl"

    def two_episodes() -> bool:
        if manifest.exists() and len(manifest.read_text().splitlines()) >= 2:
            return True
        assert proc.poll() is None, f"the collection ended (exit {proc.returncode}) before two episodes"
        return False

    try:  # (a collection of 50 episodes outlasts the wait whatever the machine: it is killed mid-run)
        wait_until(two_episodes, 400.0, what="two collected episodes in the manifest", period_s=0.2)
    finally:
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    lines = [json.loads(x) for x in manifest.read_text().splitlines() if x.strip().endswith("}")]
    assert len(lines) >= 2
    eps = list(iter_episodes(out))
    assert len(eps) >= 2
    for ep in eps:
        assert ep.frames.shape[0] == ep.info.n_frames == ep.actions.shape[0]
        assert ep.frames.shape[1:] == (64, 64, 3)


def test_merge_lists_every_part_and_names_bad_input(tmp_path, capsys):
    from stack.cli import main

    info = {"seed": 0, "success": True, "sr_steps": 1, "n_steps": 1, "events": []}
    for name, n, size in (("a", 2, (8, 8)), ("b", 1, (8, 8)), ("c", 1, (16, 16))):
        w = DatasetWriter(tmp_path / name, fps=15.0, image_size=size)
        for i in range(n):
            w.write(i, _buf(3, 10 * i), {**info, "task": name})
    out = tmp_path / "merged" / "all"
    assert main(["sim", "merge", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out)]) == 0
    assert "3 episodes of 2 datasets" in capsys.readouterr().out
    eps = list(iter_episodes(out))  # the entries resolve to the parts' files
    assert [e.info.task for e in eps] == ["a", "a", "b"] and eps[1].frames[0, 0, 0, 0] == 10
    assert [json.loads(x)["part"] for x in (out / "manifest.jsonl").read_text().splitlines()] == ["a", "a", "b"]
    assert main(["sim", "merge", str(tmp_path / "a"), str(tmp_path / "c"), "--out", str(tmp_path / "m2")]) == 2
    assert "image size" in capsys.readouterr().err
    assert main(["sim", "merge", str(tmp_path / "nope"), "--out", str(tmp_path / "m3")]) == 2
    assert "no dataset.json" in capsys.readouterr().err and not (tmp_path / "m3").exists()
