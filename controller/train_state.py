"""Where a training run stands: its `Progress`, when it stops (`Stop`), the resume point `last/` and the warm start.

`last/` holds the model (`model.pt`, `config.json`), the optimizer state in shards of at most
`SHARD_BYTES` (`optimizer_<i>.pt`, each file committable) and `train_state.pt` (the optimizer's
param groups, the `Progress`, the model's name and config). It is written into `last.tmp/` and
swapped in, so a crash leaves one whole copy.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import shutil
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from controller.checkpoint import load_checkpoint, load_weights, save_checkpoint
from controller.config import CommandLimits, ModelConfig
from controller.dist import Dist
from controller.errors import CheckpointError
from controller.train_config import TrainConfig

log = logging.getLogger(__name__)

SHARD_BYTES = 16 * 2**20  # each file of the resume point stays under 20 MB (committable)
TRAIN_MODEL = "train_model.pt"
"""The trained weights in a resume point whose model.pt is their moving average (ema_decay)."""


@dataclass
class Progress:
    """Where a run is: saved in the resume point, so a stop after any batch resumes exactly.

    epoch / batch: the next batch to train; s, n, aux: the current epoch's loss sums so far
    (global over ranks); counters over the whole run: updates, frames, train_s (training wall time,
    evaluations excluded), cpu_s (process CPU time summed over ranks), eval_s; clock_s: train_s
    averaged over the ranks after each batch (the same on every rank: the LR's minutes)."""

    epoch: int = 0
    batch: int = 0
    s: float = 0.0
    n: float = 0.0
    aux_s: float = 0.0
    aux_n: float = 0.0
    epoch_s: float = 0.0
    updates: int = 0
    frames: int = 0
    train_s: float = 0.0
    cpu_s: float = 0.0
    eval_s: float = 0.0
    clock_s: float = 0.0
    best: float = math.inf
    next_eval: int = 0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def sums(self) -> list[float]:
        """The epoch's loss sums (s, n, aux_s, aux_n)."""
        return [self.s, self.n, self.aux_s, self.aux_n]

    def clear_sums(self) -> None:
        self.s = self.n = self.aux_s = self.aux_n = 0.0


class Stop:
    """Why the run should stop now (None: go on): SIGINT/SIGTERM, the update or minute budget."""

    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        self.signalled = False
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Stop:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, h in self._old.items():
            signal.signal(sig, h)

    def _handle(self, signum: int, frame: object) -> None:
        if self.signalled:  # a second signal: stop at once
            raise KeyboardInterrupt
        self.signalled = True
        log.warning("stop requested: finishing this batch and saving the resume point (again to quit now)")

    def flags(self, prog: Progress) -> list[float]:
        """This rank's stop flags: signal, updates, minutes (summed over the ranks by the caller)."""
        cfg = self.cfg
        return [
            float(self.signalled),
            float(any(m is not None and prog.updates >= m for m in (cfg.max_updates, cfg.stop_at_updates))),
            float(cfg.budget_minutes is not None and prog.train_s >= 60.0 * cfg.budget_minutes),
        ]

    @staticmethod
    def decide(summed: list[float]) -> str | None:
        """The reason of the first flag any rank raised (so every rank stops after the same batch)."""
        for name, f in zip(("signal", "max_updates", "budget_minutes"), summed):
            if f > 0:
                return name
        return None

    def reason(self, prog: Progress, dist: Dist) -> str | None:
        return self.decide(dist.all_sum(self.flags(prog)))


def save_last(out: Path, model: nn.Module, model_name: str, limits: CommandLimits, data_info: dict[str, Any],
              opt: torch.optim.Optimizer, prog: Progress, mcfg: ModelConfig,
              train_model: nn.Module | None = None) -> None:
    """Write the resume point into last.tmp/, then swap it for last/ (a crash leaves one whole copy).

    `model` is the policy (model.pt); `train_model`, when the run keeps a moving average of the
    weights (controller.ema), the trained weights (train_model.pt) that the run resumes from."""
    tmp, last, old = out / "last.tmp", out / "last", out / "last.old"
    shutil.rmtree(tmp, ignore_errors=True)
    save_checkpoint(tmp, model, model_name, limits, {**data_info, "epoch": prog.epoch, "updates": prog.updates})
    if train_model is not None:
        torch.save(train_model.state_dict(), tmp / TRAIN_MODEL)
    state = opt.state_dict()
    shards: list[dict[int, Any]] = [{}]
    size = 0
    for k, v in state["state"].items():
        b = sum(t.numel() * t.element_size() for t in v.values() if torch.is_tensor(t))
        if shards[-1] and size + b > SHARD_BYTES:
            shards.append({})
            size = 0
        shards[-1][k] = v
        size += b
    for i, sh in enumerate(shards):
        torch.save(sh, tmp / f"optimizer_{i}.pt")
    meta = {
        "param_groups": state["param_groups"],
        "optimizer_shards": len(shards),
        "progress": prog.to_dict(),
        "model_name": model_name,
        "model_config": json.dumps(mcfg.to_dict(), sort_keys=True),
    }
    torch.save(meta, tmp / "train_state.pt")
    if last.exists():
        shutil.rmtree(old, ignore_errors=True)
        os.replace(last, old)
    os.replace(tmp, last)
    shutil.rmtree(old, ignore_errors=True)


def recover_last(out: Path) -> None:
    """After a crash between the two renames of `save_last`, put the older whole copy back."""
    last, old = out / "last", out / "last.old"
    if not (last / "train_state.pt").is_file() and (old / "train_state.pt").is_file():
        shutil.rmtree(last, ignore_errors=True)
        os.replace(old, last)


def load_last(last: Path, model: nn.Module, opt: torch.optim.Optimizer, model_name: str,
              mcfg: ModelConfig, average: nn.Module | None = None) -> Progress:
    """Load the resume point `last` into `model` and `opt` (and the moving average of a run with
    `ema_decay` into `average`); its Progress. CheckpointError when it is no resume point or one of
    another model, config, format or `ema_decay` on or off."""
    st = load_weights(last / "train_state.pt", tensors=False)
    if not all(k in st for k in ("model_name", "model_config", "optimizer_shards", "param_groups")):
        raise CheckpointError(f"{last / 'train_state.pt'}: not a resume point of `decision-nav train`; start a new run")
    if st["model_name"] != model_name or st["model_config"] != json.dumps(mcfg.to_dict(), sort_keys=True):
        raise CheckpointError(
            f"{last}: was trained as {st['model_name']} with another config; resume with the same --model and --config"
        )
    if "progress" not in st:
        raise CheckpointError(f"{last}: a resume point of an older format; start a new run (--init {last})")
    if (average is not None) != (last / TRAIN_MODEL).is_file():
        was = "with" if average is None else "without"
        raise CheckpointError(f"{last}: was trained {was} a moving average of the weights (ema_decay); resume "
                              "with the same config")
    try:
        if average is not None:
            model.load_state_dict(load_weights(last / TRAIN_MODEL))
            average.load_state_dict(load_weights(last / "model.pt"))
        else:
            model.load_state_dict(load_weights(last / "model.pt"))
        state: dict[int, Any] = {}
        for i in range(int(st["optimizer_shards"])):
            state.update(load_weights(last / f"optimizer_{i}.pt", tensors=False))
        opt.load_state_dict({"state": state, "param_groups": st["param_groups"]})
        return Progress(**st["progress"])
    except (RuntimeError, ValueError, TypeError, KeyError) as err:
        why = " ".join(str(err).split())[:200]
        raise CheckpointError(f"{last}: the resume point does not fit this run ({why}); start a new run") from None


def mixture_from_regression(state: dict, k: int, sigma: float) -> dict:
    """A state dict's regressing head (fc2 rows: velocity, yaw rate) as a mixture head of k components:
    rows velocity, k yaw rates (the regressed one, biases spread evenly over +-sigma / 2), k logits
    (zero weights and biases: equal)."""
    out = dict(state)
    for name in [n for n in state if n.startswith("head.fc2.")]:
        w = state[name]
        rows = [w[:1], *([w[1:2]] * k), torch.zeros((k, *w.shape[1:]), dtype=w.dtype)]
        new = torch.cat(rows, dim=0)
        if name.endswith(".bias"):
            new[1 : 1 + k] += torch.linspace(-sigma / 2, sigma / 2, k, dtype=w.dtype)
        out[name] = new
    return out


def warm_start(model: nn.Module, model_name: str, mcfg: ModelConfig, src: Path) -> None:
    """Copy the weights of checkpoint `src` into `model` after checking it is the same model and config.

    The configs may differ in `image_size`: every layer is convolutional up to the adaptive
    pooling, so the weights fit any input size (objects then appear at another scale in pixels,
    which the run has to learn); in `aux_outputs`: the auxiliary head starts fresh when the
    sizes differ (it is not used at run time); and from a regressing head (steer_components 1) to
    a mixture: every component's yaw rate starts as the checkpoint's, spread by +-steer_sigma / 2
    so that they can part, with equal logits (`mixture_from_regression`)."""
    init, meta = load_checkpoint(src)
    theirs, ours = init.config.to_dict(), mcfg.to_dict()
    for k in ("image_size", "aux_outputs", "steer_components", "steer_sigma"):
        theirs.pop(k)
        ours.pop(k)
    k0, k1 = init.config.steer_components, mcfg.steer_components
    if meta.get("model") != model_name or theirs != ours or k0 not in (1, k1):
        raise CheckpointError(
            f"init_from={src}: holds {meta.get('model')!r} with another config than {model_name!r} "
            "with the one asked for; warm start needs the same model and model config (image_size and "
            "aux_outputs may differ, and steer_components from 1 to more)"
        )
    state = init.state_dict()
    if k0 != k1:
        state = mixture_from_regression(state, k1, mcfg.steer_sigma)
        log.info("warm start: a mixture steering head of %d components from the regressing head", k1)
    if init.config.aux_outputs != mcfg.aux_outputs:
        state = {k: v for k, v in state.items() if not k.startswith("aux_head.")}
        missing, unexpected = model.load_state_dict(state, strict=False)
        if unexpected or any(not k.startswith("aux_head.") for k in missing):
            raise CheckpointError(f"init_from={src}: weights do not fit: missing {missing}, unexpected {unexpected}")
        log.info("warm start: a fresh auxiliary head (%d outputs)", mcfg.aux_outputs)
    else:
        model.load_state_dict(state)
    if init.config.image_size != mcfg.image_size:
        log.warning("warm start from %s at image_size %d -> %d", src, init.config.image_size, mcfg.image_size)
    else:
        log.info("warm start from %s", src)
