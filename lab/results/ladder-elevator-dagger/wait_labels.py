"""The elevator expert's labels while the robot waits for the door: how many spin it in place.

    python lab/results/ladder-elevator-dagger/wait_labels.py runs/ladder-elevator-dagger/elevator/data \
        lab/results/ladder-elevator-dagger/wait_labels

For every dataset folder under DATA (the rung's expert, noise-injected and DAgger episodes), counts
the frames recorded before the door starts opening whose label is a spin in place (|yaw rate| > 0.9,
speed < 0.11), writes OUT.json and draws OUT.png: label yaw rate against the distance to the door
for those frames, DAgger episodes against the expert's own.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def wait_frames(folder: Path):
    """(x, y, label v, label w, executed w) of the frames before the door opens, per episode."""
    for line in (folder / "manifest.jsonl").read_text().splitlines():
        m = json.loads(line)
        opens = [float(e.split(":")[0]) for e in m["events"] if e.endswith("door_opening")]
        e = np.load(folder / m["file"])
        pre = e["time"] < (opens[0] if opens else np.inf)
        yield np.column_stack([e["poses"][pre, :2], e["actions"][pre], e["executed"][pre, 1]])


def main(data: str, out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts, curves = {}, {}
    for folder in sorted(p for p in Path(data).iterdir() if (p / "episodes").is_dir()):
        eps = list(wait_frames(folder))
        spin = [int(((np.abs(f[:, 3]) > 0.9) & (f[:, 2] < 0.11)).sum()) for f in eps]
        counts[folder.name] = {"episodes": len(eps), "frames_before_the_door_opens": int(sum(len(f) for f in eps)),
                               "spin_labels": int(sum(spin)), "episodes_with_spin_labels": int(sum(s > 0 for s in spin))}
        curves[folder.name] = np.concatenate(eps)
    Path(out + ".json").write_text(json.dumps(counts, indent=2) + "\n")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for name, f in curves.items():
        who = "the learner drives" if name.startswith("dagger") else "noise-injected expert" if "-n0." in name else "expert"
        ax.scatter(f[:, 0], np.abs(f[:, 3]), s=3, alpha=0.4,
                   label=f"{name} ({who}): {counts[name]['spin_labels']} spin labels")
    ax.set_xlabel("x (m): the robot's distance along the hall; the door at x = 1.15, the wait point at 2.5")
    ax.set_ylabel("|label yaw rate| (rad/s)")
    ax.set_title("elevator expert's labels before the door opens")
    ax.legend(markerscale=4, fontsize=8)
    ax.invert_xaxis()
    fig.tight_layout()
    fig.savefig(out + ".png", dpi=110)
    print(json.dumps(counts, indent=2))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
