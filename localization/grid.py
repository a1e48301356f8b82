"""Rasterized map prior: per-level distance to the walkable area, nearest edge and its heading.

Built once per map from the corridor geometry (`m.corridors(level)`) and the edges of `m.graph`,
in tiles near the walkable area (`localization.tiles`; rasterised by `localization.raster`);
afterwards every particle lookup is an integer index into numpy arrays, so weighting thousands
of particles costs microseconds, not shapely calls.
"""

from __future__ import annotations

import logging
import math
import time
import weakref
from dataclasses import dataclass

import numpy as np

from core.config import ConfigError, check
from localization.raster import Frame, LevelRaster, Segments
from localization.tiles import LAZY_BLOCK, TileStore

log = logging.getLogger(__name__)

DEFAULT_WIDTH_M = 2.0
ELEVATOR_CAB_RADIUS_M = 1.5


@dataclass(frozen=True)
class EdgeInfo:
    """One undirected walkable edge: its graph key and its centerline polyline (K,2) from u to v."""

    key: tuple
    kind: str
    levels: tuple[int, ...]
    coords: np.ndarray  # (K, 2) float64
    cum: np.ndarray  # (K,) cumulative length along the polyline
    width: float

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    def project(self, x: float, y: float) -> tuple[float, float]:
        """(along_m from u, distance_m) of the point's projection onto the centerline."""
        a = self.coords[:-1]
        b = self.coords[1:]
        ab = b - a
        L2 = np.maximum((ab**2).sum(axis=1), 1e-12)
        t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / L2, 0.0, 1.0)
        px = a[:, 0] + t * ab[:, 0]
        py = a[:, 1] + t * ab[:, 1]
        d = np.hypot(px - x, py - y)
        i = int(np.argmin(d))
        return float(self.cum[i] + t[i] * math.sqrt(L2[i])), float(d[i])


def _edge_levels(graph, u, v, data, level_index: dict[float, int]) -> tuple[int, ...]:
    found = set()
    for n in (u, v):
        lv = graph.nodes[n].get("level")
        if lv is not None and float(lv) in level_index:
            found.add(level_index[float(lv)])
    if not found and data.get("level") is not None and float(data["level"]) in level_index:
        found.add(level_index[float(data["level"])])
    return tuple(sorted(found))


def _edge_coords(graph, u, v, data) -> np.ndarray:
    geom = data.get("geometry")
    if geom is not None:
        coords = np.asarray(geom.coords, dtype=np.float64)[:, :2]
        start = np.array([graph.nodes[u]["x"], graph.nodes[u]["y"]], dtype=np.float64)
        if np.hypot(*(coords[0] - start)) > np.hypot(*(coords[-1] - start)):
            coords = coords[::-1].copy()
    else:
        coords = np.array(
            [[graph.nodes[u]["x"], graph.nodes[u]["y"]], [graph.nodes[v]["x"], graph.nodes[v]["y"]]],
            dtype=np.float64,
        )
    return coords


@dataclass(frozen=True)
class TileConfig:
    """How `MapGrid` keeps its cells: the tiles within `near_m` of the walkable area are built at
    start, any other tile when a lookup first touches it, the last `lazy_tiles` of those kept."""

    near_m: float = 2.0
    lazy_tiles: int = 4096

    def __post_init__(self) -> None:
        check(isinstance(self.near_m, int | float) and not isinstance(self.near_m, bool)
              and math.isfinite(self.near_m) and 0 <= self.near_m <= 50, "TileConfig", "near_m", self.near_m,
              "expected a number in [0, 50] m")
        check(isinstance(self.lazy_tiles, int) and not isinstance(self.lazy_tiles, bool)
              and LAZY_BLOCK**2 <= self.lazy_tiles <= 10**7, "TileConfig", "lazy_tiles", self.lazy_tiles,
              f"expected an int in [{LAZY_BLOCK**2}, 10000000]")


