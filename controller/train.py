"""Training: AdamW, a learning-rate rule, a budget in updates or minutes, exact resume after any stop, DDP.

Output directory: `losses.csv` and `losses.png` (train/validation loss per epoch, with the updates,
frames and minutes so far), `curve.csv` / `curve.png` (closed-loop SR / CR against updates, when an
evaluator is given), `summary.json` (updates, frames, wall and CPU time, why the run stopped, the
CPU), `data_mix.json` (the mode mix before/after resampling), `last/` (model + the exact resume
point, saved every `save_every` updates and when the run stops; controller.train_state) and `best/`
(the lowest validation loss). Under `torchrun --nproc-per-node N` the same code trains with
DistributedDataParallel (gloo).

`train` runs the steps of `_Run` in order: prepare (config, threads, model config, resume checks),
data, optimizer (model, param groups, warm start or resume), outputs, then epochs of updates
(`train_epoch`, `end_epoch`) until the budget or a stop, and finish (the last curve point, the
summary). Experiment knobs reach the loop only through `controller.train_hooks`.

Every batch draws its dropout masks and augmentation from a seed of (seed, epoch, batch, rank), so
a run stopped after any batch and resumed gives the weights the uninterrupted run would have.
"""

from __future__ import annotations

import json
import logging
import os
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

