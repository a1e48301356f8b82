"""Generated street-like graphs for benchmarks and scale tests (no file involved)."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
from pyproj import Transformer

from maps.model import CampusMap


def street_grid(n_nodes: int = 100_000, *, spacing_m: float = 40.0, jitter: float = 0.25, drop: float = 0.12,
                seed: int = 0, center: tuple[float, float] = (1.2949, 103.7737)) -> CampusMap:  # fmt: skip
    """A jittered grid of about `n_nodes` junctions, with `drop` of its streets removed, one level (0).

    Streets are bidirectional walk edges (both directions, width 6 m); positions are in metres around
    `center` (lat, lon). Deterministic for a given seed.
    """
    if n_nodes < 4:
        raise ValueError(f"street_grid needs n_nodes >= 4, got {n_nodes}")
    side = math.isqrt(n_nodes - 1) + 1
    rng = np.random.default_rng(seed)
    ii, jj = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    xs = (jj.ravel() - side / 2) * spacing_m + rng.uniform(-jitter, jitter, side * side) * spacing_m
    ys = (ii.ravel() - side / 2) * spacing_m + rng.uniform(-jitter, jitter, side * side) * spacing_m
    n = min(n_nodes, side * side)
    crs = f"+proj=aeqd +lat_0={center[0]:.9f} +lon_0={center[1]:.9f} +datum=WGS84 +units=m +no_defs"
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(xs[:n], ys[:n])
    g = nx.MultiDiGraph(crs=crs)
    g.add_nodes_from(
        (i, {"x": float(xs[i]), "y": float(ys[i]), "level": 0.0, "lat": float(lat[i]), "lon": float(lon[i])})
        for i in range(n)
    )
    a = np.arange(side * side).reshape(side, side)
    pairs = np.concatenate([np.stack([a[:, :-1].ravel(), a[:, 1:].ravel()], 1),
                            np.stack([a[:-1, :].ravel(), a[1:, :].ravel()], 1)])  # fmt: skip
    pairs = pairs[(pairs < n).all(axis=1)]
    pairs = pairs[rng.random(len(pairs)) >= drop]
    lengths = np.hypot(xs[pairs[:, 0]] - xs[pairs[:, 1]], ys[pairs[:, 0]] - ys[pairs[:, 1]])
    attrs = [
        {"length": float(L), "kind": "walk", "width": 6.0, "level": 0.0, "highway": "residential"} for L in lengths
    ]
    g.add_edges_from((int(u), int(v), 0, d) for (u, v), d in zip(pairs, attrs))
    g.add_edges_from((int(v), int(u), 0, dict(d)) for (u, v), d in zip(pairs, attrs))
    giant = max(nx.weakly_connected_components(g), key=len)
    g.remove_nodes_from([v for v in list(g.nodes) if v not in giant])
    return CampusMap(g, center=center, name=f"street-grid-{n_nodes}")


def sit_building(floors: tuple[int, ...] = (-1, 0, 1, 2, 3), *, elevator: str = "polygon",
                 center: tuple[float, float] = (51.0, 13.7)) -> str:  # fmt: skip
    """OSM XML of a building in Simple Indoor Tagging, one floor per level in `floors` (consecutive).

    Each floor (own nodes): an L-shaped `indoor=corridor` (x 0-30, y 0-3, east wing to y 12); rooms
    `L{level}.1` (door on the corridor), `L{level}.2` (door on the corridor and one into `L{level}.3`,
    a room reached only through it) and `L{level}.4` (no door). One staircase (`indoor=area`,
    `stairs=yes`, `level=a;b;...`) with a door per floor, and an elevator: a `highway=elevator` +
    `indoor=room` polygon with `level=lo-hi` touching every corridor (elevator="polygon") or a
    `highway=elevator` node inside the corridors (elevator="node"). elevator="stacked": the elevator and the
    staircase mapped once per floor instead, the same outline on every floor with its own nodes and
    `level=<that floor>` (the elevator as `indoor=elevator`, the staircase with that floor's door only).
    Floor 0 has `entrance=main` at the corridor's west end, reached by an outdoor footway (no level tag).
    Refs are on the rooms only.
    """
    if elevator not in ("polygon", "node", "stacked"):
        raise ValueError(f"sit_building elevator must be 'polygon', 'node' or 'stacked', got {elevator!r}")
    floors = tuple(sorted(floors))
    if len(floors) < 2 or floors != tuple(range(floors[0], floors[-1] + 1)):
        raise ValueError(f"sit_building needs at least two consecutive floors, got {floors!r}")
    m_lat = 111_320.0
    m_lon = m_lat * math.cos(math.radians(center[0]))
    nodes: list[str] = []
    ways: list[str] = []
    counter = iter(range(1, 10**9))

    def tags_xml(tags: dict[str, str]) -> str:
        return "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())

    def node(x: float, y: float, **tags: str) -> int:
        nid = next(counter)
        lat, lon = center[0] + y / m_lat, center[1] + x / m_lon
        nodes.append(f'  <node id="{nid}" lat="{lat:.8f}" lon="{lon:.8f}">{tags_xml(tags)}</node>')
        return nid

    def way(refs: list[int], tags: dict[str, str], closed: bool = True) -> None:
        wid = next(counter)
        nds = "".join(f'<nd ref="{r}"/>' for r in ([*refs, refs[0]] if closed else refs))
        ways.append(f'  <way id="{wid}">{nds}{tags_xml(tags)}</way>')

    stair_doors = {lv: node(20.5 + 0.5 * i, 0.0, door="hinged", level=str(lv)) for i, lv in enumerate(floors)}
    for lv in floors:
        level = str(lv)
        door_a = node(5, 3, door="hinged")  # no level tag: the room's and corridor's level
        door_b = node(11, 3, door="hinged", level=level)
        door_bc = node(14, 6, door="no", level=level)  # an opening between two rooms
        ring = [node(0, 0), stair_doors[lv], node(30, 0), node(30, 12), node(27, 12), node(27, 3), door_b,
                door_a, node(0, 3)]  # fmt: skip
        if lv == 0:
            entrance = node(0, 1.5, door="yes", entrance="main", level="0")
            ring.append(entrance)
            way([node(-10, 1.5), entrance], {"highway": "footway"}, closed=False)
        way(ring, {"indoor": "corridor", "level": level})
        c8, c14 = node(8, 3), node(14, 3)
        room_tags = {"indoor": "room", "level": level}
        way([node(2, 3), door_a, c8, node(8, 9), node(2, 9)], {**room_tags, "ref": f"L{lv}.1"})
        c14n = node(14, 9)
        way([c8, door_b, c14, door_bc, c14n, node(8, 9)], {**room_tags, "ref": f"L{lv}.2"})
        way([c14, node(20, 3), node(20, 9), c14n, door_bc], {**room_tags, "ref": f"L{lv}.3"})
        way([node(20.2, 3), node(26, 3), node(26, 9), node(20.2, 9)], {**room_tags, "ref": f"L{lv}.4"})
        if elevator == "node" and lv == floors[0]:
            node(15.5, 1.5, highway="elevator", level=";".join(str(f) for f in floors), ref="Lift")
        if elevator == "stacked":
            way([node(20, -4), node(23, -4), node(23, 0), stair_doors[lv], node(20, 0)],
                {"indoor": "area", "stairs": "yes", "level": level})  # fmt: skip
            way([node(14, -3), node(17, -3), node(17, 0), node(14, 0)], {"indoor": "elevator", "level": level})
    if elevator != "stacked":
        stairs_ring = [node(20, -4), node(23, -4), node(23, 0), *reversed(stair_doors.values()), node(20, 0)]
        way(stairs_ring, {"indoor": "area", "stairs": "yes", "level": ";".join(str(f) for f in floors)})
    if elevator == "polygon":
        way([node(14, -3), node(17, -3), node(17, 0), node(14, 0)],
            {"indoor": "room", "highway": "elevator", "level": f"{floors[0]}-{floors[-1]}", "ref": "Lift"})  # fmt: skip
    return "\n".join(['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="maps.synthetic">',
                      *nodes, *ways, "</osm>", ""])  # fmt: skip


def campus_grid_osm(side_m: float = 2000.0, *, spacing_m: float = 40.0, width_m: float = 3.0,
                    center: tuple[float, float] = (1.2949, 103.7737)) -> str:  # fmt: skip
    """OSM XML of a `side_m` x `side_m` campus of footways on a grid `spacing_m` apart (`width=width_m`),
    one way per grid line, one level, with a named place at each corner and one at the centre
    ("Centre", "Corner SW", ...): a campus of a given size for start-up benchmarks of the simulator,
    loaded through the same path as a real file (`maps.load_map`)."""
    if not (math.isfinite(side_m) and math.isfinite(spacing_m) and 0 < spacing_m <= side_m):
        raise ValueError(f"campus_grid_osm needs 0 < spacing_m <= side_m, got {spacing_m!r}, {side_m!r}")
    n = int(side_m // spacing_m) + 1
    half = (n - 1) * spacing_m / 2
    crs = f"+proj=aeqd +lat_0={center[0]:.9f} +lon_0={center[1]:.9f} +datum=WGS84 +units=m +no_defs"
    to_geo = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    names = {(0, 0): "Corner SW", (n - 1, 0): "Corner SE", (0, n - 1): "Corner NW", (n - 1, n - 1): "Corner NE",
             (n // 2, n // 2): "Centre"}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="maps.synthetic">']
    for j in range(n):
        for i in range(n):
            lon, lat = to_geo.transform(i * spacing_m - half, j * spacing_m - half)
            tag = f'<tag k="name" v="{names[i, j]}"/>' if (i, j) in names else ""
            lines.append(f'  <node id="{1 + j * n + i}" lat="{lat:.8f}" lon="{lon:.8f}">{tag}</node>')
    tags = f'<tag k="highway" v="footway"/><tag k="width" v="{width_m:g}"/>'
    for k in range(n):
        row = "".join(f'<nd ref="{1 + k * n + i}"/>' for i in range(n))
        col = "".join(f'<nd ref="{1 + j * n + k}"/>' for j in range(n))
        lines.append(f'  <way id="{1 + k}">{row}{tags}</way>')
        lines.append(f'  <way id="{1 + n + k}">{col}{tags}</way>')
    return "\n".join([*lines, "</osm>", ""])
