"""`decision-nav bench localization`: update time and accuracy of the localizer on synthetic campus traces.

Routes are shortest-path tours on the bundled campus map (networkx on `m.graph`, half of
them through an elevator), driven by `localization.synth` with the noise of issue 6:
odometry drift of a few percent, fixes every 10 s with 3 m noise and 10 % outliers.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import platform
import time

import numpy as np

from localization.config import LocalizerConfig
from localization.evaluate import fixes_to_recover, kidnap_trace, oracle_fixes_to_recover, run_trace, travel_m
from localization.filter import Localizer
from localization.synth import TraceNoise, path_polyline, random_tour, simulate, straight_corridor_map, waypoint_tour

log = logging.getLogger(__name__)

MARKS_M = (50, 100, 150, 200, 250, 300)
RECOVERY_RADII_M = (2.0, 3.0, 5.0)  # a kidnap is recovered once the error stays within this


def _reference_us(n: int) -> float:
    """Median time of a fixed numpy workload of n elements (a yardstick for a shared machine)."""
    rng = np.random.default_rng(0)
    a = rng.random(n)
    times = []
    for _ in range(300):
        t0 = time.perf_counter()
        b = np.exp(-0.5 * (a * 3.0) ** 2)
        np.cos(a) * b + np.sin(a)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def _tour(campus_map, rng, i: int, length_m: float):
    if i % 2 == 0 and campus_map.elevators:
        el = campus_map.elevators[(i // 2) % len(campus_map.elevators)]
        lv = sorted(el.nodes)
        return waypoint_tour(campus_map, [el.nodes[lv[0]], el.nodes[lv[-1]]], rng, length_m)[0]
    return random_tour(campus_map, rng, length_m)[0]


def run_bench(campus_map=None, *, routes: int = 8, kidnaps: int = 40, length_m: float = 300.0,
              particles: int | None = None, seed: int = 0, progress: bool = False,
              config: LocalizerConfig | None = None) -> dict:  # fmt: skip
    """Run the benchmark; returns the JSON-ready dict (see docs/localization.md for the fields).

    config: the filter's tuning (default LocalizerConfig()); particles overrides its num_particles.
    """
    if campus_map is None:
        from maps import load_map

        campus_map = load_map()
    cfg = config or LocalizerConfig()
    if particles is not None:
        cfg = dataclasses.replace(cfg, num_particles=particles)
    filter_log = logging.getLogger("localization.filter")
    level = filter_log.level
    filter_log.setLevel(logging.ERROR)  # the traces' outliers and kidnaps are expected, not news
    try:
        return _run(campus_map, cfg, routes, kidnaps, length_m, seed, progress)
    finally:
        filter_log.setLevel(level)


def _run(campus_map, cfg: LocalizerConfig, routes: int, kidnaps: int, length_m: float, seed: int,
         progress: bool) -> dict:  # fmt: skip
    from tqdm import tqdm

    noise = TraceNoise()
    rng = np.random.default_rng(seed)
    errors, edge_ok, edge_strict, level_ok, rides, pred_s, fix_s = [], [], [], [], [], [], []
    odom_final, odom_marks = [], {m: [] for m in MARKS_M}
    for i in tqdm(range(routes), desc="routes", disable=not progress):
        trace = simulate(_tour(campus_map, rng, i, length_m), noise, rng)
        res = run_trace(Localizer(campus_map, cfg, seed=seed + i), trace, campus_map, junction_tolerance_m=1.0)
        errors.append(res.error_m)
        edge_ok.append(res.edge_ok)
        edge_strict.append(res.edge_ok_strict)
        level_ok.append(res.level_ok)
        rides.extend(res.level_after_rides)
        pred_s.append(res.predict_s)
        fix_s.append(res.fix_s)
        odo = run_trace(Localizer(campus_map, cfg, seed=seed + i), trace, campus_map, use_fixes=False,
                        score_edges=False)  # fmt: skip
        odom_final.append(odo.final_error_m)
        dist = travel_m(trace)[odo.k]
        for mark in MARKS_M:
            j = int(np.searchsorted(dist, mark))
            if j < dist.size:
                odom_marks[mark].append(float(odo.error_m[j]))
    # odometry only on one long straight corridor: nothing pins the along-track error
    straight = straight_corridor_map(350.0)
    straight_poly = path_polyline(straight.graph, list(range(7)))  # 300 m, stops 50 m before the end
    straight_marks = {m: [] for m in MARKS_M}
    for i in range(4):
        trace = simulate(straight_poly, noise, np.random.default_rng(seed + 500 + i))
        odo = run_trace(Localizer(straight, cfg, seed=seed + i), trace, straight, use_fixes=False,
                        score_edges=False)  # fmt: skip
        dist = travel_m(trace)[odo.k]
        for mark in MARKS_M:
            straight_marks[mark].append(float(odo.error_m[min(np.searchsorted(dist, mark), dist.size - 1)]))
    recovered = {r: [] for r in RECOVERY_RADII_M}  # radius -> fixes to recover per kidnap (None: never)
    oracle = {r: [] for r in RECOVERY_RADII_M}
    misses = []
    krng = np.random.default_rng(seed + 1000)
    for j in tqdm(range(kidnaps), desc="kidnaps", disable=not progress):
        made = kidnap_trace(campus_map, krng, noise, jump_m=30.0)
        if made is None:
            continue
        trace, k = made
        res = run_trace(Localizer(campus_map, cfg, seed=seed + j), trace, campus_map, eval_stride=1,
                        score_edges=False)  # fmt: skip
        for r in RECOVERY_RADII_M:
            n, errs = fixes_to_recover(res, trace, k, ok_m=r)  # errs (after each fix) is the same for every r
            recovered[r].append(n)
            oracle[r].append(oracle_fixes_to_recover(trace, k, ok_m=r))
        n5 = recovered[5.0][-1]
        if n5 is None or n5 > 3:  # not even within 5 m by the 3rd fix: what the fixes were
            after = [f for f in trace.fixes if f[0] >= k][:6]
            misses.append({
                "trial": j,
                "error_after_fix_m": [round(e, 1) for e in errs[:6]],
                "fix_error_m": [round(math.hypot(f[1] - trace.x[f[0]], f[2] - trace.y[f[0]]), 1) for f in after],
                "fix_outlier": [bool(f[4]) for f in after],
            })
    # estimate() cost on a warm filter
    loc = Localizer(campus_map, cfg, seed=seed)
    p = campus_map.nearest_walkable(0.0, 0.0, campus_map.levels[0])
    loc.reset(p.x, p.y, 0.0, campus_map.levels[0])
    est_s = []
    for n in range(300):
        loc.predict(0.05, 0.0, 0.0, 0.1 * (n + 1))
        t0 = time.perf_counter()
        loc.estimate()
        est_s.append(time.perf_counter() - t0)
    err = np.concatenate(errors)
    pred = np.concatenate(pred_s)
    fixes = np.concatenate(fix_s)

    def within(n_fixes: int, radius: float, ideal: bool = False) -> float | None:  # share recovered by fix n
        runs = (oracle if ideal else recovered)[radius]
        return round(float(np.mean([n is not None and n <= n_fixes for n in runs])), 3) if runs else None

    ref = _reference_us(cfg.num_particles)
    return {
        "update_ms": round(float(np.median(pred)) * 1e3, 4),
        "p95_error_m": round(float(np.percentile(err, 95)), 3),
        "edge_match": round(float(np.concatenate(edge_ok).mean()), 4),
        "level_ok": bool(all(rides)) and bool(np.concatenate(level_ok).all()),
        "odom_only_p95_m": round(float(np.percentile(odom_final, 95)), 3),
        "update_p99_ms": round(float(np.percentile(pred, 99)) * 1e3, 4),
        "fix_update_ms": round(float(np.median(fixes)) * 1e3, 4),
        "estimate_ms": round(float(np.median(est_s)) * 1e3, 4),
        "median_error_m": round(float(np.median(err)), 3),
        "edge_match_strict": round(float(np.concatenate(edge_strict).mean()), 4),
        "elevator_rides": len(rides),
        "level_ok_after_rides": int(sum(rides)),
        "kidnap_trials": len(recovered[2.0]),
        "kidnap_recovered_within_3_fixes": within(3, 2.0),
        "kidnap_recovered_within_5_fixes": within(5, 2.0),
        "kidnap_recovered_within_3_fixes_3m": within(3, 3.0),
        "kidnap_recovered_within_3_fixes_5m": within(3, 5.0),
        "kidnap_oracle_within_3_fixes": within(3, 2.0, ideal=True),
        "kidnap_oracle_within_3_fixes_3m": within(3, 3.0, ideal=True),
        "kidnap_oracle_within_3_fixes_5m": within(3, 5.0, ideal=True),
        "kidnap_misses_5m": misses,
        "odom_only_error_by_distance_m": {
            str(m): {"p50": round(float(np.median(v)), 2), "p95": round(float(np.percentile(v, 95)), 2), "n": len(v)}
            for m, v in odom_marks.items()
            if v
        },
        "odom_only_final_m": [round(float(v), 2) for v in odom_final],
        "odom_only_straight_error_by_distance_m": {
            str(m): {"p50": round(float(np.median(v)), 2), "max": round(float(np.max(v)), 2), "n": len(v)}
            for m, v in straight_marks.items()
        },
        "routes": routes,
        "route_length_m": length_m,
        "particles": cfg.num_particles,
        "reference_numpy_us": round(ref, 2),
        "update_per_reference": round(float(np.median(pred)) * 1e6 / ref, 2),
        "noise": {
            k: getattr(noise, k)
            for k in ("odom_scale_bias", "odom_yaw_drift_per_m", "fix_period_s", "fix_sigma_m", "fix_outlier_prob")
        },
        "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}, "
        "2 shared cores (timings are noisy: other engineers' jobs ran at the same time)",
        "seed": seed,
    }


def render(result: dict) -> str:
    """A human-readable table of a bench result."""
    lines = [
        f"localization bench ({result['routes']} routes of >= {result['route_length_m']:.0f} m, "
        f"{result['particles']} particles)",
        f"  update (predict) median  {result['update_ms']:.3f} ms   p99 {result['update_p99_ms']:.3f} ms",
        f"  fix update median        {result['fix_update_ms']:.3f} ms   estimate {result['estimate_ms']:.3f} ms",
        f"  p95 / median error       {result['p95_error_m']:.2f} m / {result['median_error_m']:.2f} m",
        f"  edge match               {result['edge_match']:.3f} (strict {result['edge_match_strict']:.3f})",
        f"  level ok after rides     {result['level_ok_after_rides']}/{result['elevator_rides']}",
        f"  kidnap (30 m) recovered  {result['kidnap_recovered_within_3_fixes']} within 3 fixes, "
        f"{result['kidnap_recovered_within_5_fixes']} within 5 ({result['kidnap_trials']} trials, 2 m); "
        f"{result['kidnap_recovered_within_3_fixes_3m']} / {result['kidnap_recovered_within_3_fixes_5m']} within 3 "
        f"(3 m / 5 m); an ideal estimator (oracle) {result['kidnap_oracle_within_3_fixes']} / "
        f"{result['kidnap_oracle_within_3_fixes_3m']} / {result['kidnap_oracle_within_3_fixes_5m']} within 3 "
        "(2 / 3 / 5 m)",
        *(f"    not within 5 m by the 3rd fix: trial {m['trial']}, error after each fix {m['error_after_fix_m']} m, "
          f"fix errors {m['fix_error_m']} m, outliers {[int(o) for o in m['fix_outlier']]}"
          for m in result.get("kidnap_misses_5m", [])),
        f"  odometry only, p95 at the end of the route  {result['odom_only_p95_m']:.2f} m",
    ]
    for mark, v in result["odom_only_error_by_distance_m"].items():
        lines.append(f"    after {mark:>4} m: p50 {v['p50']:.2f} m  p95 {v['p95']:.2f} m")
    lines.append("  odometry only on a straight 350 m corridor (no turns):")
    for mark, v in result["odom_only_straight_error_by_distance_m"].items():
        lines.append(f"    after {mark:>4} m: p50 {v['p50']:.2f} m  max {v['max']:.2f} m")
    lines.append(f"  ({result['machine']})")
    return "\n".join(lines)
