"""The cells of the map prior kept in tiles: built near the walkable area, computed elsewhere on demand.

A tile is TILE x TILE cells of one level holding `off` (float32, metres to the walkable area) and
`seg` (int32, the centreline segment of the nearest banded cell, -1: none). The store allocates at
start the tiles that hold a cell within `near_m` of the walkable area (every walkable cell, and the
cells particles stand on); any other tile is rasterised when a lookup first touches it and kept in a
ring of `lazy_tiles` tiles (the oldest leaves first). Either way a cell's values are the ones a
raster of the whole grid gives, wherever the nearest walkable cell (or banded cell, for `seg`) is
within `exact_m`; beyond that, `off` is a lower bound above `exact_m` and `seg` the nearest segment.
"""

from __future__ import annotations

import logging
import math
import threading

import numpy as np
from scipy import ndimage

from localization.raster import NO_WALKABLE_M, Frame, LevelRaster

log = logging.getLogger(__name__)

TILE_SHIFT = 3
TILE = 1 << TILE_SHIFT  # cells a tile side (2 m at 0.25 m)
LAZY_BLOCK = 4  # tiles a side rasterised together on demand
EAGER_BLOCK = 64  # tiles a side rasterised together at start
FIRST_HALO_M = 8.0  # the first try's halo; cells still uncertain get a halo of exact_m


