"""The load report: places dropped and why, levels made only of elevator stops, disconnected pieces,
the loud warning for a map that loses most of its features, and the level rule of places."""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path

import pytest

from maps import load_map

LAT0, LON0 = 1.3, 103.8
M_PER_DEG = 111_320.0


def _ll(x: float, y: float) -> tuple[float, float]:
    return LAT0 + y / M_PER_DEG, LON0 + x / (M_PER_DEG * math.cos(math.radians(LAT0)))


def osm_file(tmp_path: Path, name: str, nodes: dict, ways: list, relations: list = ()) -> Path:
    """Write an OSM XML file: nodes {id: (x, y, tags)} in local metres, ways [(id, [refs], tags)],
    relations [(id, [(type, ref, role)], tags)]."""

    def tags(t: dict) -> str:
        return "".join(f"<tag k='{k}' v='{v}'/>" for k, v in t.items())

    out = ["<osm version='0.6'>"]
    for nid, (x, y, t) in nodes.items():
        lat, lon = _ll(x, y)
        out.append(f"<node id='{nid}' lat='{lat:.9f}' lon='{lon:.9f}'>{tags(t)}</node>")
    for wid, refs, t in ways:
        out.append(f"<way id='{wid}'>" + "".join(f"<nd ref='{r}'/>" for r in refs) + tags(t) + "</way>")
    for rid, members, t in relations:
        mem = "".join(f"<member type='{ty}' ref='{r}' role='{role}'/>" for ty, r, role in members)
        out.append(f"<relation id='{rid}'>{mem}{tags(t)}</relation>")
    out.append("</osm>")
    path = tmp_path / name
    path.write_text("".join(out), encoding="utf-8")
    return path


def _footway(level: str | None = "0") -> dict:
    return {"highway": "footway"} | ({"level": level} if level is not None else {})


def _base_nodes() -> dict:
    """A 100 m footway along y = 0 (nodes 1-3)."""
    return {1: (0.0, 0.0, {}), 2: (50.0, 0.0, {}), 3: (100.0, 0.0, {})}


def test_place_too_far_is_dropped_with_its_distance(tmp_path):
    nodes = _base_nodes() | {
        10: (100.0, 29.0, {"name": "Kiosk", "amenity": "kiosk"}),  # the footway's middle node is simplified away:
        11: (0.0, 31.0, {"name": "Café", "amenity": "cafe"}),  # places snap to its end nodes
    }
    m = load_map(osm_file(tmp_path, "far.osm", nodes, [(100, [1, 2, 3], _footway())]))
    assert [p.name for p in m.places] == ["Kiosk"]
    (drop,) = m.report.dropped
    assert drop.label == "Café" and drop.osm_id == "node/11" and drop.kind == "too far"
    assert re.fullmatch(r"30\.\d m from the nearest walkable node of level 0 \(limit 30 m\)", drop.reason)
    assert any("1 place(s) dropped, too far: Café (node/11): 30." in w for w in m.report.warnings())


def test_multipolygon_room_is_a_place(tmp_path):
    # the audit: a multipolygon room was dropped as "unsupported"
    nodes = _base_nodes() | {20: (0.0, 2.0, {}), 21: (20.0, 2.0, {}), 22: (20.0, 10.0, {}), 23: (0.0, 10.0, {})}
    ways = [(100, [1, 2, 3], _footway()), (200, [20, 21, 22, 23, 20], {})]
    rel = [(300, [("way", 200, "outer")], {"type": "multipolygon", "indoor": "room", "name": "Room 7"})]
    m = load_map(osm_file(tmp_path, "mp.osm", nodes, ways, rel))
    assert m.report.dropped == [] and m.report.osm_relations == 1
    (room,) = m.places
    assert (room.name, room.kind, room.level, room.osm_id, room.node) == ("Room 7", "room", 0.0, "relation/300", 1)
    assert any(kind == "room" and poly.area == pytest.approx(160.0, rel=0.02) for _, poly, kind in m.areas)


