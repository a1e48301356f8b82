"""The map model other layers code against: `CampusMap`, `Place`, `Elevator`, `NearestPoint`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import networkx as nx
import numpy as np
import shapely
from pyproj import Transformer
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.ops import unary_union

from maps.errors import MapError
from maps.levels import format_level
from maps.report import LoadReport

LEVEL_TOL = 1e-6


@dataclass(frozen=True)
class Place:
    """A named place (room, lab, lobby, elevator hall, building...) snapped to a graph node.

    `name` or `ref` may be None (never both); `level` is the level of `node`; `building` is the name
    of the building outline the place is mapped in, when the map has one.
    """

    name: str | None
    ref: str | None
    level: float
    node: int
    kind: str
    x: float = 0.0
    y: float = 0.0
    osm_id: str = ""
    building: str | None = None

    @property
    def label(self) -> str:
        """`name (ref)`, or whichever of the two exists."""
        if self.name and self.ref:
            return f"{self.name} ({self.ref})"
        return self.name or self.ref or f"node {self.node}"

    def to_json(self) -> dict:
        """`{"name", "ref", "level", "node", "kind", "x", "y", "osm_id", "building"}`."""
        return {"name": self.name, "ref": self.ref, "level": self.level, "node": self.node, "kind": self.kind,
                "x": round(self.x, 2), "y": round(self.y, 2), "osm_id": self.osm_id, "building": self.building}  # fmt: skip


@dataclass(frozen=True)
class Elevator:
    """An elevator: its position and the graph node it serves on each level."""

    id: str
    x: float
    y: float
    nodes: dict[float, int] = field(default_factory=dict)

    @property
    def levels(self) -> tuple[float, ...]:
        """The levels served, sorted."""
        return tuple(sorted(self.nodes))


@dataclass(frozen=True)
class NearestPoint:
    """The nearest point on a walkable edge: position, the edge `(u, v, key)`, distance along it from u."""

    x: float
    y: float
    edge: tuple[int, int, int]
    along_m: float
    distance_m: float
    level: float = 0.0


class CampusMap:
    """A walkable multi-level map in metres.

    `graph`: networkx.MultiDiGraph; node attrs x, y (m), level, lat, lon; edge attrs length (m),
    kind ("walk" | "stairs" | "elevator"), width (m), level, geometry (LineString, optional).
    Build it with `maps.load_map`; `CampusMap(graph, ...)` wraps an already projected graph.
    `report`: the `maps.report.LoadReport` of the file it was loaded from.
    """

    def __init__(
        self,
        graph: nx.MultiDiGraph,
        *,
        places: tuple[Place, ...] = (),
        elevators: tuple[Elevator, ...] = (),
        center: tuple[float, float] = (0.0, 0.0),
        name: str = "map",
        path: Path | None = None,
        areas: tuple[tuple[float, Polygon, str], ...] = (),
        report: LoadReport | None = None,
    ) -> None:
        self.graph = graph
        self.places = tuple(places)
        self.elevators = tuple(elevators)
        self.center = center
        self.name = name
        self.path = path
        self.areas = tuple(areas)
        self.report = report  # what the loader used and could not (maps.report); None when built by hand
        self.crs = f"+proj=aeqd +lat_0={center[0]:.9f} +lon_0={center[1]:.9f} +datum=WGS84 +units=m +no_defs"
        self._to_local = Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)
        self._to_geo = Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)
        self.levels: tuple[float, ...] = tuple(sorted({float(d["level"]) for _, d in graph.nodes(data=True)}))
        self._corridors: dict[float, Polygon | MultiPolygon] = {}

    def __repr__(self) -> str:
        return (
            f"CampusMap({self.name!r}, nodes={self.graph.number_of_nodes()}, "
            f"edges={self.graph.number_of_edges()}, levels={self.levels}, places={len(self.places)})"
        )

    # -- coordinates -------------------------------------------------------------------------------
    def to_local(self, lat: float, lon: float) -> tuple[float, float]:
        """WGS84 (lat, lon) -> local (x east, y north) in metres."""
        x, y = self._to_local.transform(lon, lat)
        return float(x), float(y)

    def to_geo(self, x: float, y: float) -> tuple[float, float]:
        """Local (x, y) in metres -> WGS84 (lat, lon)."""
        lon, lat = self._to_geo.transform(x, y)
        return float(lat), float(lon)

    def check_level(self, level: float) -> float:
        """The map's level equal to `level` (as float); MapError listing the levels if none is."""
        try:
            value = float(level)
        except (TypeError, ValueError):
            raise MapError(f"level {level!r} is not a number; levels: {self.levels_text()}") from None
        for lv in self.levels:
            if abs(lv - value) <= LEVEL_TOL:
                return lv
        raise MapError(f"level {format_level(value)} does not exist on {self.name}; levels: {self.levels_text()}")

    def levels_text(self) -> str:
        """The levels as `1, 2`."""
        return ", ".join(format_level(lv) for lv in self.levels)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of all nodes, metres."""
        return self._bounds

    @cached_property
    def _bounds(self) -> tuple[float, float, float, float]:
        xy = self.node_xy
        return float(xy[:, 0].min()), float(xy[:, 1].min()), float(xy[:, 0].max()), float(xy[:, 1].max())

    @cached_property
    def node_ids(self) -> np.ndarray:
        """(N,) int64 node ids in graph order."""
        return np.fromiter(self.graph.nodes, dtype=np.int64, count=self.graph.number_of_nodes())

    @cached_property
    def node_xy(self) -> np.ndarray:
        """(N, 2) float64 node positions in graph order."""
        g = self.graph
        return np.array([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in g.nodes], dtype=np.float64).reshape(-1, 2)

    def node_pose(self, node) -> tuple[float, float, float, float]:
        """(x, y, yaw, level) at graph node `node`, facing along its first edge on the same level (yaw 0
        when it has none). MapError for a node the map does not have."""
        g = self.graph
        if node not in g.nodes:
            raise MapError(f"map {self.name}: no node {node!r}")
        d = g.nodes[node]
        heading = 0.0
        nbrs = [v for v in g.successors(node) if g.nodes[v].get("level") == d["level"]]
        if nbrs:
            n = g.nodes[nbrs[0]]
            heading = math.atan2(n["y"] - d["y"], n["x"] - d["x"])
        return float(d["x"]), float(d["y"]), heading, float(d["level"])

    # -- geometry ----------------------------------------------------------------------------------
    def edge_geometry(self, u: int, v: int, key: int) -> LineString:
        """The edge's LineString from u to v (the stored geometry, or the straight segment)."""
        data = self.graph.edges[u, v, key]
        geom = data.get("geometry")
        a = self.graph.nodes[u]
        b = self.graph.nodes[v]
        if geom is None:
            return LineString([(a["x"], a["y"]), (b["x"], b["y"])])
        x0, y0 = geom.coords[0]
        if (x0 - a["x"]) ** 2 + (y0 - a["y"]) ** 2 > (x0 - b["x"]) ** 2 + (y0 - b["y"]) ** 2 + 1e-9:
            geom = LineString(list(geom.coords)[::-1])
        return geom

    def edge_levels(self, u: int, v: int) -> tuple[float, float]:
        """(lowest, highest) level an edge touches."""
        lu = float(self.graph.nodes[u]["level"])
        lv = float(self.graph.nodes[v]["level"])
        return (lu, lv) if lu <= lv else (lv, lu)

    def corridors(self, level: float) -> Polygon | MultiPolygon:
        """The walkable area of one level: its walk and stairs edges buffered by width/2 (shapely)."""
        lv = self.check_level(level)
        if lv not in self._corridors:
            parts = []
            for u, v, k, d in self._level_edges(lv):
                parts.append(self.edge_geometry(u, v, k).buffer(max(float(d.get("width", 2.0)), 0.2) / 2.0))
            self._corridors[lv] = unary_union(parts) if parts else Polygon()
        return self._corridors[lv]

    def corridors_within(self, level: float, bounds: tuple[float, float, float, float]) -> Polygon | MultiPolygon:
        """The walkable area of one level inside `bounds` (minx, miny, maxx, maxy): only the edges near
        the box are buffered and merged, so its cost follows the box, not the map (`corridors` merges the
        whole level; that is clipped instead when it is merged already or the box holds most of the
        level's edges). The same area as `corridors(level)` clipped to the box, up to the last bits of the
        vertices."""
        lv = self.check_level(level)
        tree, keys, geoms = self._edge_index[lv]
        if not keys:
            return Polygon()
        widths = self._edge_widths[lv]
        clip = shapely.box(*bounds)
        hits = tree.query(clip.buffer(float(widths.max()) / 2.0))
        if len(hits) == 0:
            return Polygon()
        if lv in self._corridors or 2 * len(hits) >= len(keys):  # merged already, or most of the level anyway
            return self.corridors(lv).intersection(clip)
        return unary_union([geoms[i].buffer(widths[i] / 2.0) for i in sorted(hits)]).intersection(clip)

    @cached_property
    def _edge_widths(self) -> dict[float, np.ndarray]:
        """Per level, the corridor width of each edge of `_edge_index` (as `corridors` buffers them)."""
        return {lv: np.array([max(float(self.graph.edges[k].get("width", 2.0)), 0.2) for k in keys] or [0.2])
                for lv, (_, keys, _) in self._edge_index.items()}

    def _level_edges(self, level: float):
        """Undirected walk/stairs edges touching `level` (one direction of each pair)."""
        seen: set[tuple[int, int]] = set()
        for u, v, k, d in self.graph.edges(keys=True, data=True):
            if d.get("kind") == "elevator":
                continue
            lo, hi = self.edge_levels(u, v)
            if not (lo - LEVEL_TOL <= level <= hi + LEVEL_TOL):
                continue
            pair = (min(u, v), max(u, v), k)
            if pair in seen:
                continue
            seen.add(pair)
            yield u, v, k, d

    @cached_property
    def _edge_index(self) -> dict[float, tuple[shapely.STRtree, list[tuple[int, int, int]], list[LineString]]]:
        out = {}
        for lv in self.levels:
            keys, geoms = [], []
            for u, v, k, _ in self._level_edges(lv):
                keys.append((u, v, k))
                geoms.append(self.edge_geometry(u, v, k))
            out[lv] = (shapely.STRtree(geoms), keys, geoms)
        return out

    def nearest_walkable(self, x: float, y: float, level: float | None = None) -> NearestPoint:
        """The nearest point on a walkable (walk or stairs) edge of `level` (None: any level)."""
        levels = self.levels if level is None else (self.check_level(level),)
        best: NearestPoint | None = None
        pt = Point(float(x), float(y))
        for lv in levels:
            tree, keys, geoms = self._edge_index[lv]
            if not keys:
                continue
            i = int(tree.nearest(pt))
            geom = geoms[i]
            along = float(geom.project(pt))
            near = geom.interpolate(along)
            dist = float(math.hypot(near.x - x, near.y - y))
            if best is None or dist < best.distance_m - 1e-6:
                best = NearestPoint(float(near.x), float(near.y), keys[i], along, dist, lv)
        if best is None:
            raise MapError(f"no walkable edge on {self.name}" + ("" if level is None else f" at level {level}"))
        return best
