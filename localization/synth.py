"""Synthetic traces for evaluating the localizer: routes on the map graph, noisy odometry and fixes.

Evaluation tooling (the benchmark and the tests use it); the filter never imports it.
Routes come from shortest paths on `m.graph` (networkx), so this needs only the maps
layer; the planner's `Route.polyline` [(x, y, level)] is accepted just the same.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np


@dataclass(frozen=True)
class TraceNoise:
    """How the synthetic robot moves and how its sensors err.

    Odometry drift: a constant scale error of +-odom_scale_bias (sign drawn per trace)
    and a heading drift of +-odom_yaw_drift_per_m rad per metre, plus white noise.
    Fixes: every fix_period_s with fix_sigma_m Gaussian noise; with probability
    fix_outlier_prob a fix is an outlier displaced by a distance drawn uniformly in
    fix_outlier_range_m in a random direction.
    """

    dt_s: float = 0.1
    speed_mps: float = 1.2
    stairs_speed_mps: float = 0.5
    elevator_dwell_s: float = 15.0
    turn_rate_rps: float = 1.0
    lateral_wander_m: float = 0.3
    odom_scale_bias: float = 0.03
    odom_yaw_drift_per_m: float = 0.005
    odom_trans_sigma_m: float = 0.005
    odom_yaw_sigma_rad: float = 0.002
    fix_period_s: float = 10.0
    fix_sigma_m: float = 3.0
    fix_outlier_prob: float = 0.1
    fix_outlier_range_m: tuple[float, float] = (15.0, 60.0)

    def __post_init__(self) -> None:
        for name in ("dt_s", "speed_mps", "stairs_speed_mps", "fix_period_s", "fix_sigma_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TraceNoise.{name} must be > 0, got {value!r}")
        if not 0 <= self.fix_outlier_prob <= 1:
            raise ValueError(f"TraceNoise.fix_outlier_prob must be in [0, 1], got {self.fix_outlier_prob!r}")


@dataclass
class Trace:
    """A simulated run: truth (T,) arrays, odometry (T, 3) (row k: delta from step k-1 to k),
    fixes [(k, x, y, sigma, is_outlier)], level events [(k, kind, level)] with kind "begin" / "end"
    (elevator rides) or "stairs-begin" / "stairs-end", applied before (begin) / after (end) the
    odometry of step k, teleports: step indices where the
    truth jumped without odometry noticing (kidnapping)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    level: np.ndarray
    odom: np.ndarray
    fixes: list = field(default_factory=list)
    events: list = field(default_factory=list)
    teleports: list = field(default_factory=list)
    length_m: float = 0.0


def _edge_points(graph, u, v) -> list[tuple[float, float, float]]:
    data = min(graph.get_edge_data(u, v).values(), key=lambda d: d.get("length", 0.0))
    lu, lv = float(graph.nodes[u].get("level", 1.0)), float(graph.nodes[v].get("level", 1.0))
    xu, yu = graph.nodes[u]["x"], graph.nodes[u]["y"]
    xv, yv = graph.nodes[v]["x"], graph.nodes[v]["y"]
    geom = data.get("geometry")
    if lu != lv or geom is None:
        return [(xv, yv, lv)]
    coords = list(geom.coords)
    if math.hypot(coords[0][0] - xu, coords[0][1] - yu) > math.hypot(coords[-1][0] - xu, coords[-1][1] - yu):
        coords = coords[::-1]
    return [(float(c[0]), float(c[1]), lu) for c in coords[1:]]


def path_polyline(graph, nodes) -> list[tuple[float, float, float]]:
    """The [(x, y, level)] polyline of a node path on the map graph (edge geometry included)."""
    first = graph.nodes[nodes[0]]
    pts = [(float(first["x"]), float(first["y"]), float(first.get("level", 1.0)))]
    for u, v in itertools.pairwise(nodes):
        pts.extend(_edge_points(graph, u, v))
    return pts


def polyline_length(polyline) -> float:
    """Horizontal length (m) of a [(x, y, level)] polyline."""
    p = np.asarray(polyline, dtype=np.float64)
    return float(np.hypot(*np.diff(p[:, :2], axis=0).T).sum()) if len(p) > 1 else 0.0


