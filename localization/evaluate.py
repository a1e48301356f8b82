"""Run a synthetic trace through a Localizer and score it against the truth."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from localization.filter import Localizer
from localization.synth import Trace


@dataclass
class TraceResult:
    """Per-evaluation-step scores of one trace (arrays of equal length E) and call timings."""

    k: np.ndarray
    error_m: np.ndarray
    edge_ok: np.ndarray
    edge_ok_strict: np.ndarray
    level_ok: np.ndarray
    lost: np.ndarray
    confidence: np.ndarray
    level_after_rides: list = field(default_factory=list)
    fix_results: list = field(default_factory=list)
    predict_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fix_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    final_error_m: float = math.nan

    def p95(self) -> float:
        """95th percentile of the position error (m)."""
        return float(np.percentile(self.error_m, 95)) if self.error_m.size else math.nan

    def edge_match(self) -> float:
        """Fraction of evaluated steps whose map-matched edge is the truth's."""
        return float(self.edge_ok.mean()) if self.edge_ok.size else math.nan


def travel_m(trace: Trace) -> np.ndarray:
    """(T,) distance the truth has travelled at each step (teleports excluded)."""
    steps = np.hypot(np.diff(trace.x), np.diff(trace.y))
    steps[[k - 1 for k in trace.teleports]] = 0.0
    return np.concatenate([[0.0], np.cumsum(steps)])


def _undirected(edge) -> frozenset | None:
    return frozenset(edge[:2]) if edge is not None else None


def truth_edge(campus_map, x: float, y: float, level: float):
    """The map-matched edge of the true position (nearest walkable edge of its level)."""
    return campus_map.nearest_walkable(float(x), float(y), float(level)).edge


def run_trace(
    loc: Localizer,
    trace: Trace,
    campus_map,
    *,
    use_fixes: bool = True,
    eval_stride: int = 10,
    init_sigma_xy: float = 1.0,
    init_sigma_yaw: float = 0.1,
    score_edges: bool = True,
    junction_tolerance_m: float = 0.0,
) -> TraceResult:
    """Reset at the (blurred) true start, replay odometry / fixes / level events, score every stride.

    Edge scoring compares undirected edges; with junction_tolerance_m > 0 an estimate
    edge that shares a node with the truth edge also counts when the truth lies within
    that distance of the shared node (the edge is ambiguous on a junction).
    """
    loc.reset(
        trace.x[0],
        trace.y[0],
        trace.yaw[0],
        trace.level[0],
        sigma_xy=init_sigma_xy,
        sigma_yaw=init_sigma_yaw,
        stamp=float(trace.t[0]),
    )
    fixes = {f[0]: f for f in trace.fixes} if use_fixes else {}
    begins: dict[int, list] = {}
    ends: dict[int, list] = {}
    for k, kind, level in trace.events:
        (begins if kind.endswith("begin") else ends).setdefault(k, []).append(level)
    transition = False
    ks, errs, edges_ok, strict_ok, levels_ok, losts, confs, after_rides, fix_results = ([] for _ in range(9))
    t_pred, t_fix = [], []
    nodes = campus_map.graph.nodes
    for k in range(1, trace.t.size):
        for level in begins.get(k, ()):
            loc.begin_level_change(level)
            transition = True
        t0 = time.perf_counter()
        loc.predict(*trace.odom[k], float(trace.t[k]))
        t_pred.append(time.perf_counter() - t0)
        if k in fixes:
            _, fx, fy, sig, outlier = fixes[k]
            t0 = time.perf_counter()
            ok = loc.update_fix(fx, fy, sig, float(trace.t[k]))
            t_fix.append(time.perf_counter() - t0)
            fix_results.append((k, ok, outlier))
        ended = False
        for level in ends.get(k, ()):
            loc.end_level_change(level)
            transition = False
            ended = True
        if ended:
            after_rides.append(loc.estimate().level == trace.level[k])
        if k % eval_stride and k != trace.t.size - 1:
            continue
        if transition:
            continue
        est = loc.estimate()
        ks.append(k)
        errs.append(math.hypot(est.x - trace.x[k], est.y - trace.y[k]))
        levels_ok.append(est.level == trace.level[k])
        losts.append(est.lost)
        confs.append(est.confidence)
        if score_edges:
            te = truth_edge(campus_map, trace.x[k], trace.y[k], trace.level[k])
            ok = _undirected(est.edge) == _undirected(te)
            strict_ok.append(ok)
            if not ok and junction_tolerance_m > 0 and est.edge is not None:
                shared = _undirected(est.edge) & _undirected(te)
                ok = any(
                    math.hypot(nodes[n]["x"] - trace.x[k], nodes[n]["y"] - trace.y[k]) <= junction_tolerance_m
                    for n in shared
                )
            edges_ok.append(ok)
    return TraceResult(
        np.array(ks),
        np.array(errs),
        np.array(edges_ok, dtype=bool),
        np.array(strict_ok, dtype=bool),
        np.array(levels_ok, dtype=bool),
        np.array(losts, dtype=bool),
        np.array(confs),
        after_rides,
        fix_results,
        np.array(t_pred),
        np.array(t_fix),
        float(errs[-1]) if errs else math.nan,
    )


