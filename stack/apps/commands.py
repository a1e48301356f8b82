"""Top-level subcommands that span layers: run, goto, status, teleop, estop, replay, bus (and `bench stack|cli`).

Thin wrappers: the work is in `stack.runtime.launch`, `stack.apps.teleop`, `stack.apps.replay`,
`stack.experiments.bench`.
"""

from __future__ import annotations

import argparse
import json
import sys

from core.argtypes import count, float_range, port, positive_float, positive_int, seed
from stack.apps import bus_cli
from stack.apps.console.config import DEFAULT_PORT as CONSOLE_PORT
from stack.runtime.bus import DEFAULT_ENDPOINT
from stack.runtime.keys import DEFAULT_ROBOT

BUS_HELP = (f"zenoh endpoint of the running stack (default {DEFAULT_ENDPOINT}, where `decision-nav run` listens)")


def _bus_args(p: argparse.ArgumentParser, *, server: bool = False) -> None:
    p.add_argument("--name", default=DEFAULT_ROBOT, help=f"robot namespace of the keys decision/NAME/... "
                                                         f"(default {DEFAULT_ROBOT})")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="zenoh endpoint to connect to, e.g. tcp/10.0.0.2:7447 (a router or the stack); repeatable"
                   if server else BUS_HELP)
    p.add_argument("--zenoh-config", metavar="FILE", help="zenoh JSON5 config file (access control, TLS, routers)")
    if server:
        p.add_argument("--listen", action="append", metavar="ENDPOINT",
                       help=f"endpoint(s) the stack listens on (default {DEFAULT_ENDPOINT})")
    bus_cli.add_auth_args(p, server=server)


def add_config_args(p: argparse.ArgumentParser, reads: str = "") -> None:
    """`--config FILE` and `--set KEY=VALUE`: the stack's config tree (`stack.runtime.config.StackConfig.from_args`
    reads them) for `run`, `demo` and `replay`; `reads`: what of it the command uses, for its help."""
    p.add_argument("--config", metavar="FILE",
                   help="stack config YAML (every section and default: configs/stack/default.yaml)"
                        + (f"; {reads}" if reads else "") + "; the options above win over it")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override one config value, e.g. planner.walk_speed_mps=1.2 (YAML value; repeatable)")


def _reply_timeout_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--timeout", type=positive_float, default=2.0, metavar="SECONDS",
                   help="how long to wait for the stack's answer (default 2; more for a busy or distant robot)")


