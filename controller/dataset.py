"""The sequence dataset over recorded episodes (the simulator's format, docs/sim.md).

Frames are read once, resized to the model input and cached as uint8 in a cache folder apart from
the dataset (`frame_cache_dir`: $DECISION_NAV_CACHE/frames, else ~/.cache/decision-nav/frames; a
dataset folder is never written to); the caches are memory-mapped (`EpisodeFrames`), so DDP
processes on one machine share one copy in the page cache instead of holding one each. Sequences
take every `stride`-th frame (every phase of the stride gives its own sequences), are split
at mode changes and cut into windows of `seq_len` frames (times `elevator_factor` for
take-elevator); runs shorter than a window become one shorter, padded sequence when they
hold at least `min_seq_len` frames. The sampler resamples sequences to the target mode mix
of `mode_weights` and keeps all-straight go-forward sequences with weight `straight_keep_prob`;
inside a mode, `task_weights` weighs the sequences of a task (the episode's manifest `task`) up or down.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from controller.config import ModelConfig, _check, check_field_types
from controller.preprocess import resize_uint8
from core import dataset_format as fmt
from core.errors import DatasetError
from core.modes import Mode

log = logging.getLogger(__name__)


def _default_weights() -> dict[str, float]:
    return {"go-forward": 0.4, "turn-left": 0.2, "turn-right": 0.2, "take-elevator": 0.2}


# The modes whose sequences the flip augmentation may mirror. Not take-elevator: the elevator expert
# turns round in the cabin always to the left (sim.expert.ExpertConfig.turn_round_left_rad), a
# convention a mirror turns into a right turn on frames that look alike, i.e. a coin flip again.
MIRROR_MODES = ("go-forward", "turn-left", "turn-right")


@dataclass(frozen=True)
class DatasetConfig:
    """How sequences are cut, resampled and augmented (every value from the paper unless noted).

    stride 2 at the simulator's 15 Hz gives 7.5 Hz steps (the paper: every third frame of a
    ~30 Hz camera, 10 Hz), the nearest of 15 / 7.5 / 5 Hz; the policy must be stepped at
    fps / stride (`Policy.step_hz`).
    """

    stride: int = 2
    seq_len: int = 35
    k1: int = 5
    k2: int = 10
    elevator_factor: int = 3
    elevator_seq_len: int | None = None  # ours: take-elevator windows this long (None: seq_len x elevator_factor)
    min_seq_len: int = 5
    mode_weights: dict[str, float] = field(default_factory=_default_weights)
    task_weights: dict[str, float] = field(default_factory=dict)  # ours: a task's sequences count this much
    straight_keep_prob: float = 0.1
    straight_yaw_threshold: float = 0.15
    val_fraction: float = 0.1
    brightness: float = 0.4
    contrast: float = 0.4
    saturation: float = 0.4
    hue: float = 0.1
    grayscale_p: float = 0.1
    flip_p: float = 0.5
    flip_modes: tuple[str, ...] = MIRROR_MODES  # ours: the modes flip_p applies to
    group_by_mode: bool = True
    sequences_per_epoch: int | None = None

    def __post_init__(self) -> None:
        check_field_types(self)
        for name in ("stride", "seq_len", "k1", "k2", "elevator_factor", "min_seq_len"):
            v = getattr(self, name)
            _check(isinstance(v, int) and v >= 1, name, v, "expected an int >= 1")
        _check(self.k2 >= self.k1, "k2", self.k2, f"must be >= k1={self.k1}")
        _check(self.elevator_seq_len is None or (isinstance(self.elevator_seq_len, int) and self.elevator_seq_len >= 1),
               "elevator_seq_len", self.elevator_seq_len, "expected None or an int >= 1")
        _check(self.min_seq_len <= self.seq_len, "min_seq_len", self.min_seq_len, f"must be <= seq_len={self.seq_len}")
        labels = {m.label for m in Mode}
        _check(isinstance(self.mode_weights, dict), "mode_weights", self.mode_weights, "expected {mode: weight}")
        for k, v in self.mode_weights.items():
            _check(k in labels, "mode_weights", k, f"unknown mode; valid: {sorted(labels)}")
            _check(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0,
                   f"mode_weights[{k}]", v, "expected a finite number >= 0")
        _check(sum(self.mode_weights.values()) > 0, "mode_weights", self.mode_weights, "all weights are 0")
        _check(isinstance(self.flip_modes, (list, tuple)), "flip_modes", self.flip_modes, "expected a list of modes")
        object.__setattr__(self, "flip_modes", tuple(self.flip_modes))
        for k in self.flip_modes:
            _check(k in labels, "flip_modes", k, f"unknown mode; valid: {sorted(labels)}")
        _check(isinstance(self.task_weights, dict), "task_weights", self.task_weights, "expected {task: weight}")
        for k, v in self.task_weights.items():
            _check(isinstance(k, str) and k != "", "task_weights", k, "expected task names")
            _check(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0, f"task_weights[{k}]", v,
                   "expected a finite number >= 0")
        for name in ("straight_keep_prob", "val_fraction", "grayscale_p", "flip_p"):
            v = getattr(self, name)
            _check(0 <= v <= 1, name, v, "expected 0..1")
        for name in ("brightness", "contrast", "saturation"):
            v = getattr(self, name)
            _check(0 <= v < 1, name, v, "expected 0 <= a < 1")
        _check(0 <= self.hue <= 0.5, "hue", self.hue, "expected 0..0.5")
        _check(
            self.sequences_per_epoch is None or self.sequences_per_epoch >= 1,
            "sequences_per_epoch",
            self.sequences_per_epoch,
            "expected None or >= 1",
        )

    def window(self, mode: int) -> tuple[int, int, int]:
        """(L, k1, k2) for a mode: tripled (elevator_factor) for take-elevator, whose L is
        elevator_seq_len when set (a window longer than k2 is trained in chunks, the state carried)."""
        if mode != Mode.TAKE_ELEVATOR:
            return self.seq_len, self.k1, self.k2
        f = self.elevator_factor
        return self.elevator_seq_len or self.seq_len * f, self.k1 * f, self.k2 * f

    def required_modes(self) -> list[Mode]:
        """The modes training needs frames of: those with a weight above 0."""
        return [m for m in Mode if self.mode_weights.get(m.label, 0.0) > 0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dataclasses.asdict(self)


@dataclass
class Sequences:
    """Sequences as global frame indices: idx (N, Lmax) int64 padded with the last index, length (N,),
    mode (N,), straight (N,) bool (all |yaw rate| below the threshold), task (N,) int64 indices into
    `task_names` (the episodes' manifest tasks); `run_lengths` maps each mode to the lengths (steps)
    of its constant-mode runs, before they were cut into windows, and `run_onsets` to the step of
    each run where |yaw rate| first reaches `straight_yaw_threshold` (-1: never)."""

    idx: np.ndarray
    length: np.ndarray
    mode: np.ndarray
    straight: np.ndarray
    task: np.ndarray
    task_names: tuple[str, ...]
    run_lengths: dict[int, np.ndarray] = field(default_factory=dict)
    run_onsets: dict[int, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.length)


class EpisodeFrames:
    """The frames of many episodes as one (N, S, S, 3) uint8 array without concatenating them.

    Each part is an episode's array (a read-only memory map of its resize cache, or an in-memory
    array where no cache could be written); indexing with an int array of global frame indices of
    any shape gathers (*idx.shape, S, S, 3) from the parts.
    """

    def __init__(self, parts: list[np.ndarray]) -> None:
        if not parts:
            raise DatasetError("EpisodeFrames needs at least one episode")
        tail = parts[0].shape[1:]
        for a in parts:
            if a.ndim != 4 or a.shape[1:] != tail or a.dtype != np.uint8:
                raise DatasetError(f"episode frames must all be (T, {', '.join(map(str, tail))}) uint8, got "
                                   f"{a.shape} {a.dtype}")
        self._parts = parts
        self._starts = np.cumsum([0] + [len(a) for a in parts])
        self.shape = (int(self._starts[-1]), *tail)

    @property
    def lengths(self) -> list[int]:
        """Frames of each episode, in order."""
        return [len(a) for a in self._parts]

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, idx) -> np.ndarray:
        flat = np.asarray(idx, np.int64).reshape(-1)
        if flat.size and (flat.min() < 0 or flat.max() >= len(self)):
            raise IndexError(f"frame index out of range 0..{len(self) - 1}")
        out = np.empty((flat.size, *self.shape[1:]), np.uint8)
        ep = np.searchsorted(self._starts, flat, side="right") - 1
        for e in np.unique(ep):
            sel = ep == e
            out[sel] = self._parts[e][flat[sel] - self._starts[e]]
        return out.reshape(*np.shape(idx), *self.shape[1:])


@dataclass
class FrameStore:
    """All frames of a split: frames (N, S, S, 3) uint8 (an array or EpisodeFrames), actions (N, 2)
    float32, modes (N,) int64; aux (N, A) float32 privileged labels (NaN: unlabelled) divided by
    aux_scale (A,), their standard deviation over the labelled frames (so an auxiliary MSE of 1 is a
    head that knows nothing, 0 a perfect one), and aux_flip (A,) their signs under a left-right
    flip, when the training names `aux_targets` (else None)."""

    frames: np.ndarray | EpisodeFrames
    actions: np.ndarray
    modes: np.ndarray
    sequences: Sequences
    episodes: list[str]
    aux: np.ndarray | None = None
    aux_flip: np.ndarray | None = None
    aux_scale: np.ndarray | None = None


def aux_label_path(episode: str | Path) -> Path:
    """The labels file beside an episode (`decision-nav sim label` writes it: sim.aux_labels)."""
    p = Path(episode)
    return p.with_name(f"{p.stem}.aux.npz")


def read_aux_labels(
    root: Path, episodes: list[str], lengths: list[int], names: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """The labels `names` of every episode, concatenated -> ((sum T, A) float32 with NaN where an episode
    or frame has none, (A,) flip signs). Raises DatasetError when no episode carries one of the names."""
    cols = np.full((sum(lengths), len(names)), np.nan, np.float32)
    signs: dict[str, float] = {}
    start = 0
    for ep, n in zip(episodes, lengths):
        f = aux_label_path(ep)
        if f.is_file():
            with np.load(f) as z:
                values, file_names, flip = z["values"], [str(x) for x in z["names"]], z["flip_sign"]
            if values.shape != (n, len(file_names)):
                raise DatasetError(f"{f}: values {values.shape} do not match {n} frames x {len(file_names)} labels; "
                                   "re-run `decision-nav sim label --force`")
            for j, name in enumerate(names):
                if name in file_names:
                    k = file_names.index(name)
                    cols[start : start + n, j] = values[:, k]
                    signs.setdefault(name, float(flip[k]))
        start += n
    missing = [x for x in names if x not in signs]
    if missing:
        raise DatasetError(
            f"{root}: no episode carries the aux_targets {missing}; write the labels with "
            f"`decision-nav sim label {root}` (labels: sim.aux_labels.LABELS)"
        )
    return cols, np.array([signs[x] for x in names], np.float32)


def attach_aux_labels(store: FrameStore, root: Path, names: tuple[str, ...], scale: np.ndarray | None = None) -> None:
    """Give `store` (built by `load_split`) the labels `names` of its episodes, divided by `scale` (A,)
    (default: their standard deviation over the store's labelled frames; pass the training store's to
    read another split the same way)."""
    if not isinstance(store.frames, EpisodeFrames):
        raise DatasetError("attach_aux_labels needs a store of episodes (from load_split)")
    aux, store.aux_flip = read_aux_labels(root, store.episodes, store.frames.lengths, names)
    if scale is None:
        scale = np.array([np.nanstd(aux[:, j]) if np.isfinite(aux[:, j]).sum() > 1 else 1.0
                          for j in range(aux.shape[1])], np.float32)
        scale = np.where(scale > 1e-6, scale, 1.0)
    store.aux_scale = np.asarray(scale, np.float32)
    store.aux = aux / store.aux_scale


def read_meta(root: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """dataset.json and the manifest's entries (torn lines skipped; core.dataset_format)."""
    meta = fmt.read_meta(root)
    entries = fmt.manifest_entries(root, meta)
    if not entries:
        raise DatasetError(f"{root}: the dataset is empty (no complete episode in {fmt.MANIFEST})")
    return meta, entries


