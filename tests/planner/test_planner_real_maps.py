"""Every real map the tests use (the OpenStreetMap extracts committed in tests/data, their sources and ODbL
attribution in its README; ../shared/maps, when there, may add others): it loads with its load report,
`decision-nav places` lists its places, and a route joins two of them. Each building mapped in Simple
Indoor Tagging routes from a ground-floor room to an upper-floor room with a take-elevator between the
right levels (the synthetic SIT buildings: test_planner_indoor.py)."""

from __future__ import annotations

import collections
import json
import math
from pathlib import Path

import networkx as nx
import pytest

from maps.report import MOST_LOST
from planner import Planner

DATA = Path(__file__).resolve().parents[1] / "data"
# the committed maps by kind (issue 26: at least two outdoor campuses and two SIT buildings of several floors)
KINDS = {
    "West-Oakland": "streets",
    "MC_Rockville_campus": "campus",
    "JKU_Linz_campus": "campus",
    "Berlin_Hbf_indoor": "station",
    "TUD_APB_indoor": "sit",
    "RWTH_Aachen_PLT_indoor": "sit",
}
# per SIT building: a ground-floor room, an upper-floor room, the levels of the elevator ride between them
SIT_RIDES = {
    "TUD_APB_indoor": ("E016", "3001", (0.0, 3.0)),
    "RWTH_Aachen_PLT_indoor": ("001", "301", (0.0, 3.0)),
}
_PLANNERS: dict = {}


def _name(path: Path) -> str:
    return path.name.split(".")[0]


def _planner(m) -> Planner:
    if m.name not in _PLANNERS:
        _PLANNERS[m.name] = Planner(m)
    return _PLANNERS[m.name]


def _two_places(m):
    """Two places of the largest piece on its busiest level: the first there and the farthest from it."""
    piece = max(nx.weakly_connected_components(m.graph), key=len)
    inside = [p for p in m.places if p.node in piece]
    level = collections.Counter(p.level for p in inside).most_common(1)[0][0]
    a = next(p for p in inside if p.level == level)
    b = max((p for p in inside if p.level == level), key=lambda p: math.hypot(p.x - a.x, p.y - a.y))
    return a, b


def test_the_committed_maps_are_in_the_repository_with_their_attribution():
    files = sorted(DATA.glob("*.osm*"))
    assert {_name(p) for p in files} == set(KINDS)
    kinds = collections.Counter(KINDS.values())
    assert kinds["campus"] >= 2 and kinds["sit"] >= 2
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    assert "OpenStreetMap contributors" in readme and "Open Database License (ODbL)" in readme
    rows = {line.split("|")[1].strip(): line for line in readme.splitlines() if line.startswith("| ")}
    for p in files:
        assert p.name in rows, f"tests/data/README.md has no row for {p.name}"
        assert "/" in rows[p.name].split("|")[3], f"{p.name}: the row names no source repository and path"
        assert p.stat().st_size < 2_000_000, p.name  # a clean clone stays small (compress with bz2)


def test_a_real_map_loads_with_its_load_report(real_map_path, load_committed):
    m = load_committed(real_map_path)
    r = m.report
    assert m.name == r.map_name == _name(real_map_path)
    assert r.osm_nodes > 0 and r.walkable_ways > 0 and r.features_used > 0 and r.places == len(m.places)
    assert r.levels == m.levels and m.graph.number_of_edges() > 0
    assert sum(p.nodes for p in r.pieces) == m.graph.number_of_nodes()
    assert any(w.startswith("MOST OF THE MAP") for w in r.warnings()) == (r.lost_share > MOST_LOST)
    if KINDS.get(m.name) != "streets":  # West Oakland's streets have no sidewalk tags: the spot profile skips them
        assert r.lost_share <= MOST_LOST
    doc = json.loads(json.dumps(r.to_json()))
    assert doc["map"] == m.name and doc["warnings"] == r.warnings()
    if KINDS.get(m.name) == "sit":  # one building: its largest piece reaches every floor
        assert len(m.levels) >= 4 and r.pieces[0].levels == m.levels
        assert all(len(e.levels) >= 4 for e in m.elevators) and m.elevators


def test_places_lists_the_places_of_a_real_map(real_map_path, load_committed, capsys, monkeypatch):
    import maps
    from stack.cli import main

    monkeypatch.setattr(maps, "load_map", lambda path=None, config=None: load_committed(Path(path)))
    m = load_committed(real_map_path)
    assert main(["places", "--map", str(real_map_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{len(m.places)} places on {m.name} (levels ")
    assert main(["places", "--map", str(real_map_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["map"] == m.name and doc["levels"] == list(m.levels)
    assert doc["places"] and len(doc["places"]) == doc["load_report"]["places"] == len(m.places)
    assert all(m.graph.nodes[p["node"]]["level"] == p["level"] for p in doc["places"])


def test_a_route_joins_two_places_of_a_real_map(real_map_path, load_committed):
    m = load_committed(real_map_path)
    a, b = _two_places(m)
    r = _planner(m).plan(a.node, b.node)
    assert r.length_m > 0 and r.eta_s > 0
    (x0, y0, l0), (x1, y1, l1) = r.polyline[0], r.polyline[-1]
    assert (round(x0, 6), round(y0, 6), l0) == (round(a.x, 6), round(a.y, 6), a.level)
    assert (round(x1, 6), round(y1, 6), l1) == (round(b.x, 6), round(b.y, 6), b.level)
    assert r.length_m >= math.hypot(b.x - a.x, b.y - a.y) - 1e-6
    assert [mv.at_m for mv in r.maneuvers] == sorted(mv.at_m for mv in r.maneuvers)
    back = _planner(m).plan(b.node, a.node)
    assert back.length_m == pytest.approx(r.length_m, rel=0.05)


@pytest.mark.parametrize("name", sorted(SIT_RIDES))
def test_a_sit_building_routes_ground_floor_to_upper_floor_by_elevator(name, real_map):
    m = real_map(f"{name}.osm")
    start, goal, (lo, hi) = SIT_RIDES[name]
    p = _planner(m)
    a, b = p.resolver.find_place(start), p.resolver.find_place(goal)
    assert (a.kind, a.level, b.kind, b.level) == ("room", lo, "room", hi)
    r = p.plan(start, goal, avoid_stairs=True)
    rides = [mv for mv in r.maneuvers if mv.mode.label == "take-elevator"]
    assert [(mv.level, mv.to_level) for mv in rides] == [(lo, hi)]
    g = m.graph
    assert g.nodes[rides[0].node]["level"] == lo and g.nodes[rides[0].exit_node]["level"] == hi
    assert g.nodes[rides[0].node].get("elevator") == g.nodes[rides[0].exit_node].get("elevator")
    assert "stairs" not in r.seg_kind
    path = r.to_json()["path"]
    assert path[0][2] == lo and path[-1][2] == hi and r.length_m > 5
    assert p.plan(start, goal).eta_s <= r.eta_s  # stairs allowed: never slower
