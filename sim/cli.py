"""CLI subcommands of the sim layer: `decision-nav sim collect|expert|view` and `decision-nav bench sim`."""

from __future__ import annotations

import argparse
import json

from core.argtypes import MAX_TRIALS, MAX_WORKERS, count, non_negative_float, positive_int, seed
from core.outputs import check_output_dir, check_output_file, removed_on_failure
from sim.errors import SimError

USER_ERRORS = (SimError,)

TASK_HELP = "task: pedestrian, blindspot, elevator, loop, corridor, campus"  # tests check it lists every registered task


def register(sub: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """Add `decision-nav sim ...`; returns the `sim` subparsers action (the stack adds spot-emulator to it)."""
    p = sub.add_parser(
        "sim",
        help="MuJoCo simulator: expert data collection, expert SR/CR, episode pictures",
        description="The simulated Spot, the paper's tasks, the privileged expert and the recorder.",
    )
    sim_sub = p.add_subparsers(dest="sim_command", metavar="SIMCMD")
    sim_sub.required = True

    c = sim_sub.add_parser(
        "collect",
        help="record expert episodes into a dataset directory",
        description="Run the privileged expert and record (frame, mode, action, pose, events) "
        "episodes into DIR (format in docs/sim.md). Episode i uses seed SEED+i.",
    )
    c.add_argument("--task", required=True, help=TASK_HELP + " (a comma-separated list mixes tasks)")
    c.add_argument("--episodes", type=positive_int, required=True, help="number of episodes to record")
    c.add_argument("--out", required=True, help="dataset directory (created)")
    c.add_argument("--workers", type=count(1, MAX_WORKERS), default=1, help="worker processes (default 1)")
    c.add_argument("--seed", type=seed, default=0, help="base seed (default 0)")
    c.add_argument("--scenario", help="scenario name (sim/scenarios) or YAML path (default: the task's)")
    c.add_argument(
        "--noise",
        type=non_negative_float,
        default=0.0,
        help="noise injection: perturbation bursts per second for recovery data (default 0)",
    )
    c.add_argument(
        "--noise-phases",
        default="",
        metavar="PHASES",
        help="elevator task only: comma-separated phases in which noise bursts start (default: all): "
        "enter, turn, wait_close, exit (enter: noise on the approach only)",
    )
    c.add_argument("--resume", action="store_true", help="append to an existing dataset after its last episode")
    c.add_argument(
        "--learner",
        metavar="MODULE:FACTORY",
        help="HG-DAgger: FACTORY() returns a policy (obs -> [velocity, yaw_rate]) that drives; the "
        "expert takes over when it deviates or an obstacle is close; labels stay the expert's",
    )
    c.set_defaults(func=_collect)

    mg = sim_sub.add_parser(
        "merge",
        help="one dataset listing the episodes of several (to train on them together)",
        description="Write OUT/dataset.json and OUT/manifest.jsonl listing every episode of the PART "
        "datasets (no frames are copied; the entries point at the parts' files). The parts must share "
        "fps and image size. Re-running replaces OUT's manifest.",
    )
    mg.add_argument("parts", nargs="+", metavar="PART", help="dataset directories recorded by `sim collect`")
    mg.add_argument("--out", required=True, help="merged dataset directory (created)")
    mg.set_defaults(func=_merge)

    lb = sim_sub.add_parser(
        "label",
        help="write privileged per-frame labels beside a dataset's episodes (auxiliary losses)",
        description="For every episode of DATA (a recorded or merged dataset), compute labels the "
        "expert knows from the true state (sim.aux_labels.LABELS: the elevator door's lateral offset, "
        "heading and distance on the approach; the next basket's offset in the route tasks, their "
        "baskets rebuilt from the episode's seed; NaN elsewhere) from the recorded poses, and write them "
        "to <episode>.aux.npz beside it. A training config that names aux_targets reads them. Episodes "
        "whose labels are newer than the episode are skipped unless --force.",
    )
    lb.add_argument("data", help="dataset directory")
    lb.add_argument("--force", action="store_true", help="rewrite labels that are up to date")
    lb.set_defaults(func=_label)

    e = sim_sub.add_parser(
        "expert",
        help="run the expert and print SR and CR",
        description="Run the privileged expert for N seeded trials (headless) and print the "
        "success rate and completion rate as the paper defines them.",
    )
    e.add_argument("--task", required=True, help=TASK_HELP)
    e.add_argument("--trials", type=count(1, MAX_TRIALS), default=20, help="number of trials (default 20)")
    e.add_argument("--seed", type=seed, default=0, help="base seed (trial i uses seed+i)")
    e.add_argument("--scenario", help="scenario name or YAML path")
    e.add_argument("--render", action="store_true", help="also render frames (slower; same result)")
    e.add_argument("--json", action="store_true", help='print {"task", "trials", "sr", "cr"} as JSON')
    e.set_defaults(func=_expert)

    v = sim_sub.add_parser(
        "view",
        help="write a picture of one expert episode",
        description="A strip of camera frames beside a top-down view with the robot's path.",
    )
    v.add_argument("--task", required=True, help=TASK_HELP)
    v.add_argument("--seed", type=seed, default=0, help="episode seed")
    v.add_argument("--out", required=True, help="output image file (PNG)")
    v.add_argument("--scenario", help="scenario name or YAML path")
    v.set_defaults(func=_view)
    return sim_sub


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    b = bench_sub.add_parser(
        "sim",
        help="simulator render+step frames/s and collection throughput",
        description="Frames/s of step+render at 112x112 per process for each task scene, "
        "and collection throughput with 2 workers.",
    )
    b.add_argument("--json", action="store_true", help="print JSON (frames_per_s, collect_frames_per_s, ...)")
    b.add_argument("--quick", action="store_true", help="fewer frames (a smoke run)")
    b.add_argument("--out", help="also write the JSON to this file or directory (as sim.json)")
    b.set_defaults(func=_bench)


def _check_task(name: str) -> None:
    from sim.tasks import get_task

    get_task(name)


def _label(args) -> int:
    from sim.aux_labels import label_dataset

    c = label_dataset(args.data, force=args.force)
    print(f"{args.data}: {c['written']} episodes labelled, {c['skipped']} up to date; "
          f"{c['labelled_frames']} of {c['frames']} frames carry a label")
    return 0


def _merge(args) -> int:
    from sim.recorder import merge_datasets, read_manifest

    check_output_dir(args.out)
    root = merge_datasets(args.out, args.parts)
    print(f"{len(read_manifest(root))} episodes of {len(args.parts)} datasets listed in {root}")
    return 0


def _collect(args) -> int:
    from sim.collect import collect

    for t in args.task.split(","):
        _check_task(t.strip())
    if args.episodes < 1 or args.workers < 1:
        raise SimError("--episodes and --workers must be >= 1")
    out = check_output_dir(args.out)
    manifest = out / "manifest.jsonl"
    with removed_on_failure(out, keep=lambda: manifest.is_file() and manifest.stat().st_size > 0):
        entries = _run_collect(args, collect)
    frames = sum(e["n_frames"] for e in entries)
    ok = sum(e["success"] for e in entries)
    driven = sum(e["expert_frames"] for e in entries)
    print(
        f"collected {len(entries)} episodes ({frames} frames) of {args.task} into {args.out}; "
        f"success {ok}/{len(entries)}; expert drove {driven}/{frames} frames"
    )
    return 0


def _run_collect(args, collect) -> list[dict]:
    return collect(
        args.task,
        args.episodes,
        args.out,
        workers=args.workers,
        seed=args.seed,
        scenario=args.scenario,
        noise_rate=args.noise,
        resume=args.resume,
        learner=args.learner,
        noise_phases=tuple(p.strip() for p in args.noise_phases.split(",") if p.strip()),
    )


def _expert(args) -> int:
    from sim.collect import evaluate_expert
    from sim.metrics import completion_rate, success_rate

    _check_task(args.task)
    if args.trials < 1:
        raise SimError("--trials must be >= 1")
    res = evaluate_expert(
        args.task, args.trials, seed=args.seed, scenario=args.scenario, render=args.render, progress=not args.json
    )
    sr, cr = success_rate(res), completion_rate(res)
    if args.json:
        print(json.dumps({"task": args.task, "trials": args.trials, "sr": sr, "cr": cr}))
    else:
        print(f"{args.task}: {args.trials} trials  SR {100 * sr:.1f} %  CR {100 * cr:.1f} %")
    return 0


def _view(args) -> int:
    from sim.view import render_episode_picture

    _check_task(args.task)
    check_output_file(args.out)
    s = render_episode_picture(args.task, args.seed, args.out, scenario=args.scenario)
    print(f"wrote {args.out}: {s['frames']} frames, {s['steps_done']}/{s['n_steps']} steps")
    return 0


def _bench(args) -> int:
    from pathlib import Path

    from sim.bench import run_bench

    if args.out:
        path = Path(args.out)
        (check_output_dir if path.is_dir() or not path.suffix else check_output_file)(path)
    out = run_bench(quick=args.quick)
    text = json.dumps(out, indent=2)
    if args.out:
        path = Path(args.out)
        if path.is_dir() or not path.suffix:
            path.mkdir(parents=True, exist_ok=True)
            path = path / "sim.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n")
    if args.json:
        print(text)
    else:
        print(
            f"render+step {out['frames_per_s']:.0f} frames/s (median over task scenes, min "
            f"{out['frames_per_s_min']:.0f}; target 200), collection {out['collect_frames_per_s']:.0f} frames/s "
            f"with {out['collect_workers']} workers [{out['note']}]"
        )
    return 0
