"""CI-size learnability: a cue seen, then hidden, decides a later steering command.

Guards the training recipe (configs/train/recipe.yaml: whole-window BPTT, AdamW, warmup + cosine)
and the memory cells: the default `decision` (shrunk to 32 px, width 0.125) must learn the task in
a small budget, and the same budget leaves the memory-less ablation at chance (controller/synthetic.py).
"""

from __future__ import annotations

from dataclasses import fields

import pytest
import torch

from controller.config import IMAGENET_MEAN, IMAGENET_STD
from controller.errors import ConfigError
from controller.synthetic import CueBatch, CueTask, cue_batch, learnability

SEED = 0
UPDATES = 120  # batches of 32 sequences, one whole-window update each


def _unit(frames: torch.Tensor) -> torch.Tensor:
    """Normalized (..., 3, H, W) back to pixels in [0, 1]."""
    return frames * torch.tensor(IMAGENET_STD).view(3, 1, 1) + torch.tensor(IMAGENET_MEAN).view(3, 1, 1)


def test_cue_batches_are_deterministic_and_hide_the_cue_after_the_cue_steps():
    task = CueTask()
    a = cue_batch(task, 8, torch.Generator().manual_seed(3), balanced=True)
    b = cue_batch(task, 8, torch.Generator().manual_seed(3), balanced=True)
    for f in fields(CueBatch):
        assert torch.equal(getattr(a, f.name), getattr(b, f.name)), f.name
    t, s, d = task.steps, task.image_size, task.decision_steps
    assert a.frames.shape == (8, t, 1, 3, s, s) and a.modes.shape == (8, t) and a.targets.shape == (8, t, 2)
    assert float(a.side.sum()) == 0.0  # balanced: 4 left, 4 right
    assert torch.all(a.targets[..., 0] == task.velocity)
    assert torch.equal(a.targets[:, -d:, 1], a.side.view(8, 1).expand(8, d))
    assert torch.all(a.targets[:, :-d, 1] == 0)
    assert torch.all(a.weights[:, -d:] == 1) and torch.all(a.weights[:, :-d] == task.rest_weight)
    # out of the noise band around grey: the cue, on its side, in the cue steps; later only the marker
    odd = ((_unit(a.frames[:, :, 0]) - 0.5).abs() > task.noise + 1e-4).any(dim=2)  # (B, T, H, W)
    half = s // 2
    for i in range(8):
        cue = odd[i, : task.cue_steps]
        assert cue.any()
        on, off = (cue[..., :half], cue[..., half:]) if a.side[i] > 0 else (cue[..., half:], cue[..., :half])
        assert on.any() and not off.any()
        marker = max(2, s // 8)
        assert not odd[i, task.cue_steps :, marker:].any()  # nothing tells the side after the cue
        assert not odd[i, task.cue_steps : t - d, :marker].any()
        assert odd[i, t - d :, :marker].all()  # the decide-now marker, the same for both sides
    with pytest.raises(ConfigError, match="gap"):
        CueTask(steps=5)


def test_decision_learns_to_keep_the_cue_through_the_gap():
    r = learnability("decision", updates=UPDATES, seed=SEED)
    assert r.accuracy >= 0.95, r


def test_memoryless_ablation_stays_at_chance_with_the_same_budget():
    r = learnability("decision-no-memory", updates=UPDATES, seed=SEED)
    assert r.accuracy <= 0.7, r