def window_starts(n: int, length: int) -> list[int]:
    """Start steps of the windows a run of n steps is cut into (windows of `length`, the last
    aligned to the run's end; one window when n <= length)."""
    if n <= length:
        return [0]
    starts = list(range(0, n - length + 1, length))
    if starts[-1] + length < n:
        starts.append(n - length)
    return starts


def _cut(seg_idx: np.ndarray, mode: int, cfg: DatasetConfig) -> list[np.ndarray]:
    """Windows of one constant-mode run (global indices, already strided)."""
    L = cfg.window(mode)[0]
    if len(seg_idx) < cfg.min_seq_len:
        return []
    return [seg_idx[s : s + L] for s in window_starts(len(seg_idx), L)]


def build_sequences(
    modes: np.ndarray,
    actions: np.ndarray,
    offsets: list[tuple[int, int]],
    cfg: DatasetConfig,
    tasks: list[str] | None = None,
) -> Sequences:
    """Sequences over episodes given as (start, length) slices of the global frame arrays; `tasks`
    names each episode's task ("" for all when None)."""
    tasks = list(tasks) if tasks is not None else [""] * len(offsets)
    names = tuple(sorted(set(tasks)))
    windows: list[np.ndarray] = []
    wmodes: list[int] = []
    wtasks: list[int] = []
    runs: dict[int, list[int]] = {}
    onsets: dict[int, list[int]] = {}
    for (start, n), task in zip(offsets, tasks):
        tid = names.index(task)
        for phase in range(min(cfg.stride, n)):
            idx = np.arange(start + phase, start + n, cfg.stride)
            m = modes[idx]
            cuts = np.flatnonzero(np.diff(m)) + 1
            for seg in np.split(idx, cuts):
                if phase == 0:
                    turning = np.flatnonzero(np.abs(actions[seg, 1]) >= cfg.straight_yaw_threshold)
                    runs.setdefault(int(modes[seg[0]]), []).append(len(seg))
                    onsets.setdefault(int(modes[seg[0]]), []).append(int(turning[0]) if len(turning) else -1)
                for w in _cut(seg, int(modes[seg[0]]), cfg):
                    windows.append(w)
                    wmodes.append(int(modes[seg[0]]))
                    wtasks.append(tid)
    lmax = max((len(w) for w in windows), default=1)
    arr = np.zeros((len(windows), lmax), np.int64)
    length = np.zeros(len(windows), np.int64)
    straight = np.zeros(len(windows), bool)
    for i, w in enumerate(windows):
        arr[i, : len(w)] = w
        arr[i, len(w) :] = w[-1]
        length[i] = len(w)
        straight[i] = bool(np.all(np.abs(actions[w, 1]) < cfg.straight_yaw_threshold))
    return Sequences(
        arr,
        length,
        np.asarray(wmodes, np.int64),
        straight,
        np.asarray(wtasks, np.int64),
        names,
        {m: np.asarray(v, np.int64) for m, v in runs.items()},
        {m: np.asarray(v, np.int64) for m, v in onsets.items()},
    )


