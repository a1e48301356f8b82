"""Learning-rate schedules as pure functions of the training position.

Two rules (`TrainConfig.lr_rule`):

- `paper`: LR = base_lr x batch_size x k2, divided by 1 / lr_gamma at the `lr_milestones`
  fractions of the epochs (the paper's rule, made for 200 epochs);
- `cosine`: the peak `lr` (from an LR range test, `controller.lr_range`), reached by a linear
  warmup over `warmup_updates` and decayed along a half cosine to `min_lr_ratio x lr` at
  `max_updates` (the rule for a budget counted in updates), or earlier by training minutes
  (`lr_horizon_minutes`).

The LR is computed from (epoch, updates, training minutes) alone, so a resumed run needs no
scheduler state.
"""

from __future__ import annotations

import math


def paper_lr(peak: float, epoch: int, milestones: list[int], gamma: float) -> float:
    """The paper's step decay: `peak` x gamma^(number of milestones <= epoch); epoch counts from 0."""
    return peak * gamma ** sum(1 for m in milestones if epoch >= m)


def cosine_lr(peak: float, update: float, total: int, warmup: int = 0, min_ratio: float = 0.0) -> float:
    """Linear warmup to `peak` over `warmup` updates, then a half cosine to `min_ratio x peak` at
    `total`; `update` counts the updates done before this one (0 for the first)."""
    if warmup > 0 and update < warmup:
        return peak * (update + 1) / warmup
    span = max(1, total - warmup)
    frac = min(1.0, (update - warmup) / span)
    return peak * (min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + math.cos(math.pi * frac)))
