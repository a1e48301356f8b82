"""Privileged labels beside recorded episodes: the elevator door's geometry, the files, the CLI."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from core.errors import DatasetError
from sim.aux_labels import (
    LABELS,
    aux_path,
    basket_labels,
    elevator_door_labels,
    episode_labels,
    label_dataset,
    task_baskets,
)
from sim.env import load_scenario
from sim.tasks.elevator import ElevatorTask, task_cabin
from stack.cli import main

DOOR_X = task_cabin().front_u()


def write_dataset(root, tasks, poses_ok=True):
    (root / "episodes").mkdir(parents=True)
    meta = {"format": "decision-nav-sim-dataset", "format_version": 1, "fps": 15.0, "image_size": [8, 8]}
    (root / "dataset.json").write_text(json.dumps(meta))
    lines = []
    for i, task in enumerate(tasks):
        t = 6
        poses = np.zeros((t, 4), np.float32)
        poses[:, 0] = DOOR_X + np.linspace(3.0, 0.0, t)  # driving at the door, the last frame in the doorway
        poses[:, 1] = 0.4
        poses[:, 2] = math.pi - 0.2
        poses[:, 3] = 1.0
        arrays = {"frames": np.zeros((t, 8, 8, 3), np.uint8), "modes": np.full(t, 3, np.int8)}
        if poses_ok:
            arrays["poses"] = poses
        np.savez(root / "episodes" / f"episode_{i:06d}.npz", **arrays)
        lines.append(json.dumps({"file": f"episodes/episode_{i:06d}.npz", "episode": i, "task": task, "n_frames": t}))
    (root / "manifest.jsonl").write_text("\n".join(lines) + "\n")
    return root


def test_door_labels_on_the_approach_only():
    poses = np.array(
        [
            [DOOR_X + 2.0, 0.3, math.pi + 0.1, 1.0],  # 2 m out, 0.3 m beside the axis, 0.1 rad off
            [DOOR_X + 2.0, -0.2, -math.pi + 0.05, 2.0],  # the same side of the wrap, another floor
            [0.0, 0.0, math.pi, 1.0],  # in the cabin
            [DOOR_X + 2.0, 0.0, 0.0, 1.0],  # facing away from the door (leaving after the ride)
        ]
    )
    lab = elevator_door_labels(poses)
    np.testing.assert_allclose(lab[0], [0.3, 0.1, 2.0], atol=1e-6)
    np.testing.assert_allclose(lab[1], [-0.2, 0.05, 2.0], atol=1e-6)
    assert np.isnan(lab[2:]).all()
    task = ElevatorTask(load_scenario("elevator"), np.random.default_rng(0))
    task.build()
    assert task.door_x == DOOR_X and task.e.y == 0.0  # the labels' door is the task's
    assert np.isnan(episode_labels("blindspot", poses)).all()  # no labels for other tasks
    with pytest.raises(DatasetError, match="poses"):
        episode_labels("elevator", np.zeros(5))


def test_basket_labels_follow_the_next_basket_into_the_blind_spot():
    baskets = np.array([[3.0, 0.3], [8.0, -0.2]])
    poses = np.array(
        [
            [0.0, 0.0, 0.0],  # 3 m before the first, which is 0.3 m to the left
            [2.7, 0.0, 0.0],  # beside it, 0.3 m ahead of the centre: in the blind spot
            [3.5, 0.0, 0.0],  # 0.5 m past it: still labelled (beside the body)
            [3.7, 0.0, 0.0],  # 0.7 m past: the next one is 4.3 m ahead, beyond the window
            [8.0, 1.0, -math.pi / 2],  # facing -y, the second basket 1.2 m ahead
        ]
    )
    lab = basket_labels(poses, baskets)
    np.testing.assert_allclose(lab[:3], [[0.3, 3.0], [0.3, 0.3], [0.3, -0.5]], atol=1e-6)
    assert np.isnan(lab[3]).all()
    np.testing.assert_allclose(lab[4], [0.0, 1.2], atol=1e-6)
    assert np.isnan(basket_labels(poses, np.zeros((0, 2)))).all()


def test_route_task_baskets_are_rebuilt_from_the_seed():
    a = task_baskets("blindspot", 3, "blindspot")
    assert a.shape == (5, 2)
    np.testing.assert_allclose(np.diff(np.sort(a[:, 0])), 5.0, atol=1e-6)  # 5 m apart along the corridor
    np.testing.assert_array_equal(a, task_baskets("blindspot", 3, None))  # the bundled scenario by default
    assert not np.array_equal(a, task_baskets("blindspot", 4, None))
    lab = episode_labels("blindspot", np.array([[a[0, 0] - 2.0, a[0, 1], 0.0, 1.0]]), seed=3)
    np.testing.assert_allclose(lab[0, 3:], [0.0, 2.0], atol=1e-6)


def test_label_dataset_writes_skips_and_forces(tmp_path, capsys):
    root = write_dataset(tmp_path / "d", ["elevator", "corridor"])
    c = label_dataset(root, progress=False)
    assert c == {"written": 2, "skipped": 0, "labelled_frames": 5, "frames": 12}  # the doorway frame is not
    with np.load(aux_path(root / "episodes" / "episode_000000.npz")) as z:
        assert [str(x) for x in z["names"]] == list(LABELS)
        assert z["values"].shape == (6, len(LABELS)) and z["flip_sign"].tolist() == [-1.0, -1.0, 1.0, -1.0, 1.0]
        np.testing.assert_allclose(z["values"][0, :3], [0.4, -0.2, 3.0], atol=1e-6)
    assert label_dataset(root, progress=False)["skipped"] == 2
    assert main(["sim", "label", str(root), "--force"]) == 0
    assert "2 episodes labelled, 0 up to date; 5 of 12 frames" in capsys.readouterr().out
    ep = root / "episodes" / "episode_000001.npz"
    os.utime(ep, (ep.stat().st_atime, aux_path(ep).stat().st_mtime + 10))  # the episode re-recorded
    assert label_dataset(root, progress=False)["written"] == 1


def test_label_errors_say_what_to_do(tmp_path):
    with pytest.raises(DatasetError, match="nothing does not exist"):
        label_dataset(tmp_path / "nothing", progress=False)
    root = write_dataset(tmp_path / "d", ["elevator"], poses_ok=False)
    with pytest.raises(DatasetError, match="no poses"):
        label_dataset(root, progress=False)
