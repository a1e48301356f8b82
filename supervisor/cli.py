"""CLI of the supervisor layer: `decision-nav sim spot-emulator` and `decision-nav supervisor spot-check`."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys

from core.argtypes import non_negative_float, port
from supervisor.config import SupervisorConfigError
from supervisor.errors import SupervisorError

USER_ERRORS = (SupervisorError, SupervisorConfigError)

DEFAULT_PASSWORD = "password"
"""The emulator's default password (printed in its `connect:` line; a chosen one is not)."""
FAULT_HELP = "lease_revoked, estop_tripped, clock_skew[=SECONDS], dropped_link"


def register(sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav supervisor ...`."""
    p = sub.add_parser(
        "supervisor",
        help="robot connection checks (Spot through the SDK, or the emulator)",
        description="Tools of the supervisor layer. The supervisor itself runs inside `decision-nav run`.",
    )
    s = p.add_subparsers(dest="supervisor_command", metavar="CMD")
    s.required = True
    c = s.add_parser(
        "spot-check",
        help="connect to a Spot, stand, report state, sit and power off",
        description="Runs the spot backend's full connect sequence (auth from BOSDYN_CLIENT_USERNAME / "
        "BOSDYN_CLIENT_PASSWORD, time sync, E-Stop endpoint, lease, power on, stand), prints the "
        "backend status, odometry and camera frame size, then sits and powers off. No motion is commanded.",
    )
    c.add_argument("--hostname", required=True, help="robot address (the emulator: 127.0.0.1)")
    c.add_argument("--port", type=port, help="secure-channel port (default 443; the emulator prints its port)")
    c.add_argument("--ca-cert", help="robot CA certificate (default: the SDK's Boston Dynamics CA)")
    c.add_argument("--camera", default="spot", choices=("spot", "realsense", "none"), help="camera source")
    c.add_argument("--camera-source", default="frontleft_fisheye_image", help="Spot image source name")
    c.add_argument("--take-lease", action="store_true",
                   help="take the body lease even if another client holds it (else a held lease is an error)")
    c.add_argument("--json", action="store_true", help="print the result as JSON")
    c.set_defaults(func=_spot_check)
    a = s.add_parser(
        "acl",
        help="print a zenoh access-control block that restricts who may publish commands",
        description='Prints {"access_control": ...} for a zenoh 1.x router (or the robot computer\'s peer) '
        "config: only the controller identities may put cmd/controller (and cmd/safe), only the teleop "
        "identities cmd/teleop and the operator queries (supervisor/control, goal); nobody else. "
        "Identify machines by TLS certificate common names (with mTLS) or by zenoh ids. See docs/supervisor.md.",
    )
    a.add_argument("--robot", default="spot", help="robot namespace (default spot)")
    a.add_argument("--controller-cn", action="append", default=[], help="certificate CN of the robot computer")
    a.add_argument("--teleop-cn", action="append", default=[], help="certificate CN of an operator station")
    a.add_argument("--controller-zid", action="append", default=[], help="zenoh id of the robot computer")
    a.add_argument("--teleop-zid", action="append", default=[], help="zenoh id of an operator station")
    a.set_defaults(func=_acl)


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav bench supervisor`."""
    b = bench_sub.add_parser(
        "supervisor",
        help="gate cost per control cycle; Spot SDK command latency through the emulator",
        description="Times the supervisor gate (on_frame + on_pose + on_command + tick) and "
        "SpotBackend.send_velocity (one RobotCommand RPC over gRPC + TLS) against the Spot emulator "
        "backed by the simulator, plus how long the emulated robot takes to stop after the last "
        "command's end time. Writes results/bench/supervisor.json with --out.",
    )
    b.add_argument("--json", action="store_true", help="print the result as JSON")
    b.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    b.add_argument("--out", help="also write the JSON result to this file")
    b.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    from supervisor.bench import run

    result = run(quick=args.quick)
    text = json.dumps(result, indent=2)
    if args.out:
        import pathlib

        pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(args.out).write_text(text + "\n")
    if args.json:
        print(text)
    else:
        g, s = result["gate"]["cycle"], result["spot_emulator"]
        print(f"gate cycle: p50 {g['p50_ms'] * 1e3:.1f} us, p99 {g['p99_ms'] * 1e3:.1f} us")
        sv = s["send_velocity"]
        print(
            f"spot send_velocity via emulator: p50 {sv['p50_ms']:.2f} ms, p99 {sv['p99_ms']:.2f} ms; "
            f"connect {s['connect_s']:.2f} s; robot stopped {s['stop_after_end_time_s']:.3f} s after the "
            f"last command (end time {s['end_time_s']} s)"
        )
    return 0


def register_sim(sim_sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav sim spot-emulator` to the `sim` subcommand's subparsers."""
    e = sim_sub.add_parser(
        "spot-emulator",
        help="serve a simulated Spot over the real Spot API (gRPC + TLS on loopback)",
        description="A Spot emulator the official bosdyn-client talks to: directory, auth, robot-id, "
        "time-sync, E-Stop, lease, power, robot-state, robot-command and image services, backed by "
        "the simulator (velocity commands move the simulated Spot and honour their end times; the "
        "image service returns its camera). Faults can be scheduled with --fault or typed on stdin "
        f"({FAULT_HELP}; `clear NAME`; `status`; `quit`).",
    )
    e.add_argument("--task", default="corridor", help="simulator task whose world is served (default corridor)")
    e.add_argument(
        "--map",
        nargs="?",
        const="bundled",
        help="serve the campus map's world instead of a task's (FILE, or no value for the bundled map): "
        "the world `decision-nav run --robot spot` plans on",
    )
    e.add_argument("--start", help="with --map: where the robot starts, as `run --start` reads it: a place's name "
                   "or ref (partial names too), node:ID, lat,lon or xy:X,Y[,level] (default: the map's first place)")
    e.add_argument("--scenario", help="scenario name or YAML path (default: the task's)")
    e.add_argument("--seed", type=int, default=0, help="world seed (default 0)")
    e.add_argument("--host", default="127.0.0.1", help="listen address (default 127.0.0.1, loopback only)")
    e.add_argument("--port", type=port, default=0, help="TCP port (default 0: a free port, printed)")
    e.add_argument("--cert-dir", help="write ca.pem / server.pem / server.key here (default: a temp dir)")
    e.add_argument("--username", default="user", help="accepted username (default user)")
    e.add_argument("--password", default=DEFAULT_PASSWORD, help=f"accepted password (default {DEFAULT_PASSWORD})")
    e.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="NAME@SECONDS",
        help=f"inject a fault after SECONDS (repeatable): {FAULT_HELP}, e.g. clock_skew=5@20",
    )
    e.add_argument("--duration", type=non_negative_float, help="exit after this many seconds (default: until Ctrl-C; 0: at once)")
    e.add_argument("--info", help="write {host, port, ca_cert, username} as JSON to this file")
    e.set_defaults(func=_spot_emulator)


