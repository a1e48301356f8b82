"""`decision-nav demo`: its options (`register`) and the command (`handler`): one demo run
(`stack.apps.demo.run_demo`), or a sweep over seeds (`--runs N`, `stack.apps.demo_sweep.run_sweep`).

The command sits above both `stack.apps.demo` and `stack.apps.demo_sweep` (the sweep runs the demo), so neither
imports the other back.
"""

from __future__ import annotations

import json

from core.argtypes import MAX_TRIALS, count, positive_float, seed
from core.outputs import check_output_dir, removed_on_failure
from stack.apps import demo
from stack.apps.demo import DEFAULT_GOAL, DEFAULT_START, TEXTURES, DemoConfig, DemoError, format_summary
from stack.apps.demo_scene import SceneConfig
from stack.apps.demo_sweep import format_sweep, run_sweep
from stack.runtime.behaviors import BehaviorConfig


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
    p.add_argument("--start", default=DEFAULT_START, help=f"start place (default: {DEFAULT_START})")
    p.add_argument("--goal", default=DEFAULT_GOAL, help=f"destination place (default: {DEFAULT_GOAL})")
    p.add_argument("--checkpoint", help="controller checkpoint directory (default: the shipped one)")
    p.add_argument("--timeout", type=positive_float, default=300.0,
                   help="give up after this many seconds (simulated time with --fast, wall clock with --realtime)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the scene, odometry noise and fixes")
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
    p.set_defaults(func=handler, realtime=False)


def handler(args) -> int:
    """`decision-nav demo`: 0 when the goal was reached, 1 when not."""
    from stack.runtime.launch import sigint_event


    try:
        scene = SceneConfig(clutter_per_segment=args.clutter, pedestrians=args.pedestrians)
    except ValueError as err:
        raise DemoError(str(err)) from None
    cfg = DemoConfig(start=args.start, goal=args.goal, checkpoint=args.checkpoint, timeout_s=args.timeout,
                     seed=args.seed, out=args.out, realtime=args.realtime, map_path=args.map_path, scene=scene,
                     record=args.record, textures=args.textures,
                     behaviors=BehaviorConfig().with_enabled(turn=not getattr(args, "no_turn_in_place", False),
                                                             recovery=not getattr(args, "no_recovery", False)))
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

__all__ = ["USER_ERRORS", "handler", "register"]