def random_tour(
    campus_map, rng, min_length_m: float = 300.0, start=None, allow_kinds=None, max_legs: int = 50
) -> tuple[list, list]:
    """(polyline, node path) of shortest-path legs between random nodes until >= min_length_m.

    allow_kinds: edge kinds usable (default all: walk, stairs, elevator).
    """
    graph = campus_map.graph
    if allow_kinds is not None:
        keep = [(u, v, k) for u, v, k, d in graph.edges(keys=True, data=True) if d.get("kind", "walk") in allow_kinds]
        graph = graph.edge_subgraph(keep)
    und = nx.Graph(graph)
    comp = max(nx.connected_components(und), key=len)
    nodes = sorted(comp, key=str)
    cur = start if start is not None else nodes[int(rng.integers(len(nodes)))]
    path = [cur]
    length = 0.0
    for _ in range(max_legs):
        if length >= min_length_m:
            break
        goal = nodes[int(rng.integers(len(nodes)))]
        if goal == cur:
            continue
        try:
            leg = nx.shortest_path(graph, cur, goal, weight="length")
        except nx.NetworkXNoPath:
            continue
        path.extend(leg[1:])
        length = polyline_length(path_polyline(graph, path))
        cur = goal
    return path_polyline(graph, path), path


def waypoint_tour(campus_map, waypoints, rng=None, min_length_m: float = 0.0, allow_kinds=None):
    """(polyline, node path) of shortest paths through the given nodes, extended by random legs
    until >= min_length_m (rng needed then)."""
    graph = campus_map.graph
    path = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        path.extend(nx.shortest_path(graph, a, b, weight="length")[1:])
    poly = path_polyline(graph, path)
    if polyline_length(poly) < min_length_m:
        _more, tail = random_tour(
            campus_map, rng, min_length_m - polyline_length(poly), start=path[-1], allow_kinds=allow_kinds
        )
        path.extend(tail[1:])
        poly = path_polyline(graph, path)
    return poly, path


def _sample_truth(polyline, noise: TraceNoise):
    """Dense truth samples (x, y, level) at dt along a polyline, and the level events."""
    dt = noise.dt_s
    xs, ys, lv, events = [], [], [], []
    p = [tuple(map(float, q)) for q in polyline]
    xs.append(p[0][0])
    ys.append(p[0][1])
    lv.append(p[0][2])
    carry = 0.0
    heading = None
    for a, b in itertools.pairwise(p):
        L = math.hypot(b[0] - a[0], b[1] - a[1])
        if L >= 0.5:
            new = math.atan2(b[1] - a[1], b[0] - a[0])
            if heading is not None:
                turn = abs((new - heading + math.pi) % (2 * math.pi) - math.pi)
                if turn > math.radians(45):  # sharp turn: stop and turn in place
                    for _ in range(math.ceil(turn / (noise.turn_rate_rps * dt))):
                        xs.append(xs[-1])
                        ys.append(ys[-1])
                        lv.append(lv[-1])
            heading = new
        if a[2] != b[2] and L < 2.0:  # elevator ride (a vertical edge, or a short way)
            events.append((len(xs), "begin", b[2]))
            for _ in range(round(noise.elevator_dwell_s / dt)):
                xs.append(b[0])
                ys.append(b[1])
                lv.append(a[2])
            lv[-1] = b[2]
            events.append((len(xs) - 1, "end", b[2]))
            continue
        if L <= 0:
            continue
        stairs = a[2] != b[2]
        if stairs:
            events.append((len(xs), "stairs-begin", b[2]))
        ds = (noise.stairs_speed_mps if stairs else noise.speed_mps) * dt
        s = ds - carry
        while s <= L:
            f = s / L
            xs.append(a[0] + f * (b[0] - a[0]))
            ys.append(a[1] + f * (b[1] - a[1]))
            lv.append(a[2])
            s += ds
        carry = L - (s - ds)
        if stairs:
            lv[-1] = b[2]
            events.append((len(xs) - 1, "stairs-end", b[2]))
    return np.array(xs), np.array(ys), np.array(lv), events


def _smooth_with_wander(x, y, noise: TraceNoise, rng):
    n = x.size
    t = np.arange(n) * noise.dt_s
    hx = np.gradient(x)
    hy = np.gradient(y)
    norm = np.hypot(hx, hy)
    moving = norm > 1e-9
    nx_, ny_ = np.where(moving, -hy / np.maximum(norm, 1e-12), 0.0), np.where(moving, hx / np.maximum(norm, 1e-12), 0.0)
    phase = rng.uniform(0, 2 * math.pi)
    off = noise.lateral_wander_m * np.sin(2 * math.pi * t / 25.0 + phase)
    x2, y2 = x + off * nx_, y + off * ny_
    k = max(round(1.0 / noise.dt_s), 1)
    kern = np.ones(k) / k
    pad = k // 2
    xs = np.convolve(np.pad(x2, (pad, k - 1 - pad), mode="edge"), kern, mode="valid")
    ys = np.convolve(np.pad(y2, (pad, k - 1 - pad), mode="edge"), kern, mode="valid")
    still = ~moving
    xs[still], ys[still] = x2[still], y2[still]
    return xs, ys


