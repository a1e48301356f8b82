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
