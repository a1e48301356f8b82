"""Training: AdamW, LR = base_lr x batch_size x k2, multi-step decay, clipping, exact resume, DDP.

Output directory: `losses.csv` and `losses.png` (train/validation loss per epoch),
`data_mix.json` (the mode mix before/after resampling), `last/` (model + `train_state.pt`, the
exact resume point) and `best/` (the lowest validation loss; the checkpoint to ship).
Under `torchrun --nproc-per-node N` the same code trains with DistributedDataParallel (gloo).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from controller.checkpoint import load_checkpoint, save_checkpoint
from controller.config import CommandLimits, ModelConfig, _check, cpu_has_amx
from controller.dataset import DatasetConfig, FrameStore, load_split
from controller.errors import CheckpointError, ConfigError
from controller.partial import freeze_except_modes, freeze_norm_stats, mode_indices, mode_mask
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

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    """Optimization settings (the paper's values; `bf16` "auto" = bf16 autocast where the CPU has AMX).

    threads: torch threads per process (default 1: on this 2-core machine a 2-thread job beside
    another busy process collapses; None = all cores divided by the processes).
    init_from: a checkpoint directory of the same model and config whose weights start the run
    (warm start: fine-tune the shipped checkpoint on new data, or continue a short run longer);
    the optimizer and the schedule start fresh.
    trainable_modes: mode labels whose memory cells (and head branches) alone are trained, every
    other weight and the BatchNorm statistics frozen, the loss over those modes' frames only
    (controller.partial; None = the whole model).
    yaw_emphasis: each training frame's loss weight is multiplied by 1 + yaw_emphasis * |yaw-rate
    label| (scaled), so that steering frames (turns, swerves, corrections onto a door's axis) count
    more against the straight driving around them (0 = off; validation stays unweighted).
    aux_targets / aux_weight: privileged per-frame labels (by name, from the `<episode>.aux.npz`
    files that `decision-nav sim label` writes) that an auxiliary linear head on the pooled features
    learns to predict, each label divided by its standard deviation over the labelled training
    frames; their mean squared error over the labelled frames (1 = the head knows nothing) is added
    with this weight, so that the features must encode them (the model's `aux_outputs` is set to
    their number; the head is not used at run time; the validation loss stays the command loss).
    aux_lr_factor: the auxiliary head's learning rate over the model's (a fine-tune of a few hundred
    steps leaves a fresh head near its random start at the model's rate, and its gradient into the
    features is then noise).

    batch_size is the global batch (split over DDP processes); the learning rate is
    base_lr * batch_size * dataset.k2; it decays by lr_gamma at the lr_milestones fractions of
    `epochs` (the paper's 70 and 140 of 200).
    """

    epochs: int = 200
    batch_size: int = 36
    base_lr: float = 1e-7
    weight_decay: float = 5e-4
    lr_milestones: tuple[float, ...] = (0.35, 0.7)
    lr_gamma: float = 0.1
    grad_clip: float = 10.0
    bf16: str = "auto"
    seed: int = 0
    threads: int | None = 1
    init_from: str | None = None
    trainable_modes: tuple[str, ...] | None = None
    yaw_emphasis: float = 0.0
    aux_targets: tuple[str, ...] = ()
    aux_weight: float = 0.0
    aux_lr_factor: float = 1.0
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    limits: CommandLimits = field(default_factory=CommandLimits)

    def __post_init__(self) -> None:
        _check(self.epochs >= 1, "epochs", self.epochs, "expected >= 1")
        _check(self.batch_size >= 1, "batch_size", self.batch_size, "expected >= 1")
        _check(self.base_lr > 0, "base_lr", self.base_lr, "expected > 0")
        _check(self.weight_decay >= 0, "weight_decay", self.weight_decay, "expected >= 0")
        object.__setattr__(self, "lr_milestones", tuple(self.lr_milestones))
        if self.trainable_modes is not None:
            _check(
                isinstance(self.trainable_modes, (list, tuple)) and len(self.trainable_modes) > 0,
                "trainable_modes",
                self.trainable_modes,
                "expected a non-empty list of mode labels or null",
            )
            object.__setattr__(self, "trainable_modes", tuple(self.trainable_modes))
            mode_indices(self.trainable_modes)
        _check(
            all(0 < m < 1 for m in self.lr_milestones),
            "lr_milestones",
            self.lr_milestones,
            "expected fractions of the epochs in (0, 1)",
        )
        _check(0 < self.lr_gamma <= 1, "lr_gamma", self.lr_gamma, "expected 0 < gamma <= 1")
        _check(self.grad_clip > 0, "grad_clip", self.grad_clip, "expected > 0")
        _check(self.yaw_emphasis >= 0, "yaw_emphasis", self.yaw_emphasis, "expected >= 0 (0 = off)")
        object.__setattr__(self, "aux_targets", tuple(self.aux_targets or ()))
        _check(
            all(isinstance(t, str) and t for t in self.aux_targets) and len(set(self.aux_targets)) == len(self.aux_targets),
            "aux_targets",
            self.aux_targets,
            "expected distinct label names (sim.aux_labels.LABELS, e.g. door_lateral)",
        )
        _check(self.aux_weight >= 0, "aux_weight", self.aux_weight, "expected >= 0")
        _check(self.aux_lr_factor > 0, "aux_lr_factor", self.aux_lr_factor, "expected > 0")
        _check(
            (self.aux_weight > 0) == bool(self.aux_targets),
            "aux_weight",
            self.aux_weight,
            f"must be > 0 exactly when aux_targets are named (aux_targets={list(self.aux_targets)})",
        )
        _check(self.bf16 in ("auto", "on", "off"), "bf16", self.bf16, "expected auto, on or off")
        _check(self.threads is None or self.threads >= 1, "threads", self.threads, "expected None or >= 1")
        _check(
            self.init_from is None or (Path(self.init_from) / "model.pt").is_file(),
            "init_from",
            self.init_from,
            "expected a checkpoint directory holding model.pt (e.g. RUN/best)",
        )

    def trainable_mode_indices(self) -> list[int] | None:
        """The integer codes of `trainable_modes` (None: the whole model is trained)."""
        return mode_indices(self.trainable_modes) if self.trainable_modes else None

    @property
    def lr(self) -> float:
        """LR = BaseLR x BS x k2."""
        return self.base_lr * self.batch_size * self.dataset.k2

    def milestones(self) -> list[int]:
        """Decay epochs (at least 1)."""
        return sorted({max(1, round(m * self.epochs)) for m in self.lr_milestones})

    def use_bf16(self) -> bool:
        """Whether training runs under bf16 autocast."""
        return self.bf16 == "on" or (self.bf16 == "auto" and cpu_has_amx())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        d = dataclasses.asdict(self)
        d["lr_milestones"] = list(self.lr_milestones)
        if self.trainable_modes is not None:
            d["trainable_modes"] = list(self.trainable_modes)
        d["aux_targets"] = list(self.aux_targets)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """From a dict with optional `dataset` and `limits` sections; unknown keys are an error."""
        d = dict(d)
        ds = d.pop("dataset", {}) or {}
        lim = d.pop("limits", {}) or {}
        for c, sub in ((cls, d), (DatasetConfig, ds), (CommandLimits, lim)):
            names = {f.name for f in dataclasses.fields(c)} - {"dataset", "limits"}
            bad = sorted(set(sub) - names)
            if bad:
                raise ConfigError(f"unknown {c.__name__} field(s) {bad}; valid: {sorted(names)}")
        return cls(dataset=DatasetConfig(**ds), limits=CommandLimits(**lim), **d)


def load_config_file(path: str | Path) -> tuple[TrainConfig, dict[str, Any]]:
    """A YAML or JSON file with sections `train` (incl. `dataset`, `limits`) and `model` (overrides)."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {p} does not exist")
    d = yaml.safe_load(p.read_text()) or {}
    bad = sorted(set(d) - {"train", "model"})
    if bad:
        raise ConfigError(f"{p}: unknown section(s) {bad}; valid: ['model', 'train']")
    return TrainConfig.from_dict(d.get("train", {}) or {}), dict(d.get("model", {}) or {})


@dataclass
class Dist:
    """The process group facts (world 1 when not under torchrun)."""

    rank: int = 0
    world: int = 1

    @classmethod
    def from_env(cls) -> Dist:
        """Initialize gloo when torchrun set WORLD_SIZE > 1."""
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world <= 1:
            return cls()
        import torch.distributed as dist

        if not dist.is_initialized():
            dist.init_process_group("gloo")
        return cls(dist.get_rank(), dist.get_world_size())

    def all_sum(self, values: list[float]) -> list[float]:
        """Sum floats over processes."""
        if self.world == 1:
            return values
        import torch.distributed as dist

        t = torch.tensor(values, dtype=torch.float64)
        dist.all_reduce(t)
        return t.tolist()

    def barrier(self) -> None:
        """Wait for every process (nothing when alone)."""
        if self.world > 1:
            import torch.distributed as dist

            dist.barrier()

    def check_in_sync(self, model: nn.Module) -> None:
        """Raise when the processes' weights differ (DDP keeps them identical)."""
        if self.world == 1:
            return
        import torch.distributed as dist

        with torch.no_grad():
            total = torch.stack([p.double().sum() for p in model.parameters()]).sum().view(1)
        gathered = [torch.zeros(1, dtype=torch.float64) for _ in range(self.world)]
        dist.all_gather(gathered, total)
        if any(abs(float(g) - float(total)) > 1e-9 * max(1.0, abs(float(total))) for g in gathered):
            raise RuntimeError(f"DDP processes diverged: weight sums {[float(g) for g in gathered]}")


@dataclass
class TrainResult:
    """Where the run wrote its outputs and its last losses."""

    out: Path
    epochs_done: int
    train_loss: float
    val_loss: float | None
    frames_per_s: float
    mix: dict[str, Any]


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


def _plot(csv_path: Path, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(csv_path.open()))
    ep = [int(r["epoch"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ep, [float(r["train_loss"]) for r in rows], label="train")
    val = [(int(r["epoch"]), float(r["val_loss"])) for r in rows if r["val_loss"]]
    if val:
        ax.plot(*zip(*val), label="validation")
    ax.set_xlabel("epoch")
    ax.set_ylabel("L2 loss (scaled actions)")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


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
) -> TrainResult:
    """Train `model_name` on the recorded dataset `data`, writing to `out` (see the module doc).

    Raises DatasetError for unusable data, CheckpointError when `out` holds a run and
    `resume` is False (or holds none and `resume` is True).
    """
    cfg = cfg or TrainConfig()
    out = Path(out)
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
    groups = [{"params": [q for q in params if id(q) not in head]}]
    aux_params = [q for q in params if id(q) in head]
    if aux_params:  # the auxiliary head at its own rate: a head still near its random start sends noise back
        groups.append({"params": aux_params, "lr": cfg.lr * cfg.aux_lr_factor})
    opt = torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, cfg.milestones(), cfg.lr_gamma)
    start_epoch, best = 0, float("inf")
    if cfg.init_from and not resume:
        _warm_start(model, model_name, mcfg, Path(cfg.init_from))
    if resume:
        st = torch.load(last / "train_state.pt", map_location="cpu", weights_only=True)
        if st["model_name"] != model_name or st["model_config"] != json.dumps(mcfg.to_dict(), sort_keys=True):
            raise CheckpointError(
                f"{last}: was trained as {st['model_name']} with another config; "
                "resume with the same --model and --config"
            )
        model.load_state_dict(torch.load(last / "model.pt", map_location="cpu", weights_only=True))
        opt.load_state_dict(st["optimizer"])
        sched.load_state_dict(st["scheduler"])
        torch.set_rng_state(st["torch_rng"])
        start_epoch, best = int(st["epoch"]), float(st["best"])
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
                    "bf16_autocast": cfg.use_bf16(),
                    "lr": cfg.lr,
                },
                indent=2,
            )
        )
    csv_path = out / "losses.csv"
    if main and resume and csv_path.is_file():  # drop rows of epochs after the resume point (a crash)
        rows = csv_path.read_text().splitlines()
        keep = [rows[0]] + [r for r in rows[1:] if int(r.split(",")[0]) <= start_epoch]
        csv_path.write_text("\n".join(keep) + "\n")
    epochs = range(start_epoch, cfg.epochs)
    train_loss, val_loss, fps = float("nan"), None, 0.0
    for epoch in epochs:
        torch.manual_seed(cfg.seed * 100003 + epoch * 101 + dist.rank)
        gen = torch.Generator().manual_seed(cfg.seed * 7919 + epoch * 13 + dist.rank)
        batches = epoch_batches(
            train_store.sequences, cfg.dataset, cfg.batch_size, cfg.seed, epoch, dist.rank, dist.world
        )
        pad = global_batch_lengths(train_store.sequences, cfg.dataset, cfg.batch_size, cfg.seed, epoch, dist.world)
        model.train()
        if only:
            freeze_norm_stats(model)
        s = n = 0.0
        aux_sums = [0.0, 0.0]  # the auxiliary loss's squared errors and labelled frames of this epoch
        t0 = time.monotonic()

        def step() -> None:
            nn.utils.clip_grad_norm_(params, cfg.grad_clip)
            opt.step()
            opt.zero_grad(set_to_none=True)

        bar = tqdm(
            total=len(batches),
            desc=f"epoch {epoch + 1}/{cfg.epochs}",
            unit="batch",
            disable=not (progress and main),
            leave=False,
        )

        def load(i: int, gen: torch.Generator = gen, batches: list = batches, pad: list = pad) -> Any:
            return assemble(train_store, batches[i], cfg.dataset, _scale(cfg), gen, augment=True, pad_to=pad[i])

        # One batch is assembled ahead in a thread (torch releases the GIL); the generator is used
        # by that thread alone and in batch order, so the augmentation stays reproducible.
        with ThreadPoolExecutor(1) as pool:
            fut = pool.submit(load, 0) if batches else None
            for i in range(len(batches)):
                b = fut.result()
                if i + 1 < len(batches):
                    fut = pool.submit(load, i + 1)
                w = mode_mask(b.weights, b.modes, only) if only else b.weights
                if cfg.yaw_emphasis > 0:
                    w = w * (1.0 + cfg.yaw_emphasis * b.targets[..., 1].abs())
                aux = (b.aux, cfg.aux_weight) if cfg.aux_targets else None
                ds, dn = tbptt_batch(net, b.frames, b.modes, b.targets, w, b.k1, b.k2, step, bf16, aux, aux_sums)
                s, n = s + ds, n + dn
                bar.update(1)
                bar.set_postfix(loss=f"{ds / max(dn, 1):.4f}", fps=f"{n / max(time.monotonic() - t0, 1e-9):.0f}")
        bar.close()
        s, n, aux_s, aux_n = dist.all_sum([s, n, *aux_sums])
        dist.check_in_sync(model)
        secs = time.monotonic() - t0
        fps = n / max(secs, 1e-9)
        train_loss = s / max(n, 1.0)
        val_loss = _validate(model, val_store, cfg, dist, bf16)
        lr = opt.param_groups[0]["lr"]
        sched.step()
        if main:
            new = not csv_path.is_file() or epoch == 0
            with csv_path.open("w" if new else "a", newline="") as f:
                w = csv.writer(f)
                if new:
                    w.writerow(["epoch", "train_loss", "val_loss", "lr", "frames", "frames_per_s", "seconds", "aux_loss"])
                w.writerow(
                    [
                        epoch + 1,
                        f"{train_loss:.6g}",
                        "" if val_loss is None else f"{val_loss:.6g}",
                        f"{lr:.3g}",
                        int(n),
                        f"{fps:.1f}",
                        f"{secs:.1f}",
                        f"{aux_s / aux_n:.6g}" if aux_n else "",
                    ]
                )
            _plot(csv_path, out / "losses.png")
            score = val_loss if val_loss is not None else train_loss
            if score < best:
                best = score
                save_checkpoint(out / "best", model, model_name, cfg.limits, {**data_info, "epoch": epoch + 1})
            save_checkpoint(last, model, model_name, cfg.limits, {**data_info, "epoch": epoch + 1})
            state = {
                "optimizer": opt.state_dict(),
                "scheduler": sched.state_dict(),
                "torch_rng": torch.get_rng_state(),
                "epoch": epoch + 1,
                "best": best,
                "model_name": model_name,
                "model_config": json.dumps(mcfg.to_dict(), sort_keys=True),
            }
            torch.save(state, last / "train_state.pt.tmp")
            os.replace(last / "train_state.pt.tmp", last / "train_state.pt")
            log.info("epoch %d: train %.5f val %s, %.0f frames/s", epoch + 1, train_loss, val_loss, fps)
    return TrainResult(out, cfg.epochs, train_loss, val_loss, fps, mix)