class MapGrid:
    """Per-level rasters of a CampusMap-like map (levels, graph, corridors(level), elevators).

    Per cell and level: `off` (metres to the walkable area, 0 inside), the nearest edge (index into
    `edges` of the nearest centreline of that level, -1 where the level has no edge) and its heading
    (direction of that nearest centreline segment, rad). Cell (i, j) covers x in
    [x0 + j*res, x0 + (j+1)*res), y likewise with i, over the nodes' bounding box grown by
    `margin_m` (points beyond it read its border cells plus their distance to it).

    The cells are kept in tiles (`localization.tiles`): those near the walkable area are built at
    start, the rest on demand, so memory follows the walkable area, not the bounding box. Every
    value equals the one of a raster of the whole box wherever the nearest walkable cell (for the
    edge: the nearest cell of an edge's band) is within `margin_m`; beyond, `off` is a lower bound
    above `margin_m` and the edge the nearest centreline.
    """

    def __init__(self, campus_map, resolution_m: float = 0.25, margin_m: float = 30.0,
                 tiles: TileConfig | None = None) -> None:  # fmt: skip
        t0 = time.monotonic()
        if not (math.isfinite(resolution_m) and 0 < resolution_m <= 2.0):
            raise ConfigError(f"MapGrid.resolution_m = {resolution_m!r}: expected metres in (0, 2]")
        if not (math.isfinite(margin_m) and margin_m > 0):
            raise ConfigError(f"MapGrid.margin_m = {margin_m!r}: expected a finite number > 0 (metres)")
        self.tile_config = tiles or TileConfig()
        self.levels: tuple[float, ...] = tuple(float(lv) for lv in campus_map.levels)
        self.level_index = {lv: i for i, lv in enumerate(self.levels)}
        self.res = float(resolution_m)
        graph = campus_map.graph
        xs = np.array([d["x"] for _, d in graph.nodes(data=True)], dtype=np.float64)
        ys = np.array([d["y"] for _, d in graph.nodes(data=True)], dtype=np.float64)
        if xs.size == 0:
            raise ValueError("map graph has no nodes")
        self.x0 = float(xs.min() - margin_m)
        self.y0 = float(ys.min() - margin_m)
        self.W = math.ceil((xs.max() + margin_m - self.x0) / self.res) + 1
        self.H = math.ceil((ys.max() + margin_m - self.y0) / self.res) + 1
        self.frame = Frame(self.x0, self.y0, self.res, self.H, self.W)
        self.edges: list[EdgeInfo] = self._collect_edges(graph)
        segs = _segments(self.edges)
        self._seg_edge = np.append(segs.edge, np.int32(-1))  # index -1 (no segment) reads -1 / 0 rad
        self._seg_heading = np.append(segs.heading, np.float32(0.0))
        rasters = []
        for li, lv in enumerate(self.levels):
            ids = [k for k in range(segs.edge.size) if li in self.edges[segs.edge[k]].levels]
            rasters.append(LevelRaster(self.frame, segs, np.array(ids, dtype=np.int64), campus_map.corridors(lv),
                                       self._discs(campus_map, lv)))  # fmt: skip
        self.store = TileStore(self.frame, rasters, self.tile_config.near_m, margin_m, self.tile_config.lazy_tiles)
        st = self.store.stats()
        log.debug("map grid %dx%dx%d at %.2f m: %d tiles near the walkable area (%.0f MB) built in %.2f s",
                  len(self.levels), self.H, self.W, self.res, st["eager_tiles"], st["nbytes"] / 2**20,
                  time.monotonic() - t0)  # fmt: skip

    # ---------------------------------------------------------------- building
    def _collect_edges(self, graph) -> list[EdgeInfo]:
        seen: set = set()
        edges: list[EdgeInfo] = []
        for u, v, k, data in graph.edges(keys=True, data=True):
            kind = str(data.get("kind", "walk"))
            if kind == "elevator":
                continue
            length = round(float(data.get("length", 0.0)), 1)
            ident = (frozenset((u, v)), length)
            if ident in seen:
                continue
            seen.add(ident)
            levels = _edge_levels(graph, u, v, data, self.level_index)
            if not levels:
                continue
            coords = _edge_coords(graph, u, v, data)
            seg = np.hypot(*np.diff(coords, axis=0).T)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            width = data.get("width")
            try:
                width = float(width) if width is not None else DEFAULT_WIDTH_M
            except (TypeError, ValueError):
                width = DEFAULT_WIDTH_M
            if not math.isfinite(width) or width <= 0:
                width = DEFAULT_WIDTH_M
            edges.append(EdgeInfo((u, v, k), kind, levels, coords, cum, width))
        return edges

    def _discs(self, campus_map, lv: float) -> list:
        """The elevator cabs serving level `lv`: (x, y, radius, cell box) each."""
        out = []
        for el in getattr(campus_map, "elevators", ()):
            if lv in {float(k) for k in getattr(el, "nodes", {})}:
                r = ELEVATOR_CAB_RADIUS_M
                box = (*self.frame.row_range(el.y - r, el.y + r), *self.frame.col_range(el.x - r, el.x + r))
                out.append((el.x, el.y, r, box))
        return out

    # ----------------------------------------------------------------- lookups
    def cells(self, x: np.ndarray, y: np.ndarray):
        """(row, col, outside_m): clipped cell indices of points (N,) and their distance beyond the grid."""
        fj = (x - self.x0) / self.res
        fi = (y - self.y0) / self.res
        j = np.clip(fj.astype(np.int64), 0, self.W - 1)
        i = np.clip(fi.astype(np.int64), 0, self.H - 1)
        ex = np.maximum(np.maximum(-fj, fj - (self.W - 1)), 0.0)
        ey = np.maximum(np.maximum(-fi, fi - (self.H - 1)), 0.0)
        outside = np.hypot(ex, ey) * self.res
        return i, j, outside

    def off_distance(self, level_idx: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) metres from each point to the walkable area of its level (0 inside)."""
        i, j, outside = self.cells(x, y)
        return self.store.off_at(level_idx, i, j) + outside

    def off_distance_any(self, x: float, y: float) -> float:
        """Metres from a point to the walkable area of the nearest level."""
        i, j, outside = self.cells(np.array([x]), np.array([y]))
        n = len(self.levels)
        off = self.store.off_at(np.arange(n), np.repeat(i, n), np.repeat(j, n))
        return float(off.min() + outside[0])

    def edge_ids(self, level_idx: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) index into `edges` of the nearest edge of each point's level (-1: none)."""
        i, j, _ = self.cells(x, y)
        return self._seg_edge[self.store.seg_at(level_idx, i, j)]

    def headings(self, level_idx: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) direction (rad, from u to v) of the nearest centreline segment of each point's level."""
        i, j, _ = self.cells(x, y)
        return self._seg_heading[self.store.seg_at(level_idx, i, j)].astype(np.float64)

    def walkable_cells(self, level_idx: int) -> tuple[np.ndarray, np.ndarray]:
        """Centres (x, y) of all walkable cells of a level, in row-major order (for global seeding)."""
        ii, jj = self.store.walkable_cells(int(level_idx))
        return self.x0 + (jj + 0.5) * self.res, self.y0 + (ii + 0.5) * self.res

    def memory(self) -> dict:
        """What the grid holds: tiles built at start and on demand, `allocated_cells`, `nbytes`."""
        return self.store.stats()


