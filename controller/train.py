"""Training: AdamW, a learning-rate rule, a budget in updates or minutes, exact resume after any stop, DDP.

Output directory: `losses.csv` and `losses.png` (train/validation loss per epoch, with the updates,
frames and minutes so far), `curve.csv` / `curve.png` (closed-loop SR / CR against updates, when an
evaluator is given), `summary.json` (updates, frames, wall and CPU time, why the run stopped, the
CPU), `data_mix.json` (the mode mix before/after resampling), `last/` (model + the exact resume
point, saved every `save_every` updates and when the run stops) and `best/` (the lowest validation
loss). Under `torchrun --nproc-per-node N` the same code trains with DistributedDataParallel (gloo).

Every batch draws its dropout masks and augmentation from a seed of (seed, epoch, batch, rank), so
a run stopped after any batch and resumed gives the weights the uninterrupted run would have.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
import os
import shutil
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from controller.checkpoint import load_checkpoint, load_weights, save_checkpoint
from controller.config import ModelConfig, cpu_facts
from controller.curve import append_curve, plot_curve, plot_losses, read_curve, truncate_curve
from controller.dataset import FrameStore, load_split
from controller.dist import Dist
from controller.errors import CheckpointError, ConfigError
from controller.partial import freeze_except_modes, freeze_norm_stats, mode_mask
from controller.registry import get_spec, model_config
from controller.sampler import (
    assemble,
    epoch_batches,
    global_batch_lengths,
    mix_report,
    run_report,
    run_warnings,
    sequence_weights,
)
from controller.tbptt import sequence_loss, tbptt_batch
from controller.train_config import TrainConfig, load_config_file

__all__ = ["Dist", "TrainConfig", "TrainResult", "load_config_file", "train"]

log = logging.getLogger(__name__)

Evaluator = Callable[[Path, int], list[dict[str, Any]]]
"""(checkpoint directory, updates so far) -> rows of {task, trials, sr, cr} (controller.curve)."""

SHARD_BYTES = 16 * 2**20  # each file of the resume point stays under 20 MB (committable)
CSV_FIELDS = ["epoch", "train_loss", "val_loss", "lr", "frames", "frames_per_s", "seconds", "aux_loss",
              "updates", "total_frames", "train_minutes", "cpu_minutes"]


@dataclass
class TrainResult:
    """Where the run wrote its outputs, its last losses and its counters."""

    out: Path
    epochs_done: int
    train_loss: float
    val_loss: float | None
    frames_per_s: float
    mix: dict[str, Any]
    updates: int = 0
    frames: int = 0
    train_s: float = 0.0
    stopped_by: str = "epochs"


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


def _save_last(out: Path, model: nn.Module, model_name: str, cfg: TrainConfig, data_info: dict[str, Any],
               opt: torch.optim.Optimizer, prog: Progress, mcfg: ModelConfig) -> None:
    """Write the resume point into last.tmp/, then swap it for last/ (a crash leaves one whole copy)."""
    tmp, last, old = out / "last.tmp", out / "last", out / "last.old"
    shutil.rmtree(tmp, ignore_errors=True)
    save_checkpoint(tmp, model, model_name, cfg.limits, {**data_info, "epoch": prog.epoch, "updates": prog.updates})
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


def _recover_last(out: Path) -> None:
    """After a crash between the two renames of `_save_last`, put the older whole copy back."""
    last, old = out / "last", out / "last.old"
    if not (last / "train_state.pt").is_file() and (old / "train_state.pt").is_file():
        shutil.rmtree(last, ignore_errors=True)
        os.replace(old, last)


def _load_last(last: Path, model: nn.Module, opt: torch.optim.Optimizer, model_name: str,
               mcfg: ModelConfig) -> Progress:
    st = load_weights(last / "train_state.pt", tensors=False)
    if not all(k in st for k in ("model_name", "model_config", "optimizer_shards", "param_groups")):
        raise CheckpointError(f"{last / 'train_state.pt'}: not a resume point of `decision-nav train`; start a new run")
    if st["model_name"] != model_name or st["model_config"] != json.dumps(mcfg.to_dict(), sort_keys=True):
        raise CheckpointError(
            f"{last}: was trained as {st['model_name']} with another config; resume with the same --model and --config"
        )
    if "progress" not in st:
        raise CheckpointError(f"{last}: a resume point of an older format; start a new run (--init {last})")
    try:
        model.load_state_dict(load_weights(last / "model.pt"))
        state: dict[int, Any] = {}
        for i in range(int(st["optimizer_shards"])):
            state.update(load_weights(last / f"optimizer_{i}.pt", tensors=False))
        opt.load_state_dict({"state": state, "param_groups": st["param_groups"]})
        return Progress(**st["progress"])
    except (RuntimeError, ValueError, TypeError, KeyError) as err:
        why = " ".join(str(err).split())[:200]
        raise CheckpointError(f"{last}: the resume point does not fit this run ({why}); start a new run") from None


class _Stop:
    """Why the run should stop now (None: go on): SIGINT/SIGTERM, the update or minute budget."""

    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        self.signalled = False
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Stop:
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


def _batch_seed(cfg: TrainConfig, epoch: int, batch: int, rank: int) -> int:
    return int(np.random.SeedSequence([cfg.seed, epoch, batch, rank]).generate_state(1)[0])


def _scale(cfg: TrainConfig) -> tuple[float, float]:
    return cfg.limits.velocity_scale, cfg.limits.yaw_rate_scale


def _validate(model: nn.Module, store: FrameStore | None, cfg: TrainConfig, dist: Dist, bf16: bool) -> float | None:
    if store is None or len(store.sequences) == 0:
        return None
    model.eval()
    ids = np.arange(len(store.sequences))
    s = n = 0.0
    seqs = store.sequences
    only = cfg.trainable_mode_indices()
    for m in np.unique(seqs.mode):
        if only and int(m) not in only:  # a sequence holds one mode: the others' frames would count 0
            continue
        sel = ids[seqs.mode == m][dist.rank :: dist.world]
        for i in range(0, len(sel), cfg.batch_size):
            b = assemble(store, sel[i : i + cfg.batch_size], cfg.dataset, _scale(cfg), None, augment=False)
            ds, dn = sequence_loss(model, b.frames, b.modes, b.targets, b.weights, bf16)
            s, n = s + ds, n + dn
    s, n = dist.all_sum([s, n])
    return s / max(n, 1.0)


def _warm_start(model: nn.Module, model_name: str, mcfg: ModelConfig, src: Path) -> None:
    """Copy the weights of checkpoint `src` into `model` after checking it is the same model and config.

    The configs may differ in `image_size`: every layer is convolutional up to the adaptive
    pooling, so the weights fit any input size (objects then appear at another scale in pixels,
    which the run has to learn); and in `aux_outputs`: the auxiliary head starts fresh when the
    sizes differ (it is not used at run time)."""
    init, meta = load_checkpoint(src)
    theirs, ours = init.config.to_dict(), mcfg.to_dict()
    for k in ("image_size", "aux_outputs"):
        theirs.pop(k)
        ours.pop(k)
    if meta.get("model") != model_name or theirs != ours:
        raise CheckpointError(
            f"init_from={src}: holds {meta.get('model')!r} with another config than {model_name!r} "
            "with the one asked for; warm start needs the same model and model config (image_size and "
            "aux_outputs may differ)"
        )
    state = init.state_dict()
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


def train(
    model_name: str,
    data: str | Path,
    out: str | Path,
    cfg: TrainConfig | None = None,
    model_cfg: str | ModelConfig = "default",
    model_overrides: dict[str, Any] | None = None,
    resume: bool = False,
    progress: bool = True,
    evaluator: Evaluator | None = None,
    on_batch: Callable[[int, float, float], None] | None = None,
) -> TrainResult:
    """Train `model_name` on the recorded dataset `data`, writing to `out` (see the module doc).

    `evaluator(checkpoint_dir, updates)` scores the weights every `cfg.eval_every` updates and at the
    end (rows of the learning curve); `on_batch(updates, lr, loss)` sees every batch's mean loss (the LR
    range test). Raises DatasetError for unusable data, CheckpointError when
    `out` holds a run and `resume` is False (or holds none and `resume` is True).
    """
    cfg = cfg or TrainConfig()
    out = Path(out)
    if cfg.eval_every and evaluator is None:
        raise ConfigError(f"eval_every={cfg.eval_every}: needs an evaluator (decision-nav train --eval-every)")
    dist = Dist.from_env()
    threads = cfg.threads or max(1, (os.cpu_count() or 1) // dist.world)
    torch.set_num_threads(threads)
    mcfg = model_config(model_name, model_cfg, **(model_overrides or {}))
    if cfg.aux_targets:
        if mcfg.aux_outputs not in (0, len(cfg.aux_targets)):
            raise ConfigError(
                f"model aux_outputs={mcfg.aux_outputs} but train.aux_targets names {len(cfg.aux_targets)} "
                f"labels {list(cfg.aux_targets)}; drop model.aux_outputs (it follows aux_targets)"
            )
        mcfg = mcfg.replace(aux_outputs=len(cfg.aux_targets))
    elif mcfg.aux_outputs:
        raise ConfigError(f"model aux_outputs={mcfg.aux_outputs} with no train.aux_targets to train it on")
    get_spec(model_name).cls.check_config(mcfg)  # before loading data
    last = out / "last"
    if dist.rank == 0:
        _recover_last(out)
    dist.barrier()
    if resume and not (last / "train_state.pt").is_file():
        raise CheckpointError(f"{out}: nothing to resume (no last/train_state.pt)")
    if not resume and (last / "train_state.pt").is_file():
        raise CheckpointError(
            f"{out} already holds a training run; pass --resume to continue it or choose another --out"
        )
    # rank 0 writes the resize caches of a new dataset first and the others then map them: ranks
    # writing them side by side each keep their own copy mapped (twice the disk, 58 GB at 112 x 112)
    # (a failure on rank 0 still releases the others, which then meet it themselves)
    if dist.rank != 0:
        dist.barrier()
    try:
        train_store, val_store, meta = load_split(data, mcfg, cfg.dataset, cfg.aux_targets)
    finally:
        if dist.rank == 0:
            dist.barrier()
    probs = sequence_weights(train_store.sequences, cfg.dataset)
    mix = mix_report(train_store.sequences, probs)
    mix["runs"] = run_report(train_store.sequences, cfg.dataset)
    if train_store.aux is not None:
        mix["aux"] = {
            name: {"scale": float(train_store.aux_scale[j]), "labelled_frames": int(np.isfinite(train_store.aux[:, j]).sum())}
            for j, name in enumerate(cfg.aux_targets)
        }
    if dist.rank == 0:
        for w in run_warnings(mix["runs"]):
            log.warning(w)
    torch.manual_seed(cfg.seed)
    model = get_spec(model_name).cls(mcfg)
    only = cfg.trainable_mode_indices()
    params = freeze_except_modes(model, only) if only else list(model.parameters())
    head = {id(q) for q in model.aux_head.parameters()} if getattr(model, "aux_head", None) is not None else set()
    groups = [{"params": [q for q in params if id(q) not in head], "lr_factor": 1.0}]
    aux_params = [q for q in params if id(q) in head]
    if aux_params:  # the auxiliary head at its own rate: a head still near its random start sends noise back
        groups.append({"params": aux_params, "lr_factor": cfg.aux_lr_factor})
    opt = torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
    prog = Progress()
    if cfg.init_from and not resume:
        _warm_start(model, model_name, mcfg, Path(cfg.init_from))
    if resume:
        prog = _load_last(last, model, opt, model_name, mcfg)
        if dist.rank != 0:  # the epoch's loss sums so far are global: rank 0 carries them
            prog.s = prog.n = prog.aux_s = prog.aux_n = 0.0
    net: nn.Module = model
    if dist.world > 1:
        net = nn.parallel.DistributedDataParallel(model, find_unused_parameters=True)
    bf16 = cfg.use_bf16()
    data_info = {
        "fps": float(meta.get("fps", 15.0)),
        "stride": cfg.dataset.stride,
        "step_hz": float(meta.get("fps", 15.0)) / cfg.dataset.stride,
        "dataset": str(data),
    }
    main = dist.rank == 0
    csv_path, curve_path = out / "losses.csv", out / "curve.csv"
    if main:
        out.mkdir(parents=True, exist_ok=True)
        (out / "data_mix.json").write_text(json.dumps(mix, indent=2))
        (out / "train_config.json").write_text(
            json.dumps(
                {
                    "model": model_name,
                    "model_config": mcfg.to_dict(),
                    "train": cfg.to_dict(),
                    "world_size": dist.world,
                    "threads": threads,
                    "bf16_autocast": bf16,
                    "lr": cfg.lr,
                },
                indent=2,
            )
        )
        if resume:  # drop what came after the resume point (a crash after it)
            if csv_path.is_file():
                rows = csv_path.read_text().splitlines()
                keep = [rows[0]] + [r for r in rows[1:] if int(r.split(",")[0]) <= prog.epoch]
                csv_path.write_text("\n".join(keep) + "\n")
            truncate_curve(curve_path, prog.updates)
    if cfg.eval_every and prog.next_eval == 0:
        prog.next_eval = cfg.eval_every
    facts = cpu_facts()
    train_loss, val_loss, fps = float("nan"), None, 0.0
    curve_rows = read_curve(curve_path) if resume else []
    evaluated_at = curve_rows[-1]["updates"] if curve_rows else -1  # not again at a resumed run's end

    def save_summary(stopped_by: str | None) -> None:
        if not main:
            return
        mins = prog.train_s / 60.0
        summary = {
            "model": model_name,
            "updates": prog.updates,
            "frames": prog.frames,
            "epochs_done": prog.epoch,
            "train_minutes": round(mins, 2),
            "cpu_minutes": round(prog.cpu_s / 60.0, 4),  # a short run still shows its CPU time
            "eval_minutes": round(prog.eval_s / 60.0, 2),
            "frames_per_s": round(prog.frames / max(prog.train_s, 1e-9), 1),
            "updates_per_minute": round(prog.updates / max(mins, 1e-9), 1),
            "stopped_by": stopped_by,
            "batch_size": cfg.batch_size,
            "lr_rule": cfg.lr_rule,
            "peak_lr": cfg.lr,
            "world_size": dist.world,
            "threads": threads,
            "bf16_autocast": bf16,
            **facts,
        }
        tmp = out / "summary.json.tmp"
        tmp.write_text(json.dumps(summary, indent=2))
        os.replace(tmp, out / "summary.json")

    def checkpoint() -> None:
        """The resume point (collective: every rank calls it)."""
        g = dist.all_sum([prog.s, prog.n, prog.aux_s, prog.aux_n])
        if main:
            saved = Progress(**{**prog.to_dict(), "s": g[0], "n": g[1], "aux_s": g[2], "aux_n": g[3]})
            _save_last(out, model, model_name, cfg, data_info, opt, saved, mcfg)
            save_summary(None)
        dist.barrier()

    def evaluate() -> None:
        nonlocal evaluated_at
        if evaluator is None or evaluated_at == prog.updates:
            return
        t0 = time.monotonic()
        if main:
            rows = evaluator(out / "last", prog.updates)
            for r in rows:
                r.update(updates=prog.updates, frames=prog.frames, train_minutes=round(prog.train_s / 60.0, 3))
            append_curve(curve_path, rows)
            plot_curve(curve_path, out / "curve.png", f"{model_name}: closed-loop SR / CR")
            log.info("eval at %d updates: %s", prog.updates,
                     ", ".join(f"{r['task']} SR {100 * r['sr']:.0f}% CR {100 * r['cr']:.0f}%" for r in rows))
        dist.barrier()
        evaluated_at = prog.updates
        prog.eval_s += time.monotonic() - t0

    stopped_by: str | None = None
    bar = tqdm(total=cfg.max_updates, initial=prog.updates, desc="train", unit="upd",
               disable=not (progress and main), smoothing=0.05)
    with _Stop(cfg) as stop:
        stopped_by = stop.reason(prog, dist)
        while stopped_by is None and prog.epoch < cfg.epochs:
            epoch = prog.epoch
            batches = epoch_batches(
                train_store.sequences, cfg.dataset, cfg.batch_size, cfg.seed, epoch, dist.rank, dist.world
            )
            pad = global_batch_lengths(train_store.sequences, cfg.dataset, cfg.batch_size, cfg.seed, epoch, dist.world)
            model.train()
            if only:
                freeze_norm_stats(model)
            if cfg.max_updates is None:
                bar.reset(total=len(batches))
                bar.update(prog.batch)
            bar.set_description(f"epoch {epoch + 1}/{cfg.epochs}")

            def step(epoch: int = epoch) -> None:
                lr = cfg.lr_at(epoch, prog.updates, prog.clock_s / 60.0)
                for g in opt.param_groups:
                    g["lr"] = lr * g["lr_factor"]
                nn.utils.clip_grad_norm_(params, cfg.grad_clip)
                opt.step()
                opt.zero_grad(set_to_none=True)
                prog.updates += 1
                if cfg.max_updates is not None:
                    bar.update(1)

            def load(i: int, epoch: int = epoch, batches: list = batches, pad: list = pad) -> Any:
                gen = torch.Generator().manual_seed(_batch_seed(cfg, epoch, i, dist.rank))
                return assemble(train_store, batches[i], cfg.dataset, _scale(cfg), gen, augment=True, pad_to=pad[i])

            # One batch is assembled ahead in a thread (torch releases the GIL) from its own generator.
            with ThreadPoolExecutor(1) as pool:
                fut = pool.submit(load, prog.batch) if prog.batch < len(batches) else None
                while prog.batch < len(batches):
                    i = prog.batch
                    t0, c0 = time.monotonic(), time.process_time()
                    b = fut.result()
                    if i + 1 < len(batches):
                        fut = pool.submit(load, i + 1)
                    torch.manual_seed(_batch_seed(cfg, epoch, i, dist.rank) + 1)  # this batch's dropout masks
                    w = mode_mask(b.weights, b.modes, only) if only else b.weights
                    if cfg.yaw_emphasis > 0:
                        w = w * (1.0 + cfg.yaw_emphasis * b.targets[..., 1].abs())
                    aux = (b.aux, cfg.aux_weight) if cfg.aux_targets else None
                    aux_sums = [0.0, 0.0]
                    before = prog.updates
                    ds, dn = tbptt_batch(net, b.frames, b.modes, b.targets, w, b.k1, b.k2, step, bf16, aux, aux_sums)
                    prog.s, prog.n = prog.s + ds, prog.n + dn
                    if on_batch is not None:
                        on_batch(prog.updates, opt.param_groups[0]["lr"], ds / max(dn, 1.0))
                    prog.aux_s, prog.aux_n = prog.aux_s + aux_sums[0], prog.aux_n + aux_sums[1]
                    frames = int(b.weights.sum())
                    prog.batch += 1
                    dt = time.monotonic() - t0
                    prog.train_s += dt
                    prog.epoch_s += dt
                    # one collective a batch: CPU time and frames over the ranks, and their stop flags
                    g = dist.all_sum([time.process_time() - c0, float(frames), prog.train_s, *stop.flags(prog)])
                    prog.cpu_s += g[0]
                    prog.frames += int(g[1])
                    prog.clock_s = g[2] / dist.world
                    stopped_by = stop.decide(g[3:])
                    if cfg.max_updates is None:
                        bar.update(1)
                    bar.set_postfix(loss=f"{ds / max(dn, 1):.4f}", fps=f"{prog.frames / max(prog.train_s, 1e-9):.0f}")
                    due_eval = bool(cfg.eval_every) and prog.updates >= prog.next_eval
                    while cfg.eval_every and prog.next_eval <= prog.updates:
                        prog.next_eval += cfg.eval_every
                    if stopped_by or due_eval or prog.updates // cfg.save_every > before // cfg.save_every:
                        checkpoint()
                    if due_eval:
                        evaluate()
                        model.train()
                        if only:
                            freeze_norm_stats(model)
                        stopped_by = stopped_by or stop.reason(prog, dist)  # a stop asked for during it
                    if stopped_by:
                        break
            if prog.batch < len(batches):
                break  # stopped inside the epoch: last/ resumes at this batch
            t0 = time.monotonic()
            g = dist.all_sum([prog.s, prog.n, prog.aux_s, prog.aux_n])
            dist.check_in_sync(model)
            train_loss = g[0] / max(g[1], 1.0)
            fps = g[1] / max(prog.epoch_s, 1e-9)
            val_loss = _validate(model, val_store, cfg, dist, bf16)
            prog.train_s += time.monotonic() - t0
            epoch_row = [
                epoch + 1, f"{train_loss:.6g}", "" if val_loss is None else f"{val_loss:.6g}",
                f"{cfg.lr_at(epoch, max(prog.updates - 1, 0), prog.clock_s / 60.0):.3g}", int(g[1]), f"{fps:.1f}", f"{prog.epoch_s:.1f}",
                f"{g[2] / g[3]:.6g}" if g[3] else "", prog.updates, prog.frames,
                f"{prog.train_s / 60:.2f}", f"{prog.cpu_s / 60:.2f}",
            ]
            score = val_loss if val_loss is not None else train_loss
            if main:
                new = not csv_path.is_file() or epoch == 0
                with csv_path.open("w" if new else "a", newline="") as f:
                    wr = csv.writer(f)
                    if new:
                        wr.writerow(CSV_FIELDS)
                    wr.writerow(epoch_row)
                plot_losses(csv_path, out / "losses.png")
                if score < prog.best:
                    save_checkpoint(out / "best", model, model_name, cfg.limits,
                                    {**data_info, "epoch": epoch + 1, "updates": prog.updates})
                log.info("epoch %d: train %.5f val %s, %.0f frames/s, %d updates", epoch + 1, train_loss, val_loss,
                         fps, prog.updates)
            prog.best = min(prog.best, score)
            prog.epoch, prog.batch = epoch + 1, 0
            prog.s = prog.n = prog.aux_s = prog.aux_n = prog.epoch_s = 0.0
            checkpoint()
            if stopped_by is None:
                stopped_by = stop.reason(prog, dist)
    bar.close()
    stopped_by = stopped_by or "epochs"
    if stopped_by != "signal" and evaluator is not None:
        evaluate()  # the end of the curve
    save_summary(stopped_by)
    if main:
        log.info("stopped by %s after %d updates, %d frames, %.1f min", stopped_by, prog.updates, prog.frames,
                 prog.train_s / 60)
    dist.close()
    return TrainResult(out, prog.epoch, train_loss, val_loss, fps, mix, prog.updates, prog.frames, prog.train_s,
                       stopped_by)