def kidnap_trace(campus_map, rng, noise=None, jump_m: float = 30.0, leg_m: float = 100.0):
    """A trace that drives leg_m, is teleported about jump_m (same level, walk edges only), drives on.

    Returns (trace, teleport step) or None when no node lies at that distance from the first leg's end.
    """
    from localization.synth import random_tour, simulate

    g = campus_map.graph
    p1, path1 = random_tour(campus_map, rng, leg_m, allow_kinds={"walk"})
    end = g.nodes[path1[-1]]
    cands = sorted(
        (n for n, d in g.nodes(data=True)
         if d["level"] == end["level"] and abs(math.hypot(d["x"] - end["x"], d["y"] - end["y"]) - jump_m) <= 2.0),
        key=str,
    )  # fmt: skip
    if not cands:
        return None
    start = cands[int(rng.integers(len(cands)))]
    p2, _ = random_tour(campus_map, rng, leg_m, start=start, allow_kinds={"walk"})
    trace = simulate([p1, p2], noise, rng)
    return trace, trace.teleports[0]


def fixes_to_recover(result: TraceResult, trace: Trace, teleport_k: int, ok_m: float = 2.0) -> tuple[int | None, list]:
    """(n, errors): errors right after each fix from the teleport on, and the first n whose error and the next
    fix's error are both <= ok_m (None if never)."""
    after = [f[0] for f in trace.fixes if f[0] >= teleport_k]
    errs = [float(result.error_m[min(np.searchsorted(result.k, k), result.k.size - 1)]) for k in after]
    for i in range(len(errs) - 1):
        if errs[i] <= ok_m and errs[i + 1] <= ok_m:
            return i + 1, errs
    return None, errs


def oracle_fixes_to_recover(trace: Trace, teleport_k: int, ok_m: float = 2.0) -> int | None:
    """`fixes_to_recover` for an ideal estimator: the bound that the fix noise alone sets.

    The oracle knows which fixes are outliers, has perfect odometry and a perfect map (no
    lateral error), so its along-track error after fix n is the mean along-track noise of
    the inlier fixes since the teleport. A reference, not a strict bound: a filter can beat it
    on a trial where the map (a corner after the jump) pins the along-track position.
    """
    errs, acc = [], []
    for k, x, y, _sigma, outlier in (f for f in trace.fixes if f[0] >= teleport_k):
        if not outlier:
            h = float(trace.yaw[k])
            acc.append((x - float(trace.x[k])) * math.cos(h) + (y - float(trace.y[k])) * math.sin(h))
        errs.append(abs(float(np.mean(acc))) if acc else math.inf)
    for i in range(len(errs) - 1):
        if errs[i] <= ok_m and errs[i + 1] <= ok_m:
            return i + 1
    return None
