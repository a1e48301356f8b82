"""Two checks of the privileged labels of a dataset labelled by `decision-nav sim label`.

    python lab/results/decision-step17/label_checks.py DATA

1. The baskets rebuilt from each route-task episode's seed are the ones it was recorded with: the
   closest the expert's recorded path comes to each (robot centre to basket centre; every 10th
   blindspot and corridor episode). A wrong rebuild shows as distances far from the swerve's.
2. How the expert's yaw rate follows the door labels on the labelled approach frames (every 5th
   elevator episode): the least-squares fit yaw ~ a door_lateral + b door_heading + c and its R^2.
"""

import json
import sys
from pathlib import Path

import numpy as np

from sim.aux_labels import LABELS, aux_path, task_baskets


def main(data: str) -> None:
    root = Path(data)
    entries = [json.loads(line) for line in (root / "manifest.jsonl").read_text().splitlines() if line.strip()]
    closest, lat, head, yaw = [], [], [], []
    route = [e for e in entries if e["task"] in ("blindspot", "corridor")]
    for e in route[9::10]:
        with np.load(root / e["file"]) as z:
            p = z["poses"]
        for bx, by in task_baskets(e["task"], e["seed"], e.get("scenario")):
            closest.append(float(np.min(np.hypot(p[:, 0] - bx, p[:, 1] - by))))
    c = np.array(closest)
    print(f"baskets: {len(c)} in {len(route[9::10])} episodes; closest pass p1 / p50 / p99 "
          f"{np.percentile(c, 1):.2f} / {np.median(c):.2f} / {np.percentile(c, 99):.2f} m, min {c.min():.2f} m")
    il, ih = LABELS.index("door_lateral"), LABELS.index("door_heading")
    elev = [e for e in entries if e["task"] == "elevator"]
    for e in elev[::5]:
        ep = root / e["file"]
        with np.load(aux_path(ep)) as z:
            v = z["values"]
        with np.load(ep) as z:
            a = z["actions"]
        ok = np.isfinite(v[:, il])
        lat += list(v[ok, il])
        head += list(v[ok, ih])
        yaw += list(a[ok, 1])
    x = np.stack([lat, head, np.ones(len(lat))], 1)
    w = np.array(yaw)
    coef, *_ = np.linalg.lstsq(x, w, rcond=None)
    r2 = 1 - np.mean((w - x @ coef) ** 2) / np.var(w)
    print(f"door: {len(w)} labelled approach frames in {len(elev[::5])} episodes; yaw rate = "
          f"{coef[0]:.2f} x door_lateral {coef[1]:+.2f} x door_heading {coef[2]:+.2f}, R^2 {r2:.3f}")


if __name__ == "__main__":
    main(sys.argv[1])
