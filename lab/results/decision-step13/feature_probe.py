"""Does a checkpoint's pooled feature (the MLP head's input) encode where the robot is against the
elevator door? Linear probes on the approach frames of recorded `elevator_branch` episodes.

    python lab/results/decision-step13/feature_probe.py CHECKPOINT [DATASET] [EPISODES]

The checkpoint is stepped through each whole episode at its training stride (memory carried, as at
run time); the approach frames are those in the hall before the door (take-elevator, first level,
x > 0.6 m; the door's axis is y = 0, facing -x). Ridge regressions (strength chosen on training episodes held out from the fit), fitted on
70 % of the episodes and scored (R^2) on the other 30 %, predict from
  - the pooled feature (what the head sees),
  - the outputs h of memory layers #1-#3, each average-pooled to a 4 x 4 grid (where in the picture
    is kept at that grid; the head's feature is layer #3's pooled to 2 x 2),
  - the frame itself, grey and average-pooled to as many numbers as the feature has (a baseline
    that keeps where things are in the picture),
three targets: the lateral offset y, the heading error (yaw - pi), and the expert's yaw-rate label.
Also printed: the R^2 of the head's own yaw-rate output on the label over the same test frames.
"""

from __future__ import annotations

import sys

import numpy as np
import torch

from controller.base import Head
from controller.checkpoint import load_checkpoint
from controller.preprocess import normalize, resize_uint8, to_unit
from sim.recorder import iter_episodes


def approach_mask(modes: np.ndarray, poses: np.ndarray, x_max: float = np.inf) -> np.ndarray:
    """Frames of the approach: take-elevator, first level, 0.6 m < x < x_max (the door at x = 0)."""
    return (modes == 3) & (poses[:, 3] < 1.5) & (poses[:, 0] > 0.6) & (poses[:, 0] < x_max)


def heading_error(yaw: np.ndarray) -> np.ndarray:
    """Yaw against facing the door (-x), wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * (yaw - np.pi)))


def held_out(episode: np.ndarray) -> np.ndarray:
    """True for the frames of the 30 % of episodes (seeded) that are scored, not fitted."""
    eps = np.unique(episode)
    held = np.random.default_rng(0).choice(eps, size=max(1, round(0.3 * len(eps))), replace=False)
    return np.isin(episode, held)


def collect(checkpoint: str, dataset: str, episodes: int) -> dict[str, np.ndarray]:
    model, meta = load_checkpoint(checkpoint)
    model.eval()
    stride = int(meta.get("data", {}).get("stride", 1))
    head = next(m for m in model.modules() if isinstance(m, Head))
    captured: list[np.ndarray] = []
    hook = head.register_forward_pre_hook(lambda _m, args: captured.append(args[0].detach().float().numpy()))
    rows: dict[str, list] = {k: [] for k in ("feat", "h1", "h2", "h3", "pix", "y", "heading", "head", "label", "episode")}
    try:
        with torch.inference_mode():
            for e, ep in enumerate(iter_episodes(dataset)):
                if e >= episodes:
                    break
                state = model.init_state(1)
                model.begin_sequence()
                frames = resize_uint8(ep.frames[::stride], model.config.image_size)
                poses, modes, acts = ep.poses[::stride], ep.modes[::stride], ep.actions[::stride]
                keep = approach_mask(modes, poses)
                for frame, mode, pose, act, k in zip(frames, modes, poses, acts, keep):
                    x = normalize(to_unit(torch.from_numpy(frame))).view(1, 1, 3, *frame.shape[:2])
                    captured.clear()
                    out, state = model.step(x, int(mode), state)
                    if k:
                        feat = captured[-1][0]
                        rows["feat"].append(feat)
                        for j in range(3):  # the memory layers' outputs h, average-pooled to 4 x 4 cells
                            h = state[2 * j]
                            rows[f"h{j + 1}"].append(torch.nn.functional.adaptive_avg_pool2d(h, 4).flatten().numpy())
                        grey = frame.astype(np.float32).mean(axis=2)
                        rows["pix"].append(_pool_to(grey, feat.size))
                        rows["y"].append(pose[1])
                        rows["head"].append(float(out[0, 1]))
                        rows["label"].append(float(act[1]))
                        rows["heading"].append(heading_error(pose[2]))
                        rows["episode"].append(e)
    finally:
        hook.remove()
    return {k: np.asarray(v, dtype=np.float64) for k, v in rows.items()}


def _pool_to(img: np.ndarray, n: int) -> np.ndarray:
    """Average-pool a square image to about n numbers (side sqrt(n))."""
    side = max(1, round(np.sqrt(n)))
    h = img.shape[0] // side * side
    return img[:h, :h].reshape(side, h // side, side, h // side).mean(axis=(1, 3)).ravel()


def ridge_r2(X: np.ndarray, y: np.ndarray, fit: np.ndarray, score: np.ndarray, lam: float) -> float:
    """R^2 on the `score` rows of a ridge regression fitted on the `fit` rows (features standardized)."""
    mu, sd = X[fit].mean(0), X[fit].std(0) + 1e-6
    Z = (X - mu) / sd
    Zf, yf = Z[fit], y[fit]
    w = np.linalg.solve(Zf.T @ Zf + lam * np.eye(Z.shape[1]), Zf.T @ (yf - yf.mean()))
    res = y[score] - (Z[score] @ w + yf.mean())
    return 1.0 - float(res @ res) / float(((y[score] - y[score].mean()) ** 2).sum())


def probe(X: np.ndarray, y: np.ndarray, episode: np.ndarray, train: np.ndarray) -> float:
    """Test R^2, the ridge strength chosen on a fifth of the training episodes held out from the fit."""
    tr_eps = np.unique(episode[train])
    inner = np.isin(episode, np.random.default_rng(1).choice(tr_eps, max(1, len(tr_eps) // 5), replace=False))
    lam = max((1.0, 10.0, 100.0, 1000.0), key=lambda a: ridge_r2(X, y, train & ~inner, train & inner, a))
    return ridge_r2(X, y, train, ~train, lam)


def main(checkpoint: str, dataset: str = "runs/repro-small/data/s9-elevator-branch", episodes: int = 100) -> None:
    d = collect(checkpoint, dataset, episodes)
    eps = np.unique(d["episode"])
    train = ~held_out(d["episode"])
    print(f"{checkpoint}: {len(d['y'])} approach frames of {len(eps)} episodes "
          f"({train.sum()} fit, {(~train).sum()} scored); feature {d['feat'].shape[1]}-d")
    print(f"  std: y {d['y'].std():.3f} m, heading {d['heading'].std():.3f} rad, label {d['label'].std():.3f} rad/s")
    for target in ("y", "heading", "label"):
        scores = []
        for name in ("feat", "h1", "h2", "h3", "pix"):
            scores.append(f"{name} R^2 {probe(d[name], d[target], d['episode'], train):.2f}")
        print(f"  {target:8s} " + ", ".join(scores))
    y, h = d["label"][~train], d["head"][~train]
    r2 = 1.0 - float(((y - h) ** 2).sum()) / float(((y - y.mean()) ** 2).sum())
    print(f"  the head's own yaw rate on the label: R^2 {r2:.2f}, correlation {np.corrcoef(y, h)[0, 1]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1], *sys.argv[2:3], *(int(a) for a in sys.argv[3:4]))
