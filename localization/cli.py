"""CLI subcommands of the localization layer (registered by stack.cli)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from core.argtypes import float_range, non_negative_int, positive_int, seed
from localization.config import LocalizationError, LocalizerConfig

USER_ERRORS = (LocalizationError,)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this layer's subcommands to `decision-nav` (none besides its benchmark)."""


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav bench localization`."""
    p = bench_sub.add_parser(
        "localization",
        help="localizer update time and accuracy on synthetic campus traces",
        description=(
            "Drive synthetic >= 300 m tours of the bundled campus map (odometry drift of a few percent, "
            "fixes every 10 s with 3 m noise and 10 % outliers) through the particle filter and report "
            "the update time, p95 error, map-matched edge accuracy, level after elevator rides, kidnap "
            "recovery and the error growth with odometry only."
        ),
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--routes", type=positive_int, default=8, help="number of tours (default 8)")
    p.add_argument(
        "--kidnaps",
        type=non_negative_int,
        default=40,
        help="number of kidnap attempts (default 40; those without a node 30 m away are skipped)",
    )
    p.add_argument("--length", type=float_range(1.0, 100_000.0), default=300.0, help="minimum tour length in metres (default 300)")
    p.add_argument("--particles", type=positive_int, default=None, help="particle count (default: LocalizerConfig)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="a LocalizerConfig field for this run, e.g. --set surprise_weight=0.03 (repeatable; "
        "docs/localization.md lists the fields)",
    )
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    p.set_defaults(func=_bench)


def config_with(overrides: list[str]) -> LocalizerConfig:
    """LocalizerConfig() with `FIELD=VALUE` overrides (numbers), validated by the dataclass."""
    fields = {f.name: f for f in dataclasses.fields(LocalizerConfig)}
    changes = {}
    for item in overrides:
        name, sep, value = item.partition("=")
        if not sep or name not in fields:
            raise LocalizationError(
                f"--set {item!r}: expected FIELD=VALUE with FIELD one of {', '.join(sorted(fields))}"
            )
        kind = type(fields[name].default)  # every field is an int or a float
        try:
            changes[name] = kind(value)
        except ValueError:
            raise LocalizationError(f"--set {item!r}: {value!r} is not a valid {kind.__name__}") from None
    return LocalizerConfig(**changes)


def _bench(args: argparse.Namespace) -> int:
    from localization.bench import render, run_bench

    if args.routes < 1 or args.kidnaps < 0 or args.length <= 0:
        raise LocalizationError("--routes must be >= 1, --kidnaps >= 0 and --length > 0")
    config = config_with(args.overrides)
    result = run_bench(routes=args.routes, kidnaps=args.kidnaps, length_m=args.length, particles=args.particles,
                       seed=args.seed, progress=not args.json, config=config)  # fmt: skip
    if args.overrides:
        result["overrides"] = dict(o.split("=", 1) for o in args.overrides)
    text = json.dumps(result, indent=2)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    print(text if args.json else render(result))
    return 0
