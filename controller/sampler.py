"""Resampling sequences to a target mode mix, grouping them into batches, assembling batch tensors.

Batches never mix take-elevator with other modes (its TBPTT window is `elevator_factor`
times longer); with `group_by_mode` (default, up to 30 % faster on small models) every
batch holds one mode. Horizontal flips negate the yaw rate and swap turn-left/turn-right
(the whole batch at once with `group_by_mode`, so it stays one mode); they mirror only the modes of
`DatasetConfig.flip_modes`, by default not take-elevator, whose expert always turns left in the cabin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from controller.dataset import DatasetConfig, FrameStore, Sequences, window_starts
from controller.preprocess import color_matrix, prepare_batch
from core.modes import Mode


def sequence_weights(seqs: Sequences, cfg: DatasetConfig) -> np.ndarray:
    """Sampling probability of every sequence: the mode's share of `mode_weights` (renormalized over the
    modes present), spread over its sequences; all-straight go-forward ones count `straight_keep_prob`,
    and a task's ones `task_weights[task]` (default 1)."""
    w = np.zeros(len(seqs))
    inner = np.where((seqs.mode == Mode.GO_FORWARD) & seqs.straight, cfg.straight_keep_prob, 1.0)
    if cfg.task_weights:
        per_task = np.array([cfg.task_weights.get(t, 1.0) for t in seqs.task_names], float)
        inner = inner * per_task[seqs.task]
    for m in Mode:
        sel = seqs.mode == int(m)
        tot = inner[sel].sum()
        if tot > 0:
            w[sel] = cfg.mode_weights.get(m.label, 0.0) * inner[sel] / tot
    if w.sum() <= 0:
        w = np.ones(len(seqs))
    return w / w.sum()


def mix_report(seqs: Sequences, probs: np.ndarray) -> dict[str, Any]:
    """The mode mix before and after resampling (fractions of sequences and of frames)."""
    out: dict[str, Any] = {"sequences": len(seqs), "modes": {}}
    frames = seqs.length.astype(float)
    for m in Mode:
        sel = seqs.mode == int(m)
        out["modes"][m.label] = {
            "sequences": int(sel.sum()),
            "recorded_frame_share": round(float(frames[sel].sum() / max(frames.sum(), 1)), 4),
            "sampled_sequence_share": round(float(probs[sel].sum()), 4),
            "sampled_frame_share": round(float((probs * frames)[sel].sum() / max((probs * frames).sum(), 1e-12)), 4),
        }
    if len(seqs.task_names) > 1:
        out["tasks"] = {
            name: {
                "sequences": int((seqs.task == i).sum()),
                "sampled_sequence_share": round(float(probs[seqs.task == i].sum()), 4),
            }
            for i, name in enumerate(seqs.task_names)
        }
    fwd = seqs.mode == Mode.GO_FORWARD
    out["straight_go_forward_share"] = {
        "recorded": round(float(seqs.straight[fwd].mean()) if fwd.any() else 0.0, 4),
        "sampled": round(float(probs[fwd & seqs.straight].sum() / max(probs[fwd].sum(), 1e-12)), 4),
    }
    return out


def run_report(seqs: Sequences, cfg: DatasetConfig) -> dict[str, Any]:
    """Per mode: its constant-mode runs (steps after the stride), and the share of them longer than
    the mode's window. Such a run is cut, and every window after its first starts from the zero
    state, while the policy at run time resets only at a mode switch. For the runs that turn
    (|yaw rate| >= straight_yaw_threshold somewhere): the median step of the turn's onset, and
    the median number of steps the window holding the onset has before it (the most of any
    window holding it), which is the context the model is trained to turn from."""
    out: dict[str, Any] = {}
    for m in Mode:
        r = seqs.run_lengths.get(int(m))
        if r is None or not len(r):
            continue
        win = cfg.window(int(m))[0]
        rep: dict[str, Any] = {
            "runs": len(r),
            "median_steps": float(np.median(r)),
            "p90_steps": round(float(np.percentile(r, 90)), 1),
            "window_steps": win,
            "cut_share": round(float((r > win).mean()), 4),
            "seq_len_for_p90": math.ceil(float(np.percentile(r, 90)) * cfg.seq_len / win),
            "window_for_p90": math.ceil(float(np.percentile(r, 90))),
        }
        onsets = seqs.run_onsets.get(int(m), np.full(len(r), -1))
        ctx = [
            max(o - s for s in window_starts(int(n), win) if s <= o < s + win)
            for n, o in zip(r, onsets)
            if o >= 0
        ]
        if ctx:
            rep["turning_runs"] = len(ctx)
            rep["onset_median_step"] = float(np.median(onsets[onsets >= 0]))
            rep["onset_context_median_steps"] = float(np.median(ctx))
        out[m.label] = rep
    return out


def run_warnings(report: dict[str, Any], threshold: float = 0.25) -> list[str]:
    """Warnings for the modes other than go-forward whose runs are mostly cut into windows (see
    `run_report`): a turn, or an elevator ride, is then trained from a state it never has at run time."""
    out = []
    for label in (Mode.TURN_LEFT.label, Mode.TURN_RIGHT.label, Mode.TAKE_ELEVATOR.label):
        r = report.get(label)
        if r and r["cut_share"] > threshold:
            out.append(
                f"{r['cut_share']:.0%} of the {r['runs']} {label} runs are longer than the window "
                f"({r['window_steps']} steps; the runs' median is {r['median_steps']:.0f}, p90 "
                f"{r['p90_steps']:.0f}): their later windows start from the zero state part-way into the "
                "run, which the policy never does at run time (it resets at a mode switch)"
                + (
                    f"; the turn starts at step {r['onset_median_step']:.0f} (median), "
                    f"{r['onset_context_median_steps']:.0f} steps into the window that holds it"
                    if "onset_median_step" in r and label != Mode.TAKE_ELEVATOR.label
                    else ""
                )
                + ". "
                + (f"Set dataset.elevator_seq_len >= {r['window_for_p90']}" if label == Mode.TAKE_ELEVATOR.label
                   else f"Set dataset.seq_len >= {r['seq_len_for_p90']}")
                + " to train 90 % of them whole"
            )
    return out


