"""`decision-nav eval` and `decision-nav reproduce`: the paper's experiments in simulation."""

from __future__ import annotations

import argparse
import logging
import subprocess
import time
from pathlib import Path

log = logging.getLogger(__name__)


def _csv(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def register(sub: argparse._SubParsersAction) -> None:
    """Add `eval` and `reproduce` to `decision-nav`."""
    p = sub.add_parser(
        "eval", help="seeded trials of models on tasks -> results.json, CSV, Markdown tables",
        description="Run N seeded trials of every model on every task (and condition) in simulation, "
        "and write DIR/results.json ({'cells': [{model, task, condition, trials, sr, cr}]}), "
        "results.csv, trials.jsonl and tables.md (the paper's Tables I and II beside ours). "
        "Model names are controller registry names or `expert`; checkpoints are looked up as "
        "CHECKPOINTS/<model>/best (the output of decision-nav train).",
    )
    p.add_argument("--models", type=_csv, required=True, help="comma-separated, e.g. decision,cnn-lstm,expert")
    p.add_argument("--tasks", type=_csv, default=(), help="comma-separated task names, e.g. pedestrian,blindspot")
    p.add_argument("--trials", type=int, default=20, help="trials per cell (default 20; the paper used 10)")
    p.add_argument("--conditions", type=_csv, default=("default",),
                   help="comma-separated: default, night, unseen-textures (default: default)")
    p.add_argument("--scenario", type=Path, default=None, help="a scenario file of the simulator to run instead")
    p.add_argument("--checkpoints", type=Path, default=Path("results/checkpoints"), help="checkpoint root")
    p.add_argument("--seed", type=int, default=10_000, help="trial i uses seed SEED+i (same for every model)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (one thread each)")
    p.add_argument("--runtime", default="auto", choices=("auto", "torch", "onnx"), help="controller runtime")
    p.add_argument("--bench", type=Path, default=Path("results/bench/controller.json"),
                   help="controller benchmark JSON for the throughput column")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.set_defaults(func=_eval)

    r = sub.add_parser(
        "reproduce", help="collect -> train -> eval -> tables and figures, end to end, resumable",
        description="Reproduce the paper's Tables I and II in simulation from a committed recipe "
        "(configs/reproduce/<budget>.yaml): expert data collection with HG-DAgger for the elevator, "
        "training of every model with a learning-rate check, N seeded trials per cell, tables and "
        "figures. Re-running the same command resumes after the last finished step.",
    )
    r.add_argument("--budget", default="small", choices=("small", "full"), help="recipe size (default small)")
    r.add_argument("--config", type=Path, default=None, help="your own recipe YAML instead of a budget")
    r.add_argument("--out", type=Path, required=True, help="run directory (created; reused to resume)")
    r.add_argument("--stages", type=_csv, default=("collect", "dagger", "train", "eval", "figures"),
                   help="comma-separated subset of collect,dagger,train,eval,figures (default: all)")
    r.add_argument("--models", type=_csv, default=None, help="train only these models (default: the recipe's)")
    r.add_argument("--bench", type=Path, default=Path("results/bench/controller.json"),
                   help="controller benchmark JSON for the throughput column")
    r.set_defaults(func=_reproduce)


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _eval(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from stack.evaluate import EvalConfig, evaluate, jobs_for, write_results
    from stack.report import write_tables

    cfg = EvalConfig(models=args.models, tasks=args.tasks, trials=args.trials, seed=args.seed,
                     conditions=args.conditions, checkpoints=args.checkpoints, scenario=args.scenario,
                     runtime=args.runtime, workers=args.workers)
    total = len(jobs_for(cfg))
    t0 = time.monotonic()
    cells, trials = evaluate(cfg, progress=lambda it: tqdm(it, total=total, desc="trials", unit="trial"))
    meta = {"commit": _git_commit(), "seed": cfg.seed, "trials_per_cell": cfg.trials,
            "wall_s": round(time.monotonic() - t0, 1)}
    write_results(args.out, cells, trials, meta)
    write_tables(args.out, cells, args.bench)
    for c in cells:
        print(f"{c.model:24s} {c.task:12s} {c.condition:16s} SR {100 * c.sr:5.1f}%  CR {100 * c.cr:5.1f}%  (N={c.trials})")
    print(f"wrote {args.out / 'results.json'}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from stack.reproduce import reproduce

    timings = reproduce(args.budget, args.out, args.config, args.stages, args.models, args.bench)
    for step, secs in timings.items():
        print(f"{step:40s} {secs if secs is not None else '-':>10} s")
    print(f"run directory: {args.out}")
    return 0
