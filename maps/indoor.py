"""Simple Indoor Tagging (SIT) -> walk graph: corridors, areas, rooms, doors, elevators and stairs.

SIT maps a building as polygons (closed ways or multipolygon relations) with `indoor=corridor|area|room`
and `level=*`, `door=*` / `entrance=*` nodes on their outlines, elevators as `highway=elevator` (or
`elevator=yes`, `room=elevator`, `indoor=elevator`) polygons with a level range (`level=0-3`), and
staircases as `indoor=*` + `stairs=yes` (or `room=stairs`) polygons spanning levels. Some buildings map
an elevator or a staircase once per level instead (a one-level polygon on each floor, stacked: the RWTH
Aachen building in tests/data): one-level elevator polygons, and one-level staircases, that overlap
(by half the smaller) on different levels are joined into one shaft over those levels (`stack_connectors`);
a one-level connector with no copy on another level is a room like the others. There are no walkable
ways inside; the loader (`maps.loader`) calls `IndoorSpaces.build` to add a walk graph for them.

The graph inside one polygon on one level is a visibility graph (exact shortest paths in a polygon
run from portal to portal through reflex corners):

- the polygon is shrunk by a clearance (0.5 m, else 0.25 m, else none where that would cut it in
  pieces), with mitred corners;
- portals are its door and entrance nodes of that level, points on the boundary it shares with a
  touching corridor or area, walkable way nodes inside it, and the landing of an elevator or
  staircase next to it; each portal is joined to its nearest point in the shrunk polygon;
- nodes are those points and the shrunk polygon's reflex corners; an edge joins two nodes that see
  each other inside the shrunk polygon, unless a third node lies on the way (within 5 cm).

Rooms get the same graph between their doors (a room with two doors can be walked through); a door
on a room outline that also lies on a corridor outline is one graph node, so the room joins the
corridor there. Rooms and room clusters that reach no corridor, area, connector or way are left
out (their places snap as before). An elevator polygon becomes one landing node per level it lists,
joined pairwise by `kind="elevator"` edges (`elevator="way/ID"`); a staircase polygon becomes one
landing per level, alternating between the two ends of its long axis (so a flight has a length),
consecutive levels joined by `kind="stairs"` edges. A landing joins its level through the doors on
its outline at that level, else through a corridor or area it touches, else the nearest walkable
node of that level within `link_m`; a landing with none of these is left out.

A corridor or area that already has walkable ways of its level inside it (more than 2 m) is left to
the ways: the mapper drew the routing graph there (the ways-based indoor maps keep their graphs);
a door on its outline that no way reaches is joined to the nearest way node inside it.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import nearest_points, polygonize, unary_union

from maps.levels import feature_levels
from maps.osm import OsmData, OsmWay
from maps.walk import CLOSED_ACCESS, FOOT_BANNED, foot_allowed

log = logging.getLogger(__name__)

SPACE_VALUES = ("room", "corridor", "area")
WALK_SPACES = ("corridor", "area")
CONNECTORS = ("elevator", "stairs")
CLEARANCES_M = (0.5, 0.25, 0.0)
PASS_THROUGH_M = 0.05
WAYS_INSIDE_M = 2.0
ENTRANCE_LINK_M = 15.0
MAX_PAIRS_NODES = 800
LEVEL_TOL = 1e-6
STACK_OVERLAP = 0.5  # one-level connector polygons on different levels overlapping this much (of the smaller) stack


def space_kind(tags: dict[str, str]) -> str | None:
    """The SIT space a polygon with these tags is: room, corridor, area, elevator, stairs; None if none.

    A polygon with a walkable `highway` value other than elevator (`highway=pedestrian` + `area=yes`)
    is left to the ways loader; so are polygons closed to pedestrians.
    """
    indoor, hw = tags.get("indoor"), tags.get("highway")
    if hw not in (None, "", "elevator"):
        return None
    if indoor not in (*SPACE_VALUES, "elevator") and hw != "elevator":
        return None
    if tags.get("foot") in FOOT_BANNED or (tags.get("access") in CLOSED_ACCESS and not foot_allowed(tags)):
        return None
    if hw == "elevator" or indoor == "elevator" or tags.get("elevator") == "yes" or tags.get("room") == "elevator":
        return "elevator"
    if tags.get("stairs") == "yes" or tags.get("room") == "stairs":
        return "stairs"
    return indoor


def is_space_way(way: OsmWay) -> bool:
    """True for a closed way that is a SIT space (the ways loader must not walk its outline)."""
    return way.closed and space_kind(way.tags) is not None


def _is_door(tags: dict[str, str]) -> bool:
    return "door" in tags or "entrance" in tags


@dataclass
class Space:
    """One SIT polygon: its OSM id, kind, levels, outline node ids and (after `build`) metric polygon.

    connector: "elevator" or "stairs" for a one-level polygon of that kind (its `kind` is "room" unless
    `stack_connectors` joins it with its copies on other levels). ring_levels: the levels of each ring
    (a shaft stacked from one-level polygons: each ring is on its own level); None: every ring on every
    level of `levels`. members: the OSM ids of the polygons a stacked shaft was made of.
    """

    osm_id: str
    kind: str
    levels: tuple[float, ...]
    rings: list[tuple[int, ...]]
    outer_roles: list[bool]
    tags: dict[str, str]
    polygon: Polygon | MultiPolygon | None = None
    connector: str | None = None
    ring_levels: list[tuple[float, ...]] | None = None
    members: tuple[str, ...] = ()

    @property
    def ring_nodes(self) -> set[int]:
        return {n for ring in self.rings for n in ring}

    def rings_with_levels(self) -> list[tuple[tuple[int, ...], tuple[float, ...]]]:
        """(ring, the levels it is on) for every ring."""
        return list(zip(self.rings, self.ring_levels or [self.levels] * len(self.rings)))


@dataclass
class IndoorStats:
    """What the indoor pass built: spaces used by kind, rooms joined, shafts stacked from one-level
    polygons, landings linked, nodes and edges."""

    spaces: dict[str, int] = field(default_factory=dict)
    left_to_ways: int = 0
    rooms_joined: int = 0
    rooms_alone: int = 0
    stacked: int = 0
    nodes: int = 0
    edges: int = 0
    unlinked_landings: list[str] = field(default_factory=list)


class IndoorSpaces:
    """The SIT spaces of a map (found at construction) and the pass that adds their walk graph."""

    def __init__(self, osm: OsmData, default_level: float, link_m: float = 20.0) -> None:
        self.osm = osm
        self.default_level = float(default_level)
        self.link_m = float(link_m)
        self.spaces: list[Space] = []
        for way in osm.ways.values():
            kind = space_kind(way.tags) if way.closed else None
            if kind is None or any(n not in osm.nodes for n in way.nodes):
                continue
            self._add(f"way/{way.id}", kind, way.tags, [way.nodes], [True])
        for rel in osm.relations.values():
            if rel.tags.get("type") != "multipolygon" or (kind := space_kind(rel.tags)) is None:
                continue
            rings, outer = [], []
            for mtype, ref, role in rel.members:
                way = osm.ways.get(ref) if mtype == "way" else None
                if way is not None and all(n in osm.nodes for n in way.nodes):
                    rings.append(way.nodes)
                    outer.append(role != "inner")
            if any(outer):
                self._add(f"relation/{rel.id}", kind, rel.tags, rings, outer)

    def _add(self, osm_id: str, kind: str, tags: dict[str, str], rings, outer) -> None:
        levels = feature_levels(tags) or (self.default_level,)
        connector = None
        if kind in CONNECTORS and len(levels) < 2:  # a room, unless it has copies on other levels
            connector, kind = kind, "room"
        self.spaces.append(Space(osm_id, kind, levels, list(rings), list(outer), dict(tags), connector=connector))

    def __bool__(self) -> bool:
        return bool(self.spaces)

    def node_ids(self) -> set[int]:
        """OSM ids of every node on a space outline (the map's extent)."""
        return {n for s in self.spaces for n in s.ring_nodes}

    # -- the pass ----------------------------------------------------------------------------------
    def build(
        self,
        g: nx.MultiDiGraph,
        local: Callable[[int], tuple[float, float]],
        to_geo: Callable[[float, float], tuple[float, float]],
    ) -> IndoorStats:
        """Add the walk graph of every space to `g` (projected: node x, y in metres, level, lat, lon).

        `local(osm_node_id)` -> (x, y); `to_geo(x, y)` -> (lat, lon). Edges get kind, width, highway,
        way_levels, osmid (negative: none of them is an OSM way), `space` (the space kind: corridor, area,
        room, elevator, stairs, entrance); new nodes get `space` too.
        """
        return _Pass(self, g, local, to_geo).run()


class _Pass:
    def __init__(self, spaces: IndoorSpaces, g: nx.MultiDiGraph, local, to_geo) -> None:
        self.sp, self.g, self.local, self.to_geo = spaces, g, local, to_geo
        self.osm = spaces.osm
        self.way_nodes = {n for n in g.nodes if g.degree(n) > 0}
        self.next_id = max(max(self.osm.nodes, default=0), max(g.nodes, default=0)) + 1
        self.copies: dict[tuple[int, float], int] = {}
        self.created: set[int] = set()
        self.core: set[int] = set()
        self.portals: dict[tuple[int, float], list[int]] = defaultdict(list)
        self.stats = IndoorStats()

    # -- nodes and edges ---------------------------------------------------------------------------
    def new_node(self, x: float, y: float, level: float, **attrs) -> int:
        nid = self.next_id
        self.next_id += 1
        lat, lon = self.to_geo(x, y)
        self.g.add_node(nid, x=float(x), y=float(y), lat=lat, lon=lon, level=float(level), **attrs)
        self.created.add(nid)
        return nid

    def door_node(self, n: int, level: float) -> int:
        """The graph node of OSM node n on `level` (the way node itself when it is there on that level)."""
        key = (n, round(level, 6))
        if key in self.copies:
            return self.copies[key]
        g, node = self.g, self.osm.nodes[n]
        tags = {k: node.tags[k] for k in ("door", "entrance", "name", "ref") if k in node.tags}
        if n in g and n not in self.created and abs(float(g.nodes[n]["level"]) - level) <= LEVEL_TOL:
            nid = n
            g.nodes[n].update(tags)
        else:
            x, y = self.local(n)
            if n not in g:
                g.add_node(n, x=x, y=y, lat=node.lat, lon=node.lon, level=float(level), osm_node=n, **tags)
                self.created.add(n)
                nid = n
            else:
                nid = self.new_node(x, y, level, osm_node=n, **tags)
        self.copies[key] = nid
        return nid

    def edge(self, a: int, b: int, kind: str, width: float, level: float | None, osmid: int, space: str,
             **extra) -> None:  # fmt: skip
        if a == b:
            return
        lv = () if level is None else (float(level),)
        hw = {"walk": "corridor", "stairs": "steps", "elevator": "elevator"}[kind]
        for u, v in ((a, b), (b, a)):
            self.g.add_edge(u, v, kind=kind, width=float(width), highway=hw, way_levels=lv, osmid=osmid,
                            space=space, **extra)  # fmt: skip
        self.stats.edges += 2

    # -- the steps ---------------------------------------------------------------------------------
    def run(self) -> IndoorStats:
        spaces = self.sp.spaces
        for s in spaces:
            s.polygon = self._polygon(s)
        spaces = [s for s in spaces if s.polygon is not None]
        spaces = stack_connectors(spaces)
        self.stats.stacked = sum(1 for s in spaces if s.members)
        walk_at: dict[float, list[Space]] = defaultdict(list)
        rooms_at: dict[float, list[Space]] = defaultdict(list)
        for s in spaces:
            for lv in s.levels:
                if s.kind in WALK_SPACES:
                    walk_at[lv].append(s)
                elif s.kind == "room":
                    rooms_at[lv].append(s)
        self.door_levels = self._door_levels(spaces)
        skipped = self._left_to_ways(walk_at)
        self.stats.left_to_ways = len(skipped)
        left = [(s, lv) for lv, group in walk_at.items() for s in group if (id(s), lv) in skipped]
        for lv, group in walk_at.items():
            walk_at[lv] = [s for s in group if (id(s), lv) not in skipped]
        self._door_portals(spaces, walk_at, rooms_at)
        self._shared_portals(walk_at)
        self._way_portals(walk_at)
        landings = self._connectors([s for s in spaces if s.kind in CONNECTORS], walk_at)
        for lv, group in walk_at.items():
            for s in group:
                self._space_graph(s, lv, core=True)
        for lv, group in rooms_at.items():
            for s in group:
                self._space_graph(s, lv, core=False)
        self._link_landings(landings)
        self._doors_to_ways(left)
        self._link_entrances()
        self._prune()
        for lv, group in rooms_at.items():
            for s in group:
                joined = any(n in self.g for n in self.portals.get((id(s), lv), ()))
                self.stats.rooms_joined += joined
                self.stats.rooms_alone += not joined
        for s in spaces:
            self.stats.spaces[s.kind] = self.stats.spaces.get(s.kind, 0) + 1
        self.stats.nodes = len(self.created & set(self.g.nodes))
        return self.stats

    def _polygon(self, s: Space) -> Polygon | MultiPolygon | None:
        try:
            if len(s.rings) == 1 and s.outer_roles[0]:
                poly = Polygon([self.local(n) for n in s.rings[0]])
            else:
                outer = [LineString([self.local(n) for n in r]) for r, o in zip(s.rings, s.outer_roles) if o]
                inner = [LineString([self.local(n) for n in r]) for r, o in zip(s.rings, s.outer_roles) if not o]
                poly = unary_union(list(polygonize(outer)))
                if inner:
                    poly = poly.difference(unary_union(list(polygonize(inner))))
        except (ValueError, shapely.errors.GEOSException):
            return None
        if not poly.is_valid:
            poly = poly.buffer(0)
        if poly.is_empty or poly.area < 0.2 or not isinstance(poly, (Polygon, MultiPolygon)):
            log.debug("indoor %s: no usable polygon", s.osm_id)
            return None
        return poly

    def _door_levels(self, spaces: list[Space]) -> dict[int, tuple[float, ...]]:
        """Levels of each door node: its own level/repeat_on, else those of the rooms/corridors it is on."""
        flat: dict[int, set[float]] = defaultdict(set)
        vertical: dict[int, set[float]] = defaultdict(set)
        for s in spaces:
            for ring, levels in s.rings_with_levels():
                for n in ring:
                    if _is_door(self.osm.nodes[n].tags):
                        (vertical if s.kind in CONNECTORS else flat)[n].update(levels)
        out = {}
        for n in set(flat) | set(vertical):
            own = feature_levels(self.osm.nodes[n].tags)
            out[n] = own or tuple(sorted(flat.get(n) or vertical[n]))
        return out

    def _left_to_ways(self, walk_at: dict[float, list[Space]]) -> set[tuple[int, float]]:
        g = self.g
        lines: dict[float, list[LineString]] = defaultdict(list)
        for u, v, d in g.edges(data=True):
            if u < v and d.get("kind") != "elevator":
                a, b = g.nodes[u], g.nodes[v]
                if abs(a["level"] - b["level"]) <= LEVEL_TOL:
                    lines[float(a["level"])].append(LineString([(a["x"], a["y"]), (b["x"], b["y"])]))
        out = set()
        for lv, group in walk_at.items():
            if not lines.get(lv):
                continue
            tree = shapely.STRtree(lines[lv])
            for s in group:
                hits = tree.query(s.polygon, predicate="intersects")
                inside = sum(s.polygon.intersection(lines[lv][i]).length for i in hits)
                if inside > WAYS_INSIDE_M:
                    out.add((id(s), lv))
        return out

    def _door_portals(self, spaces, walk_at, rooms_at) -> None:
        for group_at in (walk_at, rooms_at):
            for lv, group in group_at.items():
                for s in group:
                    for n in sorted(s.ring_nodes):
                        lvls = self.door_levels.get(n)
                        if lvls and any(abs(lv - x) <= LEVEL_TOL for x in lvls):
                            self.portals[(id(s), lv)].append(self.door_node(n, lv))

    def _shared_portals(self, walk_at) -> None:
        """A portal where two corridors/areas of a level touch or overlap (no wall between them)."""
        for lv, group in walk_at.items():
            if len(group) < 2:
                continue
            polys = [s.polygon for s in group]
            tree = shapely.STRtree(polys)
            for i, j in zip(*tree.query(polys, predicate="dwithin", distance=0.05)):
                if i >= j:
                    continue
                inter = polys[i].buffer(0.05).intersection(polys[j].buffer(0.05))
                if inter.is_empty or inter.area < 0.05:
                    continue
                p = inter.representative_point()
                nid = self.new_node(p.x, p.y, lv, space="opening")
                self.portals[(id(group[i]), lv)].append(nid)
                self.portals[(id(group[j]), lv)].append(nid)

    def _way_portals(self, walk_at) -> None:
        """Walkable way nodes inside a corridor/area of their level join its graph."""
        g = self.g
        by_level: dict[float, list[int]] = defaultdict(list)
        for n in self.way_nodes:
            by_level[float(g.nodes[n]["level"])].append(n)
        for lv, group in walk_at.items():
            members = by_level.get(lv)
            if not members:
                continue
            tree = shapely.STRtree([Point(g.nodes[n]["x"], g.nodes[n]["y"]) for n in members])
            for s in group:
                for i in tree.query(s.polygon, predicate="dwithin", distance=0.3):
                    self.portals[(id(s), lv)].append(members[i])

    def _connectors(self, connectors: list[Space], walk_at) -> list[tuple[Space, float, int]]:
        """Landings of elevators and staircases, joined across levels; portals where they meet a level."""
        out = []
        for s in connectors:
            osmid = -abs(int(s.osm_id.split("/")[1]))
            spots = _landing_spots(s.polygon, s.kind, len(s.levels))
            nodes: dict[float, int] = {}
            for i, lv in enumerate(s.levels):
                x, y = spots[i]
                attrs = {"space": s.kind}
                if s.kind == "elevator":
                    attrs.update(elevator=s.osm_id, keep=True, highway="elevator")
                    for tag in ("name", "ref"):
                        if tag in s.tags:
                            attrs[tag] = s.tags[tag]
                nodes[lv] = nid = self.new_node(x, y, lv, **attrs)
                self.core.add(nid)
                # the outline at this level (a stacked shaft: this level's polygon, not the other floors')
                on_level = {n for ring, lvls in s.rings_with_levels() if any(abs(lv - x) <= LEVEL_TOL for x in lvls)
                            for n in ring}  # fmt: skip
                doors = [n for n in sorted(on_level)
                         if any(abs(lv - x) <= LEVEL_TOL for x in self.door_levels.get(n, ()))]  # fmt: skip
                for n in doors:
                    self.edge(nid, self.door_node(n, lv), "walk", 1.5, lv, osmid, s.kind)
                linked = bool(doors)
                if not linked:
                    for t in walk_at.get(lv, ()):
                        if t.polygon.distance(s.polygon) <= 0.5:
                            self.portals[(id(t), lv)].append(nid)
                            linked = True
                out.append((s, lv, nid, linked))
            levels = list(nodes)
            if s.kind == "elevator":
                for a in levels:
                    for b in levels:
                        if a < b:
                            self.edge(nodes[a], nodes[b], "elevator", 1.5, None, osmid, s.kind, elevator=s.osm_id)
            else:
                for a, b in itertools.pairwise(levels):
                    self.edge(nodes[a], nodes[b], "stairs", 1.5, None, osmid, s.kind)
        return out

    def _space_graph(self, s: Space, lv: float, core: bool) -> None:
        portals = list(dict.fromkeys(self.portals.get((id(s), lv), ())))
        if not portals:
            return
        if core:
            self.core.update(portals)
        if len(portals) < 2 and not core:
            return
        g = self.g
        pts = [(g.nodes[n]["x"], g.nodes[n]["y"]) for n in portals]
        nodes, at, pairs = visibility_graph(s.polygon, pts)
        width = min(max(4.0 * s.polygon.area / max(s.polygon.length, 1e-9), 0.8), 4.0)
        osmid = -abs(int(s.osm_id.split("/")[1]))
        ids: list[int | None] = [None] * len(nodes)
        for i, k in enumerate(at):  # a portal already in the shrunk polygon is its own node
            if ids[k] is None and math.dist(pts[i], nodes[k]) <= PASS_THROUGH_M:
                ids[k] = portals[i]
        for k, (x, y) in enumerate(nodes):
            if ids[k] is None:
                ids[k] = self.new_node(x, y, lv, space=s.kind)
        for i, k in enumerate(at):
            self.edge(portals[i], ids[k], "walk", width, lv, osmid, s.kind)
        for i, j in pairs:
            self.edge(ids[i], ids[j], "walk", width, lv, osmid, s.kind)
        if core:
            self.core.update(ids)

    def _doors_to_ways(self, left: list[tuple[Space, float]]) -> None:
        """Doors on a corridor/area left to its ways join the nearest way node inside it (rooms off it)."""
        g = self.g
        by_level: dict[float, list[int]] = defaultdict(list)
        for n in self.way_nodes:
            by_level[float(g.nodes[n]["level"])].append(n)
        trees = {lv: shapely.STRtree([Point(g.nodes[n]["x"], g.nodes[n]["y"]) for n in ms]) for lv, ms in by_level.items()}
        for s, lv in left:
            if lv not in trees:
                continue
            inside = [by_level[lv][i] for i in trees[lv].query(s.polygon, predicate="dwithin", distance=0.3)]
            if not inside:
                continue
            xy = np.array([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in inside])
            for n in sorted(s.ring_nodes):
                lvls = self.door_levels.get(n, ())
                if not any(abs(lv - x) <= LEVEL_TOL for x in lvls):
                    continue
                door = self.door_node(n, lv)
                if door in self.way_nodes:
                    continue
                d = np.hypot(xy[:, 0] - g.nodes[door]["x"], xy[:, 1] - g.nodes[door]["y"])
                self.edge(door, inside[int(d.argmin())], "walk", 1.5, lv, -abs(int(s.osm_id.split("/")[1])),
                          s.kind, link=True)  # fmt: skip

    def _link_landings(self, landings) -> None:
        g = self.g
        for s, lv, nid, linked in landings:
            if linked:
                continue
            best, best_d = None, self.sp.link_m
            x, y = g.nodes[nid]["x"], g.nodes[nid]["y"]
            for n, d in g.nodes(data=True):
                if n == nid or d.get("elevator") or d.get("space") in CONNECTORS or abs(d["level"] - lv) > LEVEL_TOL:
                    continue
                if g.degree(n) == 0 and n not in self.core:
                    continue
                dist = math.hypot(d["x"] - x, d["y"] - y)
                if dist <= best_d:
                    best, best_d = n, dist
            if best is None:  # a landing with nowhere to walk to is left out
                self.stats.unlinked_landings.append(f"{s.osm_id} level {lv:g}")
                log.debug("indoor %s: nothing walkable within %.0f m on level %g", s.osm_id, self.sp.link_m, lv)
                g.remove_node(nid)
                continue
            self.edge(nid, best, "walk", 1.5, lv, -abs(int(s.osm_id.split("/")[1])), s.kind, link=True)

    def _link_entrances(self) -> None:
        """An entrance node of the building graph that no way reaches joins the nearest way node of its level."""
        g = self.g
        outdoor = [n for n in self.way_nodes if n in g]
        if not outdoor:
            return
        by_level: dict[float, list[int]] = defaultdict(list)
        for n in outdoor:
            by_level[float(g.nodes[n]["level"])].append(n)
        trees = {lv: cKDTree([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in ms]) for lv, ms in by_level.items()}
        for (n, _lv), nid in self.copies.items():
            if nid in self.way_nodes or "entrance" not in self.osm.nodes[n].tags or nid not in self.core:
                continue
            lv = float(g.nodes[nid]["level"])
            if lv not in trees:
                continue
            dist, i = trees[lv].query((g.nodes[nid]["x"], g.nodes[nid]["y"]))
            if dist <= ENTRANCE_LINK_M:
                self.edge(nid, by_level[lv][int(i)], "walk", 2.0, lv, -n, "entrance", link=True)

    def _prune(self) -> None:
        """Drop pieces made only of rooms (no corridor, area, connector or way reaches them)."""
        g = self.g
        drop = []
        for comp in nx.weakly_connected_components(g):
            if comp & self.core or comp & self.way_nodes:
                continue
            if comp <= self.created:
                drop.extend(comp)
        g.remove_nodes_from(drop)


def stack_connectors(spaces: list[Space]) -> list[Space]:
    """`spaces` with the one-level elevator polygons, and the one-level staircases, that are copies of one
    another on other levels joined into one shaft each (see the module doc).

    Two one-level connector polygons of the same kind on different levels are copies when their overlap
    is at least `STACK_OVERLAP` of the smaller one's area; copies of copies are one shaft. A shaft keeps
    the OSM id, tags and polygon of its lowest member, lists every member's ring with that member's level,
    and names its members. A connector with no copy stays the room it is.
    """
    single = [s for s in spaces if s.connector is not None and s.polygon is not None]
    if len(single) < 2:
        return spaces
    parent = list(range(len(single)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    polys = [s.polygon for s in single]
    for i, j in zip(*shapely.STRtree(polys).query(polys, predicate="intersects")):
        a, b = single[i], single[j]
        if i >= j or a.connector != b.connector or a.levels == b.levels:
            continue
        if polys[i].intersection(polys[j]).area >= STACK_OVERLAP * min(polys[i].area, polys[j].area):
            parent[root(int(i))] = root(int(j))
    groups: dict[int, list[Space]] = defaultdict(list)
    for i, s in enumerate(single):
        groups[root(i)].append(s)
    shafts, joined = [], set()
    for members in groups.values():
        levels = tuple(sorted({lv for s in members for lv in s.levels}))
        if len(levels) < 2:
            continue
        members.sort(key=lambda s: (s.levels, s.osm_id))
        base = members[0]
        rings = [(r, s.levels) for s in members for r in s.rings]
        shafts.append(Space(base.osm_id, base.connector, levels, [r for r, _ in rings],
                            [o for s in members for o in s.outer_roles], dict(base.tags), polygon=base.polygon,
                            ring_levels=[lv for _, lv in rings], members=tuple(s.osm_id for s in members)))  # fmt: skip
        joined.update(id(s) for s in members)
        log.debug("indoor: %s stacked into one %s over levels %s", ", ".join(s.osm_id for s in members),
                  base.connector, levels)  # fmt: skip
    return [s for s in spaces if id(s) not in joined] + shafts


def _landing_spots(poly: Polygon | MultiPolygon, kind: str, count: int) -> list[tuple[float, float]]:
    """Where each level's landing lies: the car's middle, or the ends of a flight's long axis in turn."""
    mid = poly.representative_point()
    if kind != "stairs":
        return [(mid.x, mid.y)] * count
    rect = list(poly.minimum_rotated_rectangle.exterior.coords)[:4]
    if len(rect) < 4:
        return [(mid.x, mid.y)] * count
    sides = [(rect[i], rect[(i + 1) % 4]) for i in range(4)]
    short = sorted(range(4), key=lambda i: math.dist(*sides[i]))[:2]
    ends = []
    c = poly.minimum_rotated_rectangle.centroid
    for i in short:
        (ax, ay), (bx, by) = sides[i]
        ex, ey = c.x + 0.5 * ((ax + bx) / 2 - c.x), c.y + 0.5 * ((ay + by) / 2 - c.y)
        p = Point(ex, ey)
        if not poly.contains(p):
            p = nearest_points(poly.buffer(-0.05) if not poly.buffer(-0.05).is_empty else poly, p)[0]
        ends.append((p.x, p.y))
    return [ends[i % 2] for i in range(count)]


def _free_space(poly: Polygon | MultiPolygon) -> Polygon | MultiPolygon:
    """The polygon shrunk by the largest clearance that does not cut it into more pieces."""
    pieces = len(getattr(poly, "geoms", [poly]))
    for c in CLEARANCES_M:
        if c <= 0:
            return poly
        free = poly.buffer(-c, join_style="mitre", mitre_limit=3.0).simplify(0.02)
        if not free.is_empty and isinstance(free, (Polygon, MultiPolygon)) and len(getattr(free, "geoms", [free])) == pieces:
            return free
    return poly


def _reflex_corners(free: Polygon | MultiPolygon) -> list[tuple[float, float]]:
    out = []
    for piece in getattr(free, "geoms", [free]):
        piece = orient(piece, 1.0)  # exterior CCW, holes CW: free space on the left of every ring
        for ring in (piece.exterior, *piece.interiors):
            c = np.asarray(ring.coords)[:-1]
            if len(c) < 3:
                continue
            prev, nxt = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
            cross = (c[:, 0] - prev[:, 0]) * (nxt[:, 1] - c[:, 1]) - (c[:, 1] - prev[:, 1]) * (nxt[:, 0] - c[:, 0])
            out.extend(map(tuple, c[cross < -1e-9]))
    return out


def visibility_graph(
    poly: Polygon | MultiPolygon, portals: list[tuple[float, float]]
) -> tuple[list[tuple[float, float]], list[int], list[tuple[int, int]]]:
    """(nodes, at, pairs): the walk graph inside `poly` between `portals` (see the module doc).

    nodes: points in the shrunk polygon (each portal's nearest point there, then its reflex corners;
    points closer than 5 cm are one); at[i]: the index in `nodes` of portal i's point; pairs: index
    pairs of nodes that see each other (none passing within 5 cm of a third node).
    """
    free = _free_space(poly)
    cand = []
    for x, y in portals:
        p = Point(x, y)
        q = p if free.covers(p) else nearest_points(free, p)[0]
        cand.append((float(q.x), float(q.y)))
    cand.extend(_reflex_corners(free))
    nodes: list[tuple[float, float]] = []
    alias: list[int] = []
    tree = cKDTree(np.asarray(cand, dtype=float).reshape(-1, 2)) if cand else None
    first: dict[int, int] = {}
    for i, pt in enumerate(cand):
        near = min(tree.query_ball_point(pt, PASS_THROUGH_M))
        if near in first:
            alias.append(first[near])
        else:
            first[near] = first[i] = len(nodes)
            nodes.append(pt)
            alias.append(first[i])
    at = alias[: len(portals)]
    arr = np.asarray(nodes, dtype=float).reshape(-1, 2)
    n = len(arr)
    if n < 2:
        return nodes, at, []
    if n <= MAX_PAIRS_NODES:
        ii, jj = np.triu_indices(n, k=1)
    else:  # a huge hall: each node to its 40 nearest
        _, idx = cKDTree(arr).query(arr, k=min(41, n))
        pairs = {(min(a, b), max(a, b)) for a, row in enumerate(idx) for b in row[1:]}
        ii, jj = (np.array(v, dtype=int) for v in zip(*sorted(pairs)))
    lines = shapely.linestrings(np.stack([arr[ii], arr[jj]], axis=1))
    room = free.buffer(1e-4)
    shapely.prepare(room)
    seen = shapely.covers(room, lines)
    ii, jj, lines = ii[seen], jj[seen], lines[seen]
    if len(lines):
        tree = shapely.STRtree(shapely.points(arr))
        li, pi = tree.query(lines, predicate="dwithin", distance=PASS_THROUGH_M)
        through = (pi != ii[li]) & (pi != jj[li])
        drop = np.zeros(len(lines), dtype=bool)
        drop[li[through]] = True
        ii, jj = ii[~drop], jj[~drop]
    return nodes, at, [(int(a), int(b)) for a, b in zip(ii, jj)]
