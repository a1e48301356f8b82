"""Parsing of OSM `level` tag values (`1`, `-1`, `0.5`, `0,5`, `1;2`, `0-2`, `-1--3`) and `repeat_on`."""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Mapping

log = logging.getLogger(__name__)

_RANGE = re.compile(r"^\s*(-?\d+(?:\.\d+)?)\s*-\s*(-?\d+(?:\.\d+)?)\s*$")
_DECIMAL_COMMA = re.compile(r"^\s*-?\d+,\d+\s*$")


def parse_levels(value: object) -> tuple[float, ...]:
    """The sorted distinct levels named by an OSM `level` value; () when absent or unreadable.

    Accepts single values (`1`, `-2`, `0.5`, German `0,5`), lists (`1;2`, `-2;-1;0`) and
    ranges (`0-2` -> 0, 1, 2; `-1-3` -> -1 ... 3; `-1--3` -> -3, -2, -1; `0.5-2` -> 0.5, 1, 2), mixed
    (`0-1;3`). Unreadable parts are skipped with a debug log; a range over 50 levels is dropped.
    """
    if value is None:
        return ()
    text = str(value).strip()
    if not text:
        return ()
    if _DECIMAL_COMMA.match(text):
        text = text.replace(",", ".")
    out: set[float] = set()
    for part in re.split(r"[;]", text):
        part = part.strip()
        if not part:
            continue
        try:
            level = float(part)
        except ValueError:
            match = _RANGE.match(part)
            if match is None:
                log.debug("unreadable level value %r", value)
                continue
            lo, hi = sorted((float(match.group(1)), float(match.group(2))))
            if hi - lo > 50:
                log.debug("implausible level range %r", value)
                continue
            out.update(float(v) for v in range(math.ceil(lo), math.floor(hi) + 1))
            out.update((lo, hi))
            continue
        if math.isfinite(level):
            out.add(level)
    return tuple(sorted(out))


def feature_levels(tags: Mapping[str, str]) -> tuple[float, ...]:
    """Every level a feature is on: its `level` value and its `repeat_on` value, sorted, distinct.

    `level=0-3` (a range: 0, 1, 2, 3) is one feature spanning those levels (an elevator shaft, a
    staircase); `repeat_on=1;2` repeats a feature mapped once on other levels. () when neither is readable.
    """
    return tuple(sorted(set(parse_levels(tags.get("level"))) | set(parse_levels(tags.get("repeat_on")))))


def format_level(level: float) -> str:
    """A level for people: `1`, `-2`, `0.5`."""
    return str(int(level)) if float(level).is_integer() else f"{level:g}"
