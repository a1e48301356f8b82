"""`decision-nav console`: the operator console of a running stack, in the browser."""

from __future__ import annotations

import argparse
import os

from core.argtypes import float_range, port

DESCRIPTION = """\
Serve the operator console of a running stack (`decision-nav run`) as a web page, fed live from its
zenoh bus: the map and its levels, places, the planned route and its maneuvers; the robot's pose
estimate with its uncertainty (and the true pose in simulation), the intention, the next maneuver,
the distance and time left; the camera frame the controller sees, its command, the supervisor's
state and reasons, the recoveries. Click a place (or search for it) to send the robot there; STOP is
the supervisor's e-stop (a plain form: it works without the page's JavaScript); pause, resume and
releasing the e-stop need the operator's login, which the console uses by default.

The page is served to this machine only (127.0.0.1) unless --remote is given; a remote console
needs a token (${env}, or a random one printed in its URL). Open the printed URL; Ctrl-C stops it.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav console`."""
    from stack.apps.commands import _bus_args
    from stack.apps.console.config import DEFAULT_PORT, TOKEN_ENV

    p = sub.add_parser("console", help="the operator console in the browser: map, route, robot, camera, goto, STOP",
                       description=DESCRIPTION.replace("${env}", f"${TOKEN_ENV}"),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--port", type=port, default=DEFAULT_PORT, help=f"HTTP port of the page (default {DEFAULT_PORT}; "
                                                                    "0: any free port)")
    p.add_argument("--host", default=None, help="address to serve on (default 127.0.0.1; with --remote 0.0.0.0)")
    p.add_argument("--remote", action="store_true",
                   help=f"serve beyond this machine (needs a token: ${TOKEN_ENV}, else a random one in the URL)")
    p.add_argument("--map", metavar="FILE", help="the map the stack runs on (default the bundled map)")
    p.add_argument("--frame-hz", type=float_range(0.0, 30.0), default=5.0,
                   help="most camera frames a second sent to a page (default 5; 0: none)")
    _bus_args(p)
    p.add_argument("--timeout", type=float_range(0.1, 60.0), default=2.0, metavar="SECONDS",
                   help="how long a goal or stop request waits for the stack's answer (default 2)")
    p.set_defaults(func=_console)


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    """`decision-nav bench console`."""
    from core.argtypes import count
    from stack.apps.commands import result_args

    p = bench_sub.add_parser("console", help="STOP latency of the console in headless Chromium on a simulated stack",
                             description=__import__("stack.apps.console.bench", fromlist=["x"]).__doc__,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stops", type=count(1, 1000), default=5, help="STOP clicks to time (default 5)")
    p.add_argument("--goal", default="Vision Lab", help="the place clicked first (default Vision Lab)")
    p.add_argument("--screenshot", metavar="PNG", help="also write a screenshot of the console, driving, here")
    result_args(p, "console.json")
    p.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    import json

    from core.outputs import write_json
    from stack.apps.console.bench import format_result, run_bench

    result = run_bench(stops=args.stops, goal=args.goal, screenshot=args.screenshot)
    if args.out:
        write_json(result, args.out, "console.json")
    print(json.dumps(result, indent=2) if args.json else format_result(result))
    return 0


def config_from_args(args: argparse.Namespace):
    """The `ConsoleConfig` of `decision-nav console` arguments (the bus: an operator's login by default)."""
    from stack.apps.commands import _client_bus
    from stack.apps.console.config import TOKEN_ENV, ConsoleConfig, new_token

    host = args.host or ("0.0.0.0" if args.remote else "127.0.0.1")
    token = os.environ.get(TOKEN_ENV) or None
    if args.remote and token is None:
        token = new_token()
    return ConsoleConfig(host=host, port=args.port, remote=args.remote, token=token, robot=args.name,
                         map_path=args.map, bus=_client_bus(args, "operator"), frame_hz=args.frame_hz,
                         request_timeout_s=args.timeout)


def _console(args: argparse.Namespace) -> int:
    import logging

    from stack.apps.console.server import serve

    logging.getLogger("stack.apps.console").setLevel(logging.INFO)
    return serve(config_from_args(args))
