"""Rasterising one level of the map prior over a window of the grid, as a raster of the whole grid would.

`MapGrid` (grid.py) keeps its cells in tiles; this module computes the cells of any rectangle of the
grid. Per cell: walkable (a cell centre inside `corridors(level)`, within width/2 of a walk or stairs
centreline, or in an elevator cab's disc), the nearest centreline segment within the segment's band
(its bounding box grown by `BAND_M`), and from those, over a window grown by a halo, the distance to
the walkable area and the segment of the nearest banded cell (`exact_window`). Every value equals the
one the raster of the whole grid gives wherever it is marked certain: the nearest walkable cell (or
banded cell) lies within the halo, so it is inside the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage

BAND_M = 4.0  # a segment's nearest-centreline band: its bounding box grown by this
NO_WALKABLE_M = 1e6  # the distance reported on a level with no walkable cell at all
PIECE_CELLS = 64  # the corridor polygon is cut into pieces of this many cells a side (fast point tests)


@dataclass(frozen=True)
class Frame:
    """The cell lattice: cell (i, j) covers x in [x0 + j*res, x0 + (j+1)*res), y likewise with i."""

    x0: float
    y0: float
    res: float
    H: int
    W: int

    @property
    def cx(self) -> np.ndarray:
        return self.x0 + (np.arange(self.W) + 0.5) * self.res

    @property
    def cy(self) -> np.ndarray:
        return self.y0 + (np.arange(self.H) + 0.5) * self.res

    def col_range(self, xmin: float, xmax: float) -> tuple[int, int]:
        """Columns [j0, j1) whose cells may hold x in [xmin, xmax] (clipped to the grid)."""
        j0 = max(math.floor((xmin - self.x0) / self.res), 0)
        j1 = min(math.ceil((xmax - self.x0) / self.res) + 1, self.W)
        return j0, j1

    def row_range(self, ymin: float, ymax: float) -> tuple[int, int]:
        """Rows [i0, i1) whose cells may hold y in [ymin, ymax] (clipped to the grid)."""
        i0 = max(math.floor((ymin - self.y0) / self.res), 0)
        i1 = min(math.ceil((ymax - self.y0) / self.res) + 1, self.H)
        return i0, i1


def segment_distance(px, py, ax, ay, bx, by):
    """Distance from points (px, py) to the segment a-b (broadcasting numpy arrays)."""
    abx, aby = bx - ax, by - ay
    L2 = max(abx * abx + aby * aby, 1e-12)
    t = np.clip(((px - ax) * abx + (py - ay) * aby) / L2, 0.0, 1.0)
    return np.hypot(px - (ax + t * abx), py - (ay + t * aby))


@dataclass(frozen=True)
class Segments:
    """Every centreline segment of the map's edges, in edge order: ends (N, 2), edge index, half width."""

    a: np.ndarray  # (N, 2) float64
    b: np.ndarray  # (N, 2) float64
    edge: np.ndarray  # (N,) int32 index into MapGrid.edges
    half_width: np.ndarray  # (N,) float64
    heading: np.ndarray  # (N,) float32, direction from a to b (rad)


