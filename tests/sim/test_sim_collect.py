"""Noise injection and HG-DAgger takeover in the collection loop."""

import numpy as np
import pytest

from sim.collect import DeviationTakeover, collect, run_episode
from sim.env import make_env
from sim.errors import SimError
from sim.expert import ExpertConfig, make_expert


def _env():
    return make_env("blindspot", render=True, n_baskets=2, corridor_length_m=12.0, camera={"width": 32, "height": 32})


def test_noise_injection_perturbs_executed_not_labels():
    env = _env()
    try:
        expert = make_expert(env, ExpertConfig(noise_rate_per_s=1.0, seed=3))
        buf, _, _ = run_episode(env, expert, seed=1)
        a = buf.arrays()
        assert a["frames"].shape[1:] == (32, 32, 3)
        diff = np.abs(a["executed"] - a["actions"]).max(axis=1)
        assert (diff > 1e-3).mean() > 0.1  # some frames were perturbed
        assert (diff < 1e-6).mean() > 0.1  # and some were not
        assert a["expert_driving"].all()
    finally:
        env.close()


def test_hg_dagger_expert_takes_over_a_bad_learner():
    env = _env()
    try:
        expert = make_expert(env)

        def learner(obs):  # drives straight into the baskets
            assert obs["rgb"].shape == (32, 32, 3)
            return np.array([0.6, 0.0])

        buf, res, _ = run_episode(env, expert, seed=2, learner=learner, takeover=DeviationTakeover())
        a = buf.arrays()
        drove = a["expert_driving"]
        assert drove.any() and (~drove).any()
        # where the learner drove, the executed command is the learner's; the label is the expert's
        assert np.allclose(a["executed"][~drove], [0.6, 0.0])
        assert np.allclose(a["executed"][drove], a["actions"][drove])
        assert res.steps_done == res.n_steps  # the corrections kept the trial collision-free
    finally:
        env.close()


def test_evaluate_policy_scores_a_blind_policy():
    from sim.collect import evaluate_policy
    from sim.metrics import success_rate

    res = evaluate_policy(
        "blindspot",
        lambda obs: np.array([0.8, 0.0]),
        2,
        basket_lateral_m=0.0,
        n_baskets=2,
        corridor_length_m=12.0,
        camera={"width": 32, "height": 32},
    )
    assert success_rate(res) == 0.0 and all(r.steps_done == 0 and r.n_steps == 2 for r in res)


def test_collect_with_a_learner_records_takeovers(tmp_path, monkeypatch):
    from pathlib import Path

    from sim.collect import collect
    from sim.recorder import iter_episodes

    (tmp_path / "simtest_straight_learner.py").write_text(
        "import numpy as np\n\ndef make():\n    return lambda obs: np.array([0.6, 0.0])\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    scenario = str(Path(__file__).parent / "short_blindspot.yaml")
    entries = collect(
        "blindspot", 2, tmp_path / "ds", scenario=scenario, progress=False, learner="simtest_straight_learner:make"
    )
    assert all(e["takeover"] and 0 < e["expert_frames"] < e["n_frames"] for e in entries)
    eps = list(iter_episodes(tmp_path / "ds"))
    assert [int(ep.expert_driving.sum()) for ep in eps] == [e["expert_frames"] for e in entries]


def test_noise_phases_limit_the_bursts_to_the_elevator_approach(tmp_path):
    """With noise_phases=("enter",) bursts start only before the robot is in the cabin (a burst that
    started then may run on for at most its longest duration); without it they also start inside."""
    with pytest.raises(SimError, match=r"noise_phases.*enter"):
        ExpertConfig(noise_phases=("approach",))
    with pytest.raises(SimError, match="task blindspot has no such phases"):
        collect("blindspot", 1, tmp_path / "d", noise_rate=1.0, noise_phases=("enter",), progress=False)
    assert not (tmp_path / "d").exists()
    env = make_env("elevator", render=True, camera={"width": 32, "height": 32})
    try:
        late = {}
        for phases in ((), ("enter",)):
            cfg = ExpertConfig(noise_rate_per_s=2.0, noise_phases=phases, seed=5)
            buf, res, _ = run_episode(env, make_expert(env, cfg), seed=4)
            a = buf.arrays()
            entered = [float(e.split(":")[0]) for e in res.events if e.endswith("step_ok:enter")]
            assert entered, res.events
            perturbed = np.abs(a["executed"] - a["actions"]).max(axis=1) > 1e-6
            assert perturbed[a["time"] < entered[0]].any()
            late[phases] = int(perturbed[a["time"] > entered[0] + cfg.noise_duration_s[1] + 0.1].sum())
        assert late[("enter",)] == 0 and late[()] > 0, late
    finally:
        env.close()


def test_expert_overrides_reach_every_episode_and_its_manifest(tmp_path):
    """collect(expert=...) drives with those ExpertConfig fields (recorded per episode: the overrides and
    the full driving style); an unknown field fails before anything is written, naming the valid ones."""
    from sim.recorder import iter_episodes

    with pytest.raises(SimError, match=r"cabin_creep.*valid:.*cabin_creep_to_m"):
        collect("elevator", 1, tmp_path / "bad", expert={"cabin_creep": 0.2}, progress=False)
    assert not (tmp_path / "bad").exists()
    entries = collect("elevator", 1, tmp_path / "ds", seed=4000, expert={"cabin_creep_to_m": 0.2}, progress=False)
    assert entries[0]["expert"] == {"cabin_creep_to_m": 0.2} and entries[0]["success"]
    style = entries[0]["expert_style"]  # every label-shaping field, the defaults included
    assert style["cabin_creep_to_m"] == 0.2 and style["door_wait"] == "point" and "seed" not in style
    ep = next(iter_episodes(tmp_path / "ds"))
    assert ep.actions[:, 0].max() > 0.3