def _client_bus(args, role: str = "operator"):
    """The session of a command that talks to a running stack, logged in as a user of `role` (or `--user`,
    `--guest`): a zenoh client of the stack's hub, which checks its login. With `--no-bus-auth`, a peer
    that also listens on a free loopback port, so that the nodes of a `--split` stack can connect back to
    it (peers do not forward each other's samples)."""
    from stack.runtime.bus import BusConfig, free_endpoint

    connect = tuple(args.connect) if args.connect else (DEFAULT_ENDPOINT,)
    auth = bus_cli.auth_from_args(args, role)
    if auth is not None:
        return BusConfig(mode="client", connect=connect, config_file=args.zenoh_config, auth=auth)
    listen = () if args.zenoh_config else (free_endpoint(),)
    return BusConfig(listen=listen, connect=connect, config_file=args.zenoh_config)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the stack-level subcommands to `decision-nav`."""
    p = sub.add_parser("run", help="run the whole stack (robot: sim or a Spot)", description=(
        "Start the navigation stack: camera, localization, planner, controller and supervisor nodes over "
        "zenoh, in one process (default) or one process per node group (--split). Every message is recorded "
        "to a rosbag2/MCAP bag. Ctrl-C stops the robot first, then the nodes."))
    p.add_argument("--robot", choices=("sim", "spot"), help="robot backend (default sim)")
    p.add_argument("--map", metavar="FILE", help="campus map (.osm / .osm.bz2; default the bundled map)")
    p.add_argument("--goal", metavar="PLACE", help="destination to drive to at once (else use `decision-nav goto`)")
    p.add_argument("--start", metavar="PLACE", help="start place (default the map's first place)")
    p.add_argument("--split", action="store_true", help="each node group in its own process")
    p.add_argument("--no-respawn", action="store_true",
                   help="with --split: do not restart a node group's process that died")
    p.add_argument("--hostname", help="Spot's address (--robot spot; 127.0.0.1 for the emulator)")
    p.add_argument("--port", "--spot-port", dest="spot_port", type=port, help="Spot's secure-channel port (default 443; the emulator prints it)")
    p.add_argument("--ca-cert", "--spot-ca", dest="spot_ca", metavar="FILE", help="Spot's CA certificate (the emulator prints its ca.pem)")
    p.add_argument("--take-lease", action="store_true",
                   help="--robot spot: take the body lease even if another client holds it (a crashed run, the "
                        "tablet); without it a held lease is an error")
    p.add_argument("--checkpoint", metavar="FILE", help="controller checkpoint (default the shipped one)")
    p.add_argument("--record", metavar="DIR", help="bag directory to write (default runs/run-DATE-TIME)")
    p.add_argument("--duration", type=positive_float, metavar="S", help="stop after S seconds")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--no-turn-in-place", action="store_true",
                   help="never turn in place when the route starts behind the robot (docs/stack.md, Behaviours)")
    p.add_argument("--no-recovery", action="store_true",
                   help="no back-up / rotate / give-up when the robot makes no progress")
    p.add_argument("--console", nargs="?", type=port, const=CONSOLE_PORT, metavar="PORT",
                   help=f"also serve the operator console in the browser on 127.0.0.1:PORT (default {CONSOLE_PORT}) "
                        "and print its URL (`decision-nav console --help`, docs/console.md)")
    add_config_args(p)
    _bus_args(p, server=True)
    # None: not given, so --config's value (else the StackConfig default) stays
    # (stack.runtime.config.StackConfig.with_args)
    p.set_defaults(func=_run, robot=None, name=None, seed=None)

    p = sub.add_parser("goto", help="set (or --cancel) the destination of a running stack")
    p.add_argument("place", nargs="?", help="place name or ref (or a unique part of one), node id, `lat,lon[,level]` "
                   "or local metres `xy:X,Y[,level]`")
    p.add_argument("--cancel", action="store_true", help="cancel the current destination (the robot stops)")
    p.add_argument("--json", action="store_true", help="print the reply as JSON")
    _bus_args(p)
    _reply_timeout_arg(p)
    p.set_defaults(func=_goto)

    p = sub.add_parser("status", help="route, intention and supervisor state of a running stack")
    p.add_argument("--json", action="store_true", help="print the status as JSON")
    _bus_args(p)
    _reply_timeout_arg(p)
    p.set_defaults(func=_status)

    p = sub.add_parser("teleop", help="drive a running stack from the keyboard (w/a/s/d), record demonstrations",
                       description=__import__("stack.apps.teleop", fromlist=["x"]).__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--record", metavar="DIR", help="dataset directory for demonstrations (sim dataset format)")
    _bus_args(p)
    p.set_defaults(func=_teleop)

    p = sub.add_parser("estop", help="stop the robot now (anyone may), or --release the e-stop (an operator only)",
                       description="Latches the supervisor's e-stop: the robot stops and stays stopped until an "
                       "operator releases it. Any login, the public guest included (--guest), may stop the robot; "
                       "--release and --resume need an operator's login.")
    act = p.add_mutually_exclusive_group()
    act.add_argument("--release", action="store_true", help="release the e-stop (an operator's login)")
    act.add_argument("--pause", action="store_true", help="pause instead (anyone; --resume ends it)")
    act.add_argument("--resume", action="store_true", help="resume after a pause (an operator's login)")
    p.add_argument("--json", action="store_true", help="print the reply as JSON")
    _bus_args(p)
    _reply_timeout_arg(p)
    p.set_defaults(func=_estop)

    p = sub.add_parser("replay", help="play a recorded run back through the nodes, or render it (--png)")
    p.add_argument("bag", metavar="FILE", help="a bag directory written by `decision-nav run`")
    p.add_argument("--png", metavar="DIR", help="render path.png and frames.png into DIR instead of playing")
    p.add_argument("--map", metavar="FILE", help="with --png: the map drawn under the path (default the bundled "
                                                 "map; 'none' for no map)")
    p.add_argument("--speed", type=float_range(0.01, 1000.0), default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--all", action="store_true", help="republish every message, not only camera/odom/fix")
    p.add_argument("--through", action="store_true",
                   help="offline: run the recording through fresh supervisor (and, with --checkpoint, controller) "
                        "cores and compare their outputs with the recorded ones")
    p.add_argument("--checkpoint", metavar="DIR", help="with --through: the controller checkpoint to replay")
    add_config_args(p, "with --through the supervisor, controller and behaviors sections and run.rate_hz, with "
                       "--png the map section and run.map_path (the run's own file replays as it ran)")
    _bus_args(p)
    p.set_defaults(func=_replay)
    bus_cli.register(sub)


def result_args(p: argparse.ArgumentParser, file_name: str | None = None) -> None:
    """A benchmark's `--json` and `--out PATH` (a file, or a directory that gets `file_name`)."""
    where = f"file, or directory: {file_name}" if file_name else "file or directory"
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", metavar="PATH", help=f"also write the JSON result here ({where})")


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    """`decision-nav bench stack`, `decision-nav bench cli` and `decision-nav bench maps`."""
    p = bench_sub.add_parser("stack", help="frame-to-command latency through the bus and the 15 Hz loop")
    result_args(p)
    p.add_argument("--frames", type=positive_int, default=300, help="frames to send (default 300, 20 s at 15 Hz)")
    p.add_argument("--model", default="decision", help="controller model (default decision)")
    p.add_argument("--config", default="default", help="model config (default default)")
    p.set_defaults(func=_bench)
    p = bench_sub.add_parser("cli", help="start-up time of `decision-nav --help` and `places` (fresh processes)",
                             description=__import__("stack.experiments.bench_cli", fromlist=["x"]).__doc__,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=count(1, 10_000), default=5, help="timed runs per command (default 5, after one warm-up)")
    result_args(p, "cli.json")
    p.set_defaults(func=_bench_cli)
    p = bench_sub.add_parser("maps", help="start-up time and peak memory of the simulator, the Spot emulator and "
                                          "`run --robot sim` on every committed real map (fresh processes)",
                             description=__import__("stack.experiments.bench_maps", fromlist=["x"]).__doc__,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", action="append", metavar="FILE",
                   help="a map to measure (repeatable; `bundled` for the bundled campus; default: every committed map "
                        "and a generated 2 km campus)")
    p.add_argument("--parts", default="sim,emulator,run", help="what to start: sim, emulator, run (default all)")
    p.add_argument("--steps", type=count(1, 100_000), default=150,
                   help="control periods driven with a frame each after the start (default 150)")
    result_args(p, "maps.json")
    p.set_defaults(func=_bench_maps)


