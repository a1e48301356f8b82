"""Scenario validation and the task registry."""

import pytest

import sim
from sim.env import load_scenario
from sim.errors import ScenarioError, SimError
from sim.scenario import bundled_scenarios


def test_registry_lists_valid_names():
    assert {"pedestrian", "blindspot", "elevator", "loop", "corridor", "campus"} <= set(sim.task_names())
    with pytest.raises(SimError, match="valid tasks: pedestrian, blindspot"):
        sim.make_env("nope")


def test_bundled_scenarios_validate():
    for name in bundled_scenarios():
        sc = load_scenario(None, name)
        assert sc.task in sim.TASKS


@pytest.mark.parametrize(
    "raw, match",
    [
        ({"task": "blindspot", "params": {"n_basket": 3}}, "unknown parameter params.n_basket.*valid: .*n_baskets"),
        ({"task": "blindspot", "params": {"n_baskets": 99}}, r"params.n_baskets = 99: out of range"),
        ({"task": "blindspot", "params": {"lighting": "disco"}}, "unknown.*valid: day, dim, night"),
        ({"task": "blindspot", "paramz": {}}, "unknown key 'paramz'"),
        ({"task": "elevator", "params": {"door_open_delay_s": [10, 5]}}, "lo <= hi"),
        ({"task": "blindspot", "session": {"camera": {"widht": 64}}}, "session.camera.widht: unknown key"),
        ({"task": "blindspot", "session": {"dt_s": 5.0}}, "dt_s = 5.0"),
    ],
)
def test_bad_scenarios_give_clear_errors(raw, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(raw["task"], raw)


def test_overrides_and_seeds_reproduce():
    import numpy as np

    env = sim.make_env("blindspot", render=False, lighting="night", camera={"width": 64, "height": 64})
    assert env.config.camera.width == 64 and env.scenario.params["lighting"] == "night"
    a = env.reset(seed=4)[1]["privileged"]["baskets"]
    b = env.reset(seed=4)[1]["privileged"]["baskets"]
    c = env.reset(seed=5)[1]["privileged"]["baskets"]
    assert a == b and a != c
    obs, info = env.reset(seed=4)
    assert obs["rgb"] is None and obs["mode"] == 0
    for key in ("pose", "odom", "fix", "collision", "n_steps", "steps_done", "time_s", "events"):
        assert key in info
    env.step(np.array([0.3, 0.0]))
    assert env.action_space.contains(np.array([1.2, -1.0], np.float32))
    assert not env.action_space.contains(np.array([1.5, 0.0], np.float32))
    assert env.observation_space["rgb"].shape == (64, 64, 3)


def test_elevator_approach_starts_off_the_doors_axis():
    """`elevator_approach` widens the start to 1 m beside the door's axis and 0.35 rad off facing it;
    the default `elevator` keeps the paper-like 0.25 m / 0.1 rad."""
    import math

    from sim.env import make_env

    def starts(scenario):
        out = []
        for seed in range(12):
            env = make_env("elevator", scenario=scenario, seed=seed, render=False)
            env.reset(seed=seed)
            _, y, yaw, _ = env.session.pose()
            out.append((abs(y), abs(math.remainder(yaw - math.pi, 2 * math.pi))))
            env.close()
        return out

    wide, default = starts("elevator_approach"), starts(None)
    assert max(y for y, _ in default) <= 0.25 and max(a for _, a in default) <= 0.1
    assert max(y for y, _ in wide) > 0.5 and max(a for _, a in wide) > 0.2
    assert max(y for y, _ in wide) <= 1.0 and max(a for _, a in wide) <= 0.35


def test_elevator_branch_is_a_narrow_hall_like_the_maps_elevator_branches():
    """`elevator_branch` puts the door at the end of a 2.2-3 m hall (the campus map's elevator branches
    are 2.4 m wide), where the default `elevator` hall is 6 m across; the expert still rides."""
    from sim.env import make_env
    from sim.expert import make_expert

    widths = {}
    for scenario in ("elevator_branch", None):
        out = []
        for seed in range(6):
            env = make_env("elevator", scenario=scenario, seed=seed, render=False)
            env.reset(seed=seed)
            _, miny, _, maxy = env.session.world.walkable[1.0].bounds
            out.append(maxy - miny)
            env.close()
        widths[scenario] = out
    assert all(2.2 <= w <= 3.0 for w in widths["elevator_branch"]), widths
    assert all(w >= 5.9 for w in widths[None]), widths
    env = make_env("elevator", scenario="elevator_branch", seed=3, render=False)
    try:
        env.reset(seed=3)
        expert = make_expert(env)
        term = trunc = False
        while not (term or trunc):
            _, _, term, trunc, info = env.step(expert.act(env))
        assert info["steps_done"] == info["n_steps"] == 4, info["events"]
    finally:
        env.close()


def test_elevator_door_starts_close_to_the_door_and_off_its_axis():
    """`elevator_door` starts 1.8-2.6 m from the door and up to 0.45 m beside its axis (the state the
    controller arrives in), in halls 2.2-6 m across; the expert (no noise) still rides every seed tried."""
    from sim.env import make_env
    from sim.expert import make_expert

    starts, widths = [], []
    for seed in range(8):
        env = make_env("elevator", scenario="elevator_door", seed=seed, render=False)
        try:
            env.reset(seed=seed)
            x, y, _, _ = env.session.pose()
            starts.append((x - env.task.door_x, abs(y)))
            _, miny, _, maxy = env.session.world.walkable[1.0].bounds
            widths.append(maxy - miny)
            if seed < 4:
                expert = make_expert(env)
                term = trunc = False
                while not (term or trunc):
                    _, _, term, trunc, info = env.step(expert.act(env))
                assert info["steps_done"] == info["n_steps"] == 4, (seed, info["events"])
        finally:
            env.close()
    assert all(1.8 <= d <= 2.6 and y <= 0.45 for d, y in starts), starts
    assert max(y for _, y in starts) > 0.2, starts
    assert all(2.2 <= w <= 6.0 for w in widths) and max(widths) - min(widths) > 1.0, widths
