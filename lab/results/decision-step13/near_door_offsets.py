"""How far off the door's axis are the recorded approach frames near the door? Per dataset part of
`elevator_branch` (take-elevator, first level, 0.6 m < x < 2.5 m): frames, RMS offset y, and the share
farther than 0.15 m off the axis (step 8 arrives 0.25 m off it).

    python lab/results/decision-step13/near_door_offsets.py DATASET [DATASET ...]
"""

import sys

import numpy as np
from feature_probe import approach_mask  # this folder's script, beside it

from sim.recorder import iter_episodes


def main(parts: list[str]) -> None:
    for part in parts:
        ys = []
        for ep in iter_episodes(part):
            ys.append(ep.poses[approach_mask(ep.modes, ep.poses, x_max=2.5), 1])
        y = np.concatenate(ys)
        print(f"{part}: {len(y)} frames, RMS y {np.sqrt((y**2).mean()):.3f} m, "
              f"|y| > 0.15 m {100 * (np.abs(y) > 0.15).mean():.1f} % ({int((np.abs(y) > 0.15).sum())} frames)")


if __name__ == "__main__":
    main(sys.argv[1:])
