"""How far off the door's axis are the recorded approach frames near the door? Per dataset part of
`elevator_branch` (take-elevator, first level, 0.6 m < x < 2.5 m): frames, RMS offset y, and the share
farther than 0.15 m off the axis (step 8 arrives 0.25 m off it).

    python results/decision-step13/near_door_offsets.py DATASET [DATASET ...]
"""

import sys

import numpy as np

from sim.recorder import iter_episodes


def main(parts: list[str]) -> None:
    for part in parts:
        ys = []
        for ep in iter_episodes(part):
            p, m = ep.poses, ep.modes
            near = (m == 3) & (p[:, 3] < 1.5) & (p[:, 0] > 0.6) & (p[:, 0] < 2.5)
            ys.append(p[near, 1])
        y = np.concatenate(ys)
        print(f"{part}: {len(y)} frames, RMS y {np.sqrt((y**2).mean()):.3f} m, "
              f"|y| > 0.15 m {100 * (np.abs(y) > 0.15).mean():.1f} % ({int((np.abs(y) > 0.15).sum())} frames)")


if __name__ == "__main__":
    main(sys.argv[1:])
