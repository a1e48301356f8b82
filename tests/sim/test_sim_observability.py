"""Partial observability on real rendered frames."""

import numpy as np
import pytest

from sim.session import SimSession
from sim.world import Lighting, Obstacle, World, rect


@pytest.fixture(scope="module")
def corridor():
    def make(lighting="day", basket=True):
        obs = [Obstacle("b", "basket", 10.0, 0.0, radius_m=0.13, height_m=0.2, rgb=(0.1, 0.3, 0.9))] if basket else []
        world = World({1.0: rect(0, -1.25, 20, 1.25)}, obstacles=obs, lighting=Lighting.preset(lighting))
        return SimSession(world, start=(5.0, 0.0, 0.0, 1.0), seed=0)

    sessions = []

    def factory(*a, **k):
        s = make(*a, **k)
        sessions.append(s)
        return s

    yield factory
    for s in sessions:
        s.close()


def _frame_at(session, dist):
    """Camera (front of the footprint) `dist` metres from the basket centre."""
    cam_x = session.config.camera.x_m
    session.teleport(10.0 - dist - cam_x, 0.0, 0.0)
    return session.render().astype(int)


def test_basket_in_blind_spot_at_50cm_visible_at_1m5(corridor):
    with_b = corridor(basket=True)
    without = corridor(basket=False)
    near = np.abs(_frame_at(with_b, 0.5) - _frame_at(without, 0.5)).sum(axis=2)
    far = np.abs(_frame_at(with_b, 1.5) - _frame_at(without, 1.5)).sum(axis=2)
    assert (near > 30).sum() == 0, "the basket must be invisible 50 cm ahead"
    assert (far > 30).sum() > 100, "the basket must be visible 1.5 m ahead"


def test_frames_differ_across_lighting(corridor):
    frames = [_frame_at(corridor(lighting=name), 3.0) for name in ("day", "dim", "night")]
    means = [f.mean() for f in frames]
    assert means[0] > means[1] > means[2]
    assert np.abs(frames[0] - frames[2]).mean() > 10


def test_elevator_open_door_looks_the_same_on_both_floors():
    """Inside the cabin facing the open door: departure (step c) and arrival (step d) frames match."""
    from sim.env import make_env
    from sim.expert import make_expert

    env = make_env("elevator", render=True)
    expert = make_expert(env)
    env.reset(seed=3)
    frames = {}
    try:
        while True:
            _obs, _, term, trunc, info = env.step(expert.act(env))
            p = info["privileged"]
            if p["phase"] == "wait_close" and p["door"] == 1.0 and "c" not in frames:
                env.session.teleport(0.0, 0.0, 0.0)  # cabin centre, facing the door
                frames["c"] = env.session.render().astype(int)
            if p["phase"] == "exit" and p["floor"] == 2.0 and p["door"] == 1.0 and "d" not in frames:
                env.session.teleport(0.0, 0.0, 0.0)
                frames["d"] = env.session.render().astype(int)
            if term or trunc:
                break
        assert info["success"]
        diff = np.abs(frames["c"] - frames["d"])
        assert diff.max() <= 2, diff.max()
        # and the view is really through an open door (not a closed one): the hall is visible
        env.session.cars["lift"].door = 0.0
        env.session._sync()
        closed = env.session.render().astype(int)
        assert (np.abs(closed - frames["d"]).sum(axis=2) > 3).mean() > 0.05
    finally:
        env.close()


def test_seeded_episodes_render_reproducibly_and_vary_by_seed():
    from sim.env import make_env

    env = make_env("blindspot", render=True, lighting="day", camera={"width": 48, "height": 48})
    try:
        a = env.reset(seed=11)[0]["rgb"].astype(int)
        b = env.reset(seed=11)[0]["rgb"].astype(int)
        c = env.reset(seed=12)[0]["rgb"].astype(int)
    finally:
        env.close()
    assert np.array_equal(a, b)
    assert np.abs(a - c).mean() > 3  # per-episode materials and layout differ
