"""The paper's figures from our runs: t-SNE of pooled features, trajectories at junctions, training curves."""

from __future__ import annotations

import csv
import gzip
import json
import logging
from pathlib import Path

import numpy as np

from core.modes import Mode

log = logging.getLogger(__name__)
MODE_COLOURS = {Mode.GO_FORWARD: "tab:blue", Mode.TURN_LEFT: "tab:green", Mode.TURN_RIGHT: "tab:orange",
                Mode.TAKE_ELEVATOR: "tab:red"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def load_trials(path: Path) -> list[dict]:
    """The trials of an eval run (`trials.jsonl`, or `trials.jsonl.gz` as committed results keep them)."""
    path = Path(path)
    if path.is_dir():
        path = next((path / n for n in ("trials.jsonl", "trials.jsonl.gz") if (path / n).is_file()), path / "trials.jsonl")
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as f:
        return [json.loads(line) for line in f if line.strip()]


JUMP_M = 0.5  # a step longer than this between recorded poses is a re-placement, not driving


def _paths(ax, rows: list[dict], title: str, max_trials: int, window=None, equal: bool = True) -> None:
    """Draw driven paths on `ax`: green where every step succeeded, red otherwise.

    Where a task put the robot somewhere (a missed turn, a basket hit), the jump is dotted grey.
    window: (x0, x1, y0, y1) to zoom into, e.g. one junction. equal: metres the same on both axes
    (off for a long corridor, whose lateral weaving would be a few pixels high).
    """
    for t in rows[:max_trials]:
        p = np.asarray(t.get("path") or [], dtype=float)
        if p.size == 0:
            continue
        colour = "tab:green" if t["steps_done"] == t["n_steps"] else "tab:red"
        cuts = np.flatnonzero(np.hypot(*np.diff(p[:, :2], axis=0).T) > JUMP_M) + 1
        for part in np.split(p, cuts):
            ax.plot(part[:, 0], part[:, 1], color=colour, alpha=0.6, lw=1)
        for c in cuts:
            ax.plot(p[c - 1 : c + 1, 0], p[c - 1 : c + 1, 1], color="0.5", ls=":", lw=0.8)
        ax.plot(p[0, 0], p[0, 1], "k.", ms=4)
    n_ok = sum(t["steps_done"] == t["n_steps"] for t in rows)
    ax.set_title(f"{title}: {n_ok}/{len(rows)} successful", fontsize=9)
    if window is not None:
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
    if equal:
        ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)" if equal else "y (m, stretched)")
    ax.grid(alpha=0.3)


def _save(fig, out: Path) -> Path:
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    _plt().close(fig)
    return out


def trajectories(trials: list[dict], models: tuple[str, ...], task: str, out: Path, max_trials: int = 20) -> Path:
    """Top-down driven paths of each model on `task`, green for successful trials, red for failed ones.

    A task whose paths are more than 4 times longer than wide (a corridor) gets one wide panel per
    model, stacked, with the lateral axis stretched.
    """
    pts = [np.asarray(t["path"], dtype=float)[:, :2] for t in trials if t["task"] == task and t.get("path")]
    span = np.ptp(np.concatenate(pts), axis=0) if pts else np.ones(2)
    long = span[0] > 4 * max(span[1], 0.5)
    if long:
        fig, axes = _plt().subplots(len(models), 1, figsize=(12, 3 * len(models)), squeeze=False)
        axes = axes[:, 0]
    else:
        fig, axes = _plt().subplots(1, len(models), figsize=(5 * len(models), 5), squeeze=False)
        axes = axes[0]
    for ax, model in zip(axes, models):
        rows = [t for t in trials if t["model"] == model and t["task"] == task and t["condition"] == "default"]
        _paths(ax, rows, f"{model} on {task}", max_trials, equal=not long)
    return _save(fig, out)


def compare_trajectories(runs: dict[str, list[dict]], model: str, task: str, out: Path,
                         condition: str = "default", max_trials: int = 20, window=None) -> Path:
    """One panel per labelled eval run: `model`'s driven paths on `task` (e.g. two checkpoints).

    window: (x0, x1, y0, y1) in map metres to zoom every panel into (default: the whole paths).

    Raises ValueError when a run has no trial of that model, task and condition.
    """
    if not runs:
        raise ValueError("compare_trajectories: no runs given")
    fig, axes = _plt().subplots(1, len(runs), figsize=(5 * len(runs), 5), squeeze=False)
    for ax, (label, trials) in zip(axes[0], runs.items()):
        rows = [t for t in trials if t["model"] == model and t["task"] == task and t["condition"] == condition]
        if not rows:
            _plt().close(fig)
            raise ValueError(f"run {label!r} has no trial of model {model!r} on task {task!r} ({condition}); "
                             f"it has: {sorted({(t['model'], t['task'], t['condition']) for t in trials})}")
        _paths(ax, rows, f"{label}: {model} on {task}", max_trials, window)
    return _save(fig, out)