def global_batch_lengths(
    seqs: Sequences, cfg: DatasetConfig, batch_size: int, seed: int, epoch: int, world: int
) -> list[int]:
    """The longest sequence of each batch of `epoch_batches` over all `world` ranks: the length every
    rank pads that batch to, so that all run the same number of TBPTT iterations (DDP collectives)."""
    per_rank = [epoch_batches(seqs, cfg, batch_size, seed, epoch, r, world) for r in range(world)]
    return [max(int(seqs.length[rb[i]].max()) for rb in per_rank) for i in range(len(per_rank[0]))]


def epoch_batches(
    seqs: Sequences, cfg: DatasetConfig, batch_size: int, seed: int, epoch: int, rank: int = 0, world: int = 1
) -> list[np.ndarray]:
    """The batches (arrays of sequence ids) of one epoch for one rank; the same on every resume.

    Draws `sequences_per_epoch` sequences (default: as many as there are divided by the stride,
    about one pass over the frames) with `sequence_weights`, groups them into global batches of
    `batch_size`, shuffles the batches, and gives rank r the ids[r::world] of every batch
    (batches smaller than `world` are dropped so that every rank steps together).
    """
    rng = np.random.default_rng([seed, epoch])
    probs = sequence_weights(seqs, cfg)
    n = cfg.sequences_per_epoch or max(1, len(seqs) // cfg.stride)
    draw = rng.choice(len(seqs), size=max(n, world), p=probs)
    key = seqs.mode[draw] if cfg.group_by_mode else (seqs.mode[draw] == Mode.TAKE_ELEVATOR).astype(np.int64)
    batches = []
    for k in np.unique(key):
        ids = draw[key == k]
        batches += [ids[i : i + batch_size] for i in range(0, len(ids), batch_size)]
    order = rng.permutation(len(batches))
    batches = [batches[i] for i in order if len(batches[i]) >= world]
    return [b[rank::world] for b in batches]


@dataclass
class Batch:
    """frames (B, T, 1, 3, S, S) normalized float; modes (B, T) int64; targets (B, T, 2) scaled;
    weights (B, T) float (0 on padding); k1, k2 of this batch's TBPTT; aux (B, T, A) the store's
    privileged labels (NaN: unlabelled; sign-flipped with the frames) or None."""

    frames: Tensor
    modes: Tensor
    targets: Tensor
    weights: Tensor
    k1: int
    k2: int
    aux: Tensor | None = None


def assemble(
    store: FrameStore,
    ids: np.ndarray,
    cfg: DatasetConfig,
    scale: tuple[float, float],
    gen: torch.Generator | None,
    augment: bool,
    pad_to: int | None = None,
) -> Batch:
    """Gather the frames of sequences `ids` into a training batch (augmented when `augment`), padded to
    `pad_to` steps when given (DDP: every rank must run as many TBPTT iterations as the others)."""
    seqs = store.sequences
    lmax = max(int(seqs.length[ids].max()), pad_to or 0)
    idx = seqs.idx[ids, :lmax]
    frames = torch.from_numpy(store.frames[idx])  # (B, T, S, S, 3) uint8
    modes = torch.from_numpy(store.modes[idx])
    act = torch.from_numpy(store.actions[idx]).clone()
    weights = (torch.arange(lmax)[None, :] < torch.from_numpy(seqs.length[ids])[:, None]).float()
    aux = torch.from_numpy(store.aux[idx]) if store.aux is not None else None
    jitter = None
    if augment:
        jitter = color_matrix(len(ids), gen, cfg.brightness, cfg.contrast, cfg.saturation, cfg.hue, cfg.grayscale_p)
        # With group_by_mode one coin flips the whole batch, so a turn batch stays one mode after the
        # left/right swap (mixed-mode batches are slower); otherwise one coin per sequence.
        coins = torch.rand(1 if cfg.group_by_mode else len(ids), generator=gen)
        mirror = torch.tensor([Mode(int(m)).label in cfg.flip_modes for m in seqs.mode[ids]])
        flip = (coins < cfg.flip_p).expand(len(ids)) & mirror
        if flip.any():
            frames[flip] = frames[flip].flip(-2)  # (B, T, H, W, 3): W is dim -2
            act[flip, :, 1] = -act[flip, :, 1]
            if aux is not None:
                aux[flip] = aux[flip] * torch.from_numpy(store.aux_flip)
            m = modes[flip]
            modes[flip] = torch.where(
                m == Mode.TURN_LEFT, int(Mode.TURN_RIGHT), torch.where(m == Mode.TURN_RIGHT, int(Mode.TURN_LEFT), m)
            )
    x = prepare_batch(frames, jitter)  # (B, T, 3, S, S)
    act[..., 0] /= scale[0]
    act[..., 1] /= scale[1]
    k1, k2 = cfg.window(int(seqs.mode[ids[0]]))[1:]
    return Batch(x.unsqueeze(2), modes, act, weights, k1, k2, aux)
