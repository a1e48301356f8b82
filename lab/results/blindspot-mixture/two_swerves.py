"""A regressing and a mixture steering head on two swerves the frames do not tell apart.

    python lab/results/blindspot-mixture/two_swerves.py

Trains a tiny `decision` (16 px) for 150 updates on random frames whose yaw-rate label is +-0.8 at
random and prints the mean |yaw rate| of its commands on new frames, with steer_components 1 and 2
(the training of tests/controller/test_controller_mixture.py's `_train_on_two_swerves`, which this
script calls; that test asserts below 0.3 and above 0.6).
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "controller"))

from test_controller_mixture import _train_on_two_swerves  # noqa: E402

if __name__ == "__main__":
    torch.set_num_threads(1)
    for k in (1, 2):
        print(f"steer_components {k}: mean |yaw rate| {_train_on_two_swerves(k):.2f} (labels +-0.80)")
