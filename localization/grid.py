"""Rasterized map prior: per-level walkable mask, distance to the walkable area, nearest edge.

Built once per map from the corridor geometry (`m.corridors(level)`) and the edges of
`m.graph`; afterwards every particle lookup is an integer index into numpy arrays, so
weighting thousands of particles costs microseconds, not shapely calls.
"""

from __future__ import annotations

import logging
import math
import time
import weakref
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage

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


def _segment_distance(px, py, ax, ay, bx, by):
    """Distance from points (px, py) to the segment a-b (broadcasting numpy arrays)."""
    abx, aby = bx - ax, by - ay
    L2 = max(abx * abx + aby * aby, 1e-12)
    t = np.clip(((px - ax) * abx + (py - ay) * aby) / L2, 0.0, 1.0)
    return np.hypot(px - (ax + t * abx), py - (ay + t * aby))


class MapGrid:
    """Per-level rasters of a CampusMap-like map (levels, graph, corridors(level), elevators).

    Arrays are (L, H, W) with L = len(levels): `off` (float32, metres to the walkable
    area, 0 inside), `edge` (int32, index into `edges` of the nearest centerline of that
    level, -1 where the level has no edge), `heading` (float32, direction of that
    nearest centerline segment, rad). Cell (i, j) covers x in
    [x0 + j*res, x0 + (j+1)*res), y likewise with i.
    """

    def __init__(self, campus_map, resolution_m: float = 0.25, margin_m: float = 30.0) -> None:
        t0 = time.monotonic()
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
        L = len(self.levels)
        self.edges: list[EdgeInfo] = self._collect_edges(graph)
        cx = self.x0 + (np.arange(self.W) + 0.5) * self.res
        cy = self.y0 + (np.arange(self.H) + 0.5) * self.res
        self.off = np.zeros((L, self.H, self.W), dtype=np.float32)
        self.edge = np.full((L, self.H, self.W), -1, dtype=np.int32)
        self.heading = np.zeros((L, self.H, self.W), dtype=np.float32)
        for li, lv in enumerate(self.levels):
            inside, edge_id, heading = self._raster_level(campus_map, li, lv, cx, cy)
            self.heading[li] = heading
            if inside.any():
                self.off[li] = (ndimage.distance_transform_edt(~inside) * self.res).astype(np.float32)
            else:
                self.off[li] = np.float32(1e6)
            self.edge[li] = edge_id
        log.debug("map grid %dx%dx%d at %.2f m built in %.2f s", L, self.H, self.W, self.res, time.monotonic() - t0)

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

    def _raster_level(self, campus_map, li: int, lv: float, cx: np.ndarray, cy: np.ndarray):
        inside = np.zeros((self.H, self.W), dtype=bool)
        best = np.full((self.H, self.W), np.inf, dtype=np.float64)
        edge_id = np.full((self.H, self.W), -1, dtype=np.int32)
        heading = np.zeros((self.H, self.W), dtype=np.float32)
        band = 4.0
        for ei, e in enumerate(self.edges):
            if li not in e.levels:
                continue
            for (ax, ay), (bx, by) in zip(e.coords[:-1], e.coords[1:]):
                j0, j1 = self._col_range(min(ax, bx) - band, max(ax, bx) + band)
                i0, i1 = self._row_range(min(ay, by) - band, max(ay, by) + band)
                if j0 >= j1 or i0 >= i1:
                    continue
                d = _segment_distance(cx[None, j0:j1], cy[i0:i1, None], ax, ay, bx, by)
                win = best[i0:i1, j0:j1]
                closer = d < win
                win[closer] = d[closer]
                edge_id[i0:i1, j0:j1][closer] = ei
                heading[i0:i1, j0:j1][closer] = math.atan2(by - ay, bx - ax)
                # stairs and any edge the corridor polygons might miss are walkable too
                inside[i0:i1, j0:j1] |= d <= e.width / 2.0
        poly = campus_map.corridors(lv)
        if poly is not None and not poly.is_empty:
            minx, miny, maxx, maxy = poly.bounds
            j0, j1 = self._col_range(minx, maxx)
            i0, i1 = self._row_range(miny, maxy)
            if j0 < j1 and i0 < i1:
                shapely.prepare(poly)
                X, Y = np.meshgrid(cx[j0:j1], cy[i0:i1])
                inside[i0:i1, j0:j1] |= shapely.contains_xy(poly, X, Y)
        for el in getattr(campus_map, "elevators", ()):
            served = {float(k) for k in getattr(el, "nodes", {})}
            if lv in served:
                j0, j1 = self._col_range(el.x - ELEVATOR_CAB_RADIUS_M, el.x + ELEVATOR_CAB_RADIUS_M)
                i0, i1 = self._row_range(el.y - ELEVATOR_CAB_RADIUS_M, el.y + ELEVATOR_CAB_RADIUS_M)
                d = np.hypot(cx[None, j0:j1] - el.x, cy[i0:i1, None] - el.y)
                inside[i0:i1, j0:j1] |= d <= ELEVATOR_CAB_RADIUS_M
        have = edge_id >= 0
        if have.any() and not have.all():
            _, (ii, jj) = ndimage.distance_transform_edt(~have, return_indices=True)
            edge_id = edge_id[ii, jj]
            heading = heading[ii, jj]
        return inside, edge_id, heading

    def _col_range(self, xmin: float, xmax: float) -> tuple[int, int]:
        j0 = max(math.floor((xmin - self.x0) / self.res), 0)
        j1 = min(math.ceil((xmax - self.x0) / self.res) + 1, self.W)
        return j0, j1

    def _row_range(self, ymin: float, ymax: float) -> tuple[int, int]:
        i0 = max(math.floor((ymin - self.y0) / self.res), 0)
        i1 = min(math.ceil((ymax - self.y0) / self.res) + 1, self.H)
        return i0, i1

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
        return self.off[level_idx, i, j] + outside

    def off_distance_any(self, x: float, y: float) -> float:
        """Metres from a point to the walkable area of the nearest level."""
        i, j, outside = self.cells(np.array([x]), np.array([y]))
        return float(self.off[:, i[0], j[0]].min() + outside[0])

    def edge_ids(self, level_idx: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) index into `edges` of the nearest edge of each point's level (-1: none)."""
        i, j, _ = self.cells(x, y)
        return self.edge[level_idx, i, j]

    def headings(self, level_idx: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) direction (rad, from u to v) of the nearest centerline segment of each point's level."""
        i, j, _ = self.cells(x, y)
        return self.heading[level_idx, i, j].astype(np.float64)

    def walkable_cells(self, level_idx: int) -> tuple[np.ndarray, np.ndarray]:
        """Centres (x, y) of all walkable cells of a level (for global seeding)."""
        ii, jj = np.nonzero(self.off[level_idx] <= 0)
        return self.x0 + (jj + 0.5) * self.res, self.y0 + (ii + 0.5) * self.res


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
