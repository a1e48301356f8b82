"""Recovery helpers of the localizer: consistency of gated fixes, re-seeding on the map or the route."""

from __future__ import annotations

import math

import numpy as np


def corridor_yaw(grid, rng, level_idx: np.ndarray, x: np.ndarray, y: np.ndarray, uniform: float) -> np.ndarray:
    """Headings for new hypotheses: along the nearest corridor (either way), a share `uniform` of any heading."""
    n = x.size
    yaw = grid.headings(level_idx, x, y) + math.pi * rng.integers(0, 2, n) + rng.normal(0.0, 0.1, n)
    anyway = rng.random(n) < uniform
    yaw[anyway] = rng.uniform(-math.pi, math.pi, int(anyway.sum()))
    return (yaw + math.pi) % (2 * math.pi) - math.pi


def sample_walkable(grid, rng, level_idx: int, x: float, y: float, sigma: float, n: int):
    """(x, y) arrays of n samples of N((x, y), sigma^2) kept on the walkable cells of a level.

    Draws 4n candidates and keeps the walkable ones; if too few are walkable (a fix
    beside the map), the candidates closest to the walkable area fill up.
    """
    cx = x + rng.normal(0.0, sigma, 4 * n)
    cy = y + rng.normal(0.0, sigma, 4 * n)
    off = grid.off_distance(np.full(cx.size, level_idx), cx, cy)
    order = np.argsort(off, kind="stable")
    inside = order[off[order] <= 0.0]
    if inside.size >= n:
        pick = rng.choice(inside, n, replace=False)
    else:
        pick = order[:n]
    return cx[pick], cy[pick]


def sample_route(route: np.ndarray, rng, x: float, y: float, window_m: float, n: int):
    """Samples (x, y, yaw, level) along a route polyline (K, 3) within +-window_m of its point nearest (x, y)."""
    a, b = route[:-1], route[1:]
    ab = b[:, :2] - a[:, :2]
    seg = np.hypot(ab[:, 0], ab[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    L2 = np.maximum(seg**2, 1e-12)
    t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / L2, 0.0, 1.0)
    d = np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y)
    i = int(np.argmin(d))
    s0 = cum[i] + t[i] * seg[i]
    s = np.clip(s0 + rng.uniform(-window_m, window_m, n), 0.0, cum[-1])
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    # vertical segments (elevators) have no length: step to the next walkable one for heading
    frac = np.where(seg[k] > 0, (s - cum[k]) / np.maximum(seg[k], 1e-12), 0.0)
    px = a[k, 0] + frac * ab[k, 0] + rng.normal(0.0, 0.5, n)
    py = a[k, 1] + frac * ab[k, 1] + rng.normal(0.0, 0.5, n)
    yaw = np.arctan2(ab[k, 1], ab[k, 0]) + rng.normal(0.0, 0.2, n)
    level = np.where(frac < 0.5, a[k, 2], b[k, 2])
    return px, py, yaw, level