class PolygonPieces:
    """`corridors(level)` cut into square pieces on the cell lattice, for fast point-in-polygon tests.

    A piece's cuts run along cell borders, never through a cell centre, so a centre is inside the
    polygon exactly when it is inside the piece of its square (shapely `contains_xy`, boundary excluded).
    """

    def __init__(self, poly, frame: Frame, piece: int = PIECE_CELLS) -> None:
        self.frame, self.piece = frame, piece
        self.pieces: dict[tuple[int, int], object] = {}
        if poly is None or poly.is_empty:
            return
        minx, miny, maxx, maxy = poly.bounds
        j0, j1 = frame.col_range(minx, maxx)
        i0, i1 = frame.row_range(miny, maxy)
        if j0 >= j1 or i0 >= i1:
            return
        self._split(poly, i0 // piece, i1, j0 // piece, j1)

    def _split(self, geom, bi0: int, i_end: int, bj0: int, j_end: int) -> None:
        """Cut `geom` over piece rows bi0.. (cells up to i_end) and piece columns bj0.. (up to j_end)."""
        p, f = self.piece, self.frame
        nbi = -(-(i_end - bi0 * p) // p)
        nbj = -(-(j_end - bj0 * p) // p)
        if nbi <= 1 and nbj <= 1:
            if shapely.get_type_id(geom) == 7:  # a collection from the clip: its polygons only
                parts = shapely.get_parts(shapely.get_parts(geom))  # members, multi-members flattened
                geom = shapely.multipolygons(parts[shapely.get_type_id(parts) == 3])
            if not geom.is_empty:
                shapely.prepare(geom)
                minx, miny, maxx, maxy = geom.bounds
                i0, i1 = f.row_range(miny, maxy)
                j0, j1 = f.col_range(minx, maxx)
                box = (max(i0, bi0 * p), min(i1, (bi0 + 1) * p), max(j0, bj0 * p), min(j1, (bj0 + 1) * p))
                self.pieces[(bi0, bj0)] = (geom, box)
            return
        hi, hj = (nbi + 1) // 2, (nbj + 1) // 2
        for di, dj in ((0, 0), (0, 1), (1, 0), (1, 1)):
            ri0, ri1 = (bi0, bi0 + hi) if di == 0 else (bi0 + hi, bi0 + nbi)
            rj0, rj1 = (bj0, bj0 + hj) if dj == 0 else (bj0 + hj, bj0 + nbj)
            if ri0 >= ri1 or rj0 >= rj1:
                continue
            x_lo, x_hi = f.x0 + rj0 * p * f.res, f.x0 + rj1 * p * f.res
            y_lo, y_hi = f.y0 + ri0 * p * f.res, f.y0 + ri1 * p * f.res
            part = shapely.clip_by_rect(geom, x_lo, y_lo, x_hi, y_hi)
            if not part.is_empty:
                self._split(part, ri0, min(i_end, ri1 * p), rj0, min(j_end, rj1 * p))

    def boxes(self) -> list[tuple[int, int, int, int]]:
        """Cell boxes (i0, i1, j0, j1) of the pieces' bounds: every cell inside the polygon is in one."""
        return [box for _, box in self.pieces.values()]

    def mark(self, inside: np.ndarray, wi0: int, wj0: int, cx: np.ndarray, cy: np.ndarray) -> None:
        """OR into `inside` (the window from cell (wi0, wj0)) the cells whose centre is in the polygon."""
        p = self.piece
        h, w = inside.shape
        for bi in range(wi0 // p, (wi0 + h - 1) // p + 1):
            for bj in range(wj0 // p, (wj0 + w - 1) // p + 1):
                found = self.pieces.get((bi, bj))
                if found is None:
                    continue
                geom, (bi0, bi1, bj0, bj1) = found  # the piece and the cells of its bounds
                i0, i1 = max(bi0, wi0), min(bi1, wi0 + h)
                j0, j1 = max(bj0, wj0), min(bj1, wj0 + w)
                if i0 >= i1 or j0 >= j1:
                    continue
                X, Y = np.meshgrid(cx[j0:j1], cy[i0:i1])
                inside[i0 - wi0 : i1 - wi0, j0 - wj0 : j1 - wj0] |= shapely.contains_xy(geom, X, Y)


class LevelRaster:
    """One level's geometry (its segments' bands, corridor pieces, elevator discs) over the lattice."""

    def __init__(self, frame: Frame, segs: Segments, seg_ids: np.ndarray, poly, discs) -> None:
        self.frame = frame
        self.cx, self.cy = frame.cx, frame.cy
        self.segs = segs
        self.ids = np.asarray(seg_ids, dtype=np.int64)  # this level's segments, ascending
        a, b = segs.a[self.ids], segs.b[self.ids]
        rows = [frame.row_range(min(ay, by) - BAND_M, max(ay, by) + BAND_M) for (_, ay), (_, by) in zip(a, b)]
        cols = [frame.col_range(min(ax, bx) - BAND_M, max(ax, bx) + BAND_M) for (ax, _), (bx, _) in zip(a, b)]
        box = np.array([(*r, *c) for r, c in zip(rows, cols)], dtype=np.int64).reshape(-1, 4)
        keep = (box[:, 0] < box[:, 1]) & (box[:, 2] < box[:, 3])
        self.ids, self.box = self.ids[keep], box[keep]  # (n, 4): i0, i1, j0, j1 of each band
        self.polygon = PolygonPieces(poly, frame)
        self.discs = tuple(discs)  # (x, y, radius, (i0, i1, j0, j1))
        self.has_band = self.ids.size > 0
        self._tree = None

    def footprint(self) -> list[tuple[int, int, int, int]]:
        """Cell boxes (i0, i1, j0, j1) that together hold every walkable or banded cell of the level."""
        out = [tuple(int(v) for v in row) for row in self.box]
        out += self.polygon.boxes()
        out += [d[3] for d in self.discs]
        return out

    def rasterise(self, wi0: int, wi1: int, wj0: int, wj1: int) -> tuple[np.ndarray, np.ndarray]:
        """(walkable bool, segment int32 (-1: outside every band)) of the cells [wi0, wi1) x [wj0, wj1)."""
        h, w = wi1 - wi0, wj1 - wj0
        inside = np.zeros((h, w), dtype=bool)
        best = np.full((h, w), np.inf, dtype=np.float64)
        seg = np.full((h, w), -1, dtype=np.int32)
        bx = self.box
        hit = np.flatnonzero((bx[:, 0] < wi1) & (bx[:, 1] > wi0) & (bx[:, 2] < wj1) & (bx[:, 3] > wj0))
        cx, cy, s = self.cx, self.cy, self.segs
        for k in hit:
            sid = int(self.ids[k])
            i0, i1 = max(int(bx[k, 0]), wi0), min(int(bx[k, 1]), wi1)
            j0, j1 = max(int(bx[k, 2]), wj0), min(int(bx[k, 3]), wj1)
            (ax, ay), (ex, ey) = s.a[sid], s.b[sid]
            d = segment_distance(cx[None, j0:j1], cy[i0:i1, None], ax, ay, ex, ey)
            sl = (slice(i0 - wi0, i1 - wi0), slice(j0 - wj0, j1 - wj0))
            win = best[sl]
            closer = d < win
            win[closer] = d[closer]
            seg[sl][closer] = sid
            # stairs and any edge the corridor polygons might miss are walkable too
            inside[sl] |= d <= s.half_width[sid]
        self.polygon.mark(inside, wi0, wj0, cx, cy)
        for ex, ey, radius, (i0, i1, j0, j1) in self.discs:
            i0, i1, j0, j1 = max(i0, wi0), min(i1, wi1), max(j0, wj0), min(j1, wj1)
            if i0 < i1 and j0 < j1:
                d = np.hypot(cx[None, j0:j1] - ex, cy[i0:i1, None] - ey)
                inside[i0 - wi0 : i1 - wi0, j0 - wj0 : j1 - wj0] |= d <= radius
        return inside, seg

    def window(self, ci0: int, ci1: int, cj0: int, cj1: int, halo: int) -> Window:
        """The core cells [ci0, ci1) x [cj0, cj1) rasterised with `halo` cells around them (`Window`)."""
        return Window(self, ci0, ci1, cj0, cj1, halo)

    def nearest_segment(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(N,) int32 the level's segment nearest each point (-1 without segments): for far cells."""
        if not self.has_band:
            return np.full(x.shape, -1, dtype=np.int32)
        if self._tree is None:
            a, b = self.segs.a[self.ids], self.segs.b[self.ids]
            self._tree = shapely.STRtree(shapely.linestrings(np.stack([a, b], axis=1)))
        hit = self._tree.query_nearest(shapely.points(x, y), all_matches=False)  # (2, N): point, segment
        out = np.empty(x.shape, dtype=np.int32)
        out[hit[0]] = self.ids[hit[1]]
        return out


def _nearest(mask: np.ndarray, core: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, distance in cells) of the nearest False cell of `mask` to each core cell: scipy's
    Euclidean feature transform over the window, the distance computed as scipy does, on the core only."""
    ft = ndimage.distance_transform_edt(mask, return_distances=False, return_indices=True)
    fi, fj = ft[0][core], ft[1][core]
    di = (fi - np.arange(core[0].start, core[0].stop, dtype=fi.dtype)[:, None]).astype(np.float64)
    dj = (fj - np.arange(core[1].start, core[1].stop, dtype=fj.dtype)[None, :]).astype(np.float64)
    return fi, fj, np.sqrt(di * di + dj * dj)


class Window:
    """A rasterised window of one level: a core of cells and a halo of `halo` cells around it.

    `off()` is the distance from each core cell centre to the nearest walkable cell centre, `seg()`
    the segment of the nearest banded cell (the cell's own inside a band). Where their `sure` mask is
    set, the value equals the whole grid's: the nearest lies within the halo, or the window is the
    whole grid; elsewhere it lies beyond the halo.
    """

    def __init__(self, raster: LevelRaster, ci0: int, ci1: int, cj0: int, cj1: int, halo: int) -> None:
        f = raster.frame
        wi0, wi1 = max(ci0 - halo, 0), min(ci1 + halo, f.H)
        wj0, wj1 = max(cj0 - halo, 0), min(cj1 + halo, f.W)
        self.halo, self.res = halo, f.res
        self.whole = (wi0, wi1, wj0, wj1) == (0, f.H, 0, f.W)
        self.inside, self.raw_seg = raster.rasterise(wi0, wi1, wj0, wj1)
        self.core = (slice(ci0 - wi0, ci1 - wi0), slice(cj0 - wj0, cj1 - wj0))
        self.shape = (ci1 - ci0, cj1 - cj0)

    def _sure(self, dist: np.ndarray) -> np.ndarray:
        return np.ones(self.shape, dtype=bool) if self.whole else dist <= self.halo

    def off(self) -> tuple[np.ndarray, np.ndarray]:
        """(off float32 metres, sure) of the core cells."""
        if not self.inside.any():
            return np.full(self.shape, np.float32(NO_WALKABLE_M)), np.full(self.shape, self.whole)
        _, _, dist = _nearest(~self.inside, self.core)
        return (dist * self.res).astype(np.float32), self._sure(dist)

    def seg(self, need: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(seg int32, sure) of the core cells; with `need` (bool, core shape), only those cells must
        be right: when each of them is inside a band, its own segment is the answer (no transform)."""
        have = self.raw_seg >= 0
        own, have_core = self.raw_seg[self.core], have[self.core]
        if have_core.all() or (need is not None and have_core[need].all()):
            return own, have_core
        if not have.any():
            return own, np.full(self.shape, self.whole)
        fi, fj, dist = _nearest(~have, self.core)
        return self.raw_seg[fi, fj], self._sure(dist)