def _segments(edges: list[EdgeInfo]) -> Segments:
    """Every centreline segment of `edges` in order (ends, edge index, half width, heading)."""
    a, b, edge, half, heading = [], [], [], [], []
    for ei, e in enumerate(edges):
        for (ax, ay), (bx, by) in zip(e.coords[:-1], e.coords[1:]):
            a.append((ax, ay))
            b.append((bx, by))
            edge.append(ei)
            half.append(e.width / 2.0)
            heading.append(math.atan2(by - ay, bx - ax))
    return Segments(np.array(a, dtype=np.float64).reshape(-1, 2), np.array(b, dtype=np.float64).reshape(-1, 2),
                    np.array(edge, dtype=np.int32), np.array(half, dtype=np.float64),
                    np.array(heading, dtype=np.float32))  # fmt: skip


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def grid_for(campus_map, resolution_m: float, margin_m: float) -> MapGrid:
    """The MapGrid of a map, built once per (map object, resolution, margin) and cached."""
    try:
        per_map = _CACHE.setdefault(campus_map, {})
    except TypeError:  # the map object does not support weak references
        return MapGrid(campus_map, resolution_m, margin_m)
    key = (float(resolution_m), float(margin_m))
    if key not in per_map:
        per_map[key] = MapGrid(campus_map, resolution_m, margin_m)
    return per_map[key]
