"""Named places of a map: named nodes and areas (rooms, buildings) snapped to walkable graph nodes."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import replace

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree
from shapely.errors import GEOSException
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.ops import polygonize, substring, unary_union

from maps.levels import format_level, parse_levels
from maps.model import Place
from maps.osm import OsmData
from maps.report import Dropped


def find_places(
    g: nx.MultiDiGraph,
    osm: OsmData,
    local: Callable[[int], tuple[float, float]],
    default_level: float,
    place_snap_m: float,
    dropped: list[Dropped] | None = None,
    to_geo: Callable[[float, float], tuple[float, float]] | None = None,
) -> tuple[tuple[Place, ...], tuple]:
    """(places, areas): every named node, closed way or multipolygon as a `Place` on a graph node of its level.

    Named graph nodes are places as they are (each level copy of a named elevator); named nodes off
    the graph and named areas are snapped to a node within `place_snap_m` (for an area, a door or
    entrance on its outline first). The level rule: a feature with a `level` tag snaps only to nodes
    of the levels it lists (never to another level); one without snaps to `default_level` when the
    graph has it, else to the nearest node of any level. What cannot be placed is appended to
    `dropped` with its reason (too far, level with nothing walkable, building relation, broken
    outline). A named multipolygon relation is a place at its centroid (its representative point when
    the centroid is in a hole or outside), from the outer rings that close in the file less its inners.
    A named node with no graph node within `place_snap_m` but a walk edge of its level within it
    gets a new node on that edge (the edge is split; `to_geo(x, y)` -> (lat, lon) gives the node's
    position; without it such places are dropped).
    `areas` lists (level, Polygon, kind) of rooms and buildings for drawing; each place gets the
    name of the building outline that contains it. `local(node_id)` gives an OSM node's local (x, y).
    """
    ids = list(g.nodes)
    by_level: dict[float, tuple[cKDTree, list[int]]] = {}
    for lv in sorted({float(g.nodes[n]["level"]) for n in ids}):
        members = [n for n in ids if float(g.nodes[n]["level"]) == lv]
        by_level[lv] = (cKDTree([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in members]), members)
    default = float(default_level)
    drops: list[Dropped] = [] if dropped is None else dropped
    places: list[Place] = []
    origins: list[tuple[float, float]] = []  # where each place is mapped (for its building)
    seen: set[tuple] = set()
    copies_of = defaultdict(list)
    for n, d in g.nodes(data=True):
        copies_of[d.get("osm_node", n)].append(n)

    def add(tags: dict[str, str], node: int, osm_id: str, at: tuple[float, float] | None = None) -> None:
        name, ref = tags.get("name") or None, tags.get("ref") or None
        nd = g.nodes[node]
        key = (name, ref, nd["level"], node)
        if key in seen:
            return
        seen.add(key)
        places.append(Place(name, ref, float(nd["level"]), int(node), _place_kind(tags), float(nd["x"]),
                            float(nd["y"]), osm_id))  # fmt: skip
        origins.append(at or (float(nd["x"]), float(nd["y"])))

    def levels_for(tags: dict[str, str]) -> tuple[list[float], str | None]:
        """(levels to snap to, why none) by the level rule above."""
        lvls = parse_levels(tags.get("level"))
        if lvls:
            have = [lv for lv in lvls if lv in by_level]
            if not have:
                named = ", ".join(format_level(v) for v in lvls)
                return [], f"level {named} has nothing walkable on this map"
            return have, None
        return ([default] if default in by_level else list(by_level)), None

    def snap(x: float, y: float, levels: list[float], area=None) -> int | None:
        """The node within place_snap_m of the point (of the area's outline: a door on it first)."""
        best, best_score = None, math.inf
        for lv in levels:
            tree, members = by_level[lv]
            k = min(8, len(members))
            _, idx = tree.query((x, y), k=k)
            cands = [members[i] for i in np.atleast_1d(idx) if i < len(members)]
            if area is not None:  # every node near the outline, not only the 8 nearest its centroid
                reach = place_snap_m + _radius(area, x, y)
                cands += [members[i] for i in tree.query_ball_point((x, y), r=reach)]
            for n in cands:
                nd = g.nodes[n]
                pt = Point(nd["x"], nd["y"])
                if area is None:
                    dist = score = pt.distance(Point(x, y))
                else:
                    dist = area.distance(pt)
                    outline = area.exterior if isinstance(area, Polygon) else area.boundary
                    near_door = ("door" in nd or "entrance" in nd) and outline.distance(pt) <= 3.0
                    score = (0.0 if near_door else dist + 5.0) + 1e-3 * pt.distance(Point(x, y))
                if dist <= place_snap_m and score < best_score:
                    best, best_score = n, score
        return best

    def too_far(x: float, y: float, levels: list[float], shape=None) -> str:
        best = math.inf
        for lv in levels:
            tree, members = by_level[lv]
            if shape is None:
                best = min(best, float(tree.query((x, y), k=1)[0]))
            else:
                for i in tree.query_ball_point((x, y), r=2 * place_snap_m + _radius(shape, x, y)):
                    nd = g.nodes[members[i]]
                    best = min(best, shape.distance(Point(nd["x"], nd["y"])))
        lv = ", ".join(format_level(v) for v in levels)
        if not math.isfinite(best):
            dist = f"more than {place_snap_m:g}"
        else:  # "30.4 m ... (limit 30 m)", not "30 m ... (limit 30 m)"
            dist = f"{best:.1f}" if abs(best - place_snap_m) < 1.0 else f"{best:.0f}"
        return f"{dist} m from the nearest walkable node of level {lv} (limit {place_snap_m:g} m)"

    def label(tags: dict[str, str]) -> str:
        return tags.get("name") or tags.get("ref") or "?"

    for nid, node in osm.nodes.items():
        tags = node.tags
        if not (tags.get("name") or tags.get("ref")):
            continue
        if tags.get("highway") == "elevator" and not tags.get("name"):
            continue
        if nid in copies_of:
            for c in copies_of[nid]:
                add(tags, c, f"node/{nid}")
            continue
        levels, why = levels_for(tags)
        if why:
            drops.append(Dropped(label(tags), f"node/{nid}", "no walkable level", why))
            continue
        x, y = local(nid)
        target = snap(x, y, levels)
        if target is None and to_geo is not None:
            target = split_edge_at(g, x, y, levels, place_snap_m, to_geo)
        if target is not None:
            add(tags, target, f"node/{nid}", (x, y))
        else:
            drops.append(Dropped(label(tags), f"node/{nid}", "too far", too_far(x, y, levels)))
    areas = []
    buildings: list[tuple[str, Polygon]] = []

    def area(tags, shape, pieces, named: bool, ref: str, c) -> None:
        """A closed way's or a multipolygon's outline: an indoor area or building, a place at `c` if named."""
        lvls = parse_levels(tags.get("level"))
        if tags.get("indoor") in ("room", "area", "corridor") or "building" in tags:
            areas.extend((lvls[0] if lvls else None, piece, tags.get("indoor") or "building") for piece in pieces)
        if "building" in tags and tags.get("name") and "indoor" not in tags:
            buildings.append((tags["name"], shape))
        if not named:
            return
        levels, why = levels_for(tags)
        if why:
            drops.append(Dropped(label(tags), ref, "no walkable level", why))
            return
        target = snap(c.x, c.y, levels, shape)
        if target is None and not lvls:
            target = snap(c.x, c.y, list(by_level), shape)
        if target is not None:
            add(tags, target, ref, (c.x, c.y))
        else:
            drops.append(Dropped(label(tags), ref, "too far", too_far(c.x, c.y, levels, shape)))

    for way in osm.ways.values():
        tags = way.tags
        if not way.closed or "highway" in tags:
            continue
        named = bool(tags.get("name") or tags.get("ref"))
        missing = [n for n in way.nodes if n not in osm.nodes]
        if missing:
            if named:
                drops.append(Dropped(label(tags), f"way/{way.id}", "broken",
                                     f"its outline refers to {len(missing)} node(s) missing from the file"))  # fmt: skip
            continue
        poly = Polygon([local(n) for n in way.nodes])
        if not poly.is_valid or poly.area <= 0:
            if named:
                drops.append(Dropped(label(tags), f"way/{way.id}", "broken", "its outline is not a valid polygon"))
            continue
        area(tags, poly, (poly,), named, f"way/{way.id}", poly.centroid)
    for rel in osm.relations.values():
        tags = rel.tags
        named = bool(tags.get("name") or tags.get("ref"))
        if tags.get("type") != "multipolygon":
            if tags.get("type") == "building" and named:
                drops.append(Dropped(label(tags), f"relation/{rel.id}", "unsupported",
                                     "building relation: not supported (map it as a closed way or multipolygon)"))  # fmt: skip
            continue
        if not named and "building" not in tags and tags.get("indoor") not in ("room", "area", "corridor"):
            continue
        shape, why = multipolygon(rel, osm, local)
        if shape is None:
            if named:
                drops.append(Dropped(label(tags), f"relation/{rel.id}", "broken", why))
            continue
        c = shape.centroid if shape.covers(shape.centroid) else shape.representative_point()
        area(tags, shape, tuple(shape.geoms), named, f"relation/{rel.id}", c)
    if buildings:
        places = [_with_building(p, at, buildings) for p, at in zip(places, origins)]
    places.sort(key=lambda p: (p.level, (p.name or p.ref or "").lower(), p.ref or ""))
    return tuple(places), tuple(areas)


def split_edge_at(
    g: nx.MultiDiGraph,
    x: float,
    y: float,
    levels: list[float],
    limit_m: float,
    to_geo: Callable[[float, float], tuple[float, float]],
) -> int | None:
    """A new node on the nearest walk edge (both directions) of `levels` within `limit_m` of (x, y).

    The edge u-v becomes u-w-v (geometry and length split at the nearest point, other attributes
    kept); None when no walk edge of those levels is that near.
    """
    pt = Point(x, y)
    best = None
    for u, v, k, d in g.edges(keys=True, data=True):
        if d.get("kind") != "walk":
            continue
        lu, lv = float(g.nodes[u]["level"]), float(g.nodes[v]["level"])
        if lu != lv or lu not in levels:
            continue
        geom = _edge_line(g, u, v, d)
        dist = geom.distance(pt)
        if dist <= limit_m and (best is None or dist < best[0]):
            best = (dist, u, v, k, geom)
    if best is None:
        return None
    _, u, v, k, geom = best
    along = float(geom.project(pt))
    if along <= 1e-3 or along >= geom.length - 1e-3:
        return u if along <= 1e-3 else v
    w = max(g.nodes) + 1
    px, py = geom.interpolate(along).coords[0]
    lat, lon = to_geo(px, py)
    g.add_node(w, x=float(px), y=float(py), lat=float(lat), lon=float(lon), level=float(g.nodes[u]["level"]),
               keep=True)  # fmt: skip
    twins = [(v, u, kk) for kk, dd in g.get_edge_data(v, u, default={}).items()
             if dd.get("osmid") == g.edges[u, v, k].get("osmid") and dd.get("kind") == "walk"]  # fmt: skip
    for a, b, key in [(u, v, k), *twins[:1]]:
        d = dict(g.edges[a, b, key])
        line = geom if a == u else LineString(list(geom.coords)[::-1])
        cut = along if a == u else geom.length - along
        g.remove_edge(a, b, key)
        for s0, s1, n0, n1 in ((0.0, cut, a, w), (cut, line.length, w, b)):
            part = substring(line, s0, s1)
            g.add_edge(n0, n1, **(d | {"geometry": part, "length": float(part.length)}))
    return w


def _edge_line(g: nx.MultiDiGraph, u: int, v: int, d: dict) -> LineString:
    """The edge's geometry oriented u -> v (the straight segment when it has none)."""
    a, b = g.nodes[u], g.nodes[v]
    geom = d.get("geometry")
    if geom is None:
        return LineString([(a["x"], a["y"]), (b["x"], b["y"])])
    x0, y0 = geom.coords[0]
    if (x0 - a["x"]) ** 2 + (y0 - a["y"]) ** 2 > (x0 - b["x"]) ** 2 + (y0 - b["y"]) ** 2:
        return LineString(list(geom.coords)[::-1])
    return geom


def _radius(poly: Polygon | MultiPolygon, x: float, y: float) -> float:
    """The farthest outline vertex from (x, y)."""
    pieces = poly.geoms if isinstance(poly, MultiPolygon) else (poly,)
    return max(math.hypot(px - x, py - y) for piece in pieces for px, py in piece.exterior.coords)


def multipolygon(rel, osm: OsmData, local: Callable[[int], tuple[float, float]]) -> tuple[MultiPolygon | None, str]:
    """(shape, why not) of a multipolygon relation: the rings its outer member ways close (a ring may be
    split over several ways), less those of its inner members. Members missing from the file (a relation
    cut by the extract) are left out; (None, why) when no outer ring closes."""
    rings: dict[bool, list[LineString]] = {True: [], False: []}
    missing = 0
    for mtype, ref, role in rel.members:
        if mtype != "way":
            continue
        way = osm.ways.get(ref)
        if way is None or len(way.nodes) < 2 or any(n not in osm.nodes for n in way.nodes):
            missing += 1
            continue
        rings[role != "inner"].append(LineString([local(n) for n in way.nodes]))
    gone = f" ({missing} member way(s) missing from the file)" if missing else ""
    try:
        outer = unary_union(list(polygonize(unary_union(rings[True])))) if rings[True] else None
        if outer is not None and not outer.is_empty and rings[False]:
            outer = outer.difference(unary_union(list(polygonize(unary_union(rings[False])))))
    except (ValueError, GEOSException):
        return None, f"its outer ring(s) are not a valid polygon{gone}"
    if outer is not None and not outer.is_valid:
        outer = outer.buffer(0)
    if isinstance(outer, Polygon):
        outer = MultiPolygon([outer])
    if not isinstance(outer, MultiPolygon) or outer.is_empty or outer.area <= 0:
        return None, f"no outer ring of the multipolygon closes{gone}"
    return outer, ""


def _with_building(place: Place, at: tuple[float, float], buildings: list[tuple[str, Polygon]]) -> Place:
    """The place with `building` set to the smallest named building outline containing `at`."""
    if place.kind == "building":
        return place
    pt = Point(at)
    inside = [(poly.area, name) for name, poly in buildings if poly.covers(pt)]
    return replace(place, building=min(inside)[1]) if inside else place


def _place_kind(tags: dict[str, str]) -> str:
    """A place's kind from its tags: room=*, elevator hall, lobby, lab, room, building, amenity..."""
    name = (tags.get("name") or "").lower()
    if tags.get("room"):
        return tags["room"]
    if "elevator hall" in name or "lift lobby" in name:
        return "elevator_hall"
    if "lobby" in name:
        return "lobby"
    if " lab" in f" {name}":
        return "lab"
    if tags.get("highway") == "elevator":
        return "elevator"
    if tags.get("indoor") == "room":
        return "room"
    if "building" in tags:
        return "building"
    for key in ("amenity", "shop", "entrance"):
        if key in tags:
            return tags[key] if key != "entrance" else "entrance"
    if tags.get("highway"):
        return tags["highway"]
    return tags.get("indoor") or "place"
