"""A run's records: the learning curve (closed-loop SR / CR against updates), the losses per epoch, their plots.

`curve.csv` has one row per (evaluation, task): updates, frames, train_minutes, task, trials, sr,
cr; `curve.png` plots SR (solid) and CR (dashed) per task against updates. The evaluator that
produces the rows is the caller's (the controller knows nothing of the simulator).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

CURVE_FIELDS = ("updates", "frames", "train_minutes", "task", "trials", "sr", "cr")
LOSS_FIELDS = ("epoch", "train_loss", "val_loss", "lr", "frames", "frames_per_s", "seconds", "aux_loss",
               "updates", "total_frames", "train_minutes", "cpu_minutes")
"""The columns of losses.csv, one row per epoch."""


def append_curve(path: Path, rows: list[dict[str, Any]]) -> None:
    """Append evaluation rows (each with the CURVE_FIELDS) to `path`, writing the header first."""
    new = not path.is_file()
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CURVE_FIELDS, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerows(rows)


def read_curve(path: Path) -> list[dict[str, Any]]:
    """The rows of a curve.csv with numbers parsed (an empty list when there is none)."""
    if not path.is_file():
        return []
    out = []
    for r in csv.DictReader(path.open()):
        out.append({
            "updates": int(r["updates"]),
            "frames": int(r["frames"]),
            "train_minutes": float(r["train_minutes"]),
            "task": r["task"],
            "trials": int(r["trials"]),
            "sr": float(r["sr"]),
            "cr": float(r["cr"]),
        })
    return out


def truncate_curve(path: Path, max_updates: int) -> None:
    """Drop the rows after `max_updates` (a resumed run repeats what came after its resume point)."""
    rows = read_curve(path)
    if not rows:
        return
    path.unlink()
    keep = [r for r in rows if r["updates"] <= max_updates]
    if keep:
        append_curve(path, keep)


def append_losses(path: Path, row: list[Any], fresh: bool = False) -> None:
    """Append one epoch's row (LOSS_FIELDS) to losses.csv; a new file with its header when `fresh` or absent."""
    new = fresh or not path.is_file()
    with path.open("w" if new else "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(LOSS_FIELDS)
        w.writerow(row)


def truncate_losses(path: Path, epochs: int) -> None:
    """Drop the rows after epoch `epochs` (a resumed run repeats what came after its resume point)."""
    if not path.is_file():
        return
    rows = path.read_text().splitlines()
    keep = [rows[0]] + [r for r in rows[1:] if int(r.split(",")[0]) <= epochs]
    path.write_text("\n".join(keep) + "\n")


def plot_curve(path: Path, png: Path, title: str = "") -> None:
    """SR and CR per task against updates (nothing when the curve is empty)."""
    rows = read_curve(path)
    if not rows:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for k, task in enumerate(sorted({r["task"] for r in rows})):
        pts = sorted((r["updates"], r["sr"], r["cr"]) for r in rows if r["task"] == task)
        u, sr, cr = zip(*pts)
        colour = f"C{k}"
        ax.plot(u, [100 * x for x in sr], "-o", color=colour, label=f"{task} SR", ms=3)
        ax.plot(u, [100 * x for x in cr], "--", color=colour, label=f"{task} CR", alpha=0.6)
    ax.set_xlabel("optimizer updates")
    ax.set_ylabel("% (closed loop)")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def plot_losses(csv_path: Path, png: Path) -> None:
    """Train and validation loss per epoch from losses.csv, against updates when it records them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(csv_path.open()))
    if not rows:
        return
    by_updates = all(r.get("updates") for r in rows)
    x = [int(r["updates"]) if by_updates else int(r["epoch"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(x, [float(r["train_loss"]) for r in rows], label="train")
    val = [(xi, float(r["val_loss"])) for xi, r in zip(x, rows) if r["val_loss"]]
    if val:
        ax.plot(*zip(*val), label="validation")
    ax.set_xlabel("optimizer updates" if by_updates else "epoch")
    ax.set_ylabel("L2 loss (scaled actions)")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
