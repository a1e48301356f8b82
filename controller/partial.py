"""Fine-tuning some modes only: every weight frozen but the memory cells (and head branches) of chosen modes.

A multimodal controller keeps one memory cell per mode in each memory layer. Training only the cells
of, say, `take-elevator` on new data changes nothing the other modes compute: the shared CNN, its
BatchNorm statistics, the other cells and a shared head stay as they were, so their behaviour is
kept exactly while the one mode is trained for as long as it needs.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from controller.base import Head
from controller.cell import MemoryLayer
from controller.errors import ConfigError
from core.modes import Mode


def mode_indices(labels) -> list[int]:
    """Mode labels (`take-elevator`, ...) -> their integer codes; ConfigError naming the valid labels."""
    try:
        return sorted({int(Mode.parse(v)) for v in labels})
    except ValueError as e:
        raise ConfigError(f"trainable_modes: {e}") from e


def freeze_except_modes(model: nn.Module, modes: list[int]) -> list[nn.Parameter]:
    """Freeze every parameter of `model` but the per-mode cells and head branches of `modes`.

    Returns the trainable parameters. ConfigError when the model has no per-mode part for them (a
    shared memory and an unbranched head: the modes share every weight).
    """
    for p in model.parameters():
        p.requires_grad_(False)
    keep: list[nn.Parameter] = []
    for mod in model.modules():
        if isinstance(mod, MemoryLayer) and len(mod.cells) > 1:
            for m in modes:
                keep += list(mod.cells[m].parameters())
        if isinstance(mod, Head) and mod.branches > 1:
            for m in modes:
                keep += list(mod.fc2[m].parameters())
    if not keep:
        raise ConfigError(
            f"trainable_modes: {type(model).__name__} has no per-mode weights (no per-mode memory cells or head "
            "branches); train it whole (leave trainable_modes unset)"
        )
    for p in keep:
        p.requires_grad_(True)
    return keep


def freeze_norm_stats(model: nn.Module) -> None:
    """BatchNorm layers to eval mode (running statistics frozen); call after `model.train()`."""
    for mod in model.modules():
        if isinstance(mod, nn.modules.batchnorm._BatchNorm):
            mod.eval()


def mode_mask(weights: Tensor, modes: Tensor, keep: list[int]) -> Tensor:
    """weights (B, T) with the frames of other modes than `keep` set to 0; modes (B, T) int."""
    return weights * torch.isin(modes, torch.tensor(keep, dtype=modes.dtype)).to(weights.dtype)


__all__ = ["freeze_except_modes", "freeze_norm_stats", "mode_indices", "mode_mask"]
