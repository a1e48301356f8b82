"""`decision-nav eval`, `reproduce`, `dagger` and `figures`: the paper's experiments in simulation."""

from __future__ import annotations

import argparse
import logging
import subprocess
import time
from pathlib import Path

from core.argtypes import MAX_TRIALS, MAX_WORKERS, count, positive_int, seed
from core.errors import UserError
from core.outputs import check_output_dir, removed_on_failure

log = logging.getLogger(__name__)


def _csv(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def register(sub: argparse._SubParsersAction) -> None:
    """Add `eval`, `reproduce`, `dagger`, `ladder` and `figures` to `decision-nav`."""
    p = sub.add_parser(
        "eval", help="seeded trials of models on tasks -> results.json, CSV, Markdown tables",
        description="Run N seeded trials of every model on every task (and condition) in simulation, "
        "and write DIR/results.json ({'cells': [{model, task, condition, trials, sr, cr, sr_ci95}]}; "
        "sr_ci95: the Wilson 95 % interval of sr, 20-40 points wide at N = 20), "
        "results.csv, trials.jsonl and tables.md (the paper's Tables I and II beside ours). "
        "Model names are controller registry names or `expert`; checkpoints are looked up as "
        "CHECKPOINTS/<model>/best (the output of decision-nav train).",
    )
    p.add_argument("--models", type=_csv, required=True, help="comma-separated, e.g. decision,cnn-lstm,expert")
    p.add_argument("--tasks", type=_csv, default=(), help="comma-separated task names, e.g. pedestrian,blindspot")
    p.add_argument("--trials", type=count(1, MAX_TRIALS), default=20, help="trials per cell (default 20; the paper used 10)")
    p.add_argument("--conditions", type=_csv, default=("default",),
                   help="comma-separated: default, night, unseen-textures (default: default)")
    p.add_argument("--scenario", type=Path, default=None, help="a scenario file of the simulator to run instead")
    p.add_argument("--checkpoints", type=Path, default=Path("results/checkpoints"), help="checkpoint root")
    p.add_argument("--seed", type=seed, default=10_000, help="trial i uses seed SEED+i (same for every model)")
    p.add_argument("--workers", type=count(1, MAX_WORKERS), default=2, help="worker processes (one thread each)")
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

    d = sub.add_parser(
        "dagger", help="HG-DAgger collection: a trained checkpoint drives, the expert takes over and labels",
        description="Record HG-DAgger episodes (the paper's correction data for the elevator): the "
        "controller checkpoint drives the simulated Spot, the privileged expert takes over when the "
        "command deviates from its own or an obstacle is close, and every frame is labelled with the "
        "expert's action. Episode i uses seed SEED+i; re-running appends the missing episodes. The "
        "output is a dataset directory like `decision-nav sim collect`'s.",
    )
    d.add_argument("--checkpoint", type=Path, required=True, help="controller checkpoint directory (e.g. the shipped one)")
    d.add_argument("--task", default=None,
                   help="task name (default: the --scenario's task, else elevator)")
    d.add_argument("--scenario", default=None,
                   help="scenario name (sim/scenarios, e.g. campus_elevator) or YAML path (default: the task's)")
    d.add_argument("--episodes", type=positive_int, required=True, help="number of episodes in --out when done")
    d.add_argument("--seed", type=seed, default=6000, help="base seed (default 6000)")
    d.add_argument("--out", type=Path, required=True, help="dataset directory (created; reused to resume)")
    d.add_argument("--on-policy", action="store_true",
                   help="DAgger instead of HG-DAgger: the checkpoint drives every step and the expert labels "
                   "every frame it sees (no takeover)")
    d.set_defaults(func=_dagger)

    la = sub.add_parser(
        "ladder",
        help="learnability ladder: train each task alone within a fixed budget, then N trials",
        description="For each rung of --config (one per task: pedestrian, blindspot, elevator, loop): "
        "from the config's start checkpoint, collect the task's expert and noise-injected data, train "
        "with the budget recipe for the rung's minutes (optionally in on-policy DAgger rounds), with a "
        "learning curve, then drive N trials at seeds 10000-10019. Writes OUT/<task>/ (curve, losses, "
        "summary, eval, weights) and OUT/results.json + table.md. Re-running resumes every stage; an "
        "evaluation in OUT of other weights than the trained ones is redone, and a --work folder whose "
        "episodes another expert recorded is refused.",
    )
    la.add_argument("--out", type=Path, default=Path("results/ladder"), help="results (default results/ladder)")
    la.add_argument("--work", type=Path, default=Path("runs/ladder"),
                    help="data and training runs (default runs/ladder; large, not committed)")
    la.add_argument("--config", type=Path, default=None, help="ladder config (default configs/ladder.yaml)")
    la.add_argument("--tasks", type=_csv, default=None, help="comma-separated rungs (default: every rung)")
    la.set_defaults(func=_ladder)

    f = sub.add_parser(
        "figures", help="compare runs in pictures: driven paths per eval run, chained training curves",
        description="Figures across runs. `trajectories` draws one panel per labelled eval directory "
        "(its trials.jsonl or trials.jsonl.gz): the driven paths of MODEL on TASK, green where every "
        "step succeeded. `curves` draws train/validation loss from labelled losses.csv files; with "
        "--chain the runs continue one another (a warm start) and share a training-frames axis.",
    )
    fsub = f.add_subparsers(dest="figure", required=True, metavar="FIGURE")
    ft = fsub.add_parser("trajectories", help="driven paths of one model on one task, one panel per run")
    ft.add_argument("--run", type=_labelled, action="append", required=True, metavar="LABEL=EVAL_DIR",
                    help="an eval output directory and its panel label (repeat)")
    ft.add_argument("--model", default="decision", help="model name in the trials (default decision)")
    ft.add_argument("--task", required=True, help="task name, e.g. loop")
    ft.add_argument("--condition", default="default", help="condition (default: default)")
    ft.add_argument("--window", type=_window, default=None, metavar="X0,X1,Y0,Y1",
                    help="zoom every panel into this map area in metres, e.g. one junction: --window=-45,-28,-25,-12 (with =, as the numbers may be negative)")
    ft.add_argument("--out", type=Path, required=True, help="PNG to write")
    ft.set_defaults(func=_figure_trajectories)
    fc = fsub.add_parser("curves", help="training curves of several runs")
    fc.add_argument("--run", type=_labelled, action="append", required=True, metavar="LABEL=LOSSES_CSV",
                    help="a losses.csv (decision-nav train output) and its label (repeat)")
    fc.add_argument("--chain", action="store_true", help="the runs continue one another (warm starts)")
    fc.add_argument("--out", type=Path, required=True, help="PNG to write")
    fc.set_defaults(func=_figure_curves)


def _labelled(text: str) -> tuple[str, Path]:
    label, sep, path = text.partition("=")
    if not sep or not label or not path:
        raise argparse.ArgumentTypeError(f"expected LABEL=PATH, got {text!r}")
    return label, Path(path)


def _window(text: str) -> tuple[float, float, float, float]:
    try:
        x0, x1, y0, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X0,X1,Y0,Y1 (four numbers, metres), got {text!r}") from None
    if not (x0 < x1 and y0 < y1):
        raise argparse.ArgumentTypeError(f"expected X0 < X1 and Y0 < Y1, got {text!r}")
    return x0, x1, y0, y1


def _figure_trajectories(args: argparse.Namespace) -> int:
    from stack.experiments.figures import compare_trajectories, load_trials

    runs = {}
    for label, path in args.run:
        if not path.exists():
            raise UserError(f"figures: --run {label}={path}: no such eval directory or file")
        runs[label] = load_trials(path)
    try:
        out = compare_trajectories(runs, args.model, args.task, args.out, condition=args.condition,
                                   window=args.window)
    except ValueError as e:
        raise UserError(f"figures: {e}") from None
    print(f"wrote {out}")
    return 0


def _figure_curves(args: argparse.Namespace) -> int:
    from stack.experiments.figures import training_curves

    missing = [f"{label}={path}" for label, path in args.run if not path.is_file()]
    if missing:
        raise UserError(f"figures: no such losses.csv: {', '.join(missing)}")
    print(f"wrote {training_curves(dict(args.run), args.out, chain=args.chain)}")
    return 0


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _eval(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from stack.experiments.evaluate import EvalConfig, evaluate, jobs_for, write_results
    from stack.experiments.report import write_tables

    check_output_dir(args.out)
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
        lo, hi = c.sr_ci95
        print(f"{c.model:24s} {c.task:12s} {c.condition:16s} SR {100 * c.sr:5.1f}% [95 %: {100 * lo:.0f}-{100 * hi:.0f}]  "
              f"CR {100 * c.cr:5.1f}%  (N={c.trials})")
    print(f"wrote {args.out / 'results.json'}")
    return 0


def _dagger(args: argparse.Namespace) -> int:
    from controller.errors import ControllerError
    from sim.env import load_scenario
    from sim.errors import SimError
    from stack.experiments.reproduce import collect_dagger

    if args.episodes < 1:
        raise UserError(f"dagger: --episodes must be >= 1, got {args.episodes}")
    if not (args.checkpoint / "model.pt").is_file():
        raise UserError(f"dagger: --checkpoint {args.checkpoint} is not a checkpoint directory (no model.pt)")
    check_output_dir(args.out)
    manifest = args.out / "manifest.jsonl"
    try:
        task = args.task or (load_scenario(None, args.scenario).task if args.scenario else "elevator")
        with removed_on_failure(args.out, keep=lambda: manifest.is_file() and manifest.stat().st_size > 0):
            n = collect_dagger(args.checkpoint, args.out, task, args.episodes, args.seed, scenario=args.scenario,
                               takeover=not args.on_policy)
    except (ControllerError, SimError) as e:
        raise UserError(f"dagger: {e}") from None
    print(f"{n} {'DAgger (on-policy)' if args.on_policy else 'HG-DAgger'} episodes of {task} in {args.out}")
    return 0


def _ladder(args: argparse.Namespace) -> int:
    from stack.experiments.ladder import DEFAULT_CONFIG, LadderConfig, run_ladder

    cfg = LadderConfig.load(args.config or DEFAULT_CONFIG)
    cells = run_ladder(cfg, args.tasks, args.work, args.out)
    for c in cells:
        print(f"{c['task']}: SR {100 * c['sr']:.0f} % CR {100 * c['cr']:.0f} % ({c['trials']} trials), "
              f"{c['updates']} updates in {c['train_minutes']} min")
    print(f"table: {args.out / 'table.md'}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from stack.experiments.reproduce import reproduce

    timings = reproduce(args.budget, args.out, args.config, args.stages, args.models, args.bench)
    for step, secs in timings.items():
        print(f"{step:40s} {secs if secs is not None else '-':>10} s")
    print(f"run directory: {args.out}")
    return 0