def load_split(
    root: str | Path, model_cfg: ModelConfig, cfg: DatasetConfig, aux_targets: tuple[str, ...] = ()
) -> tuple[FrameStore, FrameStore | None, dict[str, Any]]:
    """Read a dataset directory -> (train store, validation store or None, dataset.json).

    Every `round(1 / val_fraction)`-th episode is held out for validation (none when fewer than
    two episodes). With `aux_targets`, the training store carries those labels (`aux`).
    Raises DatasetError for an empty dataset, missing modes, bad arrays, labels no episode has or a
    mismatch with the model's input.
    """
    root = Path(root)
    meta, entries = read_meta(root)
    if model_cfg.views != 1:
        raise DatasetError(f"{root}: recorded datasets hold one camera view; the model has views={model_cfg.views}")
    size = meta.get("image_size")
    if size and min(size) < model_cfg.image_size:
        raise DatasetError(
            f"{root}: images are {size[0]}x{size[1]}, smaller than the model input "
            f"{model_cfg.image_size}x{model_cfg.image_size}; use a model with image_size <= "
            f"{min(size)} or record larger frames"
        )
    n_val = round(1 / cfg.val_fraction) if cfg.val_fraction > 0 and len(entries) >= 2 else 0
    val_ids = {i for i in range(len(entries)) if n_val and i % n_val == n_val - 1}
    parts: dict[str, list] = {"train": [], "val": []}
    for i, e in enumerate(
        tqdm(entries, desc="reading episodes", unit="ep", leave=False, disable=os.environ.get("RANK", "0") != "0")
    ):
        parts["val" if i in val_ids else "train"].append(_read_episode(root, e, size, model_cfg))
    stores = {k: _store(v, cfg) if v else None for k, v in parts.items()}
    train = stores["train"]
    if aux_targets:  # the training store only: the validation loss is the command loss alone
        attach_aux_labels(train, root, aux_targets)
    present = set(np.unique(train.modes).tolist())
    if max(present) >= model_cfg.num_modes:
        raise DatasetError(
            f"{root}: holds mode {Mode(max(present)).label} but the model has num_modes={model_cfg.num_modes}"
        )
    for m in cfg.required_modes():
        if m.value >= model_cfg.num_modes:
            continue
        if int(m) not in present:
            raise DatasetError(
                f"{root}: no training frames of mode {m.label} ({int(m)}), which the training "
                f"needs (mode_weights[{m.label!r}]={cfg.mode_weights[m.label]}); record some, "
                "or set its weight to 0 in the training config"
            )
        if not np.any(train.sequences.mode == int(m)):
            raise DatasetError(
                f"{root}: mode {m.label} has no run of >= min_seq_len={cfg.min_seq_len} frames at stride {cfg.stride}"
            )
    unknown = sorted(set(cfg.task_weights) - set(train.sequences.task_names))
    if unknown:
        raise DatasetError(
            f"{root}: task_weights names {unknown}, which no training episode has; the tasks here are "
            f"{[t for t in train.sequences.task_names if t]}"
        )
    return train, stores["val"], meta


