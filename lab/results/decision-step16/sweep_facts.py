"""Per run of a demo sweep: reached, rides, the intentions' last two, when take-elevator began and the
first wall contacts; then how many runs reached take-elevator and had their first wall contact in a
time window.

    python lab/results/decision-step16/sweep_facts.py SWEEP.jsonl [T0 T1]

(T0 T1: the window of the first wall contact to count, in seconds of the run; default 85 96.)
"""

import json
import sys


def main(path: str, t0: float = 85.0, t1: float = 96.0) -> None:
    runs = [json.loads(line) for line in open(path) if line.strip()]
    in_window = reached_te = 0
    for r in runs:
        modes = [(i["t_s"], i["mode"]) for i in r["intentions"]]
        te = next((t for t, m in modes if m == "take-elevator"), None)
        walls = [c["t_s"] for c in (r.get("collision_events") or []) if c["with"] == "wall"]
        reached_te += te is not None
        in_window += bool(walls) and t0 <= walls[0] < t1
        print(f"seed {r['seed']:3d} reached {r['reached']!s:5} rides {r['elevator_rides']} last {[m for _, m in modes[-2:]]} "
              f"take-elevator at {te} first walls {walls[:3]}")
    print(f"{reached_te} of {len(runs)} reached take-elevator; {in_window} had their first wall contact in "
          f"[{t0:g}, {t1:g}) s")


if __name__ == "__main__":
    main(sys.argv[1], *(float(x) for x in sys.argv[2:4]))