def _run(args) -> int:
    from stack.runtime.launch import config_from_args, run

    cfg = config_from_args(args)
    console = None
    if cfg.console_port is not None:  # `--console`, or `run.console_port` of --config: served from the launcher
        from stack.apps.console.server import launcher_console as console
    return run(cfg, console)


def _goto(args) -> int:
    from core.errors import UserError
    from stack.runtime.bus import Bus

    if bool(args.place) == bool(args.cancel):
        raise UserError("give a PLACE or --cancel (not both)")
    with Bus.open(_client_bus(args), args.name, "goto") as bus:
        reply = bus.query(bus.keys.goal, {"cancel": True} if args.cancel else {"place": args.place},
                          timeout_s=args.timeout)
    if args.json:
        print(json.dumps(reply, indent=2))
    elif not reply.get("ok"):
        raise UserError(f"goal refused: {reply.get('error')}")
    elif args.cancel:
        print(f"cancelled {reply.get('cancelled')}")
    else:
        route = f", route {reply['length_m']:.0f} m, eta {reply['eta_s']:.0f} s" if reply.get("planned") else ""
        print(f"destination {reply['destination']}{route}")
    return 0 if reply.get("ok") else 2


def _status(args) -> int:
    from stack.runtime.bus import Bus

    with Bus.open(_client_bus(args, "operator"), args.name, "status") as bus:
        reply = bus.query(bus.keys.status, timeout_s=args.timeout)
    if args.json:
        print(json.dumps(reply, indent=2))
        return 0
    from stack.runtime.nodes.planner import format_status

    print(format_status(reply))
    return 0


