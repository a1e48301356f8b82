"""The bundled campus map and the loader: content, real maps, geometry queries, error messages."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import networkx as nx
import pytest

from core.config import ConfigError
from maps import MapConfig, MapError, bundled_map_path, load_map, parse_levels
from maps.draw_campus import draw
from maps.loader import WALKABLE_HIGHWAYS

REAL_MAPS = ("West-Oakland.osm.bz2", "MC_Rockville_campus.osm", "Berlin_Hbf_indoor.osm")


def _neighbours(g, n):
    return (set(g.successors(n)) | set(g.predecessors(n))) - {n}


# -- the bundled campus map ---------------------------------------------------------------------------
def test_bundled_map_is_the_drawn_one():
    assert bundled_map_path().read_text(encoding="utf-8") == draw().xml(), "run `python -m maps.draw_campus`"


def test_campus_has_the_required_content(campus):
    g = campus.graph
    assert campus.levels == (1.0, 2.0)
    buildings = [p for p in campus.places if p.kind == "building"]
    assert {p.name for p in buildings} == {"COM1", "COM2", "COM3"}
    kinds = Counter(d["kind"] for _, _, d in g.edges(data=True))
    assert kinds["stairs"] >= 6 and kinds["elevator"] >= 4 and kinds["walk"] > 50
    junctions = [n for n in g if len(_neighbours(g, n)) >= 3]
    tees = [n for n in junctions if len(_neighbours(g, n)) == 3]
    crosses = [n for n in junctions if len(_neighbours(g, n)) >= 4]
    assert len(junctions) >= 8 and len(tees) >= 4 and len(crosses) >= 2
    # two elevators: the node form (highway=elevator, level=1;2) and the way form
    assert sorted(e.id.split("/")[0] for e in campus.elevators) == ["node", "way"]
    for e in campus.elevators:
        assert e.levels == (1.0, 2.0)
        a, b = e.nodes[1.0], e.nodes[2.0]
        assert g.has_edge(a, b) and g.has_edge(b, a)
        assert g.nodes[a]["level"] == 1.0 and g.nodes[b]["level"] == 2.0
    # named places on every level, rooms with refs, labs, lobbies, elevator halls
    for lv in campus.levels:
        kinds_here = {p.kind for p in campus.places if p.level == lv}
        assert {"lab", "elevator_hall"} <= kinds_here, (lv, kinds_here)
        assert any(p.ref for p in campus.places if p.level == lv and p.kind in ("room", "lab"))
    assert any(p.kind == "lobby" for p in campus.places)
    # two levels in at least two buildings, reachable from each other within each building
    for building in ("COM1", "COM2", "COM3"):
        levels = {p.level for p in campus.places if p.ref and p.ref.startswith(building)}
        assert levels == {1.0, 2.0}, building
    # widths and levels are numbers on every edge; the graph is one component
    for _, _, d in g.edges(data=True):
        assert d["width"] > 0 and d["length"] >= 0 and isinstance(d["level"], float)
    assert nx.number_weakly_connected_components(g) == 1


def test_campus_is_placed_near_the_school_of_computing(campus):
    lats = [d["lat"] for _, d in campus.graph.nodes(data=True)]
    lons = [d["lon"] for _, d in campus.graph.nodes(data=True)]
    assert abs(sum(lats) / len(lats) - 1.2949) < 0.001 and abs(sum(lons) / len(lons) - 103.7737) < 0.001
    _n, d = next(iter(campus.graph.nodes(data=True)))
    x, y = campus.to_local(d["lat"], d["lon"])
    assert math.hypot(x - d["x"], y - d["y"]) < 0.01
    lat, lon = campus.to_geo(d["x"], d["y"])
    assert abs(lat - d["lat"]) < 1e-7 and abs(lon - d["lon"]) < 1e-7


def test_corridors_and_nearest_walkable(campus):
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    area1, area2 = campus.corridors(1), campus.corridors(2)
    assert area1.area > area2.area > 100  # level 1 also has the outdoor footways
    from shapely.geometry import Point

    assert area1.contains(Point(lobby.x, lobby.y))
    near = campus.nearest_walkable(lobby.x + 0.7, lobby.y + 0.4, 1)
    assert near.distance_m == pytest.approx(0.4, abs=1e-6)
    u, v, k = near.edge
    assert campus.graph.has_edge(u, v, k)
    assert 0 <= near.along_m <= campus.graph.edges[u, v, k]["length"] + 1e-9
    far = campus.nearest_walkable(lobby.x, lobby.y - 500, None)
    assert far.distance_m > 400



def test_node_pose(campus):
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    x, y, yaw, level = campus.node_pose(lobby.node)
    assert (x, y, level) == (lobby.x, lobby.y, lobby.level)
    g = campus.graph
    ahead = next(v for v in g.successors(lobby.node) if g.nodes[v]["level"] == level)
    assert yaw == pytest.approx(math.atan2(g.nodes[ahead]["y"] - y, g.nodes[ahead]["x"] - x))
    with pytest.raises(MapError, match=r"map campus: no node -1"):
        campus.node_pose(-1)

def test_parse_levels():
    assert parse_levels("1") == (1.0,)
    assert parse_levels("1;2") == (1.0, 2.0)
    assert parse_levels("-2;-1;0") == (-2.0, -1.0, 0.0)
    assert parse_levels("0,5") == (0.5,)
    assert parse_levels("0-2") == (0.0, 1.0, 2.0)
    assert parse_levels("2;0") == (0.0, 2.0)
    assert parse_levels(None) == () and parse_levels("roof") == ()


# -- the three real maps ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", REAL_MAPS)
def test_real_maps_load(real_map, name):
    m = real_map(name)
    if name == "West-Oakland.osm.bz2":  # streets without sidewalk tags: the default profile keeps a few footways
        m = load_map(m.path, MapConfig(walkable_highways=WALKABLE_HIGHWAYS))  # the old flat set walks the streets
    g = m.graph
    assert g.number_of_nodes() > 40 and g.number_of_edges() > 100
    highways = {d.get("highway") for _, _, d in g.edges(data=True)}
    assert not highways & {None, "motorway", "construction"}
    for _, d in g.nodes(data=True):
        assert {"x", "y", "level", "lat", "lon"} <= set(d)
    assert max(abs(d["x"]) for _, d in g.nodes(data=True)) < 5000  # metres around the map centre
    assert m.places


def test_berlin_elevator_nodes_link_their_levels(real_map):
    m = real_map("Berlin_Hbf_indoor.osm")
    assert len(m.levels) >= 5
    multi = [e for e in m.elevators if len(e.levels) >= 3]
    assert multi, "the 5-level elevators of Berlin Hbf must serve several levels"
    e = multi[0]
    nodes = list(e.nodes.values())
    assert all(m.graph.has_edge(a, b) for a in nodes for b in nodes if a != b)
    assert sum(1 for _, _, d in m.graph.edges(data=True) if d["kind"] == "stairs") > 50


# -- error messages -----------------------------------------------------------------------------------
def test_missing_file():
    with pytest.raises(MapError, match=r"map file not found: .*nowhere\.osm"):
        load_map("/nowhere.osm")


def test_broken_xml(tmp_path: Path):
    bad = tmp_path / "bad.osm"
    bad.write_text("<osm><node id='1' lat='1' lon='2'></osm>")
    with pytest.raises(MapError, match=r"broken OSM XML in .*bad\.osm"):
        load_map(bad)
    html = tmp_path / "page.osm"
    html.write_text("<html></html>")
    with pytest.raises(MapError, match=r"not OSM XML: root element is <html>"):
        load_map(html)


def test_no_walkable_ways(tmp_path: Path):
    f = tmp_path / "walls.osm"
    f.write_text(
        "<osm version='0.6'>"
        "<node id='1' lat='1.0' lon='103.0'/><node id='2' lat='1.0001' lon='103.0'/>"
        "<node id='3' lat='1.0001' lon='103.0001'/>"
        "<way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/><nd ref='1'/><tag k='building' v='yes'/></way>"
        "<way id='11'><nd ref='1'/><nd ref='3'/><tag k='highway' v='motorway'/></way>"
        "</osm>"
    )
    with pytest.raises(MapError, match=r"no walkable ways in .*walls\.osm: 2 ways, highway values found: motorway"):
        load_map(f)


def test_level_that_does_not_exist(campus):
    with pytest.raises(MapError, match=r"level 7 does not exist on campus; levels: 1, 2"):
        campus.corridors(7)
    with pytest.raises(MapError, match=r"level 3 does not exist"):
        campus.nearest_walkable(0, 0, 3)
    with pytest.raises(MapError, match=r"level 'top' is not a number"):
        campus.check_level("top")


def test_map_config_is_validated():
    with pytest.raises(ConfigError, match=r"MapConfig.place_snap_m must be >= 0, got -1"):
        MapConfig(place_snap_m=-1)
    with pytest.raises(ConfigError, match=r"walkable_highways must not be empty"):
        MapConfig(walkable_highways=())
