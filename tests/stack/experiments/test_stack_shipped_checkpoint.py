"""The shipped `decision` checkpoint drives seeded trials of the tasks it solves, as the README reports.

The seeds are trial seeds of the committed evaluation (results/decision-step7/step8/default/
and campus/: step 8, the shipped checkpoint) that it completed there; the runtime is the one
`decision-nav demo` uses ("auto"). The elevator (6 of 20 trials, SR 30 %) and pedestrian (2 of 20,
SR 10 %) run as the evaluation did (runtime torch) and are marked slow: a task it fails more often
than not is not a robust CI check (a closed-loop trial can drift apart on another CPU's float
rounding). Blindspot (SR 0) has no trial here: it completed none of 220 (results/decision-shipped/blindspot-200/). The demo (`decision-nav
demo`, reached in results/demo-sweep/) runs on seeds it reached there, also marked slow (about 40 s
a run).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from controller import Policy
from stack.experiments.evaluate import _PolicyAgent, run_trial
from stack.experiments.figures import load_trials
from stack.runtime.compose import shipped_checkpoint

ROOT = Path(__file__).resolve().parents[3]
# task -> trial seeds the shipped checkpoint completed in the committed evaluation (tried in order; the
# first success passes: a closed-loop trial can drift apart on another CPU's float rounding).
SOLVED = {"loop": (10000, 10001, 10002), "campus": (20000, 20003, 20004)}
RARE = {"elevator": 10002, "pedestrian": 10002}  # one of its completed trials of 20 (6 and 2)
DEMO_SEEDS = (2, 3, 4)  # demo seeds it reached the goal on in results/demo-sweep/ (tried in order)


def test_the_seeds_are_successes_of_the_committed_evaluation():
    evaluated = ROOT / "results" / "decision-step7" / "step8"
    rows = load_trials(evaluated / "default") + load_trials(evaluated / "campus")
    ok = {(r["task"], r["seed"]) for r in rows
          if r["model"] == "decision" and r["condition"] == "default" and r["steps_done"] == r["n_steps"]}
    assert {(t, s) for t, seeds in SOLVED.items() for s in seeds} <= ok
    assert set(RARE.items()) <= ok


@pytest.mark.parametrize("task", sorted(SOLVED))
def test_shipped_checkpoint_drives_a_seeded_trial_to_success(task):
    ckpt = shipped_checkpoint()
    assert ckpt is not None and (ckpt / "onnx").is_dir()
    agent = _PolicyAgent(Policy.load(ckpt, runtime="auto"))
    tried = []
    for seed in SOLVED[task]:
        trial = run_trial(agent, task, seed, model="decision", record_path=False)
        if trial.steps_done == trial.n_steps:
            return
        tried.append((seed, trial.steps_done, trial.n_steps, trial.events))
    pytest.fail(f"the shipped checkpoint completed none of the seeded {task} trials: {tried}")


@pytest.mark.slow
@pytest.mark.parametrize("task", sorted(RARE))
def test_shipped_checkpoint_repeats_its_rare_successes(task):
    agent = _PolicyAgent(Policy.load(shipped_checkpoint(), runtime="torch"))
    trial = run_trial(agent, task, RARE[task], model="decision", record_path=False)
    assert trial.steps_done == trial.n_steps, (trial.steps_done, trial.n_steps, trial.events)


def test_the_demo_seeds_reached_the_goal_in_the_committed_sweep():
    import json

    rows = [json.loads(x) for x in (ROOT / "results" / "demo-sweep" / "sweep.jsonl").read_text().splitlines()]
    reached = {d["seed"] for d in rows if d["reached"]}
    assert set(DEMO_SEEDS) <= reached


@pytest.mark.slow
def test_shipped_checkpoint_reaches_the_demo_goal(tmp_path):
    """The main job with the shipped checkpoint: the goal one floor up, reached (the truth on its level)."""
    from stack.apps.demo import DemoConfig, run_demo

    tried = []
    for seed in DEMO_SEEDS:
        r = run_demo(DemoConfig(out=str(tmp_path / f"s{seed}"), timeout_s=240.0, seed=seed, record=False))
        if r.reached:
            assert r.elevator_rides >= 1 and r.goal_level_ok
            return
        tried.append((seed, r.stopped_by, r.elevator_rides, r.goal_error_m))
    pytest.fail(f"the shipped checkpoint reached the demo goal on none of its seeds: {tried}")