def connect_command(args: argparse.Namespace, port: int, ca_path) -> str:
    """The shell command that starts the stack on this emulator: `decision-nav run --robot spot` with its
    address, port, CA certificate and, with `--map`, the same map and start place (shell-quoted)."""
    password = args.password if args.password == DEFAULT_PASSWORD else "..."  # a chosen password stays hidden
    words = ["decision-nav", "run", "--robot", "spot", "--hostname", args.host, "--port", str(port),
             "--ca-cert", str(ca_path)]
    if args.map and args.map != "bundled":
        words += ["--map", os.path.abspath(args.map)]
    if args.map and args.start:
        words.append(f"--start={args.start}")  # one word: a start `x,y` west of the origin begins with '-'
    env = f"BOSDYN_CLIENT_USERNAME={shlex.quote(args.username)} BOSDYN_CLIENT_PASSWORD={shlex.quote(password)}"
    return f"{env} {shlex.join(words)}"


def _parse_fault(text: str) -> tuple[str, float, float]:
    """ "name[=value]@seconds" -> (name, value, at)."""
    from supervisor.emulator import FAULTS

    spec, sep, at = text.partition("@")
    name, _, value = spec.partition("=")
    try:
        t = float(at) if sep else 0.0
        v = float(value) if value else 5.0
    except ValueError:
        raise SupervisorError(f"--fault {text!r}: expected NAME[=VALUE]@SECONDS") from None
    if name not in FAULTS:
        raise SupervisorError(f"--fault {text!r}: unknown fault {name!r}; valid faults: {', '.join(FAULTS)}")
    return name, v, t