def test_multipolygon_with_a_hole_split_ring_and_level(tmp_path):
    # a ring-shaped room on level 1 (outer 40 x 40 in two ways, a 20 x 20 hole round its centroid), a
    # level-1 corridor along its south side and a level-0 footway below: the room snaps on level 1
    nodes = {
        1: (30.0, -5.0, {}), 2: (70.0, -5.0, {}), 3: (30.0, -4.0, {}), 4: (70.0, -4.0, {}),
        20: (30.0, 0.0, {}), 21: (70.0, 0.0, {}), 22: (70.0, 40.0, {}), 23: (30.0, 40.0, {}),
        30: (40.0, 10.0, {}), 31: (60.0, 10.0, {}), 32: (60.0, 30.0, {}), 33: (40.0, 30.0, {}),
    }  # fmt: skip
    ways = [
        (100, [1, 2], _footway("0")), (101, [3, 4], _footway("1")),
        (200, [20, 21, 22], {}), (201, [22, 23, 20], {}), (202, [30, 31, 32, 33, 30], {}),
    ]  # fmt: skip
    members = [("way", 200, "outer"), ("way", 201, "outer"), ("way", 202, "inner")]
    rel = [
        (300, members, {"type": "multipolygon", "indoor": "room", "level": "1", "name": "Ring", "ref": "R1"}),
        (301, [("way", 999, "outer")], {"type": "multipolygon", "building": "yes", "name": "Cut Off"}),
        (302, [("way", 100, "outer")], {"type": "building", "name": "Parts"}),
    ]
    m = load_map(osm_file(tmp_path, "ring.osm", nodes, ways, rel))
    (ring,) = [p for p in m.places if p.osm_id == "relation/300"]
    assert (ring.label, ring.level, m.graph.nodes[ring.node]["level"]) == ("Ring (R1)", 1.0, 1.0)
    # the room as drawn: the outer ring closed over two ways, less the hole, on level 1
    (room,) = [(lv, poly) for lv, poly, kind in m.areas if kind == "room"]
    assert room[0] == 1.0 and room[1].area == pytest.approx(1600.0 - 400.0, rel=0.02)
    drops = {d.osm_id: d for d in m.report.dropped}
    assert (
        drops["relation/301"].kind == "broken"
        and "1 member way(s) missing from the file" in drops["relation/301"].reason
    )
    assert drops["relation/302"].kind == "unsupported" and "building relation" in drops["relation/302"].reason


def test_level_of_elevator_stubs_is_left_out(tmp_path, caplog):
    # the only level-1 features are two elevator nodes tagged level=0;1 on a level-0 footway
    nodes = _base_nodes() | {
        1: (0.0, 0.0, {"highway": "elevator", "level": "0;1"}),
        3: (100.0, 0.0, {"highway": "elevator", "level": "0;1"}),
    }
    with caplog.at_level(logging.WARNING, logger="maps"):
        m = load_map(osm_file(tmp_path, "stubs.osm", nodes, [(100, [1, 2, 3], _footway())]))
    assert m.levels == (0.0,) and m.elevators == ()
    assert all(d["kind"] != "elevator" for _, _, d in m.graph.edges(data=True))
    (lv,) = m.report.left_out_levels
    assert lv.level == 1.0 and lv.reason.startswith("only elevator stops (node/1, node/3)")
    assert "level 1 left out: only elevator stops" in caplog.text
    m.corridors(0)  # the emulator's walkable area exists on every level the map lists


def test_elevator_with_a_walkable_level_is_kept(tmp_path):
    nodes = _base_nodes() | {
        1: (0.0, 0.0, {"highway": "elevator", "level": "0;1"}),
        4: (0.0, 5.0, {}),
        5: (30.0, 5.0, {"name": "Office", "level": "1"}),
    }
    ways = [(100, [1, 2, 3], _footway()), (101, [4, 5], {"highway": "corridor", "level": "1"})]
    m = load_map(osm_file(tmp_path, "lift.osm", nodes, ways))
    assert m.levels == (0.0, 1.0) and len(m.elevators) == 1 and m.elevators[0].levels == (0.0, 1.0)
    assert m.report.left_out_levels == []
    office = next(p for p in m.places if p.name == "Office")
    assert office.level == 1.0


