"""Checkpoints: a directory with `model.pt` (a torch state_dict, loaded with weights_only) and
`config.json` (model name, model config, command limits, data facts). No pickled configs.

Training's `last/` adds `train_state.pt` (the run's progress, the optimizer's param groups, the
model name and config) and `optimizer_<i>.pt` (the optimizer's per-parameter state in shards under
20 MB each) to resume exactly (controller.train).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch

from controller.base import ControllerNet
from controller.config import CommandLimits, ModelConfig
from controller.errors import CheckpointError

FORMAT = "decision-nav-controller"
VERSION = 1


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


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
    _atomic_write_text(d / "config.json", json.dumps(meta, indent=2))
    return d


def read_meta(directory: str | Path) -> dict[str, Any]:
    """The parsed `config.json` of a checkpoint directory, checked for format and version."""
    d = Path(directory)
    if d.is_file() and d.name == "config.json":
        d = d.parent
    cfg = d / "config.json"
    if not cfg.is_file():
        raise CheckpointError(f"{d}: not a controller checkpoint (no config.json)")
    try:
        meta = json.loads(cfg.read_text())
    except json.JSONDecodeError as err:
        raise CheckpointError(f"{cfg}: invalid JSON ({err})") from None
    if meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise CheckpointError(
            f"{cfg}: format {meta.get('format')!r} v{meta.get('version')!r}, expected {FORMAT!r} v{VERSION}"
        )
    return meta


def load_checkpoint(directory: str | Path, map_location: str = "cpu") -> tuple[ControllerNet, dict[str, Any]]:
    """Rebuild the model of a checkpoint directory and load its weights -> (model in eval mode, meta)."""
    from controller.registry import get_spec

    d = Path(directory)
    if d.is_file():
        d = d.parent
    meta = read_meta(d)
    spec = get_spec(meta["model"])
    model = spec.cls(ModelConfig.from_dict(meta["model_config"]))
    weights = d / "model.pt"
    if not weights.is_file():
        raise CheckpointError(f"{d}: no model.pt")
    state = torch.load(weights, map_location=map_location, weights_only=True)
    try:
        model.load_state_dict(state)
    except RuntimeError as err:
        raise CheckpointError(f"{weights}: weights do not fit the config in config.json: {err}") from None
    model.eval()
    return model, meta