def _spot_emulator(args: argparse.Namespace) -> int:
    import threading
    import time

    from supervisor.emulator import EmulatorConfig, SpotEmulator

    faults = sorted((_parse_fault(f) for f in args.fault), key=lambda f: f[2])
    config = EmulatorConfig(username=args.username, password=args.password, host=args.host, port=args.port)

    def make_world():
        if args.map:
            return campus_session(None if args.map == "bundled" else args.map, args.start, args.seed)
        from sim.env import make_env

        env = make_env(args.task, scenario=args.scenario, seed=args.seed)
        env.reset(seed=args.seed)
        return env.session

    with SpotEmulator(make_world, config, cert_dir=args.cert_dir) as emu:
        info = {"host": args.host, "port": emu.port, "ca_cert": str(emu.ca_path), "username": args.username}
        if args.info:
            with open(args.info, "w") as f:
                json.dump(info, f)
        what = f"map {args.map}" if args.map else args.task
        print(f"Spot emulator ({what}) on {args.host}:{emu.port}; CA certificate {emu.ca_path}")
        print(f"  connect: {connect_command(args, emu.port, emu.ca_path)}", flush=True)
        if not args.map:
            print(f"  note: this is the {args.task} task's world; `decision-nav run` plans on a campus map, "
                  "which the emulator serves with --map", flush=True)
        stop = threading.Event()
        if sys.stdin is not None and sys.stdin.isatty():
            threading.Thread(target=_console, args=(emu, stop), daemon=True).start()
        t0 = time.monotonic()
        try:
            while not stop.is_set():
                elapsed = time.monotonic() - t0
                while faults and faults[0][2] <= elapsed:
                    name, value, _ = faults.pop(0)
                    emu.inject(name, value)
                    print(f"[{elapsed:6.1f} s] injected {name}", flush=True)
                if args.duration is not None and elapsed >= args.duration:
                    break
                stop.wait(0.05)
        except KeyboardInterrupt:
            pass
    return 0


def campus_session(map_path: str | None, start: str | None, seed: int):
    """A simulator session in the map's world (`sim.mapworld.map_session`: the whole map, or on a large
    map a window that follows the robot) at `start` (None: the map's first place), read as `run --start`
    reads it (`planner.PlaceResolver.start_node`: a place's name or ref, also partial and without
    accents, a node id, `lat,lon[,level]`, `xy:X,Y[,level]`), heading along its first edge."""
    from maps import load_map
    from planner import PlaceError, PlaceResolver
    from sim.mapworld import map_session

    campus = load_map(map_path)
    try:
        node = PlaceResolver(campus).start_node(start)
    except PlaceError as err:
        raise SupervisorError(str(err)) from None
    return map_session(campus, node, seed=seed)


def _console(emu, stop) -> None:
    """Read fault commands from the terminal."""
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        try:
            if words[0] in ("quit", "exit"):
                stop.set()
                return
            if words[0] == "status":
                r = emu.robot
                print(
                    f"motors {'on' if r.motors_on else 'off'}, e-stop: {r.estopped or 'released'}, "
                    f"pose {r.pose}, applied {r.applied}; last events: {r.events[-3:]}",
                    flush=True,
                )
            elif words[0] == "clear" and len(words) > 1:
                emu.clear(words[1])
            else:
                name, value, _ = _parse_fault(words[0] + (f"={words[1]}" if len(words) > 1 else ""))
                emu.inject(name, value)
                print(f"injected {name}", flush=True)
        except SupervisorError as err:
            print(err, flush=True)


def _acl(args: argparse.Namespace) -> int:
    from supervisor.acl import command_acl

    try:
        block = command_acl(args.robot, args.controller_cn, args.teleop_cn, args.controller_zid, args.teleop_zid)
    except ValueError as err:
        raise SupervisorError(str(err)) from err
    print(json.dumps({"access_control": block}, indent=2))
    return 0


SPOT_CHECK_WAIT_S = 10.0
"""How much longer than its first second `spot-check` waits for the first odometry and camera frame."""


def _spot_check(args: argparse.Namespace) -> int:
    import time

    from supervisor.backends import create_backend
    from supervisor.backends.spot import SpotConfig

    cfg = SpotConfig(
        hostname=args.hostname,
        port=args.port,
        ca_cert=args.ca_cert,
        camera=args.camera,
        camera_source=args.camera_source,
        take_lease=getattr(args, "take_lease", False),
    )
    backend = create_backend("spot", config=cfg)
    with backend:
        time.sleep(1.0)  # let the state and camera threads report (several of their periods)
        t_end = time.monotonic() + SPOT_CHECK_WAIT_S  # a busy computer: wait longer for their first readouts
        while (backend.odometry() is None or (cfg.camera != "none" and backend.latest_frame() is None)) and (
                time.monotonic() < t_end):
            time.sleep(0.05)
        frame, odom, status = backend.latest_frame(), backend.odometry(), backend.status()
        result = {
            "status": status.to_dict(),
            "odometry": None if odom is None else {"x": odom.x, "y": odom.y, "yaw": odom.yaw},
            "frame_shape": None if frame is None else list(frame.shape),
        }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"Spot {args.hostname}: {status.reason}; odometry {result['odometry']}; frame {result['frame_shape']}")
    return 0 if status.ok else 1
