"""The failure columns of the elevator DAgger READMEs' tables, from a rung's trials.

    python lab/results/ladder-elevator-dagger/failures.py lab/results/ladder-elevator-turn-left/eval/trials.jsonl \
        lab/results/ladder-elevator-dagger/elevator/eval/trials.jsonl \
        lab/results/ladder-elevator-dagger-doorway/elevator/eval/trials.jsonl

Per file: trials that entered the cabin (a step done), that turned more than 30 degrees off the
door's heading 1.6-2.9 m before the cabin (x), the count of every (failed step, reason), and the
failed trials' seeds.
"""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from pathlib import Path


def summary(path: str) -> dict:
    trials = [json.loads(line) for line in Path(path).read_text().splitlines()]
    reasons, away, seeds = Counter(), 0, []
    for t in trials:
        hall = [p for p in t["path"] if 1.6 < p[0] < 2.9 and p[3] == 1.0]
        dev = max((abs(math.remainder(p[2] - math.pi, 2 * math.pi)) for p in hall), default=0.0)
        away += math.degrees(dev) > 30
        if t["steps_done"] < t["n_steps"]:
            step = t["events"][-1].rsplit(":", 1)[-1]
            reason = next(e.split(":", 2)[2] for e in reversed(t["events"]) if ":fail_reason:" in e)
            reasons[f"{step}: {reason}"] += 1
            seeds.append(t["seed"])
    return {"trials": len(trials), "entered": sum(t["steps_done"] >= 1 for t in trials),
            "turned_away_before_the_door": away, "failures": dict(sorted(reasons.items())), "failed_seeds": seeds}


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for p in sys.argv[1:]:
        print(p, json.dumps(summary(p), indent=2))