def _read_episode(
    root: Path, entry: dict[str, Any], size: list[int] | None, model_cfg: ModelConfig
) -> tuple[str, np.ndarray, np.ndarray, np.ndarray, str]:
    path = root / entry.get("file", "")
    if not path.is_file():
        raise DatasetError(f"{root}: manifest lists {entry.get('file')!r}, which does not exist")
    with fmt.open_episode(path) as z:
        missing = [k for k in ("frames", "modes", "actions") if k not in z]
        if missing:
            raise DatasetError(f"{path}: missing arrays {missing}")
        shape, dtype = fmt.array_header(z, "frames")  # the frames are decoded only if the cache needs them
        modes, actions = z["modes"], z["actions"]
    if len(shape) != 4 or shape[-1] != 3 or dtype != np.uint8:
        raise DatasetError(f"{path}: frames must be (T, H, W, 3) uint8, got {shape} {dtype}")
    t = shape[0]
    if size and list(shape[1:3]) != list(size):
        raise DatasetError(f"{path}: frames are {shape[1]}x{shape[2]} but dataset.json says image_size {size}")
    if min(shape[1:3]) < model_cfg.image_size:
        raise DatasetError(
            f"{path}: frames {shape[1]}x{shape[2]} are smaller than the model input {model_cfg.image_size}"
        )
    if not np.issubdtype(modes.dtype, np.integer) or not np.issubdtype(actions.dtype, np.floating):
        raise DatasetError(f"{path}: modes must be integers and actions floats, got {modes.dtype} / {actions.dtype}")
    if modes.shape != (t,) or actions.shape != (t, 2):
        raise DatasetError(f"{path}: modes {modes.shape} / actions {actions.shape} do not match {t} frames")
    if not np.isfinite(actions).all():
        raise DatasetError(f"{path}: actions hold NaN or inf")
    if modes.min(initial=0) < 0 or modes.max(initial=0) >= len(Mode):
        raise DatasetError(f"{path}: unknown mode values {sorted(set(modes.tolist()) - set(range(len(Mode))))}")
    return (str(path), _resized(path, t, model_cfg.image_size), modes.astype(np.int64),
            actions.astype(np.float32), str(entry.get("task", "")))


