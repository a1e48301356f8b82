"""Which baskets the blindspot learners hit: the hit rate by the basket's offset from the centreline.

    python lab/results/blindspot-centre-baskets/hits_by_offset.py results/ladder/blindspot/eval/trials.jsonl \
        lab/results/ladder-blindspot-more-data/blindspot/eval/trials.jsonl \
        lab/results/ladder-blindspot-horizon/blindspot/eval/trials.jsonl

Each trial's baskets are rebuilt from its seed (`sim.make_env("blindspot").reset(seed)`); a pass is
the robot's lateral position where its x is nearest the basket's, a hit a pass closer than 0.58 m
centre to centre (the collision distance). The expert passes a basket on the side away from it, at
0.88 m, clamped 0.81 m from the centreline by the walls, so a basket near the centreline asks for
the widest swerve, and on a side that a basket 1 cm either side of the line decides.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

BINS = ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.31))


def passes(path: str, env) -> list[dict]:
    out = []
    for line in Path(path).read_text().splitlines():
        t = json.loads(line)
        env.reset(seed=int(t["seed"]))
        p = np.array(t["path"])
        for k, b in enumerate(env.task.baskets):
            i = int(np.argmin(np.abs(p[:, 0] - b.x)))
            sep = float(p[i, 1] - b.y)
            out.append({"seed": t["seed"], "basket": k, "lateral_m": round(b.lateral, 3), "sep_m": round(sep, 2),
                        "hit": abs(sep) < 0.58, "expert_side": "left" if b.lateral < 0 else "right",
                        "robot_side": "left" if sep > 0 else "right"})
    return out


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    import sim

    env = sim.make_env("blindspot")
    pooled = []
    for path in sys.argv[1:]:
        rows = passes(path, env)
        pooled += rows
        print(f"{path}: {len(rows)} passes, {sum(r['hit'] for r in rows)} hits")
        for r in rows:
            if r["hit"]:
                print(f"  seed {r['seed']} basket {r['basket']}: offset {r['lateral_m']:+.3f} m, passed at "
                      f"{r['sep_m']:+.2f} m ({r['robot_side']}; the expert: {r['expert_side']})")
    lat = np.array([abs(r["lateral_m"]) for r in pooled])
    hit = np.array([r["hit"] for r in pooled])
    hits = [r for r in pooled if r["hit"]]
    other = sum(r["robot_side"] != r["expert_side"] for r in hits)
    print(f"pooled over {len(sys.argv) - 1} files: {len(pooled)} passes, {len(hits)} hits, "
          f"{other} of them on the side the expert did not take")
    for lo, hi in BINS:
        m = (lat >= lo) & (lat < hi)
        print(f"  |offset| {lo:.2f}-{hi:.2f} m: {int(m.sum())} passes, {int(hit[m].sum())} hits "
              f"({100 * hit[m].mean():.0f} %)")


if __name__ == "__main__":
    main()
