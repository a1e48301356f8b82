"""Experiment knobs around the core training loop, behind one interface (`TrainHooks`).

The core loop (controller.train) asks the hooks which parameters train and in which optimizer
groups, how a batch's frames are weighed, which auxiliary loss to add, how the model is put in
training mode and which modes the validation counts. `hooks_for(cfg)` picks the knobs a
TrainConfig turns on; with none it is the plain run (every weight trained, every frame weighed as
recorded, no auxiliary loss):

- `TrainModes` (trainable_modes): only the chosen modes' memory cells and head branches train,
  BatchNorm statistics frozen, the loss and the validation over those modes' frames (controller.partial);
- `YawEmphasis` (yaw_emphasis): a frame's loss weight times 1 + k |yaw-rate label|;
- `AuxHead` (aux_targets, aux_weight, aux_lr_factor): an auxiliary head learns privileged labels.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from torch import Tensor, nn

from controller.config import ModelConfig
from controller.dataset import FrameStore
from controller.errors import ConfigError
from controller.partial import freeze_except_modes, freeze_norm_stats, mode_mask
from controller.sampler import Batch
from controller.train_config import TrainConfig

ParamGroups = list[dict[str, Any]]


class Knob:
    """One experiment knob; every method here leaves the run as it is."""

    aux_targets: tuple[str, ...] = ()

    def model_config(self, mcfg: ModelConfig) -> ModelConfig:
        return mcfg

    def report(self, store: FrameStore) -> dict[str, Any]:
        return {}

    def params(self, model: nn.Module, params: list[nn.Parameter]) -> list[nn.Parameter]:
        return params

    def param_groups(self, model: nn.Module, groups: ParamGroups) -> ParamGroups:
        return groups

    def train_mode(self, model: nn.Module) -> None:
        pass

    def weights(self, batch: Batch, w: Tensor) -> Tensor:
        return w

    def aux(self, batch: Batch) -> tuple[Tensor, float] | None:
        return None

    def validates(self, mode: int) -> bool:
        return True


class TrainModes(Knob):
    """Train the per-mode cells and head branches of `modes` alone, on those modes' frames."""

    def __init__(self, modes: list[int]) -> None:
        self.modes = modes

    def params(self, model: nn.Module, params: list[nn.Parameter]) -> list[nn.Parameter]:
        return freeze_except_modes(model, self.modes)

    def train_mode(self, model: nn.Module) -> None:
        freeze_norm_stats(model)

    def weights(self, batch: Batch, w: Tensor) -> Tensor:
        return mode_mask(w, batch.modes, self.modes)

    def validates(self, mode: int) -> bool:
        return mode in self.modes  # a sequence holds one mode: the others' frames would count 0


class YawEmphasis(Knob):
    """Each training frame's loss weight times 1 + k |yaw-rate label| (scaled); validation unweighted."""

    def __init__(self, k: float) -> None:
        self.k = k

    def weights(self, batch: Batch, w: Tensor) -> Tensor:
        return w * (1.0 + self.k * batch.targets[..., 1].abs())


