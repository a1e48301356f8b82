"""Checkpoints: a directory with `model.pt` (a torch state_dict, loaded with weights_only) and
`config.json` (model name, model config, command limits, data facts). No pickled configs.

Training's `last/` adds `train_state.pt` (the run's progress, the optimizer's param groups, the
model name and config), `optimizer_<i>.pt` (the optimizer's per-parameter state in shards under
20 MB each) and, for a run with `ema_decay` (whose model.pt is the moving average), `train_model.pt`
(the trained weights), to resume exactly (controller.train_state).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import torch

from controller.base import ControllerNet
from controller.config import CommandLimits, ModelConfig
from controller.errors import CheckpointError, ConfigError, UnknownModelError
from controller.registry import MODELS, get_spec
from controller.weights import load_weights
from core.outputs import write_text_atomic

FORMAT = "decision-nav-controller"
VERSION = 1


def save_checkpoint(
    directory: str | Path,
    model: ControllerNet,
    name: str,
    limits: CommandLimits | None = None,
    data: dict[str, Any] | None = None,
) -> Path:
    """Write `model.pt` and `config.json` into `directory` (created); returns the directory."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    tmp = d / "model.pt.tmp"
    torch.save(state, tmp)
    os.replace(tmp, d / "model.pt")
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "model": name,
        "model_config": model.config.to_dict(),
        "limits": (limits or CommandLimits()).to_dict(),
        "data": data or {},
    }
    write_text_atomic(d / "config.json", json.dumps(meta, indent=2))
    return d


def read_meta(directory: str | Path) -> dict[str, Any]:
    """The parsed `config.json` of a checkpoint directory, checked for format, version and structure
    (model name, a valid model config and limits, a data section)."""
    d = Path(directory)
    if d.is_file() and d.name == "config.json":
        d = d.parent
    cfg = d / "config.json"
    if not cfg.is_file():
        raise CheckpointError(f"{d}: not a controller checkpoint (no config.json)")
    try:
        meta = json.loads(cfg.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CheckpointError(f"{cfg}: invalid JSON ({err})") from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{cfg}: expected a JSON object, got {type(meta).__name__}")
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise CheckpointError(
            f"{cfg}: format {meta.get('format')!r} v{meta.get('version')!r}, expected {FORMAT!r} v{VERSION}"
        )
    if not isinstance(meta.get("model"), str) or meta["model"] not in MODELS:
        raise CheckpointError(f"{cfg}: model={meta.get('model')!r}: expected a registered model name "
                              f"({', '.join(MODELS)})")
    if not isinstance(meta.get("model_config"), dict):
        raise CheckpointError(f"{cfg}: model_config={meta.get('model_config')!r}: expected an object of fields")
    for key in ("limits", "data"):
        if not isinstance(meta.get(key, {}), dict):
            raise CheckpointError(f"{cfg}: {key}={meta.get(key)!r}: expected an object")
    try:
        ModelConfig.from_dict(meta["model_config"])
        CommandLimits.from_dict(meta.get("limits", {}))
    except ConfigError as err:
        raise CheckpointError(f"{cfg}: {err}") from None
    step_hz = meta.get("data", {}).get("step_hz", 7.5)
    if not (isinstance(step_hz, (int, float)) and not isinstance(step_hz, bool) and math.isfinite(step_hz)
            and step_hz > 0):
        raise CheckpointError(f"{cfg}: data.step_hz={step_hz!r}: expected a finite rate > 0")
    return meta


def load_checkpoint(directory: str | Path, map_location: str = "cpu") -> tuple[ControllerNet, dict[str, Any]]:
    """Rebuild the model of a checkpoint directory and load its weights -> (model in eval mode, meta)."""
    d = Path(directory)
    if d.is_file():
        d = d.parent
    meta = read_meta(d)
    try:
        spec = get_spec(meta["model"])
    except UnknownModelError as err:
        raise CheckpointError(f"{d / 'config.json'}: {' '.join(str(err).split())}") from None
    try:
        mcfg = ModelConfig.from_dict(meta["model_config"])
        spec.cls.check_config(mcfg)
        model = spec.cls(mcfg)
    except (ValueError, TypeError, RuntimeError) as err:  # ConfigError, or a config the layers cannot build
        raise CheckpointError(f"{d / 'config.json'}: {' '.join(str(err).split())}") from None
    weights = d / "model.pt"
    if not weights.is_file():
        raise CheckpointError(f"{d}: no model.pt")
    state = load_weights(weights, map_location)
    try:
        model.load_state_dict(state)
    except RuntimeError as err:
        why = " ".join(str(err).split())[:200]
        raise CheckpointError(f"{weights}: weights do not fit the config in config.json: {why}") from None
    bad = [k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all())]
    if bad:
        raise CheckpointError(f"{weights}: NaN or inf in {len(bad)} tensor(s), e.g. {bad[0]}; not a usable checkpoint")
    model.eval()
    return model, meta
