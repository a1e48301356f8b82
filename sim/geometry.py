"""2D geometry of collisions: the robot footprint against discs (objects, people) and walls."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon


def footprint(x: float, y: float, yaw: float, length: float, width: float) -> Polygon:
    """The robot's rectangle at a pose."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2, width / 2
    uv = np.array(((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw), (hl, hw)))
    pts = np.empty_like(uv)
    pts[:, 0] = x + c * uv[:, 0] - s * uv[:, 1]
    pts[:, 1] = y + s * uv[:, 0] + c * uv[:, 1]
    return shapely.polygons(pts)


def rect_point_distance(x: float, y: float, yaw: float, length: float, width: float, px, py) -> np.ndarray:
    """Distance from the footprint rectangle to points (px, py) (0 inside); arrays broadcast."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = np.asarray(px) - x, np.asarray(py) - y
    u = c * dx + s * dy
    v = -s * dx + c * dy
    return np.hypot(np.maximum(np.abs(u) - length / 2, 0.0), np.maximum(np.abs(v) - width / 2, 0.0))


def wall_distance(area_boundary, foot: Polygon) -> float:
    """Distance from the footprint to the walls (the walkable area's boundary); 0 when touching."""
    return float(shapely.distance(area_boundary, foot))
