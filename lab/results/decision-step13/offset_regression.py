"""Is the robot's offset from the elevator door's axis in the picture at all? A CNN of the controller's
backbone (no memory, fresh weights) trained by plain supervised regression on single approach frames
to predict the lateral offset y and the heading error, at two input sizes.

    python lab/results/decision-step13/offset_regression.py [DATASET] [EPOCHS] [SIZES]

Approach frames as in feature_probe.py (take-elevator, first level, x > 0.6 m, every 2nd frame) of
the dataset's episodes; 70 % of the episodes train, 30 % are scored (R^2 per target). SIZES is a
comma list of input sizes (default 64,112). Prints, after each epoch, R^2 on the training and the test frames, and on the test frames within
2.5 m of the door the RMSE against predicting the axis (y 0, heading 0).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch
from feature_probe import approach_mask, heading_error, held_out  # this folder's script, beside it
from torch import nn

from controller.config import ModelConfig
from controller.decision import DecisionBackbone
from controller.preprocess import normalize, resize_uint8, to_unit
from sim.recorder import iter_episodes


def approach_frames(dataset: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(frames (N, 112, 112, 3) uint8, targets (N, 2): y and heading error, episode index (N,), x (N,))."""
    frames, targets, eps, xs = [], [], [], []
    for e, ep in enumerate(iter_episodes(dataset)):
        f, m, p = ep.frames[::2], ep.modes[::2], ep.poses[::2]
        keep = approach_mask(m, p)
        frames.append(f[keep])
        targets.append(np.stack([p[keep, 1], heading_error(p[keep, 2])], axis=1))
        eps.append(np.full(int(keep.sum()), e))
        xs.append(p[keep, 0])
    return np.concatenate(frames), np.concatenate(targets).astype(np.float32), np.concatenate(eps), np.concatenate(xs)


def run(frames: np.ndarray, targets: np.ndarray, near: np.ndarray, train: np.ndarray, size: int, epochs: int) -> None:
    """Train one regressor at `size` and print its scores per epoch; `near` marks the frames within
    2.5 m of the door."""
    torch.manual_seed(0)
    x = normalize(to_unit(torch.from_numpy(resize_uint8(frames, size)))).float()
    mu, sd = targets[train].mean(0), targets[train].std(0)
    t = torch.from_numpy((targets - mu) / sd)
    backbone = DecisionBackbone(ModelConfig(image_size=size, memory_layers=()))
    net = nn.Sequential(PooledBackbone(backbone), nn.Linear(backbone.features, 2))
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-4)
    tr, te = np.flatnonzero(train), np.flatnonzero(~train)
    rng = np.random.default_rng(0)
    for epoch in range(epochs):
        net.train()
        t0 = time.perf_counter()
        order = rng.permutation(tr)
        for i in range(0, len(order), 64):
            b = order[i : i + 64]
            loss = ((net(x[b]) - t[b]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        net.eval()
        r2 = {name: _r2(net, x, t, idx) for name, idx in (("train", tr), ("test", te))}
        near_te = te[near[te]]
        rmse = _rmse(net, x, t, near_te) * sd
        base = np.sqrt((targets[near_te] ** 2).mean(0))  # predicting the axis, heading 0
        print(f"  {size}x{size} epoch {epoch + 1}: R^2 y / heading: "
              + ", ".join(f"{k} {v[0]:.2f} / {v[1]:.2f}" for k, v in r2.items())
              + f"; within 2.5 m of the door, RMSE y {rmse[0]:.3f} m (predicting 0: {base[0]:.3f}),"
              f" heading {rmse[1]:.3f} rad ({base[1]:.3f}) ({time.perf_counter() - t0:.0f} s)", flush=True)


def _predict(net: nn.Module, x: torch.Tensor, idx: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return torch.cat([net(x[idx[i : i + 256]]) for i in range(0, len(idx), 256)]).numpy()


def _r2(net: nn.Module, x: torch.Tensor, t: torch.Tensor, idx: np.ndarray) -> np.ndarray:
    y, pred = t[idx].numpy(), _predict(net, x, idx)
    return 1 - ((y - pred) ** 2).sum(0) / ((y - y.mean(0)) ** 2).sum(0)


def _rmse(net: nn.Module, x: torch.Tensor, t: torch.Tensor, idx: np.ndarray) -> np.ndarray:
    """Root mean squared error in standardized units (the targets' means subtracted)."""
    return np.sqrt(((t[idx].numpy() - _predict(net, x, idx)) ** 2).mean(0))


class PooledBackbone(nn.Module):
    """(N, 3, H, W) -> pooled features (N, F) through the backbone's stages (no memory layers)."""

    def __init__(self, backbone: DecisionBackbone) -> None:
        super().__init__()
        self.backbone = backbone

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z, _ = self.backbone.prefix(x)
        return self.backbone.pool(z).flatten(1)


def main(dataset: str = "runs/repro-small/data/s9-elevator-branch", epochs: int = 8, sizes: str = "64,112") -> None:
    torch.set_num_threads(2)
    frames, targets, eps, xs = approach_frames(dataset)
    train = ~held_out(eps)
    print(f"{len(frames)} approach frames of {len(np.unique(eps))} episodes ({train.sum()} train, {(~train).sum()} test); "
          f"std y {targets[:, 0].std():.3f} m, heading {targets[:, 1].std():.3f} rad")
    for size in (int(s) for s in sizes.split(",")):
        run(frames, targets, xs < 2.5, train, size, epochs)


if __name__ == "__main__":
    main(*sys.argv[1:2], *(int(a) for a in sys.argv[2:3]), *sys.argv[3:4])