@pytest.mark.parametrize("far_corridor", [False, True])
def test_level_1_node_never_moves_to_level_0(tmp_path, far_corridor):
    """A `level=1` place next to a level-0 footway: dropped whether or not level 1 exists elsewhere."""
    nodes = _base_nodes() | {10: (0.0, 5.0, {"name": "Upstairs Desk", "level": "1"})}
    ways = [(100, [1, 2, 3], _footway())]
    if far_corridor:  # an unrelated level-1 corridor 200 m away creates level 1
        nodes |= {30: (0.0, 200.0, {}), 31: (40.0, 200.0, {})}
        ways.append((101, [30, 31], {"highway": "corridor", "level": "1"}))
    m = load_map(osm_file(tmp_path, "lv.osm", nodes, ways))
    assert not [p for p in m.places if p.name == "Upstairs Desk"]
    (drop,) = m.report.dropped
    if far_corridor:
        assert drop.kind == "too far" and drop.reason.endswith("of level 1 (limit 30 m)")
    else:
        assert drop.kind == "no walkable level" and drop.reason == "level 1 has nothing walkable on this map"


def test_level_1_node_snaps_to_level_1_when_it_is_near(tmp_path):
    nodes = _base_nodes() | {10: (0.0, 5.0, {"name": "Upstairs Desk", "level": "1"}),
                             30: (0.0, 8.0, {}), 31: (100.0, 8.0, {})}  # fmt: skip
    ways = [(100, [1, 2, 3], _footway()), (101, [30, 31], {"highway": "corridor", "level": "1"})]
    m = load_map(osm_file(tmp_path, "lv2.osm", nodes, ways))
    (desk,) = [p for p in m.places if p.name == "Upstairs Desk"]
    assert desk.level == 1.0 and m.graph.nodes[desk.node]["level"] == 1.0


def test_untagged_place_snaps_to_any_level(tmp_path):
    nodes = _base_nodes() | {10: (0.0, 5.0, {"name": "Fountain"})}
    m = load_map(osm_file(tmp_path, "untagged.osm", nodes, [(100, [1, 2, 3], _footway("2"))]))
    assert [(p.name, p.level) for p in m.places] == [("Fountain", 2.0)]


def test_disconnected_pieces_are_sized(tmp_path):
    nodes = _base_nodes() | {4: (0.0, 100.0, {}), 5: (20.0, 100.0, {})}
    ways = [(100, [1, 2, 3], _footway()), (101, [4, 5], _footway())]
    m = load_map(osm_file(tmp_path, "islands.osm", nodes, ways))
    pieces = m.report.pieces
    assert len(pieces) == 2
    assert sorted(round(p.length_m) for p in pieces) == [20, 100]
    (w,) = [w for w in m.report.warnings() if "disconnected" in w]
    assert "2 disconnected pieces" in w and "100 m on level 0" in w and "20 m on level 0" in w


def test_warnings_are_counted_not_one_per_place(tmp_path, caplog):
    nodes = _base_nodes() | {10 + i: (10.0 * i, 60.0, {"name": f"Stall {i}"}) for i in range(6)}
    with caplog.at_level(logging.WARNING, logger="maps"):
        m = load_map(osm_file(tmp_path, "stalls.osm", nodes, [(100, [1, 2, 3], _footway())]))
    assert len(m.report.dropped) == 6
    lines = [r.getMessage() for r in caplog.records if "dropped" in r.getMessage()]
    assert len(lines) == 1 and lines[0].startswith("stalls: 6 place(s) dropped, too far:")
    assert lines[0].endswith("; and 3 more")


def test_map_that_loses_most_features_says_so_loudly(tmp_path, caplog):
    # indoor rooms and corridors mapped as areas with no walkable way through them
    nodes = _base_nodes()
    ways = [(100, [1, 2, 3], _footway())]
    for i in range(6):
        base = 1000 + 10 * i
        x0 = 20.0 * i
        nodes |= {base: (x0, 10.0, {}), base + 1: (x0 + 15, 10.0, {}), base + 2: (x0 + 15, 25.0, {}),
                  base + 3: (x0, 25.0, {})}  # fmt: skip
        ways.append((200 + i, [base, base + 1, base + 2, base + 3, base], {"indoor": "corridor", "level": "1"}))
    with caplog.at_level(logging.WARNING, logger="maps"):
        m = load_map(osm_file(tmp_path, "indoor.osm", nodes, ways))
    r = m.report
    assert r.features == 7 and r.features_used == 1 and r.lost_share > 0.8
    first = r.warnings()[0]
    assert first.startswith("MOST OF THE MAP IS UNUSED: indoor uses 1 of its 7 mapped features (86 % lost)")
    assert "MOST OF THE MAP IS UNUSED" in caplog.text