CACHE_ENV = "DECISION_NAV_CACHE"
"""The environment variable naming the cache folder (default ~/.cache/decision-nav, or under $XDG_CACHE_HOME)."""


def frame_cache_dir() -> Path:
    """Where resized frames are cached: $DECISION_NAV_CACHE/frames, else $XDG_CACHE_HOME (or
    ~/.cache)/decision-nav/frames. Never inside a dataset: training leaves its input unchanged."""
    root = os.environ.get(CACHE_ENV)
    if not root:
        root = str(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "decision-nav")
    return Path(root) / "frames"


def frame_cache_path(episode: Path, size: int) -> Path:
    """The cache file of an episode's frames at `size`: `<hash of its absolute path>-<name>.s<size>.npy`."""
    key = hashlib.sha256(str(episode.resolve()).encode()).hexdigest()[:16]
    return frame_cache_dir() / f"{key}-{episode.stem}.s{size}.npy"


def _resized(path: Path, n: int, size: int) -> np.ndarray:
    """The n frames of episode `path` resized to the model input, cached in `frame_cache_dir()`.

    Decompressing and resizing dominate loading; the cache makes every later training run on the
    same data start in seconds (the episode's frames are not decoded when it is valid). It is
    written atomically, rebuilt when older than the episode or of the wrong shape, and skipped where
    the cache folder cannot be written. The cache is returned memory-mapped.
    """
    cache = frame_cache_path(path, size)
    if cache.is_file() and cache.stat().st_mtime >= path.stat().st_mtime:
        try:
            cached = np.load(cache, mmap_mode="r")
            if cached.shape == (n, size, size, 3) and cached.dtype == np.uint8:
                return cached
        except (OSError, ValueError, EOFError):
            pass
    with fmt.open_episode(path) as z:
        out = resize_uint8(z["frames"], size)
    # one temporary file per process: DDP ranks reading a new dataset write the same caches
    tmp = cache.with_name(f"{cache.name}.{os.getpid()}.tmp")
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            np.save(f, out)
        os.replace(tmp, cache)
        log.debug("wrote frame cache %s", cache.name)
        mapped = np.load(cache, mmap_mode="r")  # EOFError: another process replaced it mid-read
        if mapped.shape == out.shape:
            return mapped
    except (OSError, ValueError, EOFError) as err:
        log.debug("no frame cache for %s: %s", path, err)
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
    return out