from controller.checkpoint import save_checkpoint
from controller.config import ModelConfig, cpu_facts
from controller.curve import (
    append_curve,
    append_losses,
    plot_curve,
    plot_losses,
    read_curve,
    truncate_curve,
    truncate_losses,
)
from controller.dataset import FrameStore, load_split
from controller.dist import Dist
from controller.ema import Ema
from controller.errors import CheckpointError, ConfigError
from controller.registry import get_spec, model_config
from controller.sampler import (
    Batch,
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
from controller.train_hooks import TrainHooks, hooks_for
from controller.train_state import Progress, Stop, load_last, recover_last, save_last, warm_start
from core.outputs import shown_path

__all__ = ["Dist", "TrainConfig", "TrainResult", "load_config_file", "train"]

log = logging.getLogger(__name__)

Evaluator = Callable[[Path, int], list[dict[str, Any]]]
"""(checkpoint directory, updates so far) -> rows of {task, trials, sr, cr} (controller.curve)."""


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


def _batch_seed(cfg: TrainConfig, epoch: int, batch: int, rank: int) -> int:
    return int(np.random.SeedSequence([cfg.seed, epoch, batch, rank]).generate_state(1)[0])


def _scale(cfg: TrainConfig) -> tuple[float, float]:
    return cfg.limits.velocity_scale, cfg.limits.yaw_rate_scale


def _validate(model: nn.Module, store: FrameStore | None, cfg: TrainConfig, dist: Dist, bf16: bool,
              hooks: TrainHooks | None = None) -> float | None:
    """The mean validation loss of `store` over the ranks (None without validation sequences)."""
    if store is None or len(store.sequences) == 0:
        return None
    hooks = hooks or hooks_for(cfg)
    model.eval()
    ids = np.arange(len(store.sequences))
    s = n = 0.0
    seqs = store.sequences
    for m in np.unique(seqs.mode):
        if not hooks.validates(int(m)):
            continue
        sel = ids[seqs.mode == m][dist.rank :: dist.world]
        for i in range(0, len(sel), cfg.batch_size):
            b = assemble(store, sel[i : i + cfg.batch_size], cfg.dataset, _scale(cfg), None, augment=False)
            ds, dn = sequence_loss(model, b.frames, b.modes, b.targets, b.weights, bf16)
            s, n = s + ds, n + dn
    s, n = dist.all_sum([s, n])
    return s / max(n, 1.0)


class _Run:
    """One training run: its shared state and one method per step (see the module doc)."""

    def __init__(self, model_name: str, out: Path, cfg: TrainConfig, resume: bool,
                 evaluator: Evaluator | None, on_batch: Callable[[int, float, float], None] | None) -> None:
        self.model_name, self.out, self.cfg, self.resume = model_name, out, cfg, resume
        self.evaluator, self.on_batch = evaluator, on_batch
        self.hooks = hooks_for(cfg)
        self.last, self.csv_path, self.curve_path = out / "last", out / "losses.csv", out / "curve.csv"
        self.train_loss, self.val_loss, self.fps = float("nan"), None, 0.0
        self.stopped_by: str | None = None

    # --- before the loop ----------------------------------------------------------------------
    def prepare(self, model_cfg: str | ModelConfig, model_overrides: dict[str, Any] | None) -> None:
        """The process group, torch threads, the model config (checked before any data is read) and
        whether `out` holds a run exactly when resuming."""
        cfg, out = self.cfg, self.out
        if cfg.eval_every and self.evaluator is None:
            raise ConfigError(f"eval_every={cfg.eval_every}: needs an evaluator (decision-nav train --eval-every)")
        self.dist = dist = Dist.from_env()
        self.main = dist.rank == 0
        self.threads = cfg.threads or max(1, (os.cpu_count() or 1) // dist.world)
        torch.set_num_threads(self.threads)
        self.mcfg = self.hooks.model_config(model_config(self.model_name, model_cfg, **(model_overrides or {})))
        get_spec(self.model_name).cls.check_config(self.mcfg)
        if self.main:
            recover_last(out)
        dist.barrier()
        held = (self.last / "train_state.pt").is_file()
        if self.resume and not held:
            raise CheckpointError(f"{out}: nothing to resume (no last/train_state.pt)")
        if not self.resume and held:
            raise CheckpointError(
                f"{out} already holds a training run; pass --resume to continue it or choose another --out"
            )

    def load_data(self, data: str | Path) -> None:
        """The training and validation stores, and the data mix report."""
        cfg, dist = self.cfg, self.dist
        # rank 0 writes the resize caches of a new dataset first and the others then map them: ranks
        # writing them side by side each keep their own copy mapped (twice the disk, 58 GB at 112 x 112)
        # (a failure on rank 0 still releases the others, which then meet it themselves)
        if dist.rank != 0:
            dist.barrier()
        try:
            self.train_store, self.val_store, meta = load_split(data, self.mcfg, cfg.dataset, self.hooks.aux_targets)
        finally:
            if dist.rank == 0:
                dist.barrier()
        seqs = self.train_store.sequences
        self.mix = mix_report(seqs, sequence_weights(seqs, cfg.dataset))
        self.mix["runs"] = run_report(seqs, cfg.dataset)
        self.mix.update(self.hooks.report(self.train_store))
        if self.main:
            for w in run_warnings(self.mix["runs"]):
                log.warning(w)
        fps = float(meta.get("fps", 15.0))
        self.data_info = {"fps": fps, "stride": cfg.dataset.stride, "step_hz": fps / cfg.dataset.stride,
                          "dataset": shown_path(data)}

    def build(self) -> None:
        """The model (seeded), its trained parameters and AdamW; the weights of a warm start or the
        resume point; the DDP wrapper."""
        cfg, dist = self.cfg, self.dist
        torch.manual_seed(cfg.seed)
        self.model = model = get_spec(self.model_name).cls(self.mcfg)
        self.params = self.hooks.params(model)
        self.opt = torch.optim.AdamW(self.hooks.param_groups(model, self.params), lr=cfg.lr,
                                     weight_decay=cfg.weight_decay)
        self.prog = Progress()
        if cfg.init_from and not self.resume:
            warm_start(model, self.model_name, self.mcfg, Path(cfg.init_from))
        self.ema = Ema(model, cfg.ema_decay) if cfg.ema_decay else None
        if self.resume:
            self.prog = load_last(self.last, model, self.opt, self.model_name, self.mcfg,
                                  self.ema.model if self.ema else None)
            if self.ema is not None:
                self.ema.updates = self.prog.updates
            if dist.rank != 0:  # the epoch's loss sums so far are global: rank 0 carries them
                self.prog.clear_sums()
        self.policy: nn.Module = self.ema.model if self.ema else model  # what is validated, evaluated, saved
        self.net: nn.Module = model
        if dist.world > 1:
            self.net = nn.parallel.DistributedDataParallel(model, find_unused_parameters=True)
        self.bf16 = cfg.use_bf16()

    def open_outputs(self) -> None:
        """data_mix.json and train_config.json; on resume, the records after the resume point dropped."""
        cfg, out, prog = self.cfg, self.out, self.prog
        if self.main:
            out.mkdir(parents=True, exist_ok=True)
            (out / "data_mix.json").write_text(json.dumps(self.mix, indent=2))
            (out / "train_config.json").write_text(json.dumps({
                "model": self.model_name, "model_config": self.mcfg.to_dict(), "train": cfg.to_dict(),
                "world_size": self.dist.world, "threads": self.threads, "bf16_autocast": self.bf16, "lr": cfg.lr,
            }, indent=2))
            if self.resume:  # drop what came after the resume point (a crash after it)
                truncate_losses(self.csv_path, prog.epoch)
                truncate_curve(self.curve_path, prog.updates)
        if cfg.eval_every and prog.next_eval == 0:
            prog.next_eval = cfg.eval_every
        self.facts = cpu_facts()
        curve_rows = read_curve(self.curve_path) if self.resume else []
        self.evaluated_at = curve_rows[-1]["updates"] if curve_rows else -1  # not again at a resumed run's end

    # --- the loop -----------------------------------------------------------------------------
    def fit(self, progress: bool) -> None:
        """Epochs until `cfg.epochs`, the budget or a signal."""
        cfg, prog = self.cfg, self.prog
        self.bar = tqdm(total=cfg.max_updates, initial=prog.updates, desc="train", unit="upd",
                        disable=not (progress and self.main), smoothing=0.05)
        with Stop(cfg) as self.stop:
            self.stopped_by = self.stop.reason(prog, self.dist)
            while self.stopped_by is None and prog.epoch < cfg.epochs:
                epoch = prog.epoch
                if not self.train_epoch(epoch):
                    break  # stopped inside the epoch: last/ resumes at this batch
                self.end_epoch(epoch)
                self.stopped_by = self.stopped_by or self.stop.reason(prog, self.dist)
        self.bar.close()

    def train_epoch(self, epoch: int) -> bool:
        """The batches of `epoch` from `prog.batch` on, until a stop; whether the epoch was finished."""
        cfg, prog, dist, store = self.cfg, self.prog, self.dist, self.train_store
        batches = epoch_batches(store.sequences, cfg.dataset, cfg.batch_size, cfg.seed, epoch, dist.rank, dist.world)
        pad = global_batch_lengths(store.sequences, cfg.dataset, cfg.batch_size, cfg.seed, epoch, dist.world)
        self.hooks.train_mode(self.model)
        if cfg.max_updates is None:
            self.bar.reset(total=len(batches))
            self.bar.update(prog.batch)
        self.bar.set_description(f"epoch {epoch + 1}/{cfg.epochs}")

        def load(i: int) -> Batch:
            gen = torch.Generator().manual_seed(_batch_seed(cfg, epoch, i, dist.rank))
            return assemble(store, batches[i], cfg.dataset, _scale(cfg), gen, augment=True, pad_to=pad[i])

        # One batch is assembled ahead in a thread (torch releases the GIL) from its own generator.
        with ThreadPoolExecutor(1) as pool:
            fut = pool.submit(load, prog.batch) if prog.batch < len(batches) else None
            while prog.batch < len(batches):
                i = prog.batch
                t0, c0 = time.monotonic(), time.process_time()
                b = fut.result()
                if i + 1 < len(batches):
                    fut = pool.submit(load, i + 1)
                before = prog.updates
                loss = self.train_batch(epoch, i, b)
                self.count_batch(b, loss, t0, c0)
                if self.save_or_evaluate(before):
                    break
        return prog.batch >= len(batches)

    def train_batch(self, epoch: int, i: int, b: Batch) -> float:
        """TBPTT over batch `i` of `epoch` (an update every k1 steps); its mean loss."""
        prog = self.prog
        torch.manual_seed(_batch_seed(self.cfg, epoch, i, self.dist.rank) + 1)  # this batch's dropout masks
        aux_sums = [0.0, 0.0]
        ds, dn = tbptt_batch(self.net, b.frames, b.modes, b.targets, self.hooks.weights(b), b.k1, b.k2,
                             lambda: self.update(epoch), self.bf16, self.hooks.aux(b), aux_sums)
        prog.s, prog.n = prog.s + ds, prog.n + dn
        if self.on_batch is not None:
            self.on_batch(prog.updates, self.opt.param_groups[0]["lr"], ds / max(dn, 1.0))
        prog.aux_s, prog.aux_n = prog.aux_s + aux_sums[0], prog.aux_n + aux_sums[1]
        return ds / max(dn, 1)

    def update(self, epoch: int) -> None:
        """One optimizer update at the learning rate of this point of the schedule (clipped gradients)."""
        cfg, prog = self.cfg, self.prog
        lr = cfg.lr_at(epoch, prog.updates, prog.clock_s / 60.0)
        for g in self.opt.param_groups:
            g["lr"] = lr * g["lr_factor"]
        nn.utils.clip_grad_norm_(self.params, cfg.grad_clip)
        self.opt.step()
        self.opt.zero_grad(set_to_none=True)
        if self.ema is not None:
            self.ema.update(self.model)
        prog.updates += 1
        if cfg.max_updates is not None:
            self.bar.update(1)

    def count_batch(self, b: Batch, loss: float, t0: float, c0: float) -> None:
        """The batch's time and frames added up over the ranks, and whether a rank asks to stop (one
        collective a batch)."""
        prog, dist = self.prog, self.dist
        frames = int(b.weights.sum())
        prog.batch += 1
        dt = time.monotonic() - t0
        prog.train_s += dt
        prog.epoch_s += dt
        g = dist.all_sum([time.process_time() - c0, float(frames), prog.train_s, *self.stop.flags(prog)])
        prog.cpu_s += g[0]
        prog.frames += int(g[1])
        prog.clock_s = g[2] / dist.world
        self.stopped_by = self.stop.decide(g[3:])
        if self.cfg.max_updates is None:
            self.bar.update(1)
        self.bar.set_postfix(loss=f"{loss:.4f}", fps=f"{prog.frames / max(prog.train_s, 1e-9):.0f}")

    def save_or_evaluate(self, before: int) -> bool:
        """The resume point when stopping, evaluating or past a `save_every`; the curve point when due;
        whether the run stops after this batch."""
        cfg, prog = self.cfg, self.prog
        due_eval = bool(cfg.eval_every) and prog.updates >= prog.next_eval
        while cfg.eval_every and prog.next_eval <= prog.updates:
            prog.next_eval += cfg.eval_every
        if self.stopped_by or due_eval or prog.updates // cfg.save_every > before // cfg.save_every:
            self.checkpoint()
        if due_eval:
            self.evaluate()
            self.hooks.train_mode(self.model)
            self.stopped_by = self.stopped_by or self.stop.reason(prog, self.dist)  # a stop asked for during it
        return bool(self.stopped_by)

    def end_epoch(self, epoch: int) -> None:
        """The epoch's losses (validation included), its losses.csv row, best/ and the resume point."""
        cfg, prog, dist = self.cfg, self.prog, self.dist
        t0 = time.monotonic()
        g = dist.all_sum(prog.sums())
        dist.check_in_sync(self.model)
        self.train_loss = g[0] / max(g[1], 1.0)
        self.fps = g[1] / max(prog.epoch_s, 1e-9)
        self.val_loss = _validate(self.policy, self.val_store, cfg, dist, self.bf16, self.hooks)
        prog.train_s += time.monotonic() - t0
        score = self.val_loss if self.val_loss is not None else self.train_loss
        if self.main:
            self.write_epoch(epoch, g, score)
        prog.best = min(prog.best, score)
        prog.epoch, prog.batch = epoch + 1, 0
        prog.clear_sums()
        prog.epoch_s = 0.0
        self.checkpoint()

    def write_epoch(self, epoch: int, g: list[float], score: float) -> None:
        """The epoch's losses.csv row and plot, and best/ when `score` is the lowest so far (rank 0)."""
        cfg, prog, val = self.cfg, self.prog, self.val_loss
        row = [
            epoch + 1, f"{self.train_loss:.6g}", "" if val is None else f"{val:.6g}",
            f"{cfg.lr_at(epoch, max(prog.updates - 1, 0), prog.clock_s / 60.0):.3g}", int(g[1]), f"{self.fps:.1f}",
            f"{prog.epoch_s:.1f}", f"{g[2] / g[3]:.6g}" if g[3] else "", prog.updates, prog.frames,
            f"{prog.train_s / 60:.2f}", f"{prog.cpu_s / 60:.2f}",
        ]
        append_losses(self.csv_path, row, fresh=epoch == 0)
        plot_losses(self.csv_path, self.out / "losses.png")
        if score < prog.best:
            save_checkpoint(self.out / "best", self.policy, self.model_name, cfg.limits,
                            {**self.data_info, "epoch": epoch + 1, "updates": prog.updates})
        log.info("epoch %d: train %.5f val %s, %.0f frames/s, %d updates", epoch + 1, self.train_loss, val,
                 self.fps, prog.updates)

    # --- records ------------------------------------------------------------------------------
    def checkpoint(self) -> None:
        """The resume point and the summary so far (collective: every rank calls it)."""
        prog = self.prog
        g = self.dist.all_sum(prog.sums())
        if self.main:
            saved = Progress(**{**prog.to_dict(), "s": g[0], "n": g[1], "aux_s": g[2], "aux_n": g[3]})
            save_last(self.out, self.policy, self.model_name, self.cfg.limits, self.data_info, self.opt, saved,
                      self.mcfg, self.model if self.ema else None)
            self.save_summary(None)
        self.dist.barrier()

    def evaluate(self) -> None:
        """One point of the learning curve: the evaluator scores last/ (rank 0; once per update count)."""
        prog = self.prog
        if self.evaluator is None or self.evaluated_at == prog.updates:
            return
        t0 = time.monotonic()
        if self.main:
            rows = self.evaluator(self.out / "last", prog.updates)
            for r in rows:
                r.update(updates=prog.updates, frames=prog.frames, train_minutes=round(prog.train_s / 60.0, 3))
            append_curve(self.curve_path, rows)
            plot_curve(self.curve_path, self.out / "curve.png", f"{self.model_name}: closed-loop SR / CR")
            log.info("eval at %d updates: %s", prog.updates,
                     ", ".join(f"{r['task']} SR {100 * r['sr']:.0f}% CR {100 * r['cr']:.0f}%" for r in rows))
        self.dist.barrier()
        self.evaluated_at = prog.updates
        prog.eval_s += time.monotonic() - t0

    def save_summary(self, stopped_by: str | None) -> None:
        """summary.json: the counters, the budget's settings and the CPU (rank 0)."""
        if not self.main:
            return
        cfg, prog = self.cfg, self.prog
        mins = prog.train_s / 60.0
        summary = {
            "model": self.model_name,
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
            "world_size": self.dist.world,
            "threads": self.threads,
            "bf16_autocast": self.bf16,
            **self.facts,
        }
        tmp = self.out / "summary.json.tmp"
        tmp.write_text(json.dumps(summary, indent=2))
        os.replace(tmp, self.out / "summary.json")

    def finish(self) -> TrainResult:
        """The curve's last point (unless stopped by a signal), the final summary; the result."""
        prog = self.prog
        stopped_by = self.stopped_by or "epochs"
        if stopped_by != "signal" and self.evaluator is not None:
            self.evaluate()
        self.save_summary(stopped_by)
        if self.main:
            log.info("stopped by %s after %d updates, %d frames, %.1f min", stopped_by, prog.updates, prog.frames,
                     prog.train_s / 60)
        self.dist.close()
        return TrainResult(self.out, prog.epoch, self.train_loss, self.val_loss, self.fps, self.mix, prog.updates,
                           prog.frames, prog.train_s, stopped_by)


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
    run = _Run(model_name, Path(out), cfg or TrainConfig(), resume, evaluator, on_batch)
    run.prepare(model_cfg, model_overrides)
    run.load_data(data)
    run.build()
    run.open_outputs()
    run.fit(progress)
    return run.finish()
