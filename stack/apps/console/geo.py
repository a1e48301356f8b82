"""The map as GeoJSON for the console's canvas, and the look-ups the console needs (pure, no bus).

`map_geojson(campus_map)` is one FeatureCollection of the walkable area of each level (`corridor`
polygons), the graph's edges (`edge` lines, with their kind: walk, stairs, elevator), the indoor areas
(`area`), the elevators and the named places (points). Coordinates are the map's own local metres
(x east, y north, `CampusMap.crs`: an azimuthal equidistant projection around the map's centre), the
frame every pose and route of the stack is in, not WGS84 longitudes and latitudes: RFC 7946 allows
another coordinate reference system by prior arrangement, and the collection says which in its
`crs` member. Every feature has a `level` (an edge between levels: `levels`, its lowest and highest;
a building outline: null, on every level).
"""

from __future__ import annotations

import math
from typing import Any

SIMPLIFY_M = 0.05
"""Corridor outlines are simplified to this tolerance (metres): invisible on the page, a smaller file."""


def _round(coords: Any, digits: int = 2) -> Any:
    if isinstance(coords, int | float):
        return round(float(coords), digits)
    return [_round(c, digits) for c in coords]


def _geometry(geom) -> dict | None:
    """A shapely geometry as a GeoJSON geometry dict (coordinates rounded to cm), None when empty."""
    from shapely.geometry import mapping

    if geom is None or geom.is_empty:
        return None
    g = mapping(geom)
    return {"type": g["type"], "coordinates": _round(g["coordinates"])}


def place_label(place) -> str:
    """What the planner is asked to go to for a place: its name, else its ref."""
    return place.name or place.ref or str(place.node)


def map_geojson(campus_map) -> dict:
    """The map as a GeoJSON FeatureCollection in local metres (see the module docstring)."""
    features: list[dict] = []
    for level in campus_map.levels:
        geom = _geometry(campus_map.corridors(level).simplify(SIMPLIFY_M, preserve_topology=True))
        if geom is not None:
            features.append({"type": "Feature", "geometry": geom, "properties": {"layer": "corridor", "level": level}})
    for i, area in enumerate(getattr(campus_map, "areas", ()) or ()):
        level, polygon = area[0], area[1]
        kind = area[2] if len(area) > 2 else "area"
        geom = _geometry(polygon)
        if geom is not None:
            features.append({"type": "Feature", "id": f"area-{i}", "geometry": geom,
                             "properties": {"layer": "area", "level": None if level is None else float(level),
                                            "kind": str(kind)}})
    g = campus_map.graph
    seen: set[tuple[int, int, int]] = set()
    for u, v, k, data in g.edges(keys=True, data=True):
        key = (min(u, v), max(u, v), k)
        if key in seen:  # a MultiDiGraph holds both directions of a way
            continue
        seen.add(key)
        lo, hi = campus_map.edge_levels(u, v)
        geom = _geometry(campus_map.edge_geometry(u, v, k))
        if geom is None:
            continue
        features.append({"type": "Feature", "geometry": geom, "properties": {
            "layer": "edge", "kind": str(data.get("kind", "walk")), "level": lo, "levels": [lo, hi],
            "width": round(float(data.get("width", 2.0)), 2)}})
    for e in campus_map.elevators:
        features.append({"type": "Feature", "id": f"elevator-{e.id}",
                         "geometry": {"type": "Point", "coordinates": _round([e.x, e.y])},
                         "properties": {"layer": "elevator", "id": str(e.id), "levels": list(e.levels),
                                        "level": min(e.levels) if e.levels else 0.0}})
    for p in campus_map.places:
        features.append({"type": "Feature", "id": f"place-{p.node}-{p.osm_id or p.label}",
                         "geometry": {"type": "Point", "coordinates": _round([p.x, p.y])},
                         "properties": {"layer": "place", "name": p.name, "ref": p.ref, "label": p.label,
                                        "goto": place_label(p), "kind": p.kind, "level": p.level, "node": p.node,
                                        "building": p.building}})
    xmin, ymin, xmax, ymax = campus_map.bounds()
    return {"type": "FeatureCollection", "name": campus_map.name,
            "crs": {"type": "local", "properties": {"units": "m", "axes": "x east, y north", "proj": campus_map.crs}},
            "bbox": _round([xmin, ymin, xmax, ymax]), "levels": list(campus_map.levels), "features": features}


def node_locator(campus_map):
    """`node_xy(node) -> (x, y, level)` of a graph node of the map, None for a node it does not have."""
    g = campus_map.graph

    def node_xy(node: int):
        if node not in g.nodes:
            return None
        d = g.nodes[node]
        x, y, lv = float(d["x"]), float(d["y"]), float(d["level"])
        return (x, y, lv) if all(math.isfinite(v) for v in (x, y, lv)) else None
    return node_xy


def search_places(campus_map, query: str, limit: int = 20) -> list[dict]:
    """Places whose name or ref contains `query` (case-insensitive), those that start with it first:
    `[{"label", "goto", "level", "x", "y"}]`."""
    q = query.strip().lower()
    scored = []
    for p in campus_map.places:
        words = [w for w in (p.name, p.ref) if w]
        hits = [w.lower().find(q) for w in words if q in w.lower()]
        if q and not hits:
            continue
        scored.append((min(hits) if hits else 0, p.label.lower(), p))
    scored.sort(key=lambda t: (t[0] != 0, t[1]))
    return [{"label": p.label, "goto": place_label(p), "level": p.level, "x": round(p.x, 2), "y": round(p.y, 2)}
            for _, _, p in scored[:limit]]
