"""The yaw-rate labels an elevator rung's data holds where the learners fail: x in [1.75, 2.6] m on floor 1.

    python lab/results/elevator-entrance/approach_labels.py DATASET [DATASET ...] [--checkpoint CKPT [--episodes N]]

Per dataset folder (sim collect output): the frames recorded in the window (every recorded frame is a
training frame, stride aside), the share whose label |yaw rate| exceeds 0.1 and 0.2 rad/s, and the 95th
percentile of the robot's |y| off the door's axis there. With --checkpoint, the learner is stepped on the
first N episodes' recorded frames (every `stride`-th, as it trained) from each episode's start, and the
least-squares slope of its yaw rate on the label's in the window is printed (1: it fits the labels of its
own training data there; 0: it ignores them). lab/results/elevator-entrance/frames.py shows the same slope
where the learner drives.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from frames import slope  # noqa: E402

WINDOW = (1.75, 2.6)


def window(root: Path) -> tuple[np.ndarray, np.ndarray]:
    """Label yaw rates and |y| of the frames in the window, over the folder's episodes."""
    yaws, ys = [], []
    for f in sorted((root / "episodes").glob("*.npz")):
        with np.load(f) as d:
            poses, actions = d["poses"], d["actions"]
        m = (poses[:, 3] == 1.0) & (poses[:, 0] >= WINDOW[0]) & (poses[:, 0] <= WINDOW[1])
        yaws.append(actions[m, 1])
        ys.append(np.abs(poses[m, 1]))
    return np.concatenate(yaws), np.concatenate(ys)


def fitted(policy, root: Path, episodes: int, stride: int) -> np.ndarray:
    """(learner yaw, label yaw) at the policy steps in the window, the learner fed the recorded frames."""
    pairs = []
    for f in sorted((root / "episodes").glob("*.npz"))[:episodes]:
        with np.load(f) as d:
            poses, actions, modes = d["poses"], d["actions"], d["modes"]
            last = int(np.max(np.nonzero((poses[:, 3] == 1.0) & (poses[:, 0] >= WINDOW[0]))[0], initial=-1))
            frames = d["frames"][: last + 1]
        policy.reset()
        for i in range(0, last + 1, stride):
            cmd = policy.step(frames[i], int(modes[i]))
            if poses[i, 3] == 1.0 and WINDOW[0] <= poses[i, 0] <= WINDOW[1]:
                pairs.append((float(cmd.yaw_rate), float(actions[i, 1])))
    return np.array(pairs).reshape(-1, 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("datasets", nargs="+", type=Path)
    ap.add_argument("--checkpoint", type=Path)
    ap.add_argument("--episodes", type=int, default=20, help="episodes per dataset the learner is fed (default 20)")
    ap.add_argument("--stride", type=int, default=2, help="frames between policy steps (the training stride, 2)")
    args = ap.parse_args()
    policy = None
    if args.checkpoint is not None:
        import torch

        from controller import Policy

        torch.set_num_threads(1)
        policy = Policy.load(args.checkpoint)
    for p in args.datasets:
        yaw, y = window(p)
        a = np.abs(yaw)
        print(f"{p}: {len(yaw)} frames in x in [{WINDOW[0]}, {WINDOW[1]}] m; label |yaw| mean {a.mean():.3f} rad/s, "
              f"> 0.1: {100 * np.mean(a > 0.1):.1f} %, > 0.2: {100 * np.mean(a > 0.2):.1f} %; "
              f"|y| 95th percentile {np.percentile(y, 95):.2f} m")
        if policy is not None:
            pr = fitted(policy, p, args.episodes, args.stride)
            print(f"  {args.checkpoint} on its first {args.episodes} episodes' frames: {len(pr)} policy steps in the "
                  f"window, learner yaw rate = {slope(pr[:, 0], pr[:, 1]):.2f} x the label's (learner |yaw| mean {np.abs(pr[:, 0]).mean():.2f})")


if __name__ == "__main__":
    main()