class AuxHead(Knob):
    """The model's auxiliary head learns the labels `names` (weight `weight` in the loss, its own
    learning rate `lr_factor` x the model's: a fresh head sends noise back at the model's rate)."""

    def __init__(self, names: tuple[str, ...], weight: float, lr_factor: float) -> None:
        self.aux_targets, self.weight, self.lr_factor = names, weight, lr_factor

    def model_config(self, mcfg: ModelConfig) -> ModelConfig:
        n = len(self.aux_targets)
        if mcfg.aux_outputs not in (0, n):
            raise ConfigError(
                f"model aux_outputs={mcfg.aux_outputs} but train.aux_targets names {n} "
                f"labels {list(self.aux_targets)}; drop model.aux_outputs (it follows aux_targets)"
            )
        return mcfg.replace(aux_outputs=n)

    def report(self, store: FrameStore) -> dict[str, Any]:
        return {"aux": {
            name: {"scale": float(store.aux_scale[j]), "labelled_frames": int(np.isfinite(store.aux[:, j]).sum())}
            for j, name in enumerate(self.aux_targets)
        }}

    def param_groups(self, model: nn.Module, groups: ParamGroups) -> ParamGroups:
        head = {id(q) for q in model.aux_head.parameters()} if getattr(model, "aux_head", None) is not None else set()
        rest = [{**g, "params": [q for q in g["params"] if id(q) not in head]} for g in groups]
        aux = [q for g in groups for q in g["params"] if id(q) in head]
        return [*rest, {"params": aux, "lr_factor": self.lr_factor}] if aux else rest

    def aux(self, batch: Batch) -> tuple[Tensor, float] | None:
        return batch.aux, self.weight


class TrainHooks:
    """The knobs of a run, applied in order (none: the plain run)."""

    def __init__(self, knobs: Sequence[Knob] = ()) -> None:
        self.knobs = list(knobs)
        self.aux_targets = tuple(t for k in self.knobs for t in k.aux_targets)

    def model_config(self, mcfg: ModelConfig) -> ModelConfig:
        """The model config to build; ConfigError for an auxiliary head no label trains."""
        for k in self.knobs:
            mcfg = k.model_config(mcfg)
        if mcfg.aux_outputs and not self.aux_targets:
            raise ConfigError(f"model aux_outputs={mcfg.aux_outputs} with no train.aux_targets to train it on")
        return mcfg

    def report(self, store: FrameStore) -> dict[str, Any]:
        """Entries for data_mix.json about the training store."""
        out: dict[str, Any] = {}
        for k in self.knobs:
            out.update(k.report(store))
        return out

    def params(self, model: nn.Module) -> list[nn.Parameter]:
        """The parameters trained (the others frozen), in the order their gradients are clipped."""
        params = list(model.parameters())
        for k in self.knobs:
            params = k.params(model, params)
        return params

    def param_groups(self, model: nn.Module, params: list[nn.Parameter]) -> ParamGroups:
        """The optimizer's groups of `params`, each with the `lr_factor` its learning rate is scaled by."""
        groups: ParamGroups = [{"params": params, "lr_factor": 1.0}]
        for k in self.knobs:
            groups = k.param_groups(model, groups)
        return groups

    def train_mode(self, model: nn.Module) -> None:
        """`model.train()`, and what the knobs keep fixed while training."""
        model.train()
        for k in self.knobs:
            k.train_mode(model)

    def weights(self, batch: Batch) -> Tensor:
        """The per-frame loss weights (B, T) of a training batch."""
        w = batch.weights
        for k in self.knobs:
            w = k.weights(batch, w)
        return w

    def aux(self, batch: Batch) -> tuple[Tensor, float] | None:
        """(labels (B, T, A), weight) of the auxiliary loss of a batch, or None."""
        for k in self.knobs:
            a = k.aux(batch)
            if a is not None:
                return a
        return None

    def validates(self, mode: int) -> bool:
        """Whether the validation loss counts sequences of `mode`."""
        return all(k.validates(mode) for k in self.knobs)


def hooks_for(cfg: TrainConfig) -> TrainHooks:
    """The hooks of the knobs `cfg` turns on."""
    knobs: list[Knob] = []
    if cfg.trainable_modes:
        knobs.append(TrainModes(cfg.trainable_mode_indices()))
    if cfg.yaw_emphasis > 0:
        knobs.append(YawEmphasis(cfg.yaw_emphasis))
    if cfg.aux_targets:
        knobs.append(AuxHead(cfg.aux_targets, cfg.aux_weight, cfg.aux_lr_factor))
    return TrainHooks(knobs)


__all__ = ["AuxHead", "Knob", "TrainHooks", "TrainModes", "YawEmphasis", "hooks_for"]
