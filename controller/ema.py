"""An exponential moving average of a model's weights: the policy a training run with `ema_decay` keeps.

After every optimizer update the average moves towards the trained weights by 1 - d, with d ramping
up as (1 + n) / (10 + n) to `decay` over the first updates n (so a warm-started run's average leaves
its start quickly); buffers are copied. The average is the policy the run validates, evaluates and
saves; the trained weights go on learning beside it.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


class Ema:
    """The moving average of `model`'s weights (`Ema.model`, in eval mode, without gradients)."""

    def __init__(self, model: nn.Module, decay: float, updates: int = 0) -> None:
        if not 0 < decay < 1:
            raise ValueError(f"Ema decay = {decay!r}: expected a number in (0, 1)")
        self.decay, self.updates = decay, updates
        self.model = copy.deepcopy(model).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)

    def rate(self) -> float:
        """The decay of the next update."""
        n = self.updates + 1
        return min(self.decay, (1 + n) / (10 + n))

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        """One step towards `model`'s weights (call after each optimizer update)."""
        d = self.rate()
        avg = list(self.model.parameters())
        torch._foreach_lerp_(avg, [p.detach() for p in model.parameters()], 1.0 - d)
        for b_avg, b in zip(self.model.buffers(), model.buffers(), strict=True):
            b_avg.copy_(b)
        self.updates += 1
