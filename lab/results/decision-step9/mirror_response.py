"""Does the checkpoint read left from right? Feed recorded episodes twice, as recorded and mirrored
left-right (memory carried along each), and compare the yaw rates: a model that steers by what it
sees answers a mirrored frame with the opposite yaw rate, so the correlation of (recorded,
-mirrored) is near 1; a model that ignores the picture's sides gives (recorded, mirrored) alike.

    python lab/results/decision-step9/mirror_response.py CHECKPOINT DATASET_DIR [EPISODES] [MODE]

Prints, over the frames of MODE (a mode label, default take-elevator; `approach`: take-elevator
frames in the elevator task's hall before the door, x > 1.4 m on level 1) in the first EPISODES (8)
episodes: the mean |yaw rate| of the labels and both predictions, corr(recorded, -mirrored),
corr(recorded, label) and the regression slope of recorded on label.
"""

import glob
import sys

import numpy as np

from controller import Policy
from core.modes import Mode


def main(ck: str, root: str, episodes: int = 8, mode: str = "take-elevator") -> None:
    approach = mode == "approach"
    want = Mode.parse("take-elevator" if approach else mode)
    pol = Policy.load(ck, runtime="torch", threads=1)
    every = max(1, round(15 / pol.step_hz))
    rec, mir, lab = [], [], []
    for ep in sorted(glob.glob(f"{root}/episodes/*.npz"))[:episodes]:
        with np.load(ep) as z:
            frames, modes, actions, poses = z["frames"], z["modes"], z["actions"], z["poses"]
        for flip, out in ((False, rec), (True, mir)):
            pol.reset()
            for i in range(0, len(frames), every):
                f = frames[i][:, ::-1].copy() if flip else frames[i]
                y = pol.step(f, int(modes[i])).yaw_rate
                keep = not approach or (poses[i, 0] > 1.4 and poses[i, 3] == 1.0)
                if int(modes[i]) == int(want) and keep:
                    out.append(y)
                    if not flip:
                        lab.append(float(actions[i, 1]))
    rec, mir, lab = map(np.array, (rec, mir, lab))
    print(
        f"{ck} on {root} ({mode}, {rec.size} steps): mean |yaw| label {np.abs(lab).mean():.3f}, recorded "
        f"{np.abs(rec).mean():.3f}, mirrored {np.abs(mir).mean():.3f}; corr(recorded, -mirrored) "
        f"{np.corrcoef(rec, -mir)[0, 1]:.2f}, corr(recorded, label) {np.corrcoef(rec, lab)[0, 1]:.2f}, "
        f"slope(recorded ~ label) {np.polyfit(lab, rec, 1)[0]:.2f}"
    )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(s) for s in sys.argv[3:4]), *sys.argv[4:5])
