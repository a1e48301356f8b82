"""The learning-rate range test (Smith, 2017): train a few hundred updates with a geometrically
growing rate and read off where the loss falls fastest and where it blows up.

`lr_range_test` runs `controller.train.train` with lr_rule `range` (every other setting of the
config as given: model, batch, TBPTT, warm start) and writes `lr_range.json` (every update's
rate and loss, the smoothed loss, the suggestion) and `lr_range.png`. The suggestion is a tenth
of the rate at the smoothed loss's minimum (past it the loss rises), the usual safe peak for a
one-cycle or cosine schedule; the rate of the steepest descent is recorded beside it.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from controller.train_config import TrainConfig

log = logging.getLogger(__name__)


def smooth(losses: list[float], beta: float = 0.9) -> list[float]:
    """Exponential moving average with bias correction."""
    out, avg = [], 0.0
    for i, x in enumerate(losses):
        avg = beta * avg + (1 - beta) * x
        out.append(avg / (1 - beta ** (i + 1)))
    return out


def suggest(lrs: list[float], losses: list[float], skip: int = 10) -> dict[str, float]:
    """{lr_at_min, lr_steepest, suggested_lr} from one range test's rates and smoothed losses."""
    s = np.asarray(losses, float)
    lr = np.asarray(lrs, float)
    if len(s) < skip + 3:
        raise ValueError(f"a range test needs more than {skip + 3} updates, got {len(s)}")
    i_min = skip + int(np.argmin(s[skip:]))
    grad = np.gradient(s[skip : i_min + 1], np.log(lr[skip : i_min + 1])) if i_min - skip >= 2 else np.zeros(1)
    i_steep = skip + int(np.argmin(grad))
    return {"lr_at_min": float(lr[i_min]), "lr_steepest": float(lr[i_steep]), "suggested_lr": float(lr[i_min] / 10)}


def lr_range_test(model: str, data: str | Path, out: str | Path, cfg: TrainConfig, lr_min: float = 1e-6,
                  lr_max: float = 1e-1, updates: int = 200, model_cfg: str = "default",
                  model_overrides: dict[str, Any] | None = None, progress: bool = True) -> dict[str, Any]:
    """Run the test (a fresh run under out/run, removed afterwards) and write out/lr_range.json and .png."""
    from controller.train import train

    out = Path(out)
    run = out / "run"
    shutil.rmtree(run, ignore_errors=True)
    test = dataclasses.replace(cfg, lr_rule="range", peak_lr=lr_max, min_lr_ratio=lr_min / lr_max,
                               max_updates=updates, warmup_updates=0, eval_every=0, budget_minutes=None,
                               epochs=10**6, save_every=10**9)
    lrs: list[float] = []
    losses: list[float] = []
    diverged = [False]

    def on_batch(u: int, lr: float, loss: float) -> None:
        lrs.append(lr)
        losses.append(loss)
        sm = smooth(losses)
        if not math.isfinite(loss) or (len(sm) > 20 and sm[-1] > 4 * min(sm[10:])):
            diverged[0] = True
            raise _DivergedError

    try:
        train(model, data, run, test, model_cfg, model_overrides, progress=progress, on_batch=on_batch)
    except _DivergedError:
        log.info("range test: the loss diverged at lr %.3g; stopping", lrs[-1])
    finally:
        shutil.rmtree(run, ignore_errors=True)
    sm = smooth(losses)
    rec = {
        "model": model,
        "batch_size": cfg.batch_size,
        "k1": cfg.dataset.k1,
        "k2": cfg.dataset.k2,
        "seq_len": cfg.dataset.seq_len,
        "init_from": cfg.init_from,
        "lr_min": lr_min,
        "lr_max": lr_max,
        "updates": len(lrs),
        "diverged": diverged[0],
        **suggest(lrs, sm),
        "lr": lrs,
        "loss": losses,
        "smoothed": sm,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "lr_range.json").write_text(json.dumps(rec, indent=1))
    _plot(rec, out / "lr_range.png")
    return rec


class _DivergedError(Exception):
    """The range test's loss blew up: the test is over."""

    pass


def _plot(rec: dict[str, Any], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(rec["lr"], rec["loss"], alpha=0.3, label="loss per update")
    ax.plot(rec["lr"], rec["smoothed"], label="smoothed")
    for key, style in (("suggested_lr", "g--"), ("lr_at_min", "r:")):
        ax.axvline(rec[key], color=style[0], ls=style[1:], label=f"{key} {rec[key]:.2g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("learning rate")
    ax.set_ylabel("L2 loss (scaled actions)")
    ax.set_title(f"LR range test: {rec['model']}, batch {rec['batch_size']}, TBPTT({rec['k1']}, {rec['k2']})",
                 fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
