"""Open loop on recorded `elevator_branch` expert episodes (the first 8 of
runs/repro-small/data/s9-elevator-branch, from the collection command in README.md): feed each
episode's frames in order (memory carried along) and compare the yaw rate with the expert's labels
over the approach (in the hall, before the door, the first 200 frames).

    python results/decision-step9/approach_open_loop.py CHECKPOINT [CHECKPOINT ...]
"""

import glob
import sys

import numpy as np

from controller import Policy

for ck in sys.argv[1:]:
    pol = Policy.load(ck, runtime="torch", threads=1)
    every = max(1, round(15 / pol.step_hz))
    L, P, Y = [], [], []
    for ep in sorted(glob.glob("runs/repro-small/data/s9-elevator-branch/episodes/*.npz"))[:8]:
        with np.load(ep) as z:
            frames, modes, actions, poses = z["frames"], z["modes"], z["actions"], z["poses"]
        pol.reset()
        for i in range(0, len(frames), every):
            a = pol.step(frames[i], int(modes[i]))
            if poses[i, 0] > 1.4 and poses[i, 3] == 1.0 and i < 200:  # approach: in the hall, before the door
                L.append(actions[i, 1])
                P.append(a.yaw_rate)
                Y.append(poses[i, 1])
    L, P, Y = map(np.array, (L, P, Y))
    print(
        ck,
        f"approach n={L.size} |label| {np.abs(L).mean():.3f} |pred| {np.abs(P).mean():.3f} corr {np.corrcoef(L, P)[0, 1]:.2f} "
        f"slope(pred~label) {np.polyfit(L, P, 1)[0]:.2f}",
    )
