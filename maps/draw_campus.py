"""Draws the bundled campus map (maps/data/campus.osm) as OSM XML. Run: `python -m maps.draw_campus`.

The layout is the project's own (three buildings COM1-COM3, levels 1 and 2, joined by outdoor
footways), placed on the NUS Kent Ridge campus near the School of Computing. Coordinates are
drawn in local metres (x east, y north) and written as WGS84.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

CENTER_LAT, CENTER_LON = 1.2949, 103.7737
_LOCAL_CENTER = (72.0, 33.0)  # the local point placed at CENTER
_M_PER_DEG = 111_320.0


class Drawer:
    """Collects nodes (deduplicated by position and level) and ways, then writes OSM XML."""

    def __init__(self) -> None:
        self.nodes: dict[object, tuple[int, float, float, dict[str, str]]] = {}
        self.ways: list[tuple[int, list[int], dict[str, str]]] = []
        self._next_node, self._next_way = 1, 1

    def node(self, x: float, y: float, level: object = 1, tags: dict[str, str] | None = None) -> int:
        """The id of the node at (x, y) on `level` (created on first use); `tags` are merged in."""
        key = (round(x, 3), round(y, 3), level)
        if key not in self.nodes:
            self.nodes[key] = (self._next_node, x, y, {})
            self._next_node += 1
        nid, _, _, old = self.nodes[key]
        if tags:
            old.update(tags)
        return nid

    def way(self, pts: list, tags: dict[str, str], level: object = None) -> int:
        """A way through `pts` ((x, y) on `level`, or (x, y, level)); returns its id."""
        ids = []
        for p in pts:
            ids.append(self.node(p[0], p[1], p[2]) if len(p) == 3 else self.node(p[0], p[1], level))
        wid = self._next_way
        self._next_way += 1
        self.ways.append((wid, ids, dict(tags)))
        return wid

    def area(self, pts: list, tags: dict[str, str], level: object) -> int:
        """A closed way (room, building) through `pts` on `level`."""
        return self.way([*pts, pts[0]], tags, level)

    def xml(self) -> str:
        """The OSM XML document."""
        lat0 = CENTER_LAT - _LOCAL_CENTER[1] / _M_PER_DEG
        lon0 = CENTER_LON - _LOCAL_CENTER[0] / (_M_PER_DEG * math.cos(math.radians(CENTER_LAT)))
        out = [
            "<?xml version='1.0' encoding='UTF-8'?>",
            '<osm version="0.6" generator="decision-nav maps.draw_campus">',
            "  <!-- Crude campus map drawn by the decision-nav project (layout ours), placed near the NUS",
            "       School of Computing. Regenerate with `python -m maps.draw_campus`. -->",
        ]
        for nid, x, y, tags in sorted(self.nodes.values()):
            lat = lat0 + y / _M_PER_DEG
            lon = lon0 + x / (_M_PER_DEG * math.cos(math.radians(CENTER_LAT)))
            head = f'  <node id="{nid}" lat="{lat:.8f}" lon="{lon:.8f}" version="1"'
            if not tags:
                out.append(head + "/>")
                continue
            out.append(head + ">")
            out += [f"    <tag k={quoteattr(k)} v={quoteattr(v)}/>" for k, v in sorted(tags.items())]
            out.append("  </node>")
        for wid, ids, tags in self.ways:
            out.append(f'  <way id="{wid}" version="1">')
            out += [f'    <nd ref="{n}"/>' for n in ids]
            out += [f"    <tag k={quoteattr(k)} v={quoteattr(v)}/>" for k, v in sorted(tags.items())]
            out.append("  </way>")
        out.append("</osm>")
        return "\n".join(out) + "\n"


def corridor(d: Drawer, pts: list, level: int, name: str, width: float = 2.4) -> None:
    d.way(pts, {"highway": "corridor", "indoor": "corridor", "level": str(level), "width": f"{width:g}",
                "name": name}, level)  # fmt: skip


def room(d: Drawer, pts: list, level: int, name: str, ref: str, door: tuple, kind: str | None = None) -> None:
    """A room area; `door` is the corridor node (x, y) that is its door."""
    d.node(door[0], door[1], level, {"door": "hinged"})
    tags = {"indoor": "room", "level": str(level), "name": name, "ref": ref}
    if kind:
        tags["room"] = kind
    d.area(pts, tags, level)


def footway(d: Drawer, pts: list, name: str | None = None) -> None:
    tags = {"highway": "footway", "level": "1", "width": "3"}
    if name:
        tags["name"] = name
    d.way(pts, tags, 1)


def draw() -> Drawer:
    """The whole campus."""
    d = Drawer()
    # ---------------- COM1: x 0..60, y 0..24; node-form elevator, east stairs ----------------
    d.area([(0, 0), (20, 0), (60, 0), (60, 24), (0, 24), (0, 10)],
           {"building": "university", "name": "COM1", "building:levels": "2"}, 1)  # fmt: skip
    d.node(0, 10, 1, {"entrance": "main", "door": "automatic"})
    d.node(20, 0, 1, {"entrance": "yes", "door": "hinged"})
    d.node(30, 16, "E1", {"highway": "elevator", "level": "1;2", "indoor": "yes"})
    for lv in (1, 2):
        west = [(0, 10)] if lv == 1 else [(2, 10)]
        east = [(52, 10)] if lv == 1 else [(52, 10), (58, 10)]
        corridor(
            d, [*west, (4, 10), (10, 10), (20, 10), (30, 10), (40, 10), (48, 10), *east], lv, f"COM1 L{lv} Corridor"
        )
        south = (20, 0) if lv == 1 else (20, 2)
        corridor(d, [south, (20, 10), (20, 18)], lv, f"COM1 L{lv} West Wing")
        corridor(d, [(40, 10), (40, 18)], lv, f"COM1 L{lv} North Wing", width=2.0)
        d.way([(30, 10, lv), (30, 13, lv), (30, 16, "E1")],
              {"highway": "corridor", "indoor": "corridor", "level": str(lv), "width": "2.5"})  # fmt: skip
        d.node(30, 13, lv, {"name": f"COM1 Elevator Hall L{lv}", "ref": f"COM1-0{lv}-EH", "indoor": "area"})
    d.way([(52, 10, 1), (58, 10, 2)], {"highway": "steps", "level": "1;2", "indoor": "yes", "width": "1.6",
                                       "name": "COM1 East Stairs"})  # fmt: skip
    d.node(4, 10, 1, {"name": "COM1 Lobby", "indoor": "area"})
    room(d, [(6, 11.2), (14, 11.2), (14, 18), (6, 18)], 1, "Seminar Room 1", "COM1-01-10", (10, 10))
    room(d, [(16, 18), (20, 18), (24, 18), (24, 23.5), (16, 23.5)], 1, "Tutorial Room 5", "COM1-01-18", (20, 18))
    room(d, [(35, 18), (40, 18), (45, 18), (45, 23.5), (35, 23.5)], 1, "Systems Lab", "COM1-01-20", (40, 18), "lab")
    room(d, [(44, 1), (52, 1), (52, 8.8), (44, 8.8)], 1, "Printer Room", "COM1-01-22", (48, 10))
    d.node(25, 12.5, "poi", {"name": "Vending Machine", "amenity": "vending_machine", "level": "1"})
    d.node(4, 10, 2, {"name": "COM1 Level 2 Lounge", "indoor": "area"})
    room(d, [(6, 11.2), (14, 11.2), (14, 18), (6, 18)], 2, "Meeting Room 2-04", "COM1-02-04", (10, 10))
    room(d, [(16, 18), (20, 18), (24, 18), (24, 23.5), (16, 23.5)], 2, "Tutorial Room 6", "COM1-02-18", (20, 18))
    room(d, [(35, 18), (40, 18), (45, 18), (45, 23.5), (35, 23.5)], 2, "Pantry", "COM1-02-P1", (40, 18), "kitchen")
    room(d, [(44, 1), (52, 1), (52, 8.8), (44, 8.8)], 2, "Vision Lab", "COM1-02-15", (48, 10), "lab")
    # ---------------- COM2: x 100..150, y -5..30; way-form elevator, east stairs ----------------
    d.area([(100, -5), (130, -5), (150, -5), (150, 30), (100, 30), (100, 5)],
           {"building": "university", "name": "COM2", "building:levels": "2"}, 1)  # fmt: skip
    d.node(100, 5, 1, {"entrance": "main", "door": "automatic"})
    d.node(130, -5, 1, {"entrance": "yes", "door": "hinged"})
    corridor(d, [(100, 5), (104, 5), (115, 5), (122, 5), (130, 5), (140, 5)], 1, "COM2 L1 Corridor")
    corridor(d, [(130, -5), (130, 5), (130, 12), (130, 15)], 1, "COM2 L1 Cross Corridor")
    corridor(d, [(112, 5), (115, 5), (122, 5), (130, 5), (140, 5), (146, 5)], 2, "COM2 L2 Corridor")
    corridor(d, [(130, 5), (130, 13), (130, 16)], 2, "COM2 L2 Elevator Lobby")
    for lv in (1, 2):
        corridor(d, [(115, 5), (115, 25), (135, 25)], lv, f"COM2 L{lv} North Corridor")
    d.way([(130, 15, 1), (130, 16, 2)], {"highway": "elevator", "level": "1;2", "indoor": "yes", "width": "1.8"})
    d.way([(140, 5, 1), (146, 5, 2)], {"highway": "steps", "level": "1;2", "indoor": "yes", "width": "1.6",
                                       "name": "COM2 East Stairs"})  # fmt: skip
    d.node(104, 5, 1, {"name": "COM2 Lobby", "indoor": "area"})
    d.node(130, 12, 1, {"name": "COM2 Elevator Hall L1", "ref": "COM2-01-EH", "indoor": "area"})
    d.node(130, 13, 2, {"name": "COM2 Elevator Hall L2", "ref": "COM2-02-EH", "indoor": "area"})
    room(d, [(118, -4), (126, -4), (126, 3.8), (118, 3.8)], 1, "Lecture Theatre 19", "LT19", (122, 5))
    room(d, [(135, 20), (145, 20), (145, 29), (135, 29), (135, 25)], 1, "Robotics Lab", "COM2-01-30", (135, 25), "lab")
    room(d, [(118, -4), (126, -4), (126, 3.8), (118, 3.8)], 2, "Meeting Room 2-12", "COM2-02-12", (122, 5))
    room(d, [(135, 20), (145, 20), (145, 29), (135, 29), (135, 25)], 2, "AdaComp Lab", "COM2-02-30", (135, 25), "lab")
    room(d, [(106, 1), (112, 1), (112, 5), (112, 9), (106, 9)], 2, "Pantry", "COM2-02-P1", (112, 5), "kitchen")
    # ---------------- COM3: x 30..80, y 60..92; stairs only ----------------
    d.area([(30, 60), (55, 60), (80, 60), (80, 92), (30, 92)],
           {"building": "university", "name": "COM3", "building:levels": "2"}, 1)  # fmt: skip
    d.node(55, 60, 1, {"entrance": "main", "door": "automatic"})
    corridor(d, [(55, 60), (55, 65), (55, 75), (55, 88)], 1, "COM3 L1 Spine")
    corridor(d, [(35, 75), (45, 75), (55, 75), (65, 75), (75, 75)], 1, "COM3 L1 Corridor")
    corridor(d, [(55, 70), (55, 82), (55, 88)], 2, "COM3 L2 Spine")
    corridor(d, [(35, 82), (45, 82), (55, 82), (75, 82)], 2, "COM3 L2 Corridor")
    d.way([(75, 75, 1), (75, 82, 2)], {"highway": "steps", "level": "1;2", "indoor": "yes", "width": "1.6",
                                       "name": "COM3 Stairs"})  # fmt: skip
    d.node(55, 65, 1, {"name": "COM3 Lobby", "indoor": "area"})
    room(d, [(30.5, 71), (35, 71), (35, 75), (35, 79), (30.5, 79)], 1, "Multimedia Lab", "COM3-01-20", (35, 75), "lab")
    room(d, [(50, 88), (55, 88), (60, 88), (60, 91.5), (50, 91.5)], 1, "Auditorium", "COM3-01-AUD", (55, 88))
    d.node(55, 70, 2, {"name": "Study Area", "ref": "COM3-02-SA", "indoor": "area"})
    room(d, [(41, 83.2), (49, 83.2), (49, 91), (41, 91)], 2, "Hardware Lab", "COM3-02-05", (45, 82), "lab")
    room(d, [(30.5, 78), (35, 78), (35, 82), (35, 86), (30.5, 86)], 2, "COM3 Level 2 Office", "COM3-02-10", (35, 82))
    # ---------------- outdoor footways (level 1) ----------------
    footway(d, [(0, 10), (-15, 10), (-15, -10), (-25, -10)])
    footway(d, [(-15, 10), (-15, 50), (55, 50), (55, 60)], "Kent Ridge Walk")
    footway(d, [(55, 50), (90, 50), (90, 5), (90, -10), (90, -25)], "Computing Drive Walk")
    footway(d, [(90, 5), (100, 5)])
    footway(d, [(-15, -10), (20, -10), (55, -10), (90, -10), (130, -10), (160, -10)], "Science Drive Walk")
    footway(d, [(20, 0), (20, -10)])
    footway(d, [(55, 50), (55, -10)])
    footway(d, [(130, -5), (130, -10)])
    d.node(55, 50, 1, {"name": "Central Plaza"})
    d.node(90, -25, 1, {"name": "Bus Stop COM2", "highway": "bus_stop"})
    d.node(-25, -10, 1, {"name": "Bicycle Rack", "amenity": "bicycle_parking"})
    d.node(160, -10, 1, {"name": "Car Park", "amenity": "parking"})
    return d


def main(argv: list[str] | None = None) -> int:
    """Write the campus map to maps/data/campus.osm (or the path given)."""
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path(__file__).with_name("data") / "campus.osm"
    out.write_text(draw().xml(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
