"""CLI subcommands of the controller layer (registered by stack.cli).

`decision-nav train ...`, `decision-nav controller models|export|info`, `decision-nav bench controller`.
Heavy imports (torch) happen inside the handlers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from controller.errors import ControllerError
from core.argtypes import MAX_TRIALS, MAX_WORKERS, count, non_negative_int, positive_float, positive_int, seed
from core.outputs import check_output_dir, check_output_file

USER_ERRORS = (ControllerError,)


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _run_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments `train` and `lr-range` share: model, data, output, config, warm start, batch."""
    p.add_argument("--model", required=True, help="registered model name (see `decision-nav controller models`)")
    p.add_argument("--data", required=True, type=Path, help="dataset directory (dataset.json, manifest.jsonl)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument(
        "--config",
        type=Path,
        help="YAML/JSON file with sections `train` (incl. `dataset`, `limits`) and `model` (model config overrides)",
    )
    p.add_argument("--model-config", default="default", help="named model config: default or paper")
    p.add_argument("--batch-size", type=positive_int, help="global batch size (overrides the config file)")
    p.add_argument(
        "--init",
        type=Path,
        help="warm start from this checkpoint directory (same model and config; e.g. the shipped one)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(sub: argparse._SubParsersAction) -> None:
    """Add this layer's subcommands to `decision-nav`."""
    t = sub.add_parser(
        "train",
        help="train a controller model on a recorded dataset (TBPTT, AdamW; DDP under torchrun)",
        description="Train a registered controller model on a dataset recorded by `decision-nav sim collect` "
        "(format in docs/sim.md). Writes losses.csv/.png, data_mix.json, last/ (exact resume point) and "
        "best/ (the checkpoint to ship) under --out. Run under `torchrun --nproc-per-node N` for "
        "DistributedDataParallel (gloo).",
    )
    _run_arguments(t)
    t.add_argument("--epochs", type=positive_int, help="number of epochs (overrides the config file)")
    t.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="model config override, e.g. --set image_size=96 (repeatable)",
    )
    t.add_argument("--resume", action="store_true", help="continue the run in --out exactly where it stopped")
    g = t.add_argument_group("budget and schedule (override the config file)")
    g.add_argument("--max-updates", type=positive_int, metavar="N", help="stop after N optimizer updates")
    g.add_argument("--budget-minutes", type=positive_float, metavar="M",
                   help="stop after M minutes of training wall time (closed-loop evaluations excluded; "
                   "counted over resumes)")
    g.add_argument("--lr-horizon-minutes", type=positive_float, metavar="M",
                   help="cosine rule: decay to the floor by M training minutes or by max_updates, whichever "
                   "comes first (give the --budget-minutes value so a slower machine still ends at the floor)")
    g.add_argument("--lr", type=positive_float, metavar="LR",
                   help="peak learning rate of the cosine rule (sets lr_rule cosine; needs --max-updates)")
    g.add_argument("--warmup-updates", type=non_negative_int, metavar="N", help="linear warmup over N updates")
    e = t.add_argument_group("learning curve: closed-loop trials while training")
    e.add_argument("--eval-every", type=non_negative_int, metavar="N",
                   help="every N updates (and at the end) drive seeded trials of --eval-tasks with the current "
                   "weights; writes curve.csv and curve.png")
    e.add_argument("--eval-tasks", default="pedestrian,blindspot,elevator,loop",
                   help="comma-separated tasks of the curve (default: the paper's four)")
    e.add_argument("--eval-trials", type=count(1, MAX_TRIALS), default=5, help="trials per task per evaluation (default 5)")
    e.add_argument("--eval-seed", type=seed, default=20_000,
                   help="first trial seed (default 20000, apart from the reported trials' 10000-10019)")
    e.add_argument("--eval-workers", type=count(1, MAX_WORKERS), default=2, help="simulator processes of an evaluation")
    t.set_defaults(func=_train, evaluator_factory=None)

    lr = sub.add_parser(
        "lr-range",
        help="learning-rate range test: a short run with a growing rate; suggests a peak LR for --lr",
        description="Trains --updates updates from a fresh run (or --init), the learning rate growing "
        "geometrically from --lr-min to --lr-max, with every other setting from --config (batch, TBPTT "
        "window, data mix). Writes lr_range.json (rates, losses, suggestion) and lr_range.png to --out. "
        "The suggestion is a tenth of the rate at the smoothed loss's minimum.",
    )
    _run_arguments(lr)
    lr.add_argument("--lr-min", type=positive_float, default=1e-6, help="first rate (default 1e-6)")
    lr.add_argument("--lr-max", type=positive_float, default=1e-1, help="last rate (default 1e-1)")
    lr.add_argument("--updates", type=positive_int, default=200, help="updates of the test (default 200)")
    lr.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE",
        help="dataset config override, e.g. --set 'mode_weights={\"go-forward\": 1}' (repeatable)",
    )
    lr.set_defaults(func=_lr_range)

    c = sub.add_parser("controller", help="controller models, checkpoints and ONNX export")
    csub = c.add_subparsers(dest="controller_cmd", metavar="CMD")
    csub.required = True
    m = csub.add_parser("models", help="list the registered models and their named configs")
    m.add_argument("--json", action="store_true", help="print the configs as JSON")
    m.set_defaults(func=_models)
    e = csub.add_parser(
        "export",
        help="export a checkpoint to ONNX (one graph per mode, state as inputs/"
        "outputs) and record which runtime is faster for Policy.load(runtime='auto')",
    )
    e.add_argument("checkpoint", type=Path, help="checkpoint directory (model.pt + config.json)")
    e.add_argument("--steps", type=positive_int, default=100, help="steps timed per runtime")
    e.add_argument("--threads", type=count(1, MAX_WORKERS), default=1, help="threads for the timing")
    e.set_defaults(func=_export)
    i = csub.add_parser("info", help="show a checkpoint's model, config, limits and data facts")
    i.add_argument("checkpoint", type=Path)
    i.set_defaults(func=_info)
    r = csub.add_parser(
        "runs",
        help="how a dataset's constant-mode runs are cut into training windows (and where turns start)",
        description="Per mode: the runs' lengths, the share longer than the window (cut; every window after "
        "the first starts from the zero state), and for turning runs the step of the turn's onset and the "
        "context the window holding it has before it. Reads modes and actions only (no frames).",
    )
    r.add_argument("data", type=Path, help="dataset directory")
    r.add_argument("--config", type=Path, help="training config file (its `train.dataset` section)")
    r.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE",
        help="dataset config override, e.g. --set seq_len=95 (repeatable)",
    )
    r.set_defaults(func=_runs)


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav bench controller`."""
    b = bench_sub.add_parser(
        "controller",
        help="batch-1 streaming Hz of every model (paper/default, torch/bf16/ONNX) and training frames/s",
        description="Streaming steps/s (median, p99) of every registered model on the paper-size and "
        "default configs, in eager torch (fp32 and bf16 weights + channels-last) and ONNX Runtime, and the "
        "TBPTT training frames/s of the default decision. Slow (minutes); --quick for a CI-size run.",
    )
    b.add_argument("--json", action="store_true", help="print the records as a JSON list")
    b.add_argument("--quick", action="store_true", help="CI size: default config only, few steps, small batch")
    b.add_argument("--models", nargs="+", help="only these models")
    b.add_argument("--configs", nargs="+", choices=["paper", "default"], help="only these configs")
    b.add_argument("--runtimes", nargs="+", choices=["torch", "torch-bf16", "onnx"], help="only these runtimes")
    b.add_argument("--threads", type=count(1, MAX_WORKERS), default=1, help="torch / ONNX Runtime threads (default 1)")
    b.add_argument("--no-train", action="store_true", help="skip the training measurement")
    b.add_argument("--train-only", action="store_true", help="only the training measurement (no streaming)")
    b.add_argument(
        "--tbptt",
        nargs="+",
        type=_k1k2,
        metavar="K1,K2",
        help="TBPTT settings to time at batch 36 in one process of --threads threads, each K1,K2 "
        "(shorthand for --train-setups K1,K2,36,THREADS,1)",
    )
    b.add_argument(
        "--train-setups",
        nargs="+",
        type=_setup,
        metavar="K1,K2[,BATCH[,THREADS[,PROCESSES]]]",
        help="training set-ups to time side by side, ratios against the first (default: today's exact "
        f"{' then '.join(DEFAULT_SETUPS)}; PROCESSES > 1 is DDP)",
    )
    b.add_argument("--train-seq-len", type=positive_int, default=35, metavar="L",
                   help="steps per training sequence (default 35, the paper's; the recipes since step 9 use 95)")
    b.add_argument("--out", type=Path, help="write the JSON (and a .md table) to this file or directory")
    b.set_defaults(func=_bench)


DEFAULT_SETUPS = ("5,10,36,1,1", "35,35,8,1,2")
"""`bench controller`'s training set-ups: the paper's exact TBPTT(5, 10) at batch 36 in one 1-thread
process (the job before the budget recipe), then the recipe's (configs/train/recipe.yaml)."""


def _setup(text: str):
    from controller.bench_train import Setup

    try:
        return Setup.parse(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _k1k2(text: str) -> tuple[int, int]:
    try:
        k1, k2 = (int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected K1,K2, two integers, e.g. 5,25") from None
    if not 1 <= k1 <= k2:
        raise argparse.ArgumentTypeError(f"{text!r}: need 1 <= K1 <= K2")
    return k1, k2


def _train(args: argparse.Namespace) -> int:
    import dataclasses

    from controller.train import TrainConfig, load_config_file, train

    check_output_dir(args.out)
    cfg, overrides = load_config_file(args.config) if args.config else (TrainConfig(), {})
    for kv in args.set:
        if "=" not in kv:
            raise ControllerError(f"--set {kv!r}: expected FIELD=VALUE")
        k, v = kv.split("=", 1)
        overrides[k.strip()] = _parse_value(v)
    changes = {
        k: v
        for k, v in (
            ("epochs", args.epochs), ("batch_size", args.batch_size), ("init_from", args.init),
            ("max_updates", args.max_updates), ("budget_minutes", args.budget_minutes),
            ("warmup_updates", args.warmup_updates), ("eval_every", args.eval_every),
            ("lr_horizon_minutes", args.lr_horizon_minutes),
        )
        if v is not None
    }
    if "init_from" in changes:
        changes["init_from"] = str(changes["init_from"])
    if args.lr is not None:
        changes.update(lr_rule="cosine", peak_lr=args.lr)
    if changes:
        cfg = dataclasses.replace(cfg, **changes)
    evaluator = None
    if cfg.eval_every:
        if args.evaluator_factory is None:
            raise ControllerError("--eval-every: no simulator evaluator is wired into this command")
        tasks = tuple(x for x in args.eval_tasks.split(",") if x)
        evaluator = args.evaluator_factory(args.model, tasks, args.eval_trials, args.eval_seed, args.eval_workers)
    res = train(
        args.model,
        args.data,
        args.out,
        cfg,
        args.model_config,
        overrides,
        resume=args.resume,
        progress=not args.no_progress,
        evaluator=evaluator,
    )
    if os.environ.get("RANK", "0") != "0":
        return 0
    val = "n/a" if res.val_loss is None else f"{res.val_loss:.5f}"
    print(
        f"trained {args.model}: {res.updates} updates, {res.frames} frames, {res.train_s / 60:.1f} min "
        f"({res.epochs_done} epochs, stopped by {res.stopped_by}): train loss {res.train_loss:.5f}, val loss {val}, "
        f"{res.frames_per_s:.0f} frames/s; checkpoint {res.out / 'best'}, resume point {res.out / 'last'}"
    )
    print(
        "data mix (sampled sequence share): "
        + ", ".join(f"{k} {v['sampled_sequence_share']:.2f}" for k, v in res.mix["modes"].items())
    )
    return 0


def _dataset_overrides(ds, pairs: list[str]):
    """A DatasetConfig with FIELD=VALUE overrides (JSON values); unknown fields name the valid ones."""
    import dataclasses

    from controller.dataset import DatasetConfig

    names = sorted(f.name for f in dataclasses.fields(DatasetConfig))
    changes = {}
    for kv in pairs:
        if "=" not in kv:
            raise ControllerError(f"--set {kv!r}: expected FIELD=VALUE")
        k, v = (x.strip() for x in kv.split("=", 1))
        if k not in names:
            raise ControllerError(f"--set {k}: not a dataset field; valid: {names}")
        changes[k] = _parse_value(v)
    return dataclasses.replace(ds, **changes)


def _lr_range(args: argparse.Namespace) -> int:
    import dataclasses

    from controller.lr_range import lr_range_test
    from controller.train import TrainConfig, load_config_file

    check_output_dir(args.out)
    cfg, overrides = load_config_file(args.config) if args.config else (TrainConfig(), {})
    changes = {k: v for k, v in (("batch_size", args.batch_size),) if v is not None}
    if args.init is not None:
        changes["init_from"] = str(args.init)
    cfg = dataclasses.replace(cfg, **changes) if changes else cfg
    if args.set:
        cfg = dataclasses.replace(cfg, dataset=_dataset_overrides(cfg.dataset, args.set))
    if not 0 < args.lr_min < args.lr_max:
        raise ControllerError(f"--lr-min {args.lr_min} / --lr-max {args.lr_max}: need 0 < min < max")
    if args.updates < 20:
        raise ControllerError(f"--updates {args.updates}: a range test needs at least 20")
    rec = lr_range_test(args.model, args.data, args.out, cfg, args.lr_min, args.lr_max, args.updates,
                        args.model_config, overrides, progress=not args.no_progress)
    print(
        f"LR range test of {args.model} (batch {rec['batch_size']}, {rec['updates']} updates"
        f"{', diverged' if rec['diverged'] else ''}): loss lowest at {rec['lr_at_min']:.3g}, steepest at "
        f"{rec['lr_steepest']:.3g}; suggested peak LR {rec['suggested_lr']:.3g} "
        f"(decision-nav train --lr {rec['suggested_lr']:.2g} ...); {args.out / 'lr_range.png'}"
    )
    return 0


def _models(args: argparse.Namespace) -> int:
    from controller.registry import MODELS

    if args.json:
        print(
            json.dumps({n: {c: cfg.to_dict() for c, cfg in s.configs().items()} for n, s in MODELS.items()}, indent=2)
        )
        return 0
    for name, spec in MODELS.items():
        p, d = spec.configs()["paper"], spec.configs()["default"]
        print(f"{name:24s} {spec.summary}  [paper {p.image_size}px w{p.width}, default {d.image_size}px w{d.width}]")
    return 0


def _export(args: argparse.Namespace) -> int:
    from controller.export import export_checkpoint

    rec = export_checkpoint(args.checkpoint, args.steps, args.threads)
    print(
        f"exported {args.checkpoint / 'onnx'}: torch {rec['torch_hz']} Hz, onnx {rec['onnx_hz']} Hz "
        f"({rec['threads']} thread(s)); runtime 'auto' will use {rec['fastest']}"
    )
    return 0


def _info(args: argparse.Namespace) -> int:
    """Print config.json after checking the whole checkpoint: config, weights, ONNX graphs if exported."""
    from controller.checkpoint import load_checkpoint

    _, meta = load_checkpoint(args.checkpoint)  # a garbage model.pt or an impossible config fails here
    d = args.checkpoint.parent if args.checkpoint.is_file() else args.checkpoint
    if (d / "onnx" / "graphs.json").is_file():
        from controller.onnx_runner import OnnxRunner

        OnnxRunner(d / "onnx")
    print(json.dumps(meta, indent=2))
    return 0


def _runs(args: argparse.Namespace) -> int:
    from controller.dataset import scan_sequences
    from controller.sampler import run_report, run_warnings
    from controller.train import TrainConfig, load_config_file

    ds = (load_config_file(args.config)[0] if args.config else TrainConfig()).dataset
    ds = _dataset_overrides(ds, args.set)
    rep = run_report(scan_sequences(args.data, ds), ds)
    print(json.dumps(rep, indent=2))
    for w in run_warnings(rep):
        print(f"warning: {w}")
    return 0


def _setups(args: argparse.Namespace) -> list:
    from controller.bench_train import Setup

    if args.train_setups:
        return list(args.train_setups)
    if args.tbptt:
        return [Setup(k1, k2, 36, args.threads, 1) for k1, k2 in args.tbptt]
    if args.quick:
        return [Setup(5, 10, 8, 1, 1), Setup(10, 10, 8, 1, 1)]
    return [Setup.parse(x) for x in DEFAULT_SETUPS]


def _bench(args: argparse.Namespace) -> int:
    from controller.bench import RUNTIMES, render_markdown, run_bench

    configs = args.configs or (["default"] if args.quick else ["paper", "default"])
    steps = {"paper": 10, "default": 20} if args.quick else {"paper": 50, "default": 200}
    if args.train_seq_len < 1:
        raise ControllerError(f"--train-seq-len {args.train_seq_len}: expected >= 1")
    train_kwargs = {"seq_len": 10, "batches": 1} if args.quick else {"seq_len": args.train_seq_len}
    if args.train_only and args.no_train:
        raise ControllerError("--train-only and --no-train: choose one")
    if args.out:
        (check_output_file if args.out.suffix == ".json" else check_output_dir)(args.out)
    recs = run_bench(
        args.models,
        [] if args.train_only else configs,
        args.runtimes or RUNTIMES,
        steps,
        args.threads,
        train=not args.no_train,
        train_kwargs=train_kwargs,
        progress=not args.json,
        setups=_setups(args),
    )
    command = (
        "decision-nav " + " ".join(sys.argv[1:])
        if sys.argv[0].endswith("decision-nav")
        else "decision-nav bench controller"
    )
    if args.out:
        path = args.out / "controller.json" if args.out.suffix != ".json" else args.out
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(recs, indent=1) + "\n")
        path.with_suffix(".md").write_text(render_markdown(recs, command))
    if args.json:
        print(json.dumps(recs, indent=1))
    else:
        print(render_markdown(recs, command))
    return 0
