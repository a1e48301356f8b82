"""Origins and destinations in every accepted form, and every error with its message."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from core.config import ConfigError
from maps import MapError
from planner import (
    AmbiguousPlaceError,
    OffMapError,
    PlaceError,
    Planner,
    PlannerConfig,
    UnknownPlaceError,
    UnreachableError,
)


def test_place_by_name_or_ref_case_insensitive(planner):
    a = planner.resolve("vision LAB")
    b = planner.resolve("com1-02-15")
    assert a.node == b.node and a.place.name == "Vision Lab" and a.level == 2.0
    assert planner.resolve("  Seminar   Room 1 ").place.ref == "COM1-01-10"


def test_node_id_forms(planner, campus):
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    for spec in (lobby.node, f"node:{lobby.node}", f"#{lobby.node}", str(lobby.node)):
        e = planner.resolve(spec)
        assert e.node == lobby.node and e.edge is None


def test_coordinates_local_and_geographic(planner, campus):
    lab = next(p for p in campus.places if p.ref == "COM1-02-15")
    e = planner.resolve((lab.x + 0.3, lab.y + 1.0, 2))
    assert e.level == 2.0 and abs(e.x - (lab.x + 0.3)) < 1e-3 and abs(e.y - lab.y) < 1e-3 and e.edge is not None
    lat, lon = campus.to_geo(lab.x, lab.y)
    g = planner.resolve(f"{lat:.7f},{lon:.7f},2")
    assert g.level == 2.0 and abs(g.x - lab.x) < 0.05 and abs(g.y - lab.y) < 0.05
    x = planner.resolve(f"xy:{lab.x:.3f},{lab.y:.3f},2")
    assert abs(x.x - lab.x) < 0.01
    # without a level: the nearest walkable way over all levels (lowest level on a tie)
    assert planner.resolve(f"xy:{lab.x:.3f},{lab.y:.3f}").level == 1.0
    mid = planner.resolve((lab.x - 3.0, lab.y, 2))
    assert mid.node is None and mid.edge is not None and mid.along_m > 0


def test_unknown_place_suggests(planner):
    with pytest.raises(UnknownPlaceError, match=r"unknown place 'Visoin lab' on campus; did you mean: Vision Lab"):
        planner.resolve("Visoin lab")
    with pytest.raises(UnknownPlaceError, match=r"did you mean: .*COM1 Lobby"):
        planner.resolve("lobby")
    with pytest.raises(UnknownPlaceError, match=r"run `decision-nav places` to list the 34 places"):
        planner.resolve("qqqqzzzz")


def test_ambiguous_place_lists_matches(planner):
    with pytest.raises(AmbiguousPlaceError) as err:
        planner.resolve("pantry")
    msg = str(err.value)
    assert msg.startswith("ambiguous place 'pantry': 2 places match")
    assert "COM1-02-P1" in msg and "COM2-02-P1" in msg and msg.endswith("use its ref")
    assert planner.resolve("COM2-02-P1").place.name == "Pantry"


def test_off_map_and_bad_coordinates(planner):
    with pytest.raises(
        OffMapError, match=r"'xy:5000,5000' is off the map: .* m from the nearest walkable way of campus"
    ):
        planner.resolve("xy:5000,5000")
    with pytest.raises(OffMapError, match=r"off the map: \d+\.\d m .*\(limit 25 m\)"):
        planner.resolve("1.30,103.80")
    with pytest.raises(UnknownPlaceError, match=r"node 999999 is not on the walkable graph of campus"):
        planner.resolve("node:999999")
    with pytest.raises(PlaceError, match=r"empty place"):
        planner.resolve("  ")
    with pytest.raises(PlaceError, match=r"a coordinate needs \(x, y\) or \(x, y, level\)"):
        planner.resolve((1.0,))
    with pytest.raises(MapError, match=r"level 9 does not exist on campus; levels: 1, 2"):
        planner.resolve("xy:0,0,9")


def test_unreachable_without_stairs(planner):
    # COM3 has no elevator: its level 2 needs the stairs
    r = planner.plan("COM3 Lobby", "Hardware Lab")
    assert "stairs" in r.seg_kind
    with pytest.raises(UnreachableError, match=r"no route from COM3 Lobby \(level 1\) to Hardware Lab \(COM3-02-05\) "
                       r"\(level 2\) on campus without stairs \(try again allowing stairs\)"):  # fmt: skip
        planner.plan("COM3 Lobby", "Hardware Lab", avoid_stairs=True)


def test_unreachable_component(tmp_path):
    from maps import load_map

    f = tmp_path / "islands.osm"
    nodes = "".join(f"<node id='{i}' lat='1.0' lon='{103 + i * 1e-4:.4f}'/>" for i in range(1, 5))
    f.write_text(
        f"<osm version='0.6'>{nodes}"
        "<way id='1'><nd ref='1'/><nd ref='2'/><tag k='highway' v='footway'/><tag k='name' v='West'/></way>"
        "<way id='2'><nd ref='3'/><nd ref='4'/><tag k='highway' v='footway'/><tag k='name' v='East'/></way>"
        "</osm>"
    )
    m = load_map(f)
    p = Planner(m)
    with pytest.raises(UnreachableError, match=r"no route from node 1 \(level 0\) to node 4 \(level 0\) on islands$"):
        p.plan(1, 4)


def test_planner_config_is_validated():
    with pytest.raises(ConfigError, match=r"PlannerConfig.walk_speed_mps must be a positive number, got 0"):
        PlannerConfig(walk_speed_mps=0)
    with pytest.raises(ConfigError, match=r"PlannerConfig.search must be one of auto, astar, csgraph; got 'bfs'"):
        PlannerConfig(search="bfs")


def test_start_node_is_the_spec_node_or_the_nearer_end_of_its_way(planner, campus):
    """`PlaceResolver.start_node`: what `run --start` and `spot-emulator --start` start on."""
    from planner import PlaceResolver

    r = PlaceResolver(campus)
    lab = next(p for p in campus.places if p.ref == "COM1-02-15")
    assert r.start_node(None) == campus.places[0].node and r.start_node("vision lab") == lab.node
    end = r.resolve((lab.x + 0.3, lab.y + 1.0, 2))  # a point on a way, nearer one of its ends
    u, v, k = end.edge
    nearer = u if end.along_m <= campus.graph.edges[u, v, k]["length"] / 2 else v
    assert r.start_node((lab.x + 0.3, lab.y + 1.0, 2)) == nearer
    with pytest.raises(PlaceError, match="the map empty has no named places"):
        PlaceResolver(SimpleNamespace(places=(), name="empty")).start_node(None)
