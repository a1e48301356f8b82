"""How the elevator learners line up with the door: offset and heading on the way in, per trial.

    python lab/results/ladder-elevator-deep-turn-noflip/approach.py <trials.jsonl> [<trials.jsonl> ...]

The cabin's doorway is at x = 1.15 m, 1.1 m wide, on the axis y = 0; the wait line at x = 2.5 m.
For every trial: the lateral offset y and the heading off the door's (degrees; + turns toward -y)
where the robot first crosses x = 2.6, 2.0 and 1.75 m, and whether it ended in a collision at the
entrance. Per file: the 95th percentile of |y| and |heading| at x = 2.0 m, split by outcome.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

CROSSINGS = (2.6, 2.0, 1.75)


def crossing(path: list, x: float) -> list | None:
    """The first pose of the path at or past x (toward the cabin) on the start floor, or None."""
    return next((p for p in path if p[0] <= x and p[3] == 1.0), None)


def heading_off(p: list) -> float:
    """Degrees between the robot's heading and the door's (facing -x)."""
    return math.degrees(math.remainder(p[2] - math.pi, 2 * math.pi))


def entrance_collision(t: dict) -> bool:
    return t["steps_done"] == 0 and any(e.endswith("fail_reason:collision") for e in t["events"])


def report(path: str) -> None:
    trials = [json.loads(line) for line in Path(path).read_text().splitlines()]
    print(path)
    at2 = {True: [], False: []}
    for t in trials:
        cells = []
        for x in CROSSINGS:
            p = crossing(t["path"], x)
            cells.append(f"@{x:.2f} " + ("-" if p is None else f"y {p[1]:+.2f} hdg {heading_off(p):+4.0f}"))
        hit = entrance_collision(t)
        p = crossing(t["path"], 2.0)
        if p is not None:
            at2[hit].append((abs(p[1]), abs(heading_off(p))))
        print(f"  {t['seed']} {'HIT ' if hit else 'ok  '}" + " | ".join(cells))
    for hit, rows in at2.items():
        if rows:
            a = np.array(rows)
            print(f"  {'entrance collisions' if hit else 'the others'} ({len(rows)}): at x = 2.0 m, 95th percentile "
                  f"|y| {np.percentile(a[:, 0], 95):.2f} m, |heading| {np.percentile(a[:, 1], 95):.0f} deg")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for f in sys.argv[1:]:
        report(f)
