"""Feed one recorded episode's frames to a checkpoint (open loop, every `stride`-th frame, memory
carried along) and compare its yaw rate with the recorded expert labels.

    python results/decision-step7/open_loop.py CHECKPOINT EPISODE.npz

Prints the mean absolute error, the mean |yaw rate| of labels and predictions and their correlation.
"""

import sys

import numpy as np

from controller import Policy


def main(ck: str, episode: str) -> None:
    pol = Policy.load(ck, runtime="torch", threads=1)
    every = max(1, round(15 / pol.step_hz))
    with np.load(episode) as z:
        frames, modes, actions = z["frames"], z["modes"], z["actions"]
    pol.reset()
    label, pred = [], []
    for i in range(0, len(frames), every):
        pred.append(pol.step(frames[i], int(modes[i])).yaw_rate)
        label.append(float(actions[i, 1]))
    label, pred = np.array(label), np.array(pred)
    print(f"yaw rate MAE {np.abs(label - pred).mean():.3f}, mean |label| {np.abs(label).mean():.3f}, "
          f"mean |prediction| {np.abs(pred).mean():.3f}, correlation {np.corrcoef(label, pred)[0, 1]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
