"""The rasterized map prior: distances to the corridors, nearest edges, caching."""

from __future__ import annotations

import numpy as np
import pytest

from localization.grid import MapGrid, grid_for


@pytest.fixture(scope="module")
def grid(fake_map):
    return MapGrid(fake_map, resolution_m=0.25, margin_m=10.0)


def test_inside_corridor_is_zero_and_outside_grows(grid):
    lv1 = np.zeros(3, dtype=np.int64)
    # on the centerline of a0-a1 (x=0, y 0..40), 0.5 m beside it, and 6 m beside it (width 2.5)
    d = grid.off_distance(lv1, np.array([0.0, 0.5, 6.0]), np.array([20.0, 20.0, 20.0]))
    assert d[0] == 0.0 and d[1] == 0.0
    assert d[2] == pytest.approx(6.0 - 1.25, abs=0.3)


def test_off_grid_points_keep_growing(grid):
    d = grid.off_distance(np.zeros(2, dtype=np.int64), np.array([-30.0, -300.0]), np.array([20.0, 20.0]))
    assert d[1] > d[0] > 20.0


def test_levels_differ(grid):
    # (80, 20) is a level-1 corridor (a20-a21); level 2 has nothing there (its nearest is the stairs at y=40)
    d1, d2 = (grid.off_distance(np.array([li]), np.array([80.0]), np.array([10.0]))[0] for li in (0, 1))
    assert d1 == 0.0 and d2 > 20.0


def test_nearest_edge_and_heading(grid):
    ids = grid.edge_ids(np.zeros(2, dtype=np.int64), np.array([0.3, 20.0]), np.array([20.0, 0.2]))
    keys = [set(grid.edges[i].key[:2]) for i in ids]
    assert keys[0] == {"a00", "a01"} and keys[1] == {"a00", "a10"}
    h = grid.headings(np.zeros(1, dtype=np.int64), np.array([0.3]), np.array([20.0]))
    assert abs(abs(h[0]) - np.pi / 2) < 1e-6


def test_stairs_are_walkable_on_both_levels(grid):
    for li in (0, 1):
        assert grid.off_distance(np.array([li]), np.array([72.0]), np.array([40.0]))[0] == 0.0


def test_edge_projection(grid):
    e = next(e for e in grid.edges if set(e.key[:2]) == {"a00", "a10"})
    along, dist = e.project(10.0, 1.0)
    start = e.coords[0]
    assert dist == pytest.approx(1.0)
    assert along == pytest.approx(abs(10.0 - start[0]))


def test_grid_is_cached_per_map(fake_map):
    assert grid_for(fake_map, 0.5, 10.0) is grid_for(fake_map, 0.5, 10.0)
    assert grid_for(fake_map, 0.5, 10.0) is not grid_for(fake_map, 0.25, 10.0)