def training_curves(runs: dict[str, Path], out: Path, chain: bool = False) -> Path:
    """Train and validation loss per epoch of each run, from each run's `losses.csv`.

    chain: the runs continue one another (a warm start): drawn one after the other against the
    cumulative number of training frames instead of each against its own epochs.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5))
    seen = 0
    for i, (model, csv_path) in enumerate(runs.items() if chain else sorted(runs.items())):
        if not Path(csv_path).exists():
            log.warning("no loss log for %s at %s", model, csv_path)
            continue
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
        if not rows:
            continue
        if chain:
            x = (seen + np.cumsum([float(r["frames"]) for r in rows])).tolist()
            seen = x[-1]
        else:
            x = [int(r["epoch"]) for r in rows]
        colour = f"C{i % 10}"
        ax.plot(x, [float(r["train_loss"]) for r in rows], color=colour, marker=".", label=f"{model} train")
        val = [(xi, float(r["val_loss"])) for xi, r in zip(x, rows) if r.get("val_loss") not in (None, "")]
        if val:
            ax.plot(*zip(*val), color=colour, ls="--", marker=".", label=f"{model} val")
    ax.set_xlabel("training frames" if chain else "epoch")
    ax.set_ylabel("L2 loss (velocity, yaw rate)")
    ax.set_yscale("log")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("training curves")
    return _save(fig, out)


def tsne(features: dict[str, tuple[np.ndarray, np.ndarray]], out: Path, seed: int = 0) -> Path:
    """t-SNE of pooled features coloured by mode, one panel per model.

    `features[model] = (F, modes)`: F is (N, D) pooled features before the MLP, modes (N,) mode values.
    """
    from sklearn.manifold import TSNE

    plt = _plt()
    fig, axes = plt.subplots(1, len(features), figsize=(5 * len(features), 5), squeeze=False)
    for ax, (model, (feats, modes)) in zip(axes[0], features.items()):
        perplexity = float(min(30, max(2, len(feats) // 4)))
        emb = TSNE(n_components=2, perplexity=perplexity, random_state=seed, init="pca").fit_transform(feats)
        for mode in Mode:
            sel = modes == int(mode)
            if sel.any():
                ax.scatter(emb[sel, 0], emb[sel, 1], s=4, color=MODE_COLOURS[mode], label=mode.label)
        ax.set_title(f"{model}: pooled features ({feats.shape[1]}-d) by mode")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.legend(markerscale=3, fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def pooled_features(checkpoint: Path, dataset: Path, tasks: tuple[str, ...] = ("loop",), max_frames: int = 1500,
                    seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Pooled features before the MLP (the input of the controller's Head) over recorded episodes.

    The model is stepped through whole episodes of `tasks` at its training stride, as at run
    time; returns (F (N, D), modes (N,)) subsampled to at most `max_frames` rows.
    """
    import torch

    from controller.base import Head
    from controller.checkpoint import load_checkpoint
    from controller.preprocess import normalize, resize_uint8, to_unit
    from sim.recorder import iter_episodes

    model, meta = load_checkpoint(checkpoint)
    stride = int(meta.get("data", {}).get("stride", 1))
    heads = [m for m in model.modules() if isinstance(m, Head)]
    if not heads:
        raise ValueError(f"{checkpoint}: model has no MLP head to take features from")
    captured: list[np.ndarray] = []
    hook = heads[0].register_forward_pre_hook(lambda _m, args: captured.append(args[0].detach().float().numpy()))
    feats, modes = [], []
    try:
        with torch.inference_mode():
            for ep in iter_episodes(dataset):
                if ep.info.task not in tasks:
                    continue
                state = model.init_state(1)
                model.begin_sequence()
                frames = resize_uint8(ep.frames[::stride], model.config.image_size)
                for frame, mode in zip(frames, ep.modes[::stride]):
                    x = normalize(to_unit(torch.from_numpy(frame))).view(1, 1, 3, *frame.shape[:2])
                    captured.clear()
                    _, state = model.step(x, int(mode), state)
                    feats.append(captured[-1][0])
                    modes.append(int(mode))
    finally:
        hook.remove()
    if not feats:
        raise ValueError(f"{dataset}: no episodes of tasks {tasks}")
    F, M = np.stack(feats), np.asarray(modes)
    if len(F) > max_frames:
        idx = np.sort(np.random.default_rng(seed).choice(len(F), max_frames, replace=False))
        F, M = F[idx], M[idx]
    return F, M
