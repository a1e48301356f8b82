"""`decision-nav`: the one console script. Subcommands are registered explicitly.

Each layer owns the parsers of its own subcommands in its `cli` module
(`register(subparsers)`), of its benchmark (`register_bench(subparsers)`,
optional) and the exception types a user can fix (`USER_ERRORS`, optional);
this module only collects them, so lower layers never import this one. Heavy imports (torch, MuJoCo)
happen inside the handlers that need them, so that `--help`, `places`, `route`, `goto` and `status`
start fast (tests/stack/apps/test_stack_cli.py checks it; `decision-nav bench cli` times it).
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from core.argtypes import NavArgumentParser
from core.errors import UserError

log = logging.getLogger("decision-nav")


def _layers():
    """The layer CLI modules, in the order their subcommands are listed."""
    import controller.cli
    import localization.cli
    import planner.cli
    import sim.cli
    import stack.apps.commands
    import stack.apps.console.cli
    import stack.apps.demo_cli
    import stack.experiments.cli
    import supervisor.cli

    return (planner.cli, sim.cli, controller.cli, localization.cli, supervisor.cli, stack.apps.commands,
            stack.apps.console.cli, stack.apps.demo_cli, stack.experiments.cli)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser of `decision-nav`."""
    parser = NavArgumentParser(
        prog="decision-nav",
        description=(
            "DECISION visual navigation stack for Boston Dynamics Spot: plan a route on a campus map, "
            "drive it with the DECISION controller, in simulation or on a real robot."
        ),
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench = sub.add_parser("bench", help="speed benchmarks of each layer (see README, section Speed)")
    bench_sub = bench.add_subparsers(dest="bench", metavar="LAYER")
    bench_sub.required = True
    for layer in _layers():
        layer_sub = layer.register(sub)
        if layer.__name__ == "sim.cli" and layer_sub is not None:
            # `decision-nav sim spot-emulator` belongs to the supervisor layer (which may import sim,
            # not the reverse), so it is added to the sim subcommand from here.
            import supervisor.cli

            supervisor.cli.register_sim(layer_sub)
        if layer.__name__ == "controller.cli":
            # `decision-nav train --eval-every` drives closed-loop trials in the simulator, which the
            # controller layer may not import: the evaluator is wired in from here.
            from stack.experiments.train_eval import make_evaluator

            sub.choices["train"].set_defaults(evaluator_factory=make_evaluator)
        register_bench = getattr(layer, "register_bench", None)
        if register_bench is not None:
            register_bench(bench_sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, dispatch, and turn user errors into one clear line (exit code 2)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 1
    user_errors = (UserError, *(e for layer in _layers() for e in getattr(layer, "USER_ERRORS", ())))
    try:
        return int(args.func(args) or 0)
    except user_errors as err:
        message = " ".join(line.strip() for line in str(err).splitlines() if line.strip())  # one line
        print(f"decision-nav: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("decision-nav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
