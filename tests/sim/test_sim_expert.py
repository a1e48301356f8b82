"""The privileged expert solves every task: SR 100 % over 20 seeded trials (headless)."""

import pytest

from sim.collect import evaluate_expert
from sim.metrics import completion_rate, success_rate


@pytest.mark.parametrize("task", ["pedestrian", "blindspot", "elevator", "loop", "corridor"])
def test_expert_sr_100_over_20_trials(task):
    results = evaluate_expert(task, 20, seed=1000, render=False)
    failed = [(r.seed, r.steps_done, r.n_steps, r.events) for r in results if not r.success]
    assert success_rate(results) == 1.0, failed
    assert completion_rate(results) == 1.0
    assert all(
        r.n_steps >= {"pedestrian": 8, "blindspot": 5, "elevator": 4, "loop": 4, "corridor": 1}[task] for r in results
    )
