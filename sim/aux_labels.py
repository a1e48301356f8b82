"""Privileged per-frame labels for auxiliary training losses, written beside recorded episodes.

`decision-nav sim label DATA` computes, for every episode of a dataset, quantities that the expert
reads from the true state and that the camera only hints at, from the recorded poses and the
task's geometry, and writes them beside the episode as `<episode>.aux.npz`:

- `values` (T, A) float32, NaN where a label is undefined in that frame;
- `names` (A,) str, the label names (`LABELS`);
- `flip_sign` (A,) float32, the factor a label takes when the frame is mirrored left-right (the
  training's flip augmentation): -1 for signed lateral quantities, +1 otherwise.

The controller reads these files when a training config names `aux_targets` (it knows nothing of
the simulator: the names and signs travel in the file). Labels:

- `door_lateral` (m): the robot centre's offset from the elevator door's axis, and
- `door_heading` (rad): its heading off facing the door, and
- `door_distance` (m): its distance to the door plane,
  all three on the approach only (outside the cabin, facing the door within 60 deg), in episodes of
  the `elevator` task (its scenarios included; the cabin sits at the origin, door facing +x).
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sim.errors import DatasetError
from sim.recorder import read_dataset
from sim.world import ElevatorDesc

log = logging.getLogger(__name__)

LABELS = ("door_lateral", "door_heading", "door_distance")
FLIP_SIGN = {"door_lateral": -1.0, "door_heading": -1.0, "door_distance": 1.0}
APPROACH_MAX_HEADING_RAD = math.radians(60.0)
# the robot centre must be this far out of the door plane to count as "outside the cabin" (Spot is
# 1.1 m long: at 0.3 m its nose is in the doorway)
OUTSIDE_MARGIN_M = 0.3


def aux_path(episode: str | Path) -> Path:
    """Where the labels of episode file `episode` live."""
    p = Path(episode)
    return p.with_name(f"{p.stem}.aux.npz")


def elevator_door_labels(poses: np.ndarray) -> np.ndarray:
    """poses (T, 4) x, y, yaw, level of an `elevator` task episode -> (T, 3) door_lateral,
    door_heading, door_distance (NaN off the approach)."""
    e = ElevatorDesc("lift", 0.0, 0.0, 0.0)
    door_x = e.inner_m / 2 + e.wall_m
    x, y, yaw = poses[:, 0], poses[:, 1], poses[:, 2]
    heading = np.angle(np.exp(1j * (yaw - math.pi)))  # wrapped to (-pi, pi]
    dist = x - door_x
    ok = (dist > OUTSIDE_MARGIN_M) & (np.abs(heading) < APPROACH_MAX_HEADING_RAD)
    out = np.stack([y, heading, dist], axis=1).astype(np.float32)
    out[~ok] = np.nan
    return out


def episode_labels(task: str, poses: np.ndarray) -> np.ndarray:
    """(T, len(LABELS)) labels of one episode of `task` (all NaN for tasks without labels)."""
    poses = np.asarray(poses, np.float64)
    if poses.ndim != 2 or poses.shape[1] < 3:
        raise DatasetError(f"poses must be (T, 4), got {poses.shape}")
    out = np.full((len(poses), len(LABELS)), np.nan, np.float32)
    if task == "elevator":
        out[:, :3] = elevator_door_labels(poses)
    return out


def label_dataset(root: str | Path, force: bool = False, progress: bool = True) -> dict[str, int]:
    """Write `<episode>.aux.npz` for every episode of dataset `root` (skipping those already newer than
    their episode unless `force`) -> counts {"written", "skipped", "labelled_frames", "frames"}."""
    ds = read_dataset(root)
    if not ds.episodes:
        raise DatasetError(f"{root}: the manifest lists no complete episode")
    counts = {"written": 0, "skipped": 0, "labelled_frames": 0, "frames": 0}
    names = np.array(LABELS)
    signs = np.array([FLIP_SIGN[n] for n in LABELS], np.float32)
    for info in tqdm(ds.episodes, desc="labelling episodes", unit="ep", disable=not progress):
        ep = ds.root / info.file
        dst = aux_path(ep)
        counts["frames"] += info.n_frames
        if not force and dst.is_file() and dst.stat().st_mtime >= ep.stat().st_mtime:
            counts["skipped"] += 1
            with np.load(dst) as z:
                counts["labelled_frames"] += int(np.isfinite(z["values"]).any(axis=1).sum())
            continue
        with np.load(ep) as z:
            if "poses" not in z:
                raise DatasetError(f"{ep}: no poses array; re-record it with `decision-nav sim collect`")
            poses = z["poses"]
        values = episode_labels(info.task, poses)
        tmp = dst.with_name(f"{dst.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            np.savez(f, values=values, names=names, flip_sign=signs)
        os.replace(tmp, dst)
        counts["written"] += 1
        counts["labelled_frames"] += int(np.isfinite(values).any(axis=1).sum())
    log.info("labelled %s: %s", root, counts)
    return counts
