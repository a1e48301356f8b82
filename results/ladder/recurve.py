"""Replace a rung's learning curve by its valid points: the first, and the final weights judged again.

The curve points of the 2026-12-20 rungs after the first were judged by the agent loaded at the first
point and cached (fixed in stack/experiments/evaluate.py the same day: the in-process agent cache now keys on the
checkpoint path and is cleared at every evaluation). The first point is valid; of the others only the
weights saved at the end can be judged again (5 trials at seeds 20000-20004). The original rows are
kept as curve.stale.csv.
Usage: python results/ladder/recurve.py blindspot pedestrian   (MUJOCO_GL=egl, from the repository root)
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from controller.curve import append_curve, plot_curve, read_curve
from stack.experiments.train_eval import CurveEvaluator

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("tasks", nargs="+")
p.add_argument("--work", type=Path, default=Path("runs/ladder"))
args = p.parse_args()
for task in args.tasks:
    run = args.work / task / "train"
    summary = json.loads((run / "summary.json").read_text())
    rows = CurveEvaluator("decision", (task,), trials=5, seed=20_000, workers=1)(run / "last", summary["updates"])
    for r in rows:
        r.update(updates=summary["updates"], frames=summary["frames"], train_minutes=summary["train_minutes"])
    stale = run / "curve.stale.csv"
    if not stale.is_file():
        shutil.copy2(run / "curve.csv", stale)
    first = read_curve(stale)[:1]
    (run / "curve.csv").unlink(missing_ok=True)
    append_curve(run / "curve.csv", first + rows)
    plot_curve(run / "curve.csv", run / "curve.png", f"decision on {task}: closed-loop SR / CR")
    print(task, rows)
