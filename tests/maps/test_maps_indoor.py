"""Simple Indoor Tagging (SIT): level values, space kinds, the walk graph through corridors, rooms
joined through their doors, elevators and stairs across levels, on a synthetic building and on a
real one (TU Dresden, Andreas-Pfitzmann-Bau, tests/data/TUD_APB_indoor.osm)."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest
from shapely.geometry import Point, Polygon

from maps import MapError, load_map, parse_levels
from maps.indoor import Space, space_kind, stack_connectors, visibility_graph
from maps.levels import feature_levels
from maps.synthetic import sit_building

APB = Path(__file__).resolve().parents[1] / "data" / "TUD_APB_indoor.osm"
FLOORS = (-1.0, 0.0, 1.0, 2.0, 3.0)
_CACHE: dict = {}


def _sit(tmp_path_factory, elevator: str = "polygon"):
    if elevator not in _CACHE:
        path = tmp_path_factory.mktemp("sit") / f"sit_{elevator}.osm"
        path.write_text(sit_building(elevator=elevator), encoding="utf-8")
        _CACHE[elevator] = load_map(path)
    return _CACHE[elevator]


@pytest.fixture(scope="module")
def sit(tmp_path_factory):
    return _sit(tmp_path_factory)


@pytest.fixture(scope="module")
def apb():
    if "apb" not in _CACHE:
        _CACHE["apb"] = load_map(APB)
    return _CACHE["apb"]


def _place(m, ref):
    return next(p for p in m.places if p.ref == ref)


def _space_edges(g, n):
    return {d.get("space") for _, _, d in g.out_edges(n, data=True)}


# -- level values -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "levels"),
    [
        ("1", (1.0,)),
        ("-1", (-1.0,)),
        ("1.5", (1.5,)),
        ("0,5", (0.5,)),  # decimal comma
        ("0;1", (0.0, 1.0)),
        ("2;0", (0.0, 2.0)),
        (" 1 ; 2 ", (1.0, 2.0)),
        ("-2;-1;0", (-2.0, -1.0, 0.0)),
        ("0-3", (0.0, 1.0, 2.0, 3.0)),  # a range, not minus three
        ("-1-3", (-1.0, 0.0, 1.0, 2.0, 3.0)),
        ("-1--3", (-3.0, -2.0, -1.0)),
        ("-3--1", (-3.0, -2.0, -1.0)),
        ("3-1", (1.0, 2.0, 3.0)),
        ("0-1;3", (0.0, 1.0, 3.0)),
        ("0.5-2", (0.5, 1.0, 2.0)),
        ("0;0.5", (0.0, 0.5)),
        ("", ()),
        (None, ()),
        ("roof", ()),
        ("1-", ()),
        ("0-100", ()),  # an implausible range is dropped, not 101 levels
        ("1;roof", (1.0,)),
    ],
)
def test_level_values(value, levels):
    assert parse_levels(value) == levels


@pytest.mark.parametrize(
    ("tags", "levels"),
    [
        ({"level": "0", "repeat_on": "1;2"}, (0.0, 1.0, 2.0)),
        ({"level": "1", "repeat_on": "2-4"}, (1.0, 2.0, 3.0, 4.0)),
        ({"repeat_on": "-1"}, (-1.0,)),
        ({"level": "0-3"}, (0.0, 1.0, 2.0, 3.0)),
        ({"level": "2", "repeat_on": "2"}, (2.0,)),
        ({}, ()),
    ],
)
def test_feature_levels_include_repeat_on(tags, levels):
    assert feature_levels(tags) == levels


@pytest.mark.parametrize(
    ("tags", "kind"),
    [
        ({"indoor": "corridor", "level": "1"}, "corridor"),
        ({"indoor": "area"}, "area"),
        ({"indoor": "room", "ref": "101"}, "room"),
        ({"indoor": "room", "highway": "elevator", "level": "0-3"}, "elevator"),
        ({"highway": "elevator", "level": "0;1"}, "elevator"),  # a closed elevator way without indoor=*
        ({"indoor": "room", "elevator": "yes"}, "elevator"),
        ({"indoor": "elevator", "level": "2"}, "elevator"),  # one floor of an elevator mapped per floor
        ({"indoor": "area", "stairs": "yes", "level": "0-3"}, "stairs"),
        ({"indoor": "room", "room": "stairs"}, "stairs"),
        ({"indoor": "wall"}, None),
        ({"indoor": "yes"}, None),
        ({"building": "yes", "elevator": "yes"}, None),  # a building with an elevator is not one
        ({"indoor": "corridor", "highway": "footway", "area": "yes"}, None),  # the ways loader's
        ({"indoor": "room", "access": "private"}, None),
        ({"indoor": "room", "access": "private", "foot": "yes"}, "room"),
    ],
)
def test_space_kind(tags, kind):
    assert space_kind(tags) == kind


# -- the visibility graph in one polygon --------------------------------------------------------------
def test_visibility_graph_goes_round_a_corner():
    ell = Polygon([(0, 0), (10, 0), (10, 10), (7, 10), (7, 3), (0, 3)])
    nodes, at, pairs = visibility_graph(ell, [(0.0, 1.5), (8.5, 10.0)])
    g = nx.Graph()
    for i, j in pairs:
        g.add_edge(i, j, w=Point(nodes[i]).distance(Point(nodes[j])))
    path = nx.shortest_path(g, at[0], at[1], weight="w")
    assert len(path) == 3  # via the one reflex corner, shrunk 0.5 m into the corridor
    cx, cy = nodes[path[1]]
    assert cx == pytest.approx(7.5, abs=1e-6) and cy == pytest.approx(2.5, abs=1e-6)
    assert all(ell.buffer(-0.49).covers(Point(nodes[k])) for k in range(len(nodes)))
    assert (at[0], at[1]) not in pairs and (at[1], at[0]) not in pairs  # the wall is in the way


def test_visibility_graph_skips_edges_through_a_third_node():
    box = Polygon([(0, 0), (20, 0), (20, 3), (0, 3)])
    nodes, at, pairs = visibility_graph(box, [(2.0, 1.5), (10.0, 1.5), (18.0, 1.5)])
    assert len(nodes) == 3 and len(pairs) == 2
    assert tuple(sorted((at[0], at[2]))) not in pairs


# -- the synthetic building ---------------------------------------------------------------------------
def test_sit_building_loads_every_floor(sit):
    g = sit.graph
    assert sit.levels == FLOORS
    assert nx.number_weakly_connected_components(g) == 1
    (lift,) = sit.elevators
    assert lift.levels == FLOORS  # level=-1-3 on the polygon: five levels, not one
    nodes = list(lift.nodes.values())
    assert all(g.has_edge(a, b) and g.edges[a, b, 0]["kind"] == "elevator" for a in nodes for b in nodes if a != b)
    stairs = {(g.nodes[u]["level"], g.nodes[v]["level"]) for u, v, d in g.edges(data=True) if d["kind"] == "stairs"}
    assert {tuple(sorted(p)) for p in stairs} == {(-1.0, 0.0), (0.0, 1.0), (1.0, 2.0), (2.0, 3.0)}
    for lv in FLOORS:  # rooms keep their level
        for k in (1, 2, 3, 4):
            assert _place(sit, f"L{lv:g}.{k}").level == lv
    assert all(d["length"] > 0 for _, _, d in g.edges(data=True) if d["kind"] == "stairs")


def test_rooms_join_the_corridor_through_their_doors(sit):
    g = sit.graph
    for lv in FLOORS:
        for k in (1, 2):
            door = _place(sit, f"L{lv:g}.{k}").node
            assert "door" in g.nodes[door] and g.nodes[door]["level"] == lv
            assert "corridor" in _space_edges(g, door)
        # L.3 is reached only through L.2: its place is the opening between them, off the corridor
        inner = _place(sit, f"L{lv:g}.3").node
        assert _space_edges(g, inner) == {"room"} and g.nodes[inner]["door"] == "no"
        # L.4 has no door: nothing was built inside it
        inside = Polygon([(20.2, 3), (26, 3), (26, 9), (20.2, 9)])
        origin = sit.to_local(51.0, 13.7)
        assert not any(
            inside.buffer(-0.1).contains(Point(d["x"] - origin[0], d["y"] - origin[1]))
            for _, d in g.nodes(data=True)
            if d["level"] == lv
        )


def test_entrance_joins_the_outdoor_footway(sit):
    g = sit.graph
    footway = [(u, v) for u, v, d in g.edges(data=True) if d.get("highway") == "footway"]
    assert footway
    u, v = footway[0]
    end = u if g.nodes[u].get("entrance") else v
    assert g.nodes[end].get("entrance") == "main" and "corridor" in _space_edges(g, end)


def test_elevator_node_inside_corridors_serves_every_floor(tmp_path_factory):
    m = _sit(tmp_path_factory, "node")
    (lift,) = m.elevators
    assert lift.id.startswith("node/") and lift.levels == FLOORS
    assert nx.number_weakly_connected_components(m.graph) == 1


def test_one_level_connectors_stack_into_a_shaft_when_they_overlap():
    from shapely.geometry import box

    def one(osm_id, connector, level, poly):
        return Space(osm_id, "room", (level,), [(1, 2, 3, 4, 1)], [True], {}, polygon=poly, connector=connector)

    lift = [one("way/2", "elevator", 1.0, box(0.2, 0, 2.2, 2)), one("way/1", "elevator", 0.0, box(0, 0, 2, 2)),
            one("way/3", "elevator", 2.0, box(0.1, 0.1, 2, 2))]  # fmt: skip
    alone = one("way/4", "elevator", 3.0, box(5, 5, 7, 7))  # no copy on another level: a room
    stairs = one("way/5", "stairs", 1.0, box(0, 0, 2, 2))  # another kind: not the elevator's
    beside = one("way/6", "elevator", 1.0, box(1.5, 0, 3.5, 2))  # overlaps way/1 by a quarter only
    room = Space("way/7", "room", (1.0,), [(1, 2, 3, 1)], [True], {}, polygon=box(0, 0, 2, 2))
    out = stack_connectors([*lift, alone, stairs, beside, room])
    (shaft,) = [s for s in out if s.kind == "elevator"]
    assert shaft.osm_id == "way/1" and shaft.levels == (0.0, 1.0, 2.0) and shaft.members == ("way/1", "way/2", "way/3")
    assert shaft.ring_levels == [(0.0,), (1.0,), (2.0,)] and shaft.polygon.equals(box(0, 0, 2, 2))
    assert [s.osm_id for s in out if s.kind == "room"] == ["way/4", "way/5", "way/6", "way/7"]


def test_an_elevator_and_stairs_mapped_per_floor_join_every_floor(tmp_path_factory):
    m = _sit(tmp_path_factory, "stacked")
    g = m.graph
    assert m.levels == FLOORS and nx.number_weakly_connected_components(g) == 1
    (lift,) = m.elevators
    assert lift.levels == FLOORS
    nodes = list(lift.nodes.values())
    assert all(g.has_edge(a, b) and g.edges[a, b, 0]["kind"] == "elevator" for a in nodes for b in nodes if a != b)
    stairs = {(g.nodes[u]["level"], g.nodes[v]["level"]) for u, v, d in g.edges(data=True) if d["kind"] == "stairs"}
    assert {tuple(sorted(p)) for p in stairs} == {(-1.0, 0.0), (0.0, 1.0), (1.0, 2.0), (2.0, 3.0)}
    for lv in FLOORS:  # each landing joins its floor's corridor (the elevator by touching it, the stairs by its door)
        landing = lift.nodes[lv]
        assert any(d["kind"] == "walk" and g.nodes[v]["level"] == lv for _, v, d in g.out_edges(landing, data=True))


def test_repeat_on_builds_the_space_on_each_level(tmp_path):
    f = tmp_path / "repeat.osm"
    pts = [(0, 0), (20, 0), (20, 3), (10, 3), (0, 3)]  # corridor, door at (10, 3) into a room above
    room = [(8, 3), (10, 3), (12, 3), (12, 8), (8, 8)]
    lines = ['<osm version="0.6">']
    ids = {}
    for i, (x, y) in enumerate(dict.fromkeys(pts + room), start=1):
        ids[(x, y)] = i
        door = '<tag k="door" v="hinged"/>' if (x, y) == (10, 3) else ""
        lines.append(f'<node id="{i}" lat="{51 + y / 111320:.8f}" lon="{13.7 + x / 70000:.8f}">{door}</node>')
    lines.append('<node id="99" lat="51.0000135" lon="13.7001"><tag k="highway" v="elevator"/>'
                 '<tag k="level" v="0;1"/></node>')  # fmt: skip

    def ring(p):
        return "".join(f'<nd ref="{ids[q]}"/>' for q in [*p, p[0]])

    lines.append(f'<way id="1">{ring(pts)}<tag k="indoor" v="corridor"/><tag k="level" v="0"/>'
                 '<tag k="repeat_on" v="1"/></way>')  # fmt: skip
    lines.append(f'<way id="2">{ring(room)}<tag k="indoor" v="room"/><tag k="level" v="0"/>'
                 '<tag k="repeat_on" v="1"/><tag k="ref" v="R"/></way></osm>')  # fmt: skip
    f.write_text("".join(lines))
    m = load_map(f)
    assert m.levels == (0.0, 1.0)
    doors = [n for n, d in m.graph.nodes(data=True) if d.get("door")]
    assert sorted(m.graph.nodes[n]["level"] for n in doors) == [0.0, 1.0]
    assert nx.number_weakly_connected_components(m.graph) == 1
    (lift,) = m.elevators
    assert lift.levels == (0.0, 1.0)


def test_closed_elevator_way_is_not_walked_along_its_outline(real_map):
    # MC Rockville: 'TA Elevator' is a closed highway=elevator way with level=0;0.5;1; it became
    # level-0 elevator edges along its outline before. Now it is an elevator polygon: its landings on
    # 0.5 and 1 have nothing walkable within 20 m, so they are left out, and no outline edge remains.
    m = real_map("MC_Rockville_campus.osm")

    def osmids(d):
        oid = d.get("osmid")
        return set(oid) if isinstance(oid, list) else {oid}

    assert not any(1249701515 in osmids(d) for _, _, d in m.graph.edges(data=True))
    assert all(len(e.levels) >= 2 for e in m.elevators)


def test_ways_based_indoor_maps_keep_their_graphs(campus, real_map):
    # corridors and areas with ways inside are left to the ways: no graph is built inside them; the
    # campus gains nothing, Berlin Hbf only a link from a door that no way reached to the way inside
    assert not any("space" in d for _, _, d in campus.graph.edges(data=True))
    berlin = real_map("Berlin_Hbf_indoor.osm").graph
    added = [d for _, _, d in berlin.edges(data=True) if "space" in d]
    assert len(added) <= 4 and all(d.get("link") for d in added)


# -- the real building: TU Dresden, Andreas-Pfitzmann-Bau ----------------------------------------------
def test_apb_loads_as_one_building_over_five_levels(apb):
    g = apb.graph
    assert apb.levels == FLOORS
    assert nx.number_weakly_connected_components(g) == 1
    assert sorted(e.id for e in apb.elevators) == ["way/870541349", "way/870541358"]
    assert all(e.levels == (0.0, 1.0, 2.0, 3.0) for e in apb.elevators)
    rooms = [p for p in apb.places if p.kind == "room"]
    assert len(rooms) > 350
    for lv in (0.0, 1.0, 2.0, 3.0):
        assert sum(p.level == lv for p in rooms) > 60
    for ref, lv in (("1001", 1.0), ("2001", 2.0), ("3001", 3.0), ("E016", 0.0)):
        assert _place(apb, ref).level == lv
    nodes_by_level = {lv: {n for n, d in g.nodes(data=True) if d["level"] == lv} for lv in apb.levels}
    assert len({_place(apb, r).node for r in ("1001", "2001", "3001")}) == 3
    assert _place(apb, "3001").node in nodes_by_level[3.0]


def test_building_without_any_way_loads(tmp_path):
    f = tmp_path / "pure.osm"
    f.write_text(sit_building((1, 2), elevator="node"), encoding="utf-8")  # no floor 0: no footway
    m = load_map(f)
    assert m.levels == (1.0, 2.0)

    def osm_ways(d):
        oid = d["osmid"]
        return [o for o in (oid if isinstance(oid, list) else [oid]) if o > 0]

    assert not any(osm_ways(d) for _, _, d in m.graph.edges(data=True))  # every edge is built by maps.indoor
    assert nx.number_weakly_connected_components(m.graph) == 1
    assert [e.levels for e in m.elevators] == [(1.0, 2.0)]


def test_rooms_without_doors_are_not_walkable(tmp_path):
    f = tmp_path / "rooms.osm"
    f.write_text(
        "<osm version='0.6'>"
        "<node id='1' lat='51.0' lon='13.7'/><node id='2' lat='51.0001' lon='13.7'/>"
        "<node id='3' lat='51.0001' lon='13.7001'/><node id='4' lat='51.0' lon='13.7001'/>"
        "<way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/><nd ref='4'/><nd ref='1'/>"
        "<tag k='indoor' v='room'/><tag k='level' v='1'/></way></osm>"
    )
    with pytest.raises(MapError, match=r"no walkable ways in .*rooms\.osm"):
        load_map(f)
