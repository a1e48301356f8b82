"""The `campus` training task: one-level routes in the bundled campus map's world."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString

from sim.collect import evaluate_expert
from sim.env import make_env
from sim.errors import SimError
from sim.tasks.campus import CLEARANCE_M, _bundled_map, _turn_deg, merge_collinear


def test_merge_collinear_keeps_only_real_turns():
    pts = [np.array(p, float) for p in [(0, 0), (5, 0.2), (10, 0), (10, 8), (10.3, 12)]]
    out = merge_collinear(pts, 35.0)
    assert [tuple(p) for p in out] == [(0, 0), (10, 0), (10.3, 12)]


def test_routes_follow_the_map_corridors_and_turn_like_the_planner():
    env = make_env("campus", render=False)
    try:
        for seed in range(4):
            env.reset(seed=seed)
            t = env.task
            assert t.level in _bundled_map().levels
            assert len(t.pts) - 2 >= 1
            turns = [_turn_deg(t.pts[i - 1], t.pts[i], t.pts[i + 1]) for i in range(1, len(t.pts) - 1)]
            assert min(turns) >= 35.0  # the planner's turn threshold
            line = LineString([tuple(p) for p in t.pts])
            assert line.buffer(CLEARANCE_M).within(_bundled_map().corridors(t.level))
            assert 25.0 <= line.length <= 70.0 * 1.5  # the graph length bound, shortened by merged bends
            assert env.session.pose()[3] == t.level
    finally:
        env.close()


def test_elevator_destination_routes_end_at_an_elevator_door():
    """Scenario campus_elevator: every route ends at one of its level's elevators, after a turn into its branch."""
    m = _bundled_map()
    env = make_env("campus", scenario="campus_elevator", render=False)
    try:
        for seed in range(4):
            env.reset(seed=seed)
            t = env.task
            doors = [(e.x, e.y) for e in m.elevators if t.level in e.nodes]
            end = t.pts[-1]
            assert min(math.hypot(end[0] - x, end[1] - y) for x, y in doors) < 0.5
            assert len(t.pts) - 2 >= 1 and _turn_deg(t.pts[-3], t.pts[-2], t.pts[-1]) >= 35.0
    finally:
        env.close()


@pytest.mark.parametrize(("margin", "cropped"), [(None, False), (8.0, True)])
def test_the_world_keeps_the_map_corridors_around_the_route(margin, cropped):
    # A crop closes the corridors it cuts with a wall; near the route that wall looks like a dead end
    # past the last junction (a model learned to turn there). By default the world within 30 m of the
    # route is the map's; a margin of 8 m (the old default) cuts it.
    params = {"destination": "elevator"} | ({} if margin is None else {"margin_m": margin})
    env = make_env("campus", scenario={"task": "campus", "params": params}, render=False)
    try:
        for seed in range(2):
            env.reset(seed=seed)
            t = env.task
            near = LineString([tuple(p) for p in t.pts]).buffer(30.0)
            world = env.session.world.walkable[t.level].intersection(near).area
            mapped = _bundled_map().corridors(t.level).intersection(near).area
            assert (world < 0.9 * mapped) == cropped, (seed, world, mapped)
            if not cropped:
                assert world >= 0.98 * mapped
    finally:
        env.close()


def test_the_expert_drives_campus_routes_to_the_end():
    results = evaluate_expert("campus", 3, seed=20)
    assert all(r.steps_done == r.n_steps and r.n_steps >= 1 for r in results), results


def test_an_impossible_route_length_says_what_to_change():
    env = make_env("campus", render=False, min_route_m=450.0, max_route_m=500.0)
    try:
        with pytest.raises(SimError, match="widen the length range"):
            env.reset(seed=0)
    finally:
        env.close()
