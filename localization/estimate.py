"""The pose estimate the localizer publishes after every update."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PoseEstimate:
    """Coarse pose on the map.

    x, y in map metres; yaw in radians (CCW from +x); level as in `CampusMap.levels`;
    cov: (3, 3) covariance of (x, y, yaw); edge: the map-matched graph edge (u, v, key)
    or None; along_m: position along that edge from u; confidence in [0, 1] (1: tight,
    consistent with the map and the fixes); lost: too few consistent hypotheses, the
    estimate is being re-seeded; stamp: time of the last accepted input (s).
    """

    x: float
    y: float
    yaw: float
    level: float
    cov: np.ndarray
    edge: tuple | None
    along_m: float
    confidence: float
    lost: bool
    stamp: float

    @property
    def sigma_xy(self) -> float:
        """Standard deviation of the position along its worst axis (m)."""
        return float(np.sqrt(max(np.linalg.eigvalsh(self.cov[:2, :2]).max(), 0.0)))

    def to_dict(self) -> dict:
        """A JSON-friendly dict of the estimate."""
        return {
            "x": self.x,
            "y": self.y,
            "yaw": self.yaw,
            "level": self.level,
            "cov": self.cov.tolist(),
            "edge": list(self.edge) if self.edge is not None else None,
            "along_m": self.along_m,
            "confidence": self.confidence,
            "lost": self.lost,
            "stamp": self.stamp,
        }


@dataclass(frozen=True)
class CloudSummary:
    """Moments of the main cluster: sel (N,) bool mask, p_mode its share of all the weight."""

    level_idx: int
    sel: np.ndarray
    p_mode: float
    x: float
    y: float
    yaw: float
    cov: np.ndarray


def summarize(px, py, pyaw, plev, w, level_idx: int, radius_m: float) -> CloudSummary:
    """Weighted moments of the densest cluster of particles (N,) of one level.

    The cluster: the heaviest cell of a radius_m grid, grown to every particle within
    radius_m of its weighted centre (two mean-shift steps). A unimodal cloud narrower
    than radius_m gives its plain weighted moments.
    """
    on = plev == level_idx
    x, y = px[on], py[on]
    ww = w[on]
    keys = np.floor(x / radius_m).astype(np.int64) * 1_000_003 + np.floor(y / radius_m).astype(np.int64)
    uniq, inv = np.unique(keys, return_inverse=True)
    best = inv == int(np.argmax(np.bincount(inv, weights=ww, minlength=uniq.size)))
    sel = best
    for _ in range(2):
        ws = ww[sel]
        tot = max(float(ws.sum()), 1e-300)
        cx, cy = float(np.dot(ws, x[sel])) / tot, float(np.dot(ws, y[sel])) / tot
        sel = np.hypot(x - cx, y - cy) <= radius_m
        if not sel.any():
            sel = best
    ws = ww[sel]
    tot = max(float(ws.sum()), 1e-300)
    ws = ws / tot
    xs, ys, yaws = x[sel], y[sel], pyaw[on][sel]
    mx, my = float(np.dot(ws, xs)), float(np.dot(ws, ys))
    myaw = math.atan2(float(np.dot(ws, np.sin(yaws))), float(np.dot(ws, np.cos(yaws))))
    res = np.stack([xs - mx, ys - my, (yaws - myaw + math.pi) % (2 * math.pi) - math.pi])
    cov = (res * ws) @ res.T
    full = np.zeros(px.size, dtype=bool)
    full[np.nonzero(on)[0][sel]] = True
    return CloudSummary(level_idx, full, tot, mx, my, myaw, cov)