def _headings(x, y):
    dx = np.diff(x, append=x[-1])
    dy = np.diff(y, append=y[-1])
    moving = np.hypot(dx, dy) > 1e-6
    yaw = np.zeros(x.size)
    if not moving.any():
        return yaw
    idx = np.nonzero(moving)[0]
    yaw[idx] = np.arctan2(dy[idx], dx[idx])
    # stationary runs (elevator rides): turn in place from the heading before to the one after
    unwrapped = np.unwrap(yaw[idx])
    full = np.interp(np.arange(x.size), idx, unwrapped)
    return (full + math.pi) % (2 * math.pi) - math.pi


def simulate(polylines, noise: TraceNoise | None = None, rng=None) -> Trace:
    """A trace along one polyline, or several: between consecutive ones the truth teleports
    (a kidnapped robot) while odometry goes on as if nothing happened."""
    noise = noise or TraceNoise()
    rng = rng if rng is not None else np.random.default_rng(0)
    if polylines and not isinstance(polylines[0][0], (list, tuple, np.ndarray)):
        polylines = [polylines]
    xs, ys, lvs, events, teleports = [], [], [], [], []
    offset = 0
    for poly in polylines:
        x, y, lv, ev = _sample_truth(poly, noise)
        x, y = _smooth_with_wander(x, y, noise, rng)
        if offset:
            teleports.append(offset)
        xs.append(x)
        ys.append(y)
        lvs.append(lv)
        events.extend((k + offset, kind, level) for k, kind, level in ev)
        offset += x.size
    x, y, lv = np.concatenate(xs), np.concatenate(ys), np.concatenate(lvs)
    yaw = _headings(x, y)
    for k in teleports:  # the heading of the jump itself is not a real heading
        yaw[k - 1] = yaw[k - 2]
    n = x.size
    t = np.arange(n) * noise.dt_s
    # true body-frame deltas
    c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
    ddx, ddy = np.diff(x), np.diff(y)
    bx = c * ddx + s * ddy
    by = -s * ddx + c * ddy
    byaw = (np.diff(yaw) + math.pi) % (2 * math.pi) - math.pi
    for k in teleports:  # the robot felt an ordinary step
        bx[k - 1], by[k - 1], byaw[k - 1] = bx[k - 2], by[k - 2], 0.0
    scale = 1.0 + noise.odom_scale_bias * rng.choice([-1.0, 1.0])
    drift = noise.odom_yaw_drift_per_m * rng.choice([-1.0, 1.0])
    dist = np.hypot(bx, by)
    odom = np.zeros((n, 3))
    odom[1:, 0] = bx * scale + rng.normal(0, noise.odom_trans_sigma_m, n - 1) * (dist > 0)
    odom[1:, 1] = by * scale + rng.normal(0, noise.odom_trans_sigma_m, n - 1) * (dist > 0)
    odom[1:, 2] = byaw + drift * dist + rng.normal(0, noise.odom_yaw_sigma_rad, n - 1)
    fixes = []
    every = max(round(noise.fix_period_s / noise.dt_s), 1)
    for k in range(every, n, every):
        fx = x[k] + rng.normal(0, noise.fix_sigma_m)
        fy = y[k] + rng.normal(0, noise.fix_sigma_m)
        outlier = bool(rng.random() < noise.fix_outlier_prob)
        if outlier:
            r = rng.uniform(*noise.fix_outlier_range_m)
            a = rng.uniform(0, 2 * math.pi)
            fx, fy = fx + r * math.cos(a), fy + r * math.sin(a)
        fixes.append((k, float(fx), float(fy), noise.fix_sigma_m, outlier))
    steps = np.hypot(np.diff(x), np.diff(y))
    steps[[k - 1 for k in teleports]] = 0.0
    length = float(steps.sum())
    return Trace(t, x, y, yaw, lv, odom, fixes, sorted(events), teleports, length)


def straight_corridor_map(length_m: float = 350.0, width_m: float = 2.4, node_every_m: float = 50.0):
    """A maps.CampusMap of one straight corridor along +x (nodes every node_every_m): the worst case
    for odometry-only localization, with no turn to pin the along-track error."""
    from shapely.geometry import LineString

    from maps import CampusMap

    g = nx.MultiDiGraph()
    n = max(int(length_m // node_every_m), 1)
    for i in range(n + 1):
        g.add_node(i, x=node_every_m * i, y=0.0, level=1.0, lat=0.0, lon=0.0)
    for i in range(n):
        for a, b in ((i, i + 1), (i + 1, i)):
            geom = LineString([(g.nodes[a]["x"], 0.0), (g.nodes[b]["x"], 0.0)])
            g.add_edge(a, b, length=node_every_m, kind="walk", width=width_m, level=1.0, geometry=geom)
    return CampusMap(g, name="straight corridor")
