"""A synthetic memory task (a cue is seen, then hidden, and decides a later command) and a learnability probe.

The task, one sequence of `steps` frames (B, T, V=1, 3, H, W), ImageNet-normalized like training batches:

    steps [0, cue_steps)            grey noise + a square of a random colour in the left or right half (the cue)
    steps [cue_steps, T - decide)   grey noise only (the gap)
    steps [T - decide, T)           grey noise + a white bar along the top (`marker`, the same for both
                                    sides: "decide now"); the target steering is +1 (cue left) or -1 (right)

The velocity target is `velocity` at every step, the steering target 0 before the decision steps.
The weights are 1 on the decision steps and `rest_weight` elsewhere, so every TBPTT window has
a loss. Nothing in a frame after the cue tells its side, so a model without memory is at chance;
with the defaults the gap (7 steps) is longer than any feed-forward window (`mf-cnn` stacks 5 frames).

`learnability` trains a registered model on fresh sequences with the project's exact TBPTT and
returns the share of held-out sequences it decides right: a CI-size guard of the training recipe
and the memory cells (tests/controller/test_controller_learnability.py).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

from controller.config import _check
from controller.errors import ConfigError
from controller.preprocess import normalize
from controller.registry import build_model
from controller.schedule import cosine_lr
from controller.tbptt import sequence_loss, tbptt_batch

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CueTask:
    """The task's shape: frame side, sequence length, cue and decision steps, targets and noise.

    rest_weight: loss weight of the steps before the decision steps; marker: draw the decision
    marker (without it and with rest_weight > 0 a model must count steps to know when to steer);
    noise: half-width of the uniform pixel noise around grey 0.5 (pixels in [0, 1] before
    normalization); cue_size: side of the cue square in pixels (0: 3/8 of the frame side);
    mode: the mode index every step carries (the decision cell of that mode does the work).
    """

    image_size: int = 32
    steps: int = 12
    cue_steps: int = 2
    decision_steps: int = 3
    velocity: float = 0.5
    rest_weight: float = 0.25
    marker: bool = True
    noise: float = 0.2
    cue_size: int = 0
    mode: int = 0

    def __post_init__(self) -> None:
        _check(self.image_size >= 16, "image_size", self.image_size, "expected >= 16")
        _check(self.cue_steps >= 1 and self.decision_steps >= 1 and self.gap >= 1, "steps", self.steps,
               f"with cue_steps={self.cue_steps} and decision_steps={self.decision_steps}: expected at least "
               "one cue step, one gap step and one decision step")
        _check(0 <= self.noise <= 0.5, "noise", self.noise, "expected 0 <= noise <= 0.5")
        _check(0 <= self.cue_size <= self.image_size // 2, "cue_size", self.cue_size, "expected 0..image_size // 2")
        _check(self.rest_weight >= 0, "rest_weight", self.rest_weight, "expected >= 0")

    @property
    def gap(self) -> int:
        """Steps between the last cue frame and the first decision step."""
        return self.steps - self.cue_steps - self.decision_steps

    @property
    def span(self) -> int:
        """Steps from the first cue frame to the last decision step: the k2 that lets every decision's
        gradient reach the cue (TBPTT's loss at step t reaches steps t-k2+1..t)."""
        return self.steps


@dataclass(frozen=True)
class CueBatch:
    """frames (B, T, 1, 3, H, W) normalized, modes (B, T) int64, targets (B, T, 2), weights (B, T),
    side (B,) +1 for a cue on the left, -1 on the right (the sign of the decision steering)."""

    frames: Tensor
    modes: Tensor
    targets: Tensor
    weights: Tensor
    side: Tensor


def cue_batch(task: CueTask, batch: int, generator: torch.Generator, balanced: bool = False) -> CueBatch:
    """`batch` sequences of `task` drawn with `generator` (deterministic for a given seed).

    balanced: exactly half the sequences (rounded down) have the cue on the left, in random
    order, so that a constant output scores exactly 50 % (for evaluation).
    """
    b, t, s = batch, task.steps, task.image_size
    if balanced:
        side = torch.where(torch.arange(b) < b // 2, 1.0, -1.0)[torch.randperm(b, generator=generator)]
    else:
        side = torch.randint(0, 2, (b,), generator=generator).float() * 2 - 1
    unit = 0.5 + task.noise * (2 * torch.rand(b, t, 3, s, s, generator=generator) - 1)
    size = task.cue_size or s * 3 // 8
    half = s // 2
    colour = torch.randint(0, 2, (b, 3), generator=generator).float()  # a corner of the RGB cube
    col = torch.randint(0, half - size + 1, (b,), generator=generator) + torch.where(side > 0, 0, half)
    row = torch.randint(0, s - size + 1, (b,), generator=generator)
    for i in range(b):
        r, c = int(row[i]), int(col[i])
        unit[i, : task.cue_steps, :, r : r + size, c : c + size] = colour[i].view(1, 3, 1, 1)
    if task.marker:
        unit[:, t - task.decision_steps :, :, : max(2, s // 8)] = 1.0
    targets = torch.zeros(b, t, 2)
    targets[..., 0] = task.velocity
    decide = slice(t - task.decision_steps, t)
    targets[:, decide, 1] = side.view(b, 1)
    weights = torch.full((b, t), float(task.rest_weight))
    weights[:, decide] = 1.0
    modes = torch.full((b, t), int(task.mode), dtype=torch.long)
    return CueBatch(normalize(unit).unsqueeze(2), modes, targets, weights, side)


@torch.no_grad()
def decision_accuracy(model: nn.Module, data: CueBatch, task: CueTask) -> float:
    """Share of sequences whose steering has the cue's sign at every decision step (model in eval mode,
    each sequence from the zero state)."""
    model.eval()
    model.begin_sequence()
    b = data.modes.shape[0]
    out, _, _ = model(data.frames, data.modes, model.init_state(b))
    steer = out[:, task.steps - task.decision_steps :, 1]
    right = (torch.sign(steer) == data.side.view(b, 1)).all(dim=1)
    return float(right.float().mean())


@dataclass(frozen=True)
class LearnabilityResult:
    """accuracy: share of held-out sequences decided right (0.5 is chance); loss: held-out weighted
    MSE; train_loss: the mean training loss of the last tenth of the batches; updates: optimizer
    steps done; seconds: wall time of training and evaluation."""

    model: str
    accuracy: float
    loss: float
    train_loss: float
    updates: int
    seconds: float


def learnability(
    model_name: str,
    *,
    updates: int,
    seed: int,
    task: CueTask | None = None,
    batch_size: int = 32,
    lr: float = 1e-2,
    warmup: int = 10,
    weight_decay: float = 5e-4,
    grad_clip: float = 10.0,
    k1: int | None = None,
    k2: int | None = None,
    eval_sequences: int = 256,
    model_overrides: dict[str, Any] | None = None,
) -> LearnabilityResult:
    """Train `model_name` for `updates` optimizer steps on fresh cue sequences; evaluate on held-out ones.

    The model is `build_model(model_name, "default", image_size=task.image_size, width=0.125,
    **model_overrides)`, dropout as configured. Training: `tbptt_batch` with AdamW (the paper's
    weight decay) and gradient clipping at `grad_clip` (as controller.train does); every TBPTT
    iteration is one update, so a batch of T steps gives ceil(T / k1) of them (`updates` is
    rounded up to whole batches). The LR follows the recipe's rule (controller.schedule.cosine_lr):
    a linear warmup over `warmup` updates to `lr`, a half cosine to 0 at `updates`. Measured at batch 32 and 120 updates: a constant 3e-3 left
    some seeds without the memory solution; a constant 6e-3 found it but some seeds lost it again
    for a while (accuracy 1.0 -> 0.52 -> 1.0); the decay keeps what was found.

    k1 and k2 default to `task.span` (the sequence length): whole-window BPTT, the budget recipe's
    TBPTT(L, L) (configs/train/recipe.yaml), one update per batch whose gradient reaches from every
    decision back to the cue. Exact TBPTT with k1 < k2 (the paper's) is there to compare: TBPTT(4, 12)
    learns it too. A k2 shorter than the span mostly fails, but not always: a cell that learns to
    hold the cue over k2 steps may hold it longer with the same weights (TBPTT(4, 4): accuracy
    0.48-0.91 over 17 seeds), so this task is no exact test of the k2 reach (test_controller_train
    has that).

    Deterministic for a given seed on one thread: weights, dropout and data come from `seed`
    (the caller's global RNG state is restored afterwards). The caller sets torch's thread count.
    """
    task = task or CueTask()
    k2 = k2 or task.span
    k1 = k1 or k2
    if updates < 1:
        raise ConfigError(f"updates={updates!r}: expected >= 1")
    if k1 < 1 or k2 < 1:
        raise ConfigError(f"k1={k1!r}, k2={k2!r}: expected >= 1")
    per_batch = math.ceil(task.steps / k1)
    overrides = {"image_size": task.image_size, "width": 0.125, **(model_overrides or {})}
    start = time.perf_counter()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = build_model(model_name, "default", **overrides)
        gen = torch.Generator().manual_seed(seed)
        opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
        done = 0
        losses: list[float] = []

        def step() -> None:
            nonlocal done
            for g in opt.param_groups:
                g["lr"] = cosine_lr(lr, min(done, updates), updates, warmup)
            nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
            opt.step()
            opt.zero_grad(set_to_none=True)
            done += 1

        model.train()
        while done < updates:
            data = cue_batch(task, batch_size, gen)
            total, count = tbptt_batch(model, data.frames, data.modes, data.targets, data.weights, k1, k2, step)
            losses.append(total / max(count, 1.0))
            if len(losses) % 50 == 0:
                log.debug("%s: %d updates, loss %.4f", model_name, done, losses[-1])
        held_out = cue_batch(task, eval_sequences, torch.Generator().manual_seed(seed + 1_000_003), balanced=True)
        accuracy = decision_accuracy(model, held_out, task)
        s, n = sequence_loss(model, held_out.frames, held_out.modes, held_out.targets, held_out.weights)
    tail = losses[-max(1, len(losses) // 10) :]
    result = LearnabilityResult(
        model=model_name,
        accuracy=accuracy,
        loss=s / max(n, 1.0),
        train_loss=sum(tail) / len(tail),
        updates=done,
        seconds=time.perf_counter() - start,
    )
    log.info(
        "learnability %s: accuracy %.3f, held-out loss %.4f after %d updates (%d per batch), %.1f s",
        model_name,
        result.accuracy,
        result.loss,
        done,
        per_batch,
        result.seconds,
    )
    return result
