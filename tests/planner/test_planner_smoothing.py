"""Intention smoothing: turns closer than `PlannerConfig.merge_turns_m` merge into one move or none."""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest

from core.config import ConfigError
from core.modes import Mode
from planner import Maneuver, Planner, PlannerConfig, RouteTracker, TrackerConfig, UnreachableError
from planner.route import merge_close_turns, wrap_deg

F, L, R, E = Mode.GO_FORWARD, Mode.TURN_LEFT, Mode.TURN_RIGHT, Mode.TAKE_ELEVATOR
RAW = PlannerConfig(merge_turns_m=0.0)


def turn(at: float, deg: float, node: int = 0) -> Maneuver:
    lv = 0.0
    return Maneuver(L if deg > 0 else R, at, node, lv, deg, at, lv, node)


def ride(at: float, node: int = 0) -> Maneuver:
    return Maneuver(E, at, node, 1.0, 0.0, at, 2.0, node + 1)


# -- the merge rule on hand-made maneuver lists -------------------------------------------------------------
def test_a_jog_becomes_go_forward_and_a_double_turn_one_turn():
    assert merge_close_turns([turn(749.8, 90, 1), turn(753.8, -90, 2)], 8.0, 35.0) == []
    assert merge_close_turns([turn(10, -80, 1), turn(14, 85, 2)], 8.0, 35.0) == []
    (both,) = merge_close_turns([turn(10, 70, 1), turn(15, 60, 2)], 8.0, 35.0)
    assert (both.mode, both.at_m, both.node, both.end_m, both.exit_node) == (L, 10, 1, 15, 2)
    assert both.turn_deg == pytest.approx(130)
    # right 40 then left 90 within 4 m: a 50 deg left, at the left turn
    (net,) = merge_close_turns([turn(20, -40, 1), turn(24, 90, 2)], 8.0, 35.0)
    assert (net.mode, net.at_m, net.node, net.end_m) == (L, 24, 2, 24)


def test_far_turns_elevators_and_zero_distance_are_kept():
    far = [turn(10, 90), turn(18, -90), turn(40, 45)]
    assert merge_close_turns(far, 8.0, 35.0) == far
    # a take-elevator is never merged away, and no turns merge across it
    mixed = [turn(10, 90, 1), ride(12, 5), turn(14, -90, 3)]
    assert merge_close_turns(mixed, 8.0, 35.0) == mixed
    close = [turn(10, 90), turn(12, -90)]
    assert merge_close_turns(close, 0.0, 35.0) == close
    # a run is chained junction to junction: L R L within 5 m each, net left
    (run,) = merge_close_turns([turn(0, 90, 1), turn(5, -90, 2), turn(10, 90, 3)], 8.0, 35.0)
    assert (run.mode, run.at_m, run.end_m, run.exit_node) == (L, 0, 10, 3)


def test_a_run_is_judged_by_its_net_turn_wrapped():
    # corners of 90, 100 and 88 deg left sum to 278: the net turn is an 82 deg right (the audit, TUD APB)
    (net,) = merge_close_turns([turn(0.5, 90, 1), turn(5, 100, 2), turn(10, 88, 3)], 8.0, 35.0)
    assert net.mode == R and net.turn_deg == pytest.approx(-82)
    assert (net.at_m, net.node, net.end_m, net.exit_node) == (0.5, 1, 10, 3)  # no right turn in it: the first
    assert net.describe() == "turn 82 deg right (to node 3 at 10.0 m)"
    # two rights of 170 (-340) net a 20 deg left: below min_turn_deg, go-forward
    assert merge_close_turns([turn(0, -170, 1), turn(4, -170, 2)], 8.0, 35.0) == []
    # a net turn of exactly 180 either way is reported as 180 left
    (back,) = merge_close_turns([turn(0, -90, 1), turn(4, -90, 2)], 8.0, 35.0)
    assert back.mode == L and back.turn_deg == pytest.approx(180)
    assert [wrap_deg(d) for d in (278, -278, 180, -180, 540, 0, -90)] == [-82, 82, 180, 180, 180, 0, -90]


def test_merge_distance_is_validated():
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match=r"PlannerConfig.merge_turns_m must be >= 0, got"):
            PlannerConfig(merge_turns_m=bad)
    assert PlannerConfig().merge_turns_m == 8.0


# -- a hand-made jog map -----------------------------------------------------------------------------------
#   5 W2 (-50,4) ---- 4 J2 (0,4) ---- 6 B (50,4)
#                        |
#   1 A  (-50,0) ---- 2 J1 (0,0) ---- 3 E (20,0)
JOG_NODES = {1: (-50, 0), 2: (0, 0), 3: (20, 0), 4: (0, 4), 5: (-50, 4), 6: (50, 4)}
JOG_WAYS = {10: (1, 2, 3), 11: (2, 4), 12: (5, 4, 6)}


def _way_xml(wid: int, refs: tuple[int, ...]) -> str:
    nds = "".join(f"<nd ref='{n}'/>" for n in refs)
    return f"<way id='{wid}'>{nds}<tag k='highway' v='footway'/></way>"