def _store(eps: list[tuple[str, np.ndarray, np.ndarray, np.ndarray, str]], cfg: DatasetConfig) -> FrameStore:
    frames = EpisodeFrames([e[1] for e in eps])
    modes = np.concatenate([e[2] for e in eps])
    actions = np.concatenate([e[3] for e in eps])
    offsets, s = [], 0
    for e in eps:
        offsets.append((s, len(e[1])))
        s += len(e[1])
    seqs = build_sequences(modes, actions, offsets, cfg, [e[4] for e in eps])
    return FrameStore(frames, actions, modes, seqs, [e[0] for e in eps])


def scan_sequences(root: str | Path, cfg: DatasetConfig) -> Sequences:
    """The sequences of a whole dataset (train and validation episodes) from its modes and actions
    only, without loading frames: for `decision-nav controller runs`."""
    root = Path(root)
    _, entries = read_meta(root)
    modes, actions, offsets, tasks = [], [], [], []
    start = 0
    for e in tqdm(entries, desc="scanning episodes", unit="ep", leave=False):
        path = root / e.get("file", "")
        if not path.is_file():
            raise DatasetError(f"{root}: manifest lists {e.get('file')!r}, which does not exist")
        with fmt.open_episode(path) as z:
            if "modes" not in z or "actions" not in z:
                raise DatasetError(f"{path}: missing arrays modes/actions")
            m, a = z["modes"].astype(np.int64), z["actions"].astype(np.float32)
        if a.shape != (len(m), 2):
            raise DatasetError(f"{path}: modes {m.shape} / actions {a.shape} do not match")
        modes.append(m)
        actions.append(a)
        offsets.append((start, len(m)))
        tasks.append(str(e.get("task", "")))
        start += len(m)
    return build_sequences(np.concatenate(modes), np.concatenate(actions), offsets, cfg, tasks)