def _estop(args) -> int:
    from core.errors import UserError
    from stack.runtime.bus import Bus

    action = "release" if args.release else "pause" if args.pause else "resume" if args.resume else "estop"
    with Bus.open(_client_bus(args), args.name, "estop") as bus:
        reply = bus.query(bus.keys.supervisor_control, {"action": action}, timeout_s=args.timeout)
    if args.json:
        print(json.dumps(reply, indent=2))
    elif not reply.get("ok"):
        raise UserError(f"{action} refused: {reply.get('error')}")
    else:
        print(f"supervisor {reply.get('state')}: {reply.get('reason')}")
    return 0 if reply.get("ok") else 2


def _teleop(args) -> int:
    from core.errors import UserError
    from stack.apps.teleop import run_teleop
    from stack.runtime.bus import Bus

    if not sys.stdin.isatty():
        raise UserError("teleop needs an interactive terminal")
    with Bus.open(_client_bus(args), args.name, "teleop") as bus:
        return run_teleop(bus, record_dir=args.record)


def _replay(args) -> int:
    from stack.apps.replay import play, render
    from stack.runtime.bus import Bus
    from stack.runtime.record import check_bag

    check_bag(args.bag)  # before the map, the policy or the bus: "no such bag", not a connection failure
    if args.png or args.through:
        cfg = _replay_config(args)
    if args.png:
        campus_map = None
        if args.map != "none":
            from stack.runtime.compose import load_campus_map

            campus_map = load_campus_map(cfg)
        for path in render(args.bag, args.png, None, campus_map=campus_map):
            print(path)
        return 0
    if args.through:
        from stack.apps.replay import through_nodes

        policy = None
        if args.checkpoint:
            from stack.runtime.compose import load_policy

            policy = load_policy(args.checkpoint)
        print(json.dumps(through_nodes(args.bag, policy, cfg=cfg), indent=2))
        return 0
    with Bus.open(_client_bus(args, "robot"), args.name, "replay") as bus:
        print(f"sent {play(bus, args.bag, args.speed, args.all)} messages")
    return 0


def _replay_config(args):
    """The run `replay --through` / `--png` rebuilds its parts from: `--config` / `--set` (the defaults without
    them), `--map` over the file's `run.map_path`; it opens no launcher's session (no login from the file)."""
    from dataclasses import replace

    from stack.runtime.bus import BusConfig
    from stack.runtime.config import StackConfig

    cfg = StackConfig.from_args(args).run_config(bus=BusConfig())
    return replace(cfg, map_path=args.map) if args.map not in (None, "none") else cfg


def _bench_cli(args) -> int:
    from stack.experiments.bench_cli import format_result, run_bench, write_result

    result = run_bench(repeats=args.repeats)
    if args.out:
        write_result(result, args.out)
    print(json.dumps(result, indent=2) if args.json else format_result(result))
    return 0


def _bench_maps(args) -> int:
    from stack.experiments.bench_maps import format_result, run_bench, write_result

    parts = tuple(p.strip() for p in args.parts.split(",") if p.strip())
    result = run_bench(maps=args.map, parts=parts, steps=args.steps)
    if args.out:
        write_result(result, args.out)
    print(json.dumps(result, indent=2) if args.json else format_result(result))
    return 0


def _bench(args) -> int:
    from stack.experiments.bench import format_result, run_bench, write_result

    result = run_bench(frames=args.frames, model=args.model, config=args.config)
    if args.out:
        write_result(result, args.out)
    print(json.dumps(result, indent=2) if args.json else format_result(result))
    return 0