def test_bundled_campus_report_is_clean(campus):
    r = campus.report
    assert r.places == 34 and r.dropped == [] and r.left_out_levels == [] and len(r.pieces) == 1
    assert r.features_used == r.features and r.warnings() == []
    assert r.levels == campus.levels


def test_real_maps_report(real_map):
    m = real_map("Berlin_Hbf_indoor.osm")
    r = m.report
    assert set(r.dropped_counts()) <= {"too far", "unsupported", "no walkable level", "broken"}
    # its multipolygons (the station building, the level-0 and level-1 concourses) are places
    relations = {p.name: p for p in m.places if p.osm_id.startswith("relation/")}
    assert {"Berlin Hauptbahnhof", "Eingangsebene", "Zwischenebene Oben"} <= set(relations)
    assert relations["Zwischenebene Oben"].level == 1.0 and relations["Eingangsebene"].building == "Berlin Hauptbahnhof"
    assert not any(d.osm_id.startswith("relation/") for d in r.dropped)
    # every level the map lists has walkable area (no level made of elevator stops only)
    for lv in m.levels:
        assert not m.corridors(lv).is_empty, lv
    assert all(lv.level not in m.levels for lv in r.left_out_levels)


def test_real_map_multipolygon_places(real_map):
    # the audit: TUD's Foyer and Rockville's school building (multipolygons) were dropped as "unsupported"
    tud = real_map("TUD_APB_indoor.osm")
    (foyer,) = [p for p in tud.places if p.ref == "E100"]
    assert (foyer.label, foyer.osm_id, foyer.level, foyer.building) == (
        "Foyer (E100)",
        "relation/11878686",
        0.0,
        "Andreas-Pfitzmann-Bau",
    )
    (cut,) = [d for d in tud.report.dropped if d.osm_id == "relation/3614878"]  # none of its ways in the extract
    assert cut.kind == "broken" and "missing from the file" in cut.reason
    rockville = real_map("MC_Rockville_campus.osm")
    assert any(p.osm_id == "relation/2097013" and p.kind == "building" for p in rockville.places)


def test_place_near_a_long_way_gets_a_node_on_it(tmp_path):
    """No node within the limit (the footway's middle node is simplified away), the way itself 20 m away."""
    nodes = _base_nodes() | {10: (60.0, 20.0, {"name": "Food Truck", "amenity": "fast_food"})}
    m = load_map(osm_file(tmp_path, "truck.osm", nodes, [(100, [1, 2, 3], _footway())]))
    (truck,) = m.places
    assert truck.name == "Food Truck" and m.report.dropped == []
    g = m.graph
    west, east = g.nodes[1], g.nodes[3]  # local metres are around the map centre
    assert truck.x - west["x"] == pytest.approx(60.0, abs=0.5) and truck.y == pytest.approx(west["y"], abs=0.5)
    assert east["x"] - truck.x == pytest.approx(40.0, abs=0.5)
    assert g.degree(truck.node) == 4  # in and out on both sides
    total = sum(d["length"] for _, _, d in g.edges(data=True)) / 2
    assert total == pytest.approx(100.0, abs=0.1)
    lat, lon = m.to_geo(truck.x, truck.y)
    assert (g.nodes[truck.node]["lat"], g.nodes[truck.node]["lon"]) == pytest.approx((lat, lon), abs=1e-7)
    from planner import Planner

    p = Planner(m)
    assert p.plan(1, "food truck").length_m == pytest.approx(60.0, abs=0.5)
    assert p.plan("Food Truck", 3).length_m == pytest.approx(40.0, abs=0.5)
