"""The one registry of controller networks: model name -> class and named configs.

Registration is explicit (this module lists every model); lookups of an unknown model or
config name raise `UnknownModelError` listing the valid names.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from controller.base import ControllerNet
from controller.config import ModelConfig
from controller.decision import CnnLstm, DecisionNet
from controller.errors import UnknownModelError
from controller.resnet import CnnNet

# The two base configs every model derives its named configs from.
PAPER = ModelConfig(image_size=112, width=1.0)
"""Paper size: 112x112 input and the public code's channels (64, 128, 192, 256)."""
DEFAULT = ModelConfig(image_size=64, width=0.25)
"""The default trained here: 64x64 input, quarter width (chosen by measurement, docs/controller.md)."""


@dataclass(frozen=True)
class ModelSpec:
    """A registered model: its class, what it is, and how each named config differs from the base."""

    cls: Callable[[ModelConfig], ControllerNet]
    summary: str
    changes: dict[str, Any]
    paper_changes: dict[str, Any] | None = None
    default_changes: dict[str, Any] | None = None

    def configs(self) -> dict[str, ModelConfig]:
        """Named configs of this model: `paper` and `default`."""
        return {
            "paper": PAPER.replace(**self.changes, **(self.paper_changes or {})),
            "default": DEFAULT.replace(**self.changes, **(self.default_changes or {})),
        }


MODELS: dict[str, ModelSpec] = {
    "decision": ModelSpec(DecisionNet, "DECISION: memory layers #1-#3, one cell per mode", {}),
    "decision-no-memory": ModelSpec(
        DecisionNet,
        "ablation w/o L#1-3: the backbone alone, mode-branched MLP",
        {"memory_layers": (), "head_branched": True},
    ),
    "decision-l1": ModelSpec(DecisionNet, "ablation w/o L#2-3: memory layer #1 only", {"memory_layers": (1,)}),
    "decision-l3": ModelSpec(DecisionNet, "ablation w/o L#1-2: memory layer #3 only", {"memory_layers": (3,)}),
    "decision-shared-memory": ModelSpec(
        DecisionNet,
        "ablation w/o multimodal memory: one cell per layer shared by all modes, mode-branched MLP",
        {"multimodal": False, "head_branched": True},
    ),
    "cnn": ModelSpec(
        CnnNet,
        "baseline: ResNet-50 + MLP branched by mode (reactive)",
        {"backbone": "resnet50", "memory_layers": (), "head_branched": True},
    ),
    "mf-cnn": ModelSpec(
        CnnNet,
        "baseline: ResNet-50 features of 5 frames + MLP branched by mode",
        {"backbone": "resnet50", "memory_layers": (), "head_branched": True, "frames": 5},
    ),
    "cnn-lstm": ModelSpec(
        CnnLstm,
        "baseline: DECISION backbone w/o memory + 3-layer LSTM + MLP branched by mode",
        {"memory_layers": (), "head_branched": True, "lstm_layers": 3},
        paper_changes={"lstm_hidden": 512},
        default_changes={"lstm_hidden": 128},
    ),
}

CONFIG_NAMES = ("paper", "default")


def get_spec(name: str) -> ModelSpec:
    """The registered spec of `name`, or UnknownModelError listing the registered names."""
    try:
        return MODELS[name]
    except KeyError:
        raise UnknownModelError(f"unknown model {name!r}; registered models: {', '.join(MODELS)}") from None


def model_config(name: str, config: str | ModelConfig = "default", **overrides: Any) -> ModelConfig:
    """The ModelConfig of model `name` under the named config (or a given one), with overrides."""
    spec = get_spec(name)
    if isinstance(config, ModelConfig):
        cfg = config
    else:
        named = spec.configs()
        if config not in named:
            raise UnknownModelError(f"unknown config {config!r} for model {name!r}; named configs: {', '.join(named)}")
        cfg = named[config]
    return cfg.replace(**overrides) if overrides else cfg


def build_model(name: str, config: str | ModelConfig = "default", **overrides: Any) -> ControllerNet:
    """Build a registered model: `build_model("decision", "paper")`, `build_model("cnn", image_size=96)`."""
    return get_spec(name).cls(model_config(name, config, **overrides))
