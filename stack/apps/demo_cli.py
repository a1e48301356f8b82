"""`decision-nav demo`: its options (`register`) and the command (`handler`): one demo run
(`stack.apps.demo.run_demo`), or a sweep over seeds (`--runs N`, `stack.apps.demo_sweep.run_sweep`).

The command sits above both `stack.apps.demo` and `stack.apps.demo_sweep` (the sweep runs the demo), so neither
imports the other back. `--config FILE` and `--set a.b=v` are read as `decision-nav run` reads them (`demo_config`):
the parts the composition root builds for the demo (`stack.runtime.compose`) follow the file's component sections.
"""

from __future__ import annotations

import json

from core.argtypes import MAX_TRIALS, count, positive_float, seed
from core.outputs import check_output_dir, removed_on_failure
from stack.apps import demo
from stack.apps.commands import add_config_args
from stack.apps.demo import DEFAULT_GOAL, DEFAULT_START, TEXTURES, DemoConfig, DemoError, format_summary
from stack.apps.demo_scene import SceneConfig
from stack.apps.demo_sweep import format_sweep, run_sweep


def register(sub) -> None:
    """Add `decision-nav demo`."""
    p = sub.add_parser(
        "demo", help="the main job: the whole stack drives the simulated Spot across the campus (elevator included)",
        description=(
            "On the bundled campus map, in simulation, the whole stack (camera, localization, planner, controller "
            "with the shipped checkpoint, supervisor) drives from --start to --goal past clutter and a walking "
            "pedestrian, riding an elevator on the way. Stops on arrival, after --timeout or on Ctrl-C (robot "
            "stopped first); prints a summary and writes summary.json, map.png (route, true and estimated "
            "path), frames.png (camera strip with the intention) and bag/ (every message, rosbag2/MCAP) into --out."
        ),
    )
    p.add_argument("--start", help=f"start place (default: {DEFAULT_START})")
    p.add_argument("--goal", help=f"destination place (default: {DEFAULT_GOAL})")
    p.add_argument("--checkpoint", help="controller checkpoint directory (default: the shipped one)")
    p.add_argument("--timeout", type=positive_float, default=300.0,
                   help="give up after this many seconds (simulated time with --fast, wall clock with --realtime)")
    p.add_argument("--seed", type=seed, help="seed of the scene, odometry noise and fixes (default 0)")
    p.add_argument("--out", default="runs/demo", help="output directory (default: runs/demo)")
    p.add_argument("--map", dest="map_path", help="map file (default: the bundled campus)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--fast", dest="realtime", action="store_false",
                       help="(default) the node cores in lockstep with the simulator, as fast as the machine allows")
    speed.add_argument("--realtime", dest="realtime", action="store_true",
                       help="the node adapters over the zenoh bus, the simulator in wall-clock time")
    p.add_argument("--clutter", type=count(0, 100), default=1, help="clutter objects per 8 m of each long straight (default 1)")
    p.add_argument("--pedestrians", type=count(0, 100), default=1, help="walking pedestrians (default 1)")
    p.add_argument("--textures", choices=TEXTURES, default="fixed",
                   help="the world's materials: fixed (default; the simulator's own, which no training task "
                        "draws) or random (one draw from --seed of the families the training tasks draw from)")
    p.add_argument("--no-record", dest="record", action="store_false", help="do not record the bag")
    p.add_argument("--no-turn-in-place", action="store_true",
                   help="no turning round in place when a route starts behind the robot")
    p.add_argument("--no-recovery", action="store_true",
                   help="no recovery (back up, rotate, retry, give up) when the robot makes no progress")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--runs", type=count(1, MAX_TRIALS), default=1, metavar="N",
                   help="run N times, on seeds --seed .. --seed+N-1, each into OUT/seed-<seed>/, and write "
                        "OUT/sweep.jsonl and OUT/sweep.md: how often the demo reaches the goal (default 1)")
    add_config_args(p, "the demo reads its component sections (map, planner, tracker, localizer, supervisor, "
                       "controller, camera), behaviors, and run.start, goal, map_path, checkpoint, seed, rate_hz")
    # None: not given, so --config's value (else the demo's default) stays (demo_config)
    p.set_defaults(func=handler, realtime=False)


def demo_config(args) -> DemoConfig:
    """The DemoConfig of `decision-nav demo` arguments: the defaults, then `--config FILE` and `--set a.b=v` (read
    as `decision-nav run` reads them, `stack.runtime.config.StackConfig.from_args`), then the options, which win.

    From the tree the demo takes the component sections (what the composition root builds its parts from),
    `behaviors`, and of `run` the settings it shares with `decision-nav run`: `start`, `goal` (null: the
    demo's route), `map_path`, `checkpoint`, `seed`, `rate_hz`. The rest (`run.robot`, `split`, `record`, ...,
    and `bus`) is `decision-nav run`'s: the demo drives the simulated Spot on a local bus of its own."""
    from stack.runtime.config import StackConfig  # here: the config tree loads the map and planner layers

    stack = StackConfig.from_args(args)
    run = stack.run
    try:
        scene = SceneConfig(clutter_per_segment=args.clutter, pedestrians=args.pedestrians)
    except ValueError as err:
        raise DemoError(str(err)) from None
    return DemoConfig(
        start=_given(args.start, run.start, DEFAULT_START), goal=_given(args.goal, run.goal, DEFAULT_GOAL),
        checkpoint=_given(args.checkpoint, run.checkpoint, None), timeout_s=args.timeout,
        seed=_given(args.seed, run.seed, 0), out=args.out, realtime=args.realtime,
        map_path=_given(args.map_path, run.map_path, None), rate_hz=run.rate_hz, scene=scene, record=args.record,
        textures=args.textures, components=stack.components(),
        behaviors=stack.behaviors.with_enabled(turn=not getattr(args, "no_turn_in_place", False),
                                               recovery=not getattr(args, "no_recovery", False)))


def _given(option, from_file, default):
    """The option when given, else the file's value when it has one, else the demo's default."""
    return option if option is not None else from_file if from_file is not None else default


def handler(args) -> int:
    """`decision-nav demo`: 0 when the goal was reached, 1 when not."""
    from stack.runtime.launch import sigint_event

    cfg = demo_config(args)  # before the output directory: a bad config leaves nothing behind
    if args.runs < 1:
        raise DemoError(f"--runs must be >= 1, got {args.runs}")
    out = check_output_dir(args.out)
    if args.runs > 1:
        sweep = out / "sweep.jsonl"
        with sigint_event() as stop, removed_on_failure(out, keep=lambda: sweep.is_file() and sweep.stat().st_size > 0):
            done = run_sweep(cfg, args.runs, stop=stop)
        rows = [{"seed": s, **r.to_dict()} for s, r in done]
        print(json.dumps(rows, indent=1) if args.json else format_sweep(cfg, done))
        return 0 if done and all(r.reached for _, r in done) else 1
    with sigint_event() as stop, removed_on_failure(out):
        result = demo.run_demo(cfg, stop=stop)  # looked up on the module: tests stand in for it there
    print(json.dumps(result.to_dict(), indent=1) if args.json else format_summary(result))
    return 0 if result.reached else 1


USER_ERRORS = (DemoError,)

__all__ = ["USER_ERRORS", "demo_config", "handler", "register"]
