"""The elevator expert's episodes: where its approach runs and how its frames split over the phases.

    python lab/results/ladder-elevator-deep-turn-noflip/episode_phases.py <dataset folder> [...]

Per dataset folder (one with manifest.jsonl): the episodes that succeed; the expert's lateral offset |y| and heading off the
door's (degrees) where it first crosses x = 2.0 m (median, 95th percentile); the mean share of an
episode's frames before the door first opens and from then until the robot is inside (with that
span's median in seconds); and the share of frames whose label is standing still (|v|, |w| < 0.02).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np


def first_events(events: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for e in events:
        t, name = e.split(":", 1)
        out.setdefault(name, float(t))
    return out


def report(folder: Path) -> None:
    lat, hdg, before, opening, open_s, still, frames, ok = [], [], [], [], [], 0, 0, 0
    for line in (folder / "manifest.jsonl").read_text().splitlines():
        m = json.loads(line)
        ok += bool(m["success"])
        e = np.load(folder / m["file"])
        p, a = e["poses"], e["actions"]
        i = int(np.argmax((p[:, 0] < 2.0) & (p[:, 3] == 1.0)))
        lat.append(abs(p[i, 1]))
        hdg.append(abs(math.degrees(math.remainder(p[i, 2] - math.pi, 2 * math.pi))))
        ev, T = first_events(m["events"]), len(p) * float(np.median(np.diff(e["time"])))
        if "door_opening" in ev and "step_ok:enter" in ev:
            before.append(ev["door_opening"] / T)
            opening.append((ev["step_ok:enter"] - ev["door_opening"]) / T)
            open_s.append(ev["step_ok:enter"] - ev["door_opening"])
        still += int(((np.abs(a[:, 0]) < 0.02) & (np.abs(a[:, 1]) < 0.02)).sum())
        frames += len(a)
    print(f"{folder}: {len(lat)} episodes, {ok} succeed; at x = 2.0 m |y| median {np.median(lat):.2f} m, 95th percentile "
          f"{np.percentile(lat, 95):.2f} m, |heading| 95th percentile {np.percentile(hdg, 95):.0f} deg; "
          f"before the door opens {100 * np.mean(before):.0f} %, door open -> inside {100 * np.mean(opening):.0f} % "
          f"(median {np.median(open_s):.1f} s); standing-still labels {100 * still / frames:.0f} %")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for f in sys.argv[1:]:
        report(Path(f))
