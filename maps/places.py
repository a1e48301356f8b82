"""Named places of a map: named nodes and areas (rooms, buildings) snapped to walkable graph nodes."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import Point, Polygon

from maps.levels import parse_levels
from maps.model import Place
from maps.osm import OsmData


def find_places(
    g: nx.MultiDiGraph,
    osm: OsmData,
    local: Callable[[int], tuple[float, float]],
    default_level: float,
    place_snap_m: float,
) -> tuple[tuple[Place, ...], tuple]:
    """(places, areas): every named node or closed way as a `Place` on a graph node of its level.

    Named graph nodes are places as they are (each level copy of a named elevator); named nodes off
    the graph and named areas are snapped to a node within `place_snap_m` (for an area, a door or
    entrance on its outline first). `areas` lists (level, Polygon, kind) of rooms and buildings
    for drawing. `local(node_id)` gives an OSM node's local (x, y).
    """
    ids = list(g.nodes)
    by_level: dict[float, tuple[cKDTree, list[int]]] = {}
    for lv in sorted({float(g.nodes[n]["level"]) for n in ids}):
        members = [n for n in ids if float(g.nodes[n]["level"]) == lv]
        by_level[lv] = (cKDTree([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in members]), members)
    default = float(default_level)
    places: list[Place] = []
    seen: set[tuple] = set()
    copies_of = defaultdict(list)
    for n, d in g.nodes(data=True):
        copies_of[d.get("osm_node", n)].append(n)

    def add(tags: dict[str, str], node: int, osm_id: str) -> None:
        name, ref = tags.get("name") or None, tags.get("ref") or None
        nd = g.nodes[node]
        key = (name, ref, nd["level"], node)
        if key in seen:
            return
        seen.add(key)
        places.append(Place(name, ref, float(nd["level"]), int(node), _place_kind(tags), float(nd["x"]),
                            float(nd["y"]), osm_id))  # fmt: skip

    def snap(x: float, y: float, level: float | None, prefer=None) -> int | None:
        levels = [level] if level in by_level else list(by_level)
        best, best_d = None, place_snap_m
        for lv in levels:
            tree, members = by_level[lv]
            k = min(8, len(members))
            dists, idx = tree.query((x, y), k=k)
            for dist, i in zip(np.atleast_1d(dists), np.atleast_1d(idx)):
                if i >= len(members):
                    continue
                score = float(prefer(members[i]) if prefer else dist)
                if score <= best_d:
                    best, best_d = members[i], score
        return best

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
        lvls = parse_levels(tags.get("level"))
        x, y = local(nid)
        target = snap(x, y, lvls[0] if lvls else default)
        if target is not None:
            add(tags, target, f"node/{nid}")
    areas = []
    for way in osm.ways.values():
        tags = way.tags
        if not way.closed or "highway" in tags:
            continue
        lvls = parse_levels(tags.get("level"))
        try:
            poly = Polygon([local(n) for n in way.nodes])
        except KeyError:
            continue
        if not poly.is_valid or poly.area <= 0:
            continue
        if tags.get("indoor") in ("room", "area", "corridor") or "building" in tags:
            areas.append((lvls[0] if lvls else None, poly, tags.get("indoor") or "building"))
        if not (tags.get("name") or tags.get("ref")):
            continue
        c = poly.centroid

        def prefer(n, poly=poly, c=c):
            nd = g.nodes[n]
            pt = Point(nd["x"], nd["y"])
            near_door = ("door" in nd or "entrance" in nd) and poly.exterior.distance(pt) <= 3.0
            return (0.0 if near_door else poly.distance(pt) + 5.0) + 1e-3 * pt.distance(c)

        target = snap(c.x, c.y, lvls[0] if lvls else default, prefer)
        if target is None:
            target = snap(c.x, c.y, None, prefer)
        if target is not None:
            add(tags, target, f"way/{way.id}")
    places.sort(key=lambda p: (p.level, (p.name or p.ref or "").lower(), p.ref or ""))
    return tuple(places), tuple(areas)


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
