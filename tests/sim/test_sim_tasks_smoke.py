"""A cheap smoke test over every registered task: reset, a few steps, a finite pose and a valid mode
(the experts' 20-trial tests in test_sim_expert.py are the thorough ones)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim
from core.modes import Mode


@pytest.mark.parametrize("task", sim.task_names())
def test_every_registered_task_resets_and_steps(task):
    env = sim.make_env(task, render=False)
    try:
        obs, info = env.reset(seed=3)
        assert int(obs["mode"]) in {int(m) for m in Mode}
        assert info["n_steps"] >= 1 and info["steps_done"] == 0
        x0 = np.asarray(info["pose"], float)
        for _ in range(15):  # one second at 15 Hz, forward
            obs, reward, term, trunc, info = env.step([0.3, 0.0])
            assert math.isfinite(reward)
            if term or trunc:
                break
        pose = np.asarray(info["pose"], float)
        assert pose.shape == x0.shape and np.isfinite(pose).all()
        assert np.hypot(*(pose[:2] - x0[:2])) > 0.0 or term  # it moved (or the episode ended at once)
        assert int(obs["mode"]) in {int(m) for m in Mode}
    finally:
        env.close()
