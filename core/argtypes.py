"""Argparse types for numbers at the CLI boundary, shared by every layer's CLI (stdlib only), and
`NavArgumentParser`, the parser of `decision-nav` (and of a split stack's node groups) that reads a
list of numbers such as `-34.60,-58.38` as a value, never as an option.

Each is a callable for `add_argument(type=...)` that rejects NaN, infinities and values outside
its range with an `argparse.ArgumentTypeError`, so argparse prints one usage line and exits 2
before any work starts (a NaN duration or length otherwise never ends a loop, a zero count
divides by zero, a huge count runs for days).
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable

MAX_COUNT = 1_000_000
"""The default largest count an option accepts (trials, episodes, frames, routes, ...)."""

MAX_TRIALS = 10_000
"""The largest number of closed-loop trials per cell (`eval --trials`, `sim expert --trials`): about
a day of simulation at 10 s a trial; give several seeds' runs for more."""

MAX_WORKERS = 256
"""The largest number of worker processes or threads an option accepts."""


def _number(text: str, kind: type) -> float | int:
    try:
        if kind is int:
            value = float(text)  # accepts 1e3; rejects 1.5 below
            if not math.isfinite(value) or value != int(value):
                raise ValueError
            return int(value)
        value = float(text)
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(f"{text!r}: expected {'an integer' if kind is int else 'a number'}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a finite number")
    return value


def finite_float(text: str) -> float:
    """Any finite float (no NaN, no inf)."""
    return float(_number(text, float))


def _bounded(kind: type, lo: float | None, hi: float | None, lo_open: bool, name: str) -> Callable[[str], float | int]:
    def parse(text: str):
        value = _number(text, kind)
        if lo is not None and (value <= lo if lo_open else value < lo):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {'>' if lo_open else '>='} {lo:g}")
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"{text!r}: expected <= {hi:g}")
        return value

    parse.__name__ = name  # argparse names the type in its messages
    return parse


def positive_float(text: str) -> float:
    """A finite float > 0 (durations, rates, lengths)."""
    return float(_bounded(float, 0, None, True, "positive_float")(text))


def non_negative_float(text: str) -> float:
    """A finite float >= 0 (noise rates, delays; 0 = off)."""
    return float(_bounded(float, 0, None, False, "non_negative_float")(text))


def float_range(lo: float, hi: float) -> Callable[[str], float]:
    """A finite float in [lo, hi]."""
    return _bounded(float, lo, hi, False, "float_range")


def positive_int(text: str) -> int:
    """An integer 1..MAX_COUNT."""
    return int(_bounded(int, 1, MAX_COUNT, False, "positive_int")(text))


def non_negative_int(text: str) -> int:
    """An integer 0..MAX_COUNT (0 = off)."""
    return int(_bounded(int, 0, MAX_COUNT, False, "non_negative_int")(text))


def count(lo: int = 1, hi: int = MAX_COUNT) -> Callable[[str], int]:
    """An integer in [lo, hi] (e.g. `count(1, MAX_TRIALS)` for trials)."""
    return _bounded(int, lo, hi, False, "count")


def seed(text: str) -> int:
    """A seed: an integer 0..2**32 - 1 (numpy's range)."""
    return int(_bounded(int, 0, 2**32 - 1, False, "seed")(text))


def port(text: str) -> int:
    """A TCP port 0..65535 (0: a free one)."""
    return int(_bounded(int, 0, 65535, False, "port")(text))


_NUM = re.compile(r"\s*[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?\s*")


def is_number_list(word: str) -> bool:
    """True for `-34.60,-58.38`, `-63.48,2.1,0.5,1`, `-3,4@2`: two or more numbers split by `,` or `@`."""
    parts = re.split(r"[,@]", word)
    return len(parts) >= 2 and all(_NUM.fullmatch(part) for part in parts)


class NavArgumentParser(argparse.ArgumentParser):
    """An ArgumentParser that reads `-34.60,-58.38` after an option (or as a positional) as a value.

    Plain argparse takes any word starting with `-` that is not a single negative number for an
    option, so `--from -34.60,-58.38` failed with `expected one argument`. Here a word that is a list
    of numbers (`is_number_list`) is always a value; `--from=-34.60,-58.38` works as before.
    Subparsers made by `add_subparsers` are of this class too.
    """

    def _parse_optional(self, arg_string):  # the argparse hook that tells options from values
        if arg_string.startswith("-") and is_number_list(arg_string):
            return None
        return super()._parse_optional(arg_string)

    def error(self, message: str):
        """Errors are one line (what was wrong, where to look), exit code 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
