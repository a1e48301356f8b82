"""Routes through buildings mapped in Simple Indoor Tagging: a synthetic five-floor building (its elevator
a polygon over every level, a node, or one polygon per floor with the staircase likewise) and the real TU
Dresden Andreas-Pfitzmann-Bau (tests/data/TUD_APB_indoor.osm): ground floor to third floor with a
take-elevator of the right levels, stairs when allowed, rooms reached through other rooms (every committed
SIT building: test_planner_real_maps.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from maps import load_map
from maps.synthetic import sit_building
from planner import Planner, PlannerConfig

APB = Path(__file__).resolve().parents[1] / "data" / "TUD_APB_indoor.osm"
_CACHE: dict = {}


@pytest.fixture(scope="module", params=["polygon", "node", "stacked"])
def sit_planner(request, tmp_path_factory):
    form = request.param
    if form not in _CACHE:
        path = tmp_path_factory.mktemp("sit") / f"sit_{form}.osm"
        path.write_text(sit_building(elevator=form), encoding="utf-8")
        _CACHE[form] = Planner(load_map(path))
    return _CACHE[form]


@pytest.fixture(scope="module")
def apb_planner():
    if "apb" not in _CACHE:
        _CACHE["apb"] = Planner(load_map(APB))
    return _CACHE["apb"]


def _rides(route):
    return [(m.level, m.to_level) for m in route.maneuvers if m.mode.label == "take-elevator"]


def _check_levels(route, start, end):
    path = route.to_json()["path"]
    assert path[0][2] == start and path[-1][2] == end
    assert route.length_m > 0 and route.eta_s > 0


def test_ground_floor_to_third_floor_takes_the_elevator(sit_planner):
    r = sit_planner.plan("L0.1", "L3.2", avoid_stairs=True)
    assert _rides(r) == [(0.0, 3.0)]
    assert "stairs" not in r.seg_kind
    _check_levels(r, 0.0, 3.0)
    ride = next(m for m in r.maneuvers if m.mode.label == "take-elevator")
    g = sit_planner.map.graph
    assert g.nodes[ride.node]["level"] == 0.0 and g.nodes[ride.exit_node]["level"] == 3.0


def test_basement_to_top_and_back_down(sit_planner):
    up = sit_planner.plan("L-1.2", "L3.1", avoid_stairs=True)
    down = sit_planner.plan("L3.1", "L-1.2", avoid_stairs=True)
    assert _rides(up) == [(-1.0, 3.0)] and _rides(down) == [(3.0, -1.0)]
    assert up.length_m == pytest.approx(down.length_m, rel=1e-6)


def test_stairs_join_every_level_they_list(sit_planner):
    slow_lift = Planner(sit_planner.map, PlannerConfig(elevator_wait_s=600.0))
    r = slow_lift.plan("L0.1", "L3.2")
    assert _rides(r) == [] and r.seg_kind.count("stairs") == 3
    levels = sorted({lv for a, b in r.seg_levels for lv in (a, b)})
    assert levels == [0.0, 1.0, 2.0, 3.0]
    assert r.eta_s > r.length_m / slow_lift.config.walk_speed_mps  # the flights are slower than walking


def test_room_reached_only_through_another_room(sit_planner):
    r = sit_planner.plan("L2.3", "L2.1")
    g = sit_planner.map.graph
    doors = [n for n in r.nodes if "door" in g.nodes[n]]
    # out of L2.3 through the opening into L2.2, out of L2.2 through its corridor door
    assert len(doors) >= 2 and g.nodes[doors[0]]["door"] == "no"
    assert {g.edges[e].get("space") for e in r.seg_edge if g.has_edge(*e)} >= {"room", "corridor"}


def test_apb_ground_floor_to_third_floor(apb_planner):
    r = apb_planner.plan("E016", "3001", avoid_stairs=True)
    assert _rides(r) == [(0.0, 3.0)]
    _check_levels(r, 0.0, 3.0)
    assert 20 < r.length_m < 300


def test_apb_first_to_second_floor(apb_planner):
    # the issue: on this building `route --from 1001 --to 2001` gave a 0 m route on level 0
    r = apb_planner.plan("1001", "2001", avoid_stairs=True)
    assert _rides(r) == [(1.0, 2.0)]
    _check_levels(r, 1.0, 2.0)
    with_stairs = apb_planner.plan("1001", "2001")
    assert with_stairs.eta_s <= r.eta_s and with_stairs.length_m > 0


def test_apb_merged_turn_is_the_net_turn(apb_planner):
    # the audit: the stairs route 1001 -> 2001 said `turn 278 deg left`; its corners net an 82 deg right
    r = apb_planner.plan("1001", "2001")
    turns = [m for m in r.maneuvers if m.mode.label in ("turn-left", "turn-right")]
    assert turns and all(-180 < m.turn_deg <= 180 for m in turns)
    merged = [m for m in turns if m.end_m > m.at_m]
    assert [(m.mode.label, round(m.turn_deg)) for m in merged] == [("turn-right", -82)]
    assert merged[0].describe().startswith("turn 82 deg right")
