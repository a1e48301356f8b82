"""Routes on the campus map: costs, elevator vs stairs, maneuvers, JSON, both search back-ends."""

from __future__ import annotations

import math

import pytest

from core.modes import Mode
from planner import PlanError, Planner, PlannerConfig


def test_stairs_are_faster_than_the_elevator_unless_avoided(planner):
    with_stairs = planner.plan("COM1 Lobby", "Vision Lab")
    no_stairs = planner.plan("COM1 Lobby", "Vision Lab", avoid_stairs=True)
    assert "stairs" in with_stairs.seg_kind and "elevator" not in with_stairs.seg_kind
    assert "elevator" in no_stairs.seg_kind and "stairs" not in no_stairs.seg_kind
    assert with_stairs.eta_s < no_stairs.eta_s
    # the elevator ride is costed by time: wait + per level, on top of walking
    cfg = PlannerConfig()
    walk = no_stairs.length_m / cfg.walk_speed_mps
    assert no_stairs.eta_s == pytest.approx(walk + cfg.elevator_wait_s + cfg.elevator_s_per_level, abs=1e-6)
    assert [m.mode for m in with_stairs.maneuvers] == []  # straight along the corridor, up the stairs


def test_maneuver_details(planner, campus):
    r = planner.plan("COM1 Lobby", "Bus Stop COM2")
    assert [m.mode for m in r.maneuvers] == [Mode.TURN_RIGHT, Mode.TURN_LEFT, Mode.TURN_RIGHT]
    for m in r.maneuvers:
        assert m.turn_deg == pytest.approx(90 if m.mode == Mode.TURN_LEFT else -90, abs=1.0)
        assert m.node in r.nodes and campus.graph.nodes[m.node]["level"] == m.level
        i = r.nodes.index(m.node)
        assert r.node_m[i] == pytest.approx(m.at_m)
    # bends that are not junctions carry no turn: COM3 stairs corner and the L2 corner
    r = planner.plan("COM3 Lobby", "Hardware Lab")
    assert len(r.maneuvers) == 1
    assert r.length_m > 0 and r.eta_s > r.length_m  # stairs are slower than walking


def test_route_json_shape(planner):
    r = planner.plan("COM2 Lobby", "AdaComp Lab", avoid_stairs=True)
    j = r.to_json()
    assert {"length_m", "eta_s", "maneuvers", "path"} <= set(j)
    assert j["maneuvers"][1] == {**j["maneuvers"][1], "mode": "take-elevator", "to_level": 2.0}
    assert all(set(m) >= {"mode", "at_m", "node", "level"} for m in j["maneuvers"])
    assert j["path"][0][2] == 1.0 and j["path"][-1][2] == 2.0 and len(j["path"][0]) == 3


def test_route_from_a_coordinate_mid_edge(planner, campus):
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    r = planner.plan((lobby.x + 3.0, lobby.y + 0.5, 1), "COM1 Lobby")
    assert r.length_m == pytest.approx(3.0, abs=1e-6) and r.nodes == [lobby.node]
    same = planner.plan("COM1 Lobby", "COM1 Lobby")
    assert same.length_m == 0.0 and same.maneuvers == []
    # origin and destination on the same edge
    r = planner.plan((lobby.x + 1.0, lobby.y, 1), (lobby.x + 4.0, lobby.y, 1))
    assert r.length_m == pytest.approx(3.0, abs=1e-6) and r.nodes == []


def test_heading_prefers_driving_on(campus):
    plaza = next(p for p in campus.places if p.name == "Central Plaza")
    start = (plaza.x, plaza.y - 50.0, 1)  # on the footway south of the plaza, on the outdoor loop
    p = Planner(campus, PlannerConfig(uturn_penalty_s=1000.0))
    facing = p.plan(start, "Central Plaza", heading=math.pi / 2)
    away = p.plan(start, "Central Plaza", heading=-math.pi / 2)
    assert facing.length_m == pytest.approx(50.0, abs=1e-6)
    assert away.length_m > 100.0  # drives on around a loop instead of turning back
    assert Planner(campus).plan(start, "Central Plaza", heading=-math.pi / 2).length_m == pytest.approx(50.0)


def test_both_search_backends_agree(campus):
    a = Planner(campus, PlannerConfig(search="astar"))
    c = Planner(campus, PlannerConfig(search="csgraph"))
    for src, dst, avoid in [("COM1 Lobby", "AdaComp Lab", True), ("Bicycle Rack", "Hardware Lab", False),
                            ("Car Park", "COM1 Level 2 Lounge", True)]:  # fmt: skip
        ra, rc = a.plan(src, dst, avoid_stairs=avoid), c.plan(src, dst, avoid_stairs=avoid)
        assert ra.eta_s == pytest.approx(rc.eta_s) and ra.length_m == pytest.approx(rc.length_m)


def test_large_generated_graph_uses_the_compiled_search():
    from maps.synthetic import street_grid

    g = street_grid(2500, seed=1)
    auto = Planner(g, PlannerConfig(astar_max_nodes=1000))
    ref = Planner(g, PlannerConfig(search="astar"))
    assert auto.search_name == "csgraph"
    nodes = sorted(g.graph.nodes)
    for a, b in [(nodes[0], nodes[-1]), (nodes[10], nodes[-300]), (nodes[1200], nodes[40])]:
        assert auto.plan(a, b).eta_s == pytest.approx(ref.plan(a, b).eta_s)


@pytest.mark.parametrize("which", ["grid", "campus"])
def test_landmark_potentials_stay_exact(monkeypatch, campus, which):
    import random

    import planner.search as search
    from maps.synthetic import street_grid

    monkeypatch.setattr(search, "ALT_MIN_NODES", 0)  # force ALT potentials on a small graph
    g = street_grid(900, seed=4) if which == "grid" else campus
    alt = Planner(g, PlannerConfig(search="csgraph"))
    ref = Planner(g, PlannerConfig(search="astar"))
    assert alt.compiled.variant(False).landmarks() is not None
    rng = random.Random(5)
    xmin, ymin, xmax, ymax = g.bounds()
    nodes = sorted(g.graph.nodes)
    checked = 0
    for _ in range(40):
        a = rng.choice(nodes) if rng.random() < 0.5 else (rng.uniform(xmin, xmax), rng.uniform(ymin, ymax))
        b = rng.choice(nodes) if rng.random() < 0.5 else (rng.uniform(xmin, xmax), rng.uniform(ymin, ymax))
        avoid = rng.random() < 0.3
        try:
            want = ref.plan(a, b, avoid_stairs=avoid)
        except PlanError as err:  # off the map or unreachable: the other search must fail alike
            with pytest.raises(type(err)):
                alt.plan(a, b, avoid_stairs=avoid)
            continue
        assert alt.plan(a, b, avoid_stairs=avoid).eta_s == pytest.approx(want.eta_s)
        checked += 1
    assert checked >= 15
