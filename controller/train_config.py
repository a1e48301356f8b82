"""The training config: optimization, the learning-rate rule, the budget, the dataset and the limits.

Loaded from YAML/JSON (`load_config_file`: sections `train` and `model`), validated in
`__post_init__` with errors that name the field and the value; saved as JSON in every run.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller.config import CommandLimits, _check, check_field_types, cpu_has_amx
from controller.dataset import DatasetConfig
from controller.errors import ConfigError
from controller.partial import mode_indices
from controller.schedule import cosine_lr, paper_lr

LR_RULES = ("paper", "cosine", "range")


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
    These experiment knobs (trainable_modes, yaw_emphasis, aux_*) reach the training loop through
    controller.train_hooks.

    ema_decay (0 = off): the run keeps an exponential moving average of the weights (controller.ema;
    the decay ramps up as (1 + n) / (10 + n) to ema_decay over the first updates), and the average is
    the policy it validates, evaluates and saves (`model.pt` of last/ and best/); the trained weights
    travel in last/train_model.pt for the exact resume.

    batch_size is the global batch (split over DDP processes). lr_rule `paper`: the learning rate
    is base_lr * batch_size * dataset.k2 and decays by lr_gamma at the lr_milestones fractions of
    `epochs` (the paper's 70 and 140 of 200). lr_rule `cosine` (the rule for a budget in updates):
    peak_lr (e.g. from `decision-nav controller lr-range`), a linear warmup over warmup_updates and
    a half cosine to min_lr_ratio x peak_lr at max_updates (lr_horizon_minutes: the cosine's position is
    the larger of updates / max_updates and training minutes / lr_horizon_minutes, so that a run a
    minutes budget ends decays to its floor on a slower machine too, at fewer updates). lr_rule `range` (the LR range test,
    controller.lr_range): the rate grows geometrically from min_lr_ratio x peak_lr to peak_lr over
    max_updates.

    The budget: the run stops after max_updates optimizer updates, after budget_minutes of training
    wall time (closed-loop evaluations excluded), or after `epochs`, whichever comes first
    (stop_at_updates: an earlier stop that leaves the schedule's horizon at max_updates, for runs
    trained in rounds); it saves
    its exact resume point every save_every updates and when it stops (SIGINT/SIGTERM included).
    eval_every: every that many updates an evaluator (given by the caller: `decision-nav train
    --eval-every` drives seeded closed-loop trials) scores the current weights (0 = never).
    """

    epochs: int = 200
    batch_size: int = 36
    base_lr: float = 1e-7
    weight_decay: float = 5e-4
    lr_milestones: tuple[float, ...] = (0.35, 0.7)
    lr_gamma: float = 0.1
    grad_clip: float = 10.0
    ema_decay: float = 0.0
    bf16: str = "auto"
    seed: int = 0
    threads: int | None = 1
    init_from: str | None = None
    trainable_modes: tuple[str, ...] | None = None
    yaw_emphasis: float = 0.0
    aux_targets: tuple[str, ...] = ()
    aux_weight: float = 0.0
    aux_lr_factor: float = 1.0
    lr_rule: str = "paper"
    peak_lr: float | None = None
    warmup_updates: int = 0
    min_lr_ratio: float = 0.05
    max_updates: int | None = None
    lr_horizon_minutes: float | None = None
    stop_at_updates: int | None = None
    budget_minutes: float | None = None
    save_every: int = 250
    eval_every: int = 0
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    limits: CommandLimits = field(default_factory=CommandLimits)

    def __post_init__(self) -> None:
        check_field_types(self)
        _check(isinstance(self.dataset, DatasetConfig), "dataset", self.dataset, "expected a DatasetConfig")
        _check(isinstance(self.limits, CommandLimits), "limits", self.limits, "expected a CommandLimits")
        _check(isinstance(self.lr_milestones, (list, tuple))
               and all(isinstance(m, (int, float)) and not isinstance(m, bool) for m in self.lr_milestones),
               "lr_milestones", self.lr_milestones, "expected a list of fractions of the epochs in (0, 1)")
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
        _check(0 <= self.ema_decay < 1, "ema_decay", self.ema_decay,
               "expected 0 (off) or a decay in (0, 1), e.g. 0.999")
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
        _check(self.lr_rule in LR_RULES, "lr_rule", self.lr_rule, f"expected one of {list(LR_RULES)}")
        _check(self.peak_lr is None or self.peak_lr > 0, "peak_lr", self.peak_lr, "expected > 0 or null")
        if self.lr_rule != "paper":
            _check(self.peak_lr is not None, "peak_lr", self.peak_lr,
                   f"lr_rule {self.lr_rule} needs a peak learning rate (decision-nav controller lr-range suggests one)")
            _check(self.max_updates is not None, "max_updates", self.max_updates,
                   f"lr_rule {self.lr_rule} follows max_updates: give the budget in updates")
        _check(isinstance(self.warmup_updates, int) and self.warmup_updates >= 0, "warmup_updates",
               self.warmup_updates, "expected an int >= 0")
        _check(0 <= self.min_lr_ratio <= 1, "min_lr_ratio", self.min_lr_ratio, "expected 0..1")
        _check(self.lr_rule != "range" or self.min_lr_ratio > 0, "min_lr_ratio", self.min_lr_ratio,
               "lr_rule range starts at min_lr_ratio x peak_lr: expected > 0")
        _check(self.lr_horizon_minutes is None or (self.lr_rule == "cosine" and self.lr_horizon_minutes > 0),
               "lr_horizon_minutes", self.lr_horizon_minutes, "expected > 0 minutes with lr_rule cosine, or null")
        _check(self.max_updates is None or (isinstance(self.max_updates, int) and self.max_updates >= 1),
               "max_updates", self.max_updates, "expected an int >= 1 or null")
        _check(self.stop_at_updates is None or (isinstance(self.stop_at_updates, int) and self.stop_at_updates >= 1),
               "stop_at_updates", self.stop_at_updates, "expected an int >= 1 or null")
        _check(self.budget_minutes is None or self.budget_minutes > 0, "budget_minutes", self.budget_minutes,
               "expected > 0 or null")
        _check(isinstance(self.save_every, int) and self.save_every >= 1, "save_every", self.save_every,
               "expected an int >= 1 (updates)")
        _check(isinstance(self.eval_every, int) and self.eval_every >= 0, "eval_every", self.eval_every,
               "expected an int >= 0 (updates; 0 = never)")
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
        """The peak learning rate: peak_lr (cosine rule) or BaseLR x BS x k2 (paper rule)."""
        if self.lr_rule != "paper":
            return float(self.peak_lr)
        return self.base_lr * self.batch_size * self.dataset.k2

    def lr_at(self, epoch: int, update: int, minutes: float = 0.0) -> float:
        """The learning rate of the update after `update` updates, in epoch `epoch` (both from 0),
        `minutes` of training into the run (used by lr_horizon_minutes only)."""
        if self.lr_rule == "range":
            return self.lr * self.min_lr_ratio ** (1.0 - min(update, int(self.max_updates)) / int(self.max_updates))
        if self.lr_rule == "cosine":
            total, pos = int(self.max_updates), float(update)
            if self.lr_horizon_minutes and update >= self.warmup_updates:
                by_time = self.warmup_updates + (total - self.warmup_updates) * minutes / self.lr_horizon_minutes
                pos = max(pos, by_time)
            return cosine_lr(self.lr, pos, total, self.warmup_updates, self.min_lr_ratio)
        lr = paper_lr(self.lr, epoch, self.milestones(), self.lr_gamma)
        if self.warmup_updates and update < self.warmup_updates:
            lr *= (update + 1) / self.warmup_updates
        return lr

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
        _check(isinstance(d, dict), "train", d, "expected a mapping of field: value")
        d = dict(d)
        ds = d.pop("dataset", {}) or {}
        lim = d.pop("limits", {}) or {}
        for c, sub in ((cls, d), (DatasetConfig, ds), (CommandLimits, lim)):
            _check(isinstance(sub, dict), c.__name__, sub, "expected a mapping of field: value")
            names = {f.name for f in dataclasses.fields(c)} - {"dataset", "limits"}
            bad = sorted(set(sub) - names)
            if bad:
                raise ConfigError(f"unknown {c.__name__} field(s) {bad}; valid: {sorted(names)}")
        return cls(dataset=DatasetConfig(**ds), limits=CommandLimits(**lim), **d)


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """`over` on top of `base`: mappings merged key by key, any other value replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_composed(p: Path, chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The mapping of one config file with its `base:` (a file path relative to it) merged beneath."""
    import yaml

    if not p.is_file():
        where = f" (base of {chain[-1]})" if chain else ""
        raise ConfigError(f"config file {p} does not exist{where}")
    try:
        d = yaml.safe_load(p.read_text()) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise ConfigError(f"{p}: not valid YAML or JSON ({' '.join(str(err).split())})") from None
    if not isinstance(d, dict):
        raise ConfigError(f"{p}: expected a mapping with sections `train` and `model`, got {type(d).__name__}")
    base = d.pop("base", None)
    if base is None:
        return d
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{p}: base={base!r}: expected the path of another config file, relative to this one")
    bp = (p.parent / base).resolve()
    if bp in chain or bp == p.resolve():
        raise ConfigError(f"{p}: base {base}: the bases form a cycle ({' -> '.join(str(c) for c in (*chain, p, bp))})")
    return _merge(_read_composed(bp, (*chain, p.resolve())), d)


def load_config_file(path: str | Path) -> tuple[TrainConfig, dict[str, Any]]:
    """A YAML or JSON file with sections `train` (incl. `dataset`, `limits`) and `model` (overrides),
    and optionally `base: FILE` (relative to it): that file's settings beneath this one's, mappings
    merged key by key (so a step of a lineage names only what it changes)."""
    p = Path(path)
    d = _read_composed(p)
    bad = sorted(set(d) - {"train", "model"})
    if bad:
        raise ConfigError(f"{p}: unknown section(s) {bad}; valid: ['base', 'model', 'train']")
    model = d.get("model", {}) or {}
    if not isinstance(model, dict):
        raise ConfigError(f"{p}: section `model` must map model config fields to values, got {model!r}")
    train = d.get("train", {}) or {}
    try:
        return TrainConfig.from_dict(train), dict(model)
    except ConfigError as err:
        raise ConfigError(f"{p}: {err}") from None