@pytest.fixture
def jog(tmp_path: Path):
    """The map above in metres near lat 1, lon 103: two junctions 4 m apart."""
    from maps import load_map

    nodes = "".join(f"<node id='{n}' lat='{1.0 + y / 110_574:.9f}' lon='{103.0 + x / 111_303:.9f}'/>"
                    for n, (x, y) in JOG_NODES.items())  # fmt: skip
    ways = "".join(_way_xml(w, refs) for w, refs in JOG_WAYS.items())
    f = tmp_path / "jog.osm"
    f.write_text(f"<osm version='0.6'>{nodes}{ways}</osm>")
    return load_map(f)


def test_jog_map_left_right_becomes_go_forward(jog, trace):
    raw = Planner(jog, RAW).plan(1, 6)
    assert [m.mode for m in raw.maneuvers] == [L, R]
    assert raw.maneuvers[1].at_m - raw.maneuvers[0].at_m == pytest.approx(4.0, abs=0.1)
    p = Planner(jog)
    smooth = p.plan(1, 6)
    assert smooth.maneuvers == [] and smooth.polyline == raw.polyline and smooth.length_m == raw.length_m
    tracker = RouteTracker(jog, smooth, TrackerConfig(), planner=p)
    modes = [tracker.update(pose).mode for _, pose in trace(smooth, noise=0.0, yaw_noise=0.0)]
    assert set(modes) == {F} and tracker.replans == 0


def test_jog_map_left_left_is_one_left_turn_through_both_junctions(jog, trace):
    raw = Planner(jog, RAW).plan(1, 5)
    assert [m.mode for m in raw.maneuvers] == [L, L]
    p = Planner(jog)
    route = p.plan(1, 5)
    (m,) = route.maneuvers
    assert (m.mode, m.node, m.exit_node) == (L, 2, 4) and m.turn_deg == pytest.approx(180, abs=2)
    assert (m.at_m, m.end_m) == (raw.maneuvers[0].at_m, raw.maneuvers[1].at_m)
    cfg = TrackerConfig()
    tracker = RouteTracker(jog, route, cfg, planner=p)
    sts = [(s, tracker.update(pose)) for s, pose in trace(route, noise=0.0, yaw_noise=0.0)]
    modes = [st.mode for _, st in sts]
    assert [k for i, k in enumerate(modes) if i == 0 or modes[i - 1] != k] == [F, L, F]
    on = [s for s, st in sts if st.mode == L]
    assert on[0] <= m.at_m - cfg.turn_lead_m + 0.3 and on[-1] >= m.end_m + cfg.turn_exit_m - 0.3
    assert on[-1] <= m.end_m + cfg.turn_exit_max_m + 0.3 and tracker.replans == 0


def test_metres_by_highway_adds_up(jog, planner):
    r = Planner(jog).plan(1, 6)
    assert list(r.metres_by_highway()) == ["footway"]
    assert r.metres_by_highway()["footway"] == pytest.approx(r.length_m)
    c = planner.plan("COM2 Lobby", "AdaComp Lab", avoid_stairs=True)
    by_hw = c.metres_by_highway()
    assert set(by_hw) <= {"corridor", "footway", "elevator"} and sum(by_hw.values()) == pytest.approx(c.length_m)


# -- real maps ---------------------------------------------------------------------------------------------
def test_real_map_routes_are_smoothed_without_changing_the_path(real_map):
    import networkx as nx

    close_raw: dict[str, int] = {}
    for name in ("MC_Rockville_campus.osm", "Berlin_Hbf_indoor.osm"):
        m = real_map(name)
        smooth, raw = Planner(m), Planner(m, RAW)
        d = smooth.config.merge_turns_m
        nodes = sorted(max(nx.weakly_connected_components(m.graph), key=len))
        rng = random.Random(11)
        planned = close = merged = 0
        for _ in range(60):
            a, b = rng.choice(nodes), rng.choice(nodes)
            try:
                rs = smooth.plan(a, b)
            except UnreachableError:
                continue
            rr = raw.plan(a, b)
            planned += 1
            assert rs.polyline == rr.polyline and rs.length_m == rr.length_m and rs.eta_s == rr.eta_s
            assert rs.nodes == rr.nodes and rs.seg_highway == rr.seg_highway
            assert [x for x in rs.maneuvers if x.mode == E] == [x for x in rr.maneuvers if x.mode == E]
            for x, y in itertools.pairwise(rs.maneuvers):
                assert y.at_m >= x.at_m
                if x.mode != E and y.mode != E:  # no two turns closer than the distance
                    assert y.at_m - x.end_m >= d - 1e-9, (name, a, b, x, y)
            turns = [x for x in rr.maneuvers if x.mode != E]
            close += sum(1 for x, y in itertools.pairwise(turns) if y.at_m - x.at_m < d)
            merged += len(rr.maneuvers) - len(rs.maneuvers)
        assert planned >= 40, (name, planned)
        assert merged <= 2 * close  # every maneuver removed comes from a close pair
        close_raw[name] = close
    assert sum(close_raw.values()) > 0, close_raw  # the real maps do have turns to smooth
