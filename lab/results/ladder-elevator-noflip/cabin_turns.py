"""How the learners of elevator rungs turn round in the cabin, from a rung's trials.

    python lab/results/ladder-elevator-noflip/cabin_turns.py lab/results/ladder-elevator-turn-left/eval/trials.jsonl \
        lab/results/ladder-elevator-noflip/elevator/eval/trials.jsonl [--out PNG]

Per trial that reached the cabin (centre closer than 0.6 m to the cabin's centre, x < 0.6): the
direction of the turn round (the sign of the heading change over the 4 s after that point, left
+, beyond 0.5 rad; for a trial that ended inside the 4 s, beyond 10 degrees), how far it turned
in those seconds (a trial that does not turn stays near 0), the stopping depth
(x where the robot's speed first falls below 0.05 m/s), and the outcome. The elevator expert
always turns left (sim.expert.ExpertConfig.turn_round_left_rad). With --out, a picture of the
heading change against time for every trial of every file, one panel per file.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path


def turns(path: str) -> list[dict]:
    out = []
    for t in (json.loads(line) for line in Path(path).read_text().splitlines()):
        p = t["path"]
        dt = t["time_s"] / max(1, len(p) - 1)
        i0 = next((i for i, q in enumerate(p) if q[0] < 0.6), None)
        if i0 is None:
            continue
        n = min(len(p) - 1, i0 + round(4.0 / dt))
        heading = [0.0]
        for a, b in zip(p[i0:n], p[i0 + 1 : n + 1]):
            heading.append(heading[-1] + math.remainder(b[2] - a[2], 2 * math.pi))
        stop = next((p[i][0] for i in range(i0 + 1, n + 1)
                     if math.hypot(p[i][0] - p[i - 1][0], p[i][1] - p[i - 1][1]) / dt < 0.05), None)
        total = heading[-1]
        window = (n - i0) * dt
        # a trial that ended inside the 4 s (a failure) is judged by the sign of what it turned, from 10 degrees
        least = 0.5 if window > 3.9 else math.radians(10)
        out.append({
            "seed": t["seed"], "turn": "left" if total > least else "right" if total < -least else "none",
            "turned_deg_in_4s": round(math.degrees(total)), "stop_x_m": None if stop is None else round(stop, 2),
            "window_s": round(window, 2),
            "outcome": "success" if t["steps_done"] == t["n_steps"] else t["events"][-1].split(":", 1)[1],
            "heading": [round(h, 3) for h in heading], "dt": dt,
        })
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trials", nargs="+", help="eval/trials.jsonl files of elevator rungs")
    ap.add_argument("--out", help="write the heading-change picture here (PNG)")
    a = ap.parse_args()
    rows = {f: turns(f) for f in a.trials}
    pooled = {"left": 0, "right": 0, "none": 0}
    for f, rs in rows.items():
        count = {k: sum(r["turn"] == k for r in rs) for k in ("left", "right", "none")}
        print(f"{f}: {len(rs)} reached the cabin; turned {count}")
        for k in count:
            pooled[k] += count[k]
        for r in rs:
            print(f"  seed {r['seed']}: {r['turn']:5s} {r['turned_deg_in_4s']:5d} deg in {r['window_s']} s, "
                  f"stopped at x = {r['stop_x_m']}, {r['outcome']}")
    if len(rows) > 1:
        print(f"all {len(rows)} files: {sum(pooled.values())} reached the cabin; turned {pooled}")
    if a.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        cols = min(3, len(rows))
        nrows = -(-len(rows) // cols)
        fig, axes = plt.subplots(nrows, cols, figsize=(4.6 * cols, 3.3 * nrows), sharey=True, squeeze=False)
        for ax in axes.flat[len(rows):]:
            ax.set_visible(False)
        for ax, (f, rs) in zip(axes.flat, rows.items()):
            for r in rs:
                ts = [k * r["dt"] for k in range(len(r["heading"]))]
                ok = r["outcome"] == "success"
                ax.plot(ts, [math.degrees(h) for h in r["heading"]], color="tab:green" if ok else "tab:red",
                        alpha=0.7, lw=1.2)
            ax.axhline(0, color="grey", lw=0.5)
            parts = Path(f).parts
            ax.set_title("/".join(parts[parts.index("eval") - 2 : parts.index("eval")]), fontsize=9)
            ax.set_xlabel("s after the centre passed x = 0.6 m")
        for row in axes:
            row[0].set_ylabel("heading change (deg, left +)")
        fig.suptitle("elevator: the turn round in the cabin (green: trial succeeded)", fontsize=10)
        fig.tight_layout()
        fig.savefig(a.out, dpi=110)


if __name__ == "__main__":
    main()
