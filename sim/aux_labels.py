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
  the `elevator` task (its scenarios included; the cabin sits at the origin, door facing +x);
- `basket_lateral` (m, + to the robot's left) and `basket_forward` (m) of the nearest basket the
  robot has not yet passed (from 4 m ahead until it is 0.6 m behind the robot's centre, beside its
  body, where the camera has long lost it), in episodes of the route tasks (`blindspot`,
  `corridor`, `loop`): the baskets are rebuilt from the episode's seed and scenario.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from core.errors import DatasetError
from sim.recorder import read_dataset
from sim.tasks.elevator import task_cabin

log = logging.getLogger(__name__)

LABELS = ("door_lateral", "door_heading", "door_distance", "basket_lateral", "basket_forward")
FLIP_SIGN = {"door_lateral": -1.0, "door_heading": -1.0, "door_distance": 1.0, "basket_lateral": -1.0,
             "basket_forward": 1.0}
APPROACH_MAX_HEADING_RAD = math.radians(60.0)
# the robot centre must be this far out of the door plane to count as "outside the cabin" (Spot is
# 1.1 m long: at 0.3 m its nose is in the doorway)
OUTSIDE_MARGIN_M = 0.3
BASKET_AHEAD_M = 4.0
BASKET_BEHIND_M = 0.6
BASKET_SIDE_M = 1.5


def aux_path(episode: str | Path) -> Path:
    """Where the labels of episode file `episode` live."""
    p = Path(episode)
    return p.with_name(f"{p.stem}.aux.npz")


def elevator_door_labels(poses: np.ndarray) -> np.ndarray:
    """poses (T, 4) x, y, yaw, level of an `elevator` task episode -> (T, 3) door_lateral,
    door_heading, door_distance (NaN off the approach)."""
    e = task_cabin()  # door facing +x
    door_x = e.x + e.front_u()
    x, y, yaw = poses[:, 0], poses[:, 1] - e.y, poses[:, 2]
    heading = np.angle(np.exp(1j * (yaw - math.pi)))  # wrapped to (-pi, pi]
    dist = x - door_x
    ok = (dist > OUTSIDE_MARGIN_M) & (np.abs(heading) < APPROACH_MAX_HEADING_RAD)
    out = np.stack([y, heading, dist], axis=1).astype(np.float32)
    out[~ok] = np.nan
    return out


def basket_labels(poses: np.ndarray, baskets: np.ndarray) -> np.ndarray:
    """poses (T, >=3) x, y, yaw; baskets (K, 2) centres -> (T, 2) basket_lateral, basket_forward of the
    nearest basket in the window [-BASKET_BEHIND_M, BASKET_AHEAD_M] ahead and within BASKET_SIDE_M
    beside the robot (NaN when none)."""
    out = np.full((len(poses), 2), np.nan, np.float32)
    if len(baskets) == 0:
        return out
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    dx = baskets[None, :, 0] - poses[:, 0:1]
    dy = baskets[None, :, 1] - poses[:, 1:2]
    fwd, lat = dx * c + dy * s, -dx * s + dy * c  # (T, K) in the robot frame
    ok = (fwd >= -BASKET_BEHIND_M) & (fwd <= BASKET_AHEAD_M) & (np.abs(lat) <= BASKET_SIDE_M)
    key = np.where(ok, fwd, np.inf)
    k = np.argmin(key, axis=1)
    rows = np.flatnonzero(np.isfinite(key[np.arange(len(poses)), k]))
    out[rows, 0] = lat[rows, k[rows]]
    out[rows, 1] = fwd[rows, k[rows]]
    return out


def task_baskets(task: str, seed: int, scenario: str | None) -> np.ndarray:
    """(K, 2) basket centres of the world that `task` builds from `seed` and `scenario`."""
    from sim.env import load_scenario
    from sim.tasks import get_task

    sc = load_scenario(task, scenario)
    t = get_task(task)(sc, np.random.default_rng(seed))
    t.build()
    return np.array([(b.x, b.y) for b in getattr(t, "baskets", [])], np.float64).reshape(-1, 2)


def _route_task(task: str) -> bool:
    from sim.tasks import TASKS
    from sim.tasks.route import RouteTask

    cls = TASKS.get(task)
    return cls is not None and issubclass(cls, RouteTask)


def episode_labels(task: str, poses: np.ndarray, seed: int | None = None, scenario: str | None = None) -> np.ndarray:
    """(T, len(LABELS)) labels of one episode of `task` (all NaN for tasks without labels); route tasks
    need the episode's `seed` (and `scenario`) to rebuild their baskets."""
    poses = np.asarray(poses, np.float64)
    if poses.ndim != 2 or poses.shape[1] < 3:
        raise DatasetError(f"poses must be (T, 4), got {poses.shape}")
    out = np.full((len(poses), len(LABELS)), np.nan, np.float32)
    if task == "elevator":
        out[:, :3] = elevator_door_labels(poses)
    elif _route_task(task) and seed is not None and seed >= 0:
        out[:, 3:5] = basket_labels(poses, task_baskets(task, seed, scenario))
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
        values = episode_labels(info.task, poses, info.seed, info.extra.get("scenario"))
        tmp = dst.with_name(f"{dst.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            np.savez(f, values=values, names=names, flip_sign=signs)
        os.replace(tmp, dst)
        counts["written"] += 1
        counts["labelled_frames"] += int(np.isfinite(values).any(axis=1).sum())
    log.info("labelled %s: %s", root, counts)
    return counts
