"""Typed configs of the controller: the model, the command limits.

Every config is a frozen dataclass validated in `__post_init__`; errors name the
field and the value. Configs are saved as JSON (`to_dict` / `from_dict`), never pickled.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.errors import ConfigError

BACKBONES = ("decision", "resnet50")


def _check(cond: bool, name: str, value: Any, what: str) -> None:
    if not cond:
        raise ConfigError(f"{name}={value!r}: {what}")


def check_field_types(obj: Any) -> None:
    """Check the scalar fields of a config dataclass against their annotations (`int`, `float`, `bool`,
    `str`, each optionally `| None`): an int field takes no float or bool, a float field only a finite
    number, so that a YAML `.inf`, `2.5` epochs or `"abc"` fail with the field's name before any
    comparison in `__post_init__` raises a TypeError or lets them through."""
    for f in dataclasses.fields(obj):
        ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        parts = [p.strip() for p in ann.split("|")]
        optional = "None" in parts
        base = [p for p in parts if p != "None"]
        if len(base) != 1 or base[0] not in ("int", "float", "bool", "str"):
            continue
        v = getattr(obj, f.name)
        if v is None and optional:
            continue
        kind = base[0]
        none = " or null" if optional else ""
        if kind == "int":
            ok = isinstance(v, numbers.Integral) and not isinstance(v, bool)
            _check(ok, f.name, v, f"expected an integer{none}")
        elif kind == "float":
            ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
            _check(ok, f.name, v, f"expected a finite number{none}")
        elif kind == "bool":
            _check(isinstance(v, bool), f.name, v, f"expected true or false{none}")
        else:
            _check(isinstance(v, str), f.name, v, f"expected a string{none}")


@dataclass(frozen=True)
class ModelConfig:
    """Architecture of one controller network (all registered models share this config type).

    image_size: square input side in pixels (frames are resized to it); width: channel
    multiplier on the public code's channels (64, 128, 192, 256); views: camera views per
    step (weights shared, features concatenated); memory_layers: which of the memory
    layers #1-#3 exist; multimodal: one memory cell per mode (False: one shared cell);
    head_branched: one MLP head per mode (the mode's only way in when no cell takes it);
    frames: frames stacked by `mf-cnn`; lstm_layers/lstm_hidden: the LSTM of `cnn-lstm`.
    aux_outputs: outputs of a linear auxiliary head on the pooled features, trained on privileged
    labels (`TrainConfig.aux_targets`) and unused at run time (0: none; `decision` models only).
    steer_components: 1, the head regresses the yaw rate; K > 1, it predicts K yaw rates and their
    logits, trained as a mixture of Gaussians of std `steer_sigma` (in yaw-rate units), and the
    command takes the most probable one, so that two demonstrated swerves are not averaged into
    none (`decision` models only).
    """

    backbone: str = "decision"
    image_size: int = 64
    width: float = 0.25
    views: int = 1
    memory_layers: tuple[int, ...] = (1, 2, 3)
    multimodal: bool = True
    num_modes: int = 4
    dropout: float = 0.3
    head_dropout: float = 0.4
    head_hidden: int = 64
    head_branched: bool = False
    gn_groups: int = 32
    kernel_size: int = 3
    pool: int = 2
    frames: int = 1
    lstm_layers: int = 0
    lstm_hidden: int = 256
    aux_outputs: int = 0
    steer_components: int = 1
    steer_sigma: float = 0.15

    def __post_init__(self) -> None:
        check_field_types(self)
        _check(self.backbone in BACKBONES, "backbone", self.backbone, f"expected one of {BACKBONES}")
        _check(
            isinstance(self.image_size, int) and self.image_size >= 16,
            "image_size",
            self.image_size,
            "expected an int >= 16",
        )
        _check(0 < self.width <= 4, "width", self.width, "expected 0 < width <= 4")
        _check(isinstance(self.views, int) and 1 <= self.views <= 8, "views", self.views, "expected 1..8")
        _check(isinstance(self.memory_layers, (list, tuple)), "memory_layers", self.memory_layers,
               "expected a list of distinct values of 1, 2, 3")
        object.__setattr__(self, "memory_layers", tuple(self.memory_layers))
        _check(
            all(m in (1, 2, 3) for m in self.memory_layers) and len(set(self.memory_layers)) == len(self.memory_layers),
            "memory_layers",
            self.memory_layers,
            "expected distinct values of 1, 2, 3",
        )
        object.__setattr__(self, "memory_layers", tuple(sorted(self.memory_layers)))
        _check(
            isinstance(self.num_modes, int) and 1 <= self.num_modes <= 16, "num_modes", self.num_modes, "expected 1..16"
        )
        _check(0 <= self.dropout < 1, "dropout", self.dropout, "expected 0 <= p < 1")
        _check(0 <= self.head_dropout < 1, "head_dropout", self.head_dropout, "expected 0 <= p < 1")
        _check(self.head_hidden >= 1, "head_hidden", self.head_hidden, "expected >= 1")
        _check(self.gn_groups >= 1, "gn_groups", self.gn_groups, "expected >= 1")
        _check(self.kernel_size in (1, 3, 5, 7), "kernel_size", self.kernel_size, "expected 1, 3, 5 or 7")
        _check(1 <= self.pool <= 8, "pool", self.pool, "expected 1..8")
        _check(1 <= self.frames <= 16, "frames", self.frames, "expected 1..16")
        _check(0 <= self.lstm_layers <= 8, "lstm_layers", self.lstm_layers, "expected 0..8")
        _check(self.lstm_hidden >= 1, "lstm_hidden", self.lstm_hidden, "expected >= 1")
        _check(
            isinstance(self.aux_outputs, int) and 0 <= self.aux_outputs <= 16,
            "aux_outputs",
            self.aux_outputs,
            "expected an int 0..16",
        )
        _check(1 <= self.steer_components <= 8, "steer_components", self.steer_components, "expected 1..8")
        _check(0 < self.steer_sigma <= 1, "steer_sigma", self.steer_sigma, "expected 0 < sigma <= 1")
        if self.backbone == "resnet50":
            _check(
                not self.memory_layers,
                "memory_layers",
                self.memory_layers,
                "the resnet50 backbone has no memory layers",
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        d = dataclasses.asdict(self)
        d["memory_layers"] = list(self.memory_layers)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ModelConfig:
        """Inverse of `to_dict`; unknown keys are an error naming them."""
        _check(isinstance(d, dict), "model_config", d, "expected a mapping of field: value")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown model config field(s) {unknown}; valid fields: {sorted(names)}")
        return cls(**d)

    def replace(self, **overrides: Any) -> ModelConfig:
        """A copy with fields replaced (validated); unknown field names are an error."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ConfigError(f"unknown model config field(s) {unknown}; valid fields: {sorted(names)}")
        return dataclasses.replace(self, **overrides)


@dataclass(frozen=True)
class CommandLimits:
    """Physical limits of the commands (velocity m/s, yaw rate rad/s) and the scale of the outputs.

    The network predicts (velocity / velocity_scale, yaw_rate / yaw_rate_scale); the policy
    multiplies back and clamps to [velocity_min, velocity_max] and [yaw_rate_min, yaw_rate_max].
    """

    velocity_min: float = -0.5
    velocity_max: float = 1.2
    yaw_rate_min: float = -1.0
    yaw_rate_max: float = 1.0
    velocity_scale: float = 1.0
    yaw_rate_scale: float = 1.0

    def __post_init__(self) -> None:
        check_field_types(self)
        _check(
            self.velocity_min < self.velocity_max,
            "velocity_min",
            self.velocity_min,
            f"must be below velocity_max={self.velocity_max}",
        )
        _check(
            self.yaw_rate_min < self.yaw_rate_max,
            "yaw_rate_min",
            self.yaw_rate_min,
            f"must be below yaw_rate_max={self.yaw_rate_max}",
        )
        _check(self.velocity_scale > 0, "velocity_scale", self.velocity_scale, "expected > 0")
        _check(self.yaw_rate_scale > 0, "yaw_rate_scale", self.yaw_rate_scale, "expected > 0")

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CommandLimits:
        """Inverse of `to_dict`; unknown keys are an error naming them."""
        _check(isinstance(d, dict), "limits", d, "expected a mapping of field: value")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown limits field(s) {unknown}; valid fields: {sorted(names)}")
        return cls(**d)


IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def cpu_has_amx() -> bool:
    """True when /proc/cpuinfo lists amx_bf16 (bf16 matrix units: bf16 pays off on this CPU)."""
    try:
        return "amx_bf16" in Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


def cpu_facts() -> dict[str, Any]:
    """The CPU a measurement ran on: model name, its AVX/AMX/FMA flags, AMX bf16, core count."""
    import os
    import platform

    name, flags = "", []
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and not name:
                name = line.split(":", 1)[1].strip()
            if line.startswith("flags") and not flags:
                flags = line.split(":", 1)[1].split()
    except OSError:
        pass
    keep = [f for f in flags if f.startswith(("avx", "amx", "fma"))]
    return {"cpu": name or platform.processor() or platform.machine(), "cpu_flags": keep,
            "amx_bf16": "amx_bf16" in flags, "cores": os.cpu_count()}