class TileStore:
    """Tiles of every level (see the module docstring); `off_at` / `seg_at` read cells (N,)."""

    def __init__(self, frame: Frame, rasters: list[LevelRaster], near_m: float, exact_m: float,
                 lazy_tiles: int) -> None:  # fmt: skip
        self.frame, self.rasters = frame, rasters
        self.near_m, self.exact_m = float(near_m), float(exact_m)
        # the first halo reaches past any cell of a tile near the walkable area, so such tiles are only
        # ever uncertain in `seg`, never in `off` (the far bound needs the finished eager tiles)
        self.halo0 = math.ceil(max(FIRST_HALO_M, near_m + TILE * frame.res * math.sqrt(2.0)) / frame.res) + 1
        self.halo1 = max(math.ceil(exact_m / frame.res) + 1, self.halo0)
        L = len(rasters)
        self.nti, self.ntj = -(-frame.H // TILE), -(-frame.W // TILE)
        self.slot = np.full((L, self.nti, self.ntj), -1, dtype=np.int32)
        self._coarse: np.ndarray | None = None
        self.n_eager: int | None = None  # set once the eager tiles are built
        offs: list[np.ndarray] = []
        segs: list[np.ndarray] = []
        owners: list[np.ndarray] = []
        for li, r in enumerate(rasters):
            self._build_level(li, r, offs, segs, owners)
        owner = np.concatenate(owners) if owners else np.zeros((0, 3), dtype=np.int64)
        n_eager = len(owner)
        self.lazy_tiles = min(int(lazy_tiles), self.slot.size - n_eager)  # no more than there are
        # one pool at a time, the parts freed as they are joined: the peak stays near 1.5x the pools
        self.off = np.concatenate([*offs, np.zeros((self.lazy_tiles, TILE, TILE), dtype=np.float32)])
        offs.clear()
        self.seg = np.concatenate([*segs, np.full((self.lazy_tiles, TILE, TILE), -1, dtype=np.int32)])
        segs.clear()
        self.owner = np.full((n_eager + self.lazy_tiles, 3), -1, dtype=np.int64)
        self.owner[:n_eager] = owner
        self.slot[owner[:, 0], owner[:, 1], owner[:, 2]] = np.arange(n_eager, dtype=np.int32)
        self.n_eager = n_eager
        self._next = 0  # the next lazy slot to (re)use
        self.lazy_built = 0
        self._lock = threading.Lock()  # a lookup may build tiles: one at a time (a map's grid is shared)

    # ------------------------------------------------------------------ building
    def _build_level(self, li: int, r: LevelRaster, offs: list, segs: list, owners: list) -> None:
        """The level's tiles within near_m of its walkable area, rasterised a block of tiles at a time:
        appends (n, TILE, TILE) arrays of off and seg and their (n, 3) owners (level, tile row, col)."""
        f, B, h = self.frame, EAGER_BLOCK * TILE, self.halo0
        marked = np.zeros((-(-f.H // B), -(-f.W // B)), dtype=bool)
        for i0, i1, j0, j1 in r.footprint():
            marked[max(i0 - h, 0) // B : (i1 + h) // B + 1, max(j0 - h, 0) // B : (j1 + h) // B + 1] = True
        pending: list[tuple[int, int]] = []
        for bi, bj in zip(*np.nonzero(marked)):
            ci0, ci1, cj0, cj1 = bi * B, min((bi + 1) * B, f.H), bj * B, min((bj + 1) * B, f.W)
            win = r.window(ci0, ci1, cj0, cj1, h)
            off, sure_off = win.off()
            near = _tiles(sure_off & (off <= self.near_m), False).any(axis=(2, 3))
            if not near.any():
                continue
            need = np.repeat(np.repeat(near, TILE, 0), TILE, 1)[: ci1 - ci0, : cj1 - cj0]
            seg, sure_seg = win.seg(need)
            sure = _tiles(sure_off & sure_seg, True).all(axis=(2, 3))
            ti, tj = np.nonzero(near & sure)
            offs.append(_tiles(off, np.float32(NO_WALKABLE_M))[ti, tj])
            segs.append(_tiles(seg, np.int32(-1))[ti, tj])
            owners.append(np.stack([np.full(ti.size, li), ti + ci0 // TILE, tj + cj0 // TILE], axis=1).astype(np.int64))
            pending += [(int(a) + ci0 // TILE, int(b) + cj0 // TILE) for a, b in zip(*np.nonzero(near & ~sure))]
        for t in pending:  # near tiles with a cell whose nearest banded cell is beyond the first halo
            tile_off, tile_seg = self._solve(li, [t])[t]
            offs.append(tile_off[None])
            segs.append(tile_seg[None])
            owners.append(np.array([[li, t[0], t[1]]], dtype=np.int64))

    def _solve(self, li: int, tiles: list[tuple[int, int]]) -> dict:
        """{(ti, tj): (off, seg)} of tiles of one level (all within one LAZY_BLOCK): first with the
        first halo, then the uncertain ones with exact_m's, then the far values for what remains."""
        f, r = self.frame, self.rasters[li]
        ti0, tj0 = min(t[0] for t in tiles), min(t[1] for t in tiles)
        ti1, tj1 = max(t[0] for t in tiles) + 1, max(t[1] for t in tiles) + 1
        ci0, ci1 = ti0 * TILE, min(ti1 * TILE, f.H)
        cj0, cj1 = tj0 * TILE, min(tj1 * TILE, f.W)
        shape = (ci1 - ci0, cj1 - cj0)
        off, seg = np.zeros(shape, dtype=np.float32), np.full(shape, -1, dtype=np.int32)
        sure_off = sure_seg = np.zeros(shape, dtype=bool)
        # the first halo is tried only where walkable cells may lie within it (always while building)
        far = self.n_eager is not None and self._coarse_bound(li)[ti0:ti1, tj0:tj1].min() > self.halo0 * f.res
        for halo in (self.halo1,) if far else (self.halo0, self.halo1):
            win = r.window(ci0, ci1, cj0, cj1, halo)
            (off1, sure_off1), (seg1, sure_seg1) = win.off(), win.seg()
            off, seg = np.where(sure_off, off, off1), np.where(sure_seg, seg, seg1)
            sure_off, sure_seg = sure_off | sure_off1, sure_seg | sure_seg1
            if sure_off.all() and sure_seg.all():
                break
        if not sure_off.all():  # nothing walkable within exact_m: a lower bound of the distance, above it
            lb = np.repeat(np.repeat(self._coarse_bound(li)[ti0:ti1, tj0:tj1], TILE, 0), TILE, 1)
            off = np.where(sure_off, off, np.maximum(lb[: ci1 - ci0, : cj1 - cj0], np.float32(self.halo1 * f.res)))
        if not sure_seg.all():
            ii, jj = np.nonzero(~sure_seg)
            seg = seg.copy()
            seg[ii, jj] = r.nearest_segment(f.cx[cj0 + jj], f.cy[ci0 + ii])
        off_t = _tiles(off.astype(np.float32), np.float32(NO_WALKABLE_M))
        seg_t = _tiles(seg.astype(np.int32), np.int32(-1))
        return {(ti, tj): (off_t[ti - ti0, tj - tj0], seg_t[ti - ti0, tj - tj0]) for ti, tj in tiles}

    def _coarse_bound(self, li: int) -> np.ndarray:
        """(nti, ntj) float32 per tile a lower bound of any of its cells' distance to the walkable area,
        from the distance between tile centres to the nearest tile holding a walkable cell."""
        if self._coarse is None:
            L, res = len(self.rasters), self.frame.res
            walk = np.zeros((L, self.nti, self.ntj), dtype=bool)
            o = self.owner[: self.n_eager]
            walk[o[:, 0], o[:, 1], o[:, 2]] = (self.off[: self.n_eager] <= 0).any(axis=(1, 2))
            self._coarse = np.full((L, self.nti, self.ntj), np.float32(NO_WALKABLE_M))
            for k in range(L):
                if walk[k].any():
                    d = ndimage.distance_transform_edt(~walk[k]) * (TILE * res) - (TILE - 1) * res * math.sqrt(2.0)
                    self._coarse[k] = np.maximum(d, 0.0).astype(np.float32)
        return self._coarse[li]

    def _fill(self, li: int, tiles: list[tuple[int, int]]) -> None:
        """Rasterise the missing `tiles` of a level (grouped by LAZY_BLOCK) into the ring of lazy slots."""
        groups: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for t in tiles:
            groups.setdefault((t[0] // LAZY_BLOCK, t[1] // LAZY_BLOCK), []).append(t)
        for group in groups.values():
            for (ti, tj), (off, seg) in self._solve(li, group).items():
                k = self.n_eager + self._next
                self._next = (self._next + 1) % self.lazy_tiles
                old = self.owner[k]
                if old[0] >= 0:
                    self.slot[old[0], old[1], old[2]] = -1
                self.off[k], self.seg[k] = off, seg
                self.owner[k] = (li, ti, tj)
                self.slot[li, ti, tj] = k
                self.lazy_built += 1

    # ------------------------------------------------------------------- lookups
    def off_at(self, level_idx: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(N,) float32 metres to the walkable area of cells (level_idx, i, j) (valid cell indices)."""
        return self._gather(self.off, level_idx, i, j)

    def seg_at(self, level_idx: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(N,) int32 nearest centreline segment of cells (level_idx, i, j) (-1: the level has none)."""
        return self._gather(self.seg, level_idx, i, j)

    def _gather(self, pool: np.ndarray, level_idx, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """`pool` (self.off or self.seg) at the cells, building the tiles not built yet."""
        ti, tj = i >> TILE_SHIFT, j >> TILE_SHIFT
        ii, jj = i & (TILE - 1), j & (TILE - 1)
        with self._lock:
            s = self.slot[level_idx, ti, tj]
            if s.size == 0 or s.min() >= 0:
                return pool[s, ii, jj]
            return self._gather_missing(pool, level_idx, s, ti, tj, ii, jj)

    def _gather_missing(self, pool, level_idx, s, ti, tj, ii, jj) -> np.ndarray:
        """`_gather` where some tiles are not built: builds them a block at a time (under the lock)."""
        level_idx = np.broadcast_to(np.asarray(level_idx, dtype=np.int64), s.shape)
        out = np.empty(s.shape, dtype=pool.dtype)
        ok = s >= 0
        out[ok] = pool[s[ok], ii[ok], jj[ok]]  # before any fill: a fill may reuse these tiles' slots
        miss = np.flatnonzero(~ok)
        key = (level_idx[miss] * self.nti + ti[miss] // LAZY_BLOCK) * self.ntj + tj[miss] // LAZY_BLOCK
        for block in np.unique(key):  # one block at a time, read at once: a later fill may reuse its slots
            sel = miss[key == block]
            li = int(level_idx[sel[0]])
            wanted = sorted({(int(a), int(b)) for a, b in zip(ti[sel], tj[sel])})
            self._fill(li, [t for t in wanted if self.slot[li, t[0], t[1]] < 0])
            out[sel] = pool[self.slot[li, ti[sel], tj[sel]], ii[sel], jj[sel]]
        return out

    def walkable_cells(self, li: int) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) int64 of every walkable cell of a level, in row-major order of the grid."""
        slots = np.flatnonzero(self.owner[: self.n_eager, 0] == li)
        rows, cols = [], []
        for k in range(0, slots.size, 1 << 16):
            part = slots[k : k + (1 << 16)]
            n, a, b = np.nonzero(self.off[part] <= 0)
            rows.append(self.owner[part[n], 1] * TILE + a)
            cols.append(self.owner[part[n], 2] * TILE + b)
        i = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
        j = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
        order = np.lexsort((j, i))
        return i[order], j[order]

    def stats(self) -> dict:
        """Tiles and cells allocated (eager and the lazy ring), lazy tiles built so far, bytes held."""
        cells = TILE * TILE
        return {"tile_cells": cells, "eager_tiles": self.n_eager, "lazy_tiles": self.lazy_tiles,
                "lazy_built": self.lazy_built, "allocated_cells": (self.n_eager + self.lazy_tiles) * cells,
                "nbytes": int(self.off.nbytes + self.seg.nbytes + self.owner.nbytes + self.slot.nbytes)}  # fmt: skip


def _tiles(a: np.ndarray, fill) -> np.ndarray:
    """(rows/TILE, cols/TILE, TILE, TILE) view of a block of cells whose corner is a tile corner,
    padded with `fill` up to whole tiles (the cells beyond the grid, never looked up)."""
    h, w = a.shape
    ph, pw = -h % TILE, -w % TILE
    if ph or pw:
        a = np.pad(a, ((0, ph), (0, pw)), constant_values=fill)
    return a.reshape((h + ph) // TILE, TILE, (w + pw) // TILE, TILE).swapaxes(1, 2)
