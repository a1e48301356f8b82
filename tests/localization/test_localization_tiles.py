"""The tiled map prior: equal to a raster of the whole bounding box on the cells that matter, memory
that follows the walkable area (a 2 km campus), the ring of tiles built on demand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from scipy import ndimage

from core.config import ConfigError
from localization.grid import ELEVATOR_CAB_RADIUS_M, MapGrid, TileConfig


def _dense_reference(campus_map, grid: MapGrid):
    """The map prior as it was computed before the tiles: whole (L, H, W) rasters of the bounding box.

    Returns (off, edge, heading, band_m): metres to the walkable area, nearest edge index, its heading,
    and the metres to the nearest banded cell (where the nearest edge is exact: within the margin).
    """
    L, H, W, res = len(grid.levels), grid.H, grid.W, grid.res
    cx = grid.x0 + (np.arange(W) + 0.5) * res
    cy = grid.y0 + (np.arange(H) + 0.5) * res

    def cols(a, b):
        return max(math.floor((a - grid.x0) / res), 0), min(math.ceil((b - grid.x0) / res) + 1, W)

    def rows(a, b):
        return max(math.floor((a - grid.y0) / res), 0), min(math.ceil((b - grid.y0) / res) + 1, H)

    off = np.zeros((L, H, W), dtype=np.float32)
    edge = np.full((L, H, W), -1, dtype=np.int32)
    heading = np.zeros((L, H, W), dtype=np.float32)
    band_m = np.zeros((L, H, W), dtype=np.float64)
    for li, lv in enumerate(grid.levels):
        inside = np.zeros((H, W), dtype=bool)
        best = np.full((H, W), np.inf)
        for ei, e in enumerate(grid.edges):
            if li not in e.levels:
                continue
            for (ax, ay), (bx, by) in zip(e.coords[:-1], e.coords[1:]):
                j0, j1 = cols(min(ax, bx) - 4.0, max(ax, bx) + 4.0)
                i0, i1 = rows(min(ay, by) - 4.0, max(ay, by) + 4.0)
                if j0 >= j1 or i0 >= i1:
                    continue
                px, py = cx[None, j0:j1], cy[i0:i1, None]
                L2 = max((bx - ax) ** 2 + (by - ay) ** 2, 1e-12)
                t = np.clip(((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / L2, 0.0, 1.0)
                d = np.hypot(px - (ax + t * (bx - ax)), py - (ay + t * (by - ay)))
                win = best[i0:i1, j0:j1]
                closer = d < win
                win[closer] = d[closer]
                edge[li, i0:i1, j0:j1][closer] = ei
                heading[li, i0:i1, j0:j1][closer] = math.atan2(by - ay, bx - ax)
                inside[i0:i1, j0:j1] |= d <= e.width / 2.0
        poly = campus_map.corridors(lv)
        if not poly.is_empty:
            j0, j1 = cols(poly.bounds[0], poly.bounds[2])
            i0, i1 = rows(poly.bounds[1], poly.bounds[3])
            X, Y = np.meshgrid(cx[j0:j1], cy[i0:i1])
            inside[i0:i1, j0:j1] |= shapely.contains_xy(poly, X, Y)
        for el in campus_map.elevators:
            if lv in {float(k) for k in el.nodes}:
                j0, j1 = cols(el.x - ELEVATOR_CAB_RADIUS_M, el.x + ELEVATOR_CAB_RADIUS_M)
                i0, i1 = rows(el.y - ELEVATOR_CAB_RADIUS_M, el.y + ELEVATOR_CAB_RADIUS_M)
                d = np.hypot(cx[None, j0:j1] - el.x, cy[i0:i1, None] - el.y)
                inside[i0:i1, j0:j1] |= d <= ELEVATOR_CAB_RADIUS_M
        have = edge[li] >= 0
        if have.any() and not have.all():
            dist, (ii, jj) = ndimage.distance_transform_edt(~have, return_indices=True)
            edge[li], heading[li], band_m[li] = edge[li][ii, jj], heading[li][ii, jj], dist * res
        off[li] = (ndimage.distance_transform_edt(~inside) * res).astype(np.float32) if inside.any() else 1e6
    return off, edge, heading, band_m


def _points(campus_map, grid: MapGrid, rng, n: int):
    """(level_idx, x, y) of n points: a tenth uniform over the grid's box and 20 m beyond it (far cells,
    built on demand), the rest near nodes (most of them on the tiles built at start)."""
    xy = np.array([(d["x"], d["y"]) for _, d in campus_map.graph.nodes(data=True)])
    x1, y1 = grid.x0 + grid.W * grid.res, grid.y0 + grid.H * grid.res
    k = n // 10
    ux, uy = rng.uniform(grid.x0 - 20, x1 + 20, k), rng.uniform(grid.y0 - 20, y1 + 20, k)
    pick = rng.integers(0, len(xy), n - k)
    nx, ny = xy[pick, 0] + rng.normal(0, 6.0, n - k), xy[pick, 1] + rng.normal(0, 6.0, n - k)
    return rng.integers(0, len(grid.levels), n), np.concatenate([ux, nx]), np.concatenate([uy, ny])


def _assert_equal_where_it_matters(grid, ref, li, x, y, margin):
    off, edge, heading, band_m = ref
    i, j, outside = grid.cells(x, y)
    want_off = off[li, i, j] + outside
    got = grid.off_distance(li, x, y)
    near = off[li, i, j] <= margin
    assert near.sum() > 1000 and (~near).sum() > 100  # both kinds are sampled
    np.testing.assert_array_equal(got[near], want_off[near])
    far = ~near  # beyond the margin: a lower bound above it, so every check against it decides the same
    assert (got[far] > margin).all() and (got[far] <= want_off[far]).all()
    sure = band_m[li, i, j] <= margin
    np.testing.assert_array_equal(grid.edge_ids(li, x, y)[sure], edge[li, i, j][sure])
    np.testing.assert_array_equal(grid.headings(li, x, y)[sure], heading[li, i, j][sure].astype(np.float64))
    assert sure.mean() > 0.6


@pytest.fixture(scope="module")
def campus_reference(campus_map):
    grid = MapGrid(campus_map, 0.25, 30.0)
    return grid, _dense_reference(campus_map, grid)


def test_tiled_grid_equals_the_dense_raster_on_the_campus(campus_map, campus_reference):
    grid, ref = campus_reference
    li, x, y = _points(campus_map, grid, np.random.default_rng(0), 60_000)
    _assert_equal_where_it_matters(grid, ref, li, x, y, 30.0)
    i, j, outside = grid.cells(x[:500], y[:500])
    any_level = ref[0][:, i, j].min(axis=0) + outside
    got = np.array([grid.off_distance_any(float(a), float(b)) for a, b in zip(x[:500], y[:500])])
    np.testing.assert_array_equal(got[any_level <= 30.0], any_level[any_level <= 30.0])
    for level in range(len(grid.levels)):  # global seeding draws from the same cells in the same order
        ii, jj = np.nonzero(ref[0][level] <= 0)
        wx, wy = grid.walkable_cells(level)
        np.testing.assert_array_equal(wx, grid.x0 + (jj + 0.5) * grid.res)
        np.testing.assert_array_equal(wy, grid.y0 + (ii + 0.5) * grid.res)


def test_far_tiles_built_on_demand_in_a_small_ring_stay_exact(fake_map):
    """Sixteen lazy slots for hundreds of far tiles: each lookup still reads its own values."""
    grid = MapGrid(fake_map, 0.25, 10.0, TileConfig(lazy_tiles=16))
    ref = _dense_reference(fake_map, grid)
    li, x, y = _points(fake_map, grid, np.random.default_rng(1), 20_000)
    _assert_equal_where_it_matters(grid, ref, li, x, y, 10.0)
    mem = grid.memory()
    assert mem["lazy_tiles"] == 16 and mem["lazy_built"] > 16


def test_grid_memory_follows_the_walkable_area_on_a_2km_campus(tmp_path):
    from maps import load_map
    from maps.synthetic import campus_grid_osm

    path = tmp_path / "campus-2km.osm"
    path.write_text(campus_grid_osm(2000.0))
    m = load_map(path)
    grid = MapGrid(m, 0.25, 30.0)
    mem = grid.memory()
    walkable = sum(grid.walkable_cells(k)[0].size for k in range(len(grid.levels)))
    box = len(grid.levels) * grid.H * grid.W  # the cells a raster of the bounding box holds (68 M)
    # footways 3 m wide every 40 m: 15 % of the box is walkable; the tiles hold it and 2-4 m around it
    assert walkable < 0.2 * box
    assert mem["allocated_cells"] <= 3 * walkable + 64 * 4096, (mem, walkable)
    assert mem["allocated_cells"] < 0.4 * box and mem["nbytes"] < 10 * mem["allocated_cells"]
    node = m.graph.nodes[m.places[0].node]
    assert grid.off_distance(np.zeros(1, dtype=np.int64), np.array([node["x"]]), np.array([node["y"]]))[0] == 0.0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"near_m": -1.0}, r"TileConfig.near_m = -1.0: expected a number in \[0, 50\] m"),
    ({"near_m": float("nan")}, "TileConfig.near_m"),
    ({"lazy_tiles": 3}, "TileConfig.lazy_tiles = 3: expected an int in"),
    ({"lazy_tiles": 100.0}, "TileConfig.lazy_tiles"),
])  # fmt: skip
def test_bad_tile_config_is_one_line(kwargs, match):
    with pytest.raises(ConfigError, match=match) as err:
        TileConfig(**kwargs)
    assert "\n" not in str(err.value)


def test_the_grid_builds_on_every_committed_map(committed_map, load_committed):
    """The localizer's map prior (what `run` builds) on every real map: its nodes stand on walkable cells,
    and it holds a few bytes per walkable cell, not per cell of the bounding box."""
    m = load_committed(committed_map)
    grid = MapGrid(m, 0.25, 30.0)
    walkable = sum(grid.walkable_cells(k)[0].size for k in range(len(grid.levels)))
    xy = np.array([(d["x"], d["y"], grid.level_index[float(d["level"])]) for _, d in m.graph.nodes(data=True)])
    off = grid.off_distance(xy[:, 2].astype(np.int64), xy[:, 0], xy[:, 1])
    assert np.mean(off <= grid.res) > 0.99, np.percentile(off, [50, 99])
    mem = grid.memory()
    assert mem["nbytes"] <= 40 * walkable + 8 * 64 * 4096 + 16 * grid.store.slot.size, (mem, walkable)
