"""`decision-nav bench planner`: route search and tracker update speed (medians)."""

from __future__ import annotations

import json
import logging
import math
import os
import platform
import random
import statistics
import time
from pathlib import Path

from tqdm import tqdm

log = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[1]


def default_real_maps() -> list[Path]:
    """The real OSM extracts committed in tests/data (sources and attribution in its README), then any
    other in ../shared/maps beside the repository (when there; a map of the same name is tests/data's)."""
    found = sorted((ROOT / "tests" / "data").glob("*.osm*"))
    names = {p.name.split(".")[0] for p in found}
    shared = ROOT.parent / "shared" / "maps"
    if shared.is_dir():
        found += [p for p in sorted(shared.glob("*.osm*")) if p.name.split(".")[0] not in names]
    return found


def _time_routes(planner, pairs, desc: str, cpu: list[float] | None = None) -> list[float]:
    """Wall-clock ms of `plan()` per pair; appends this thread's CPU ms to `cpu` when given."""
    out = []
    for a, b in tqdm(pairs, desc=desc, leave=False, mininterval=1.0):
        c0, t0 = time.thread_time(), time.perf_counter()
        planner.plan(a, b)
        out.append((time.perf_counter() - t0) * 1e3)
        if cpu is not None:
            cpu.append((time.thread_time() - c0) * 1e3)
    return out


def _pairs(planner, n: int, seed: int) -> list[tuple[int, int]]:
    """Random node pairs that have a route (same weakly connected component)."""
    import networkx as nx

    g = planner.map.graph
    comp = max(nx.weakly_connected_components(g), key=len)
    nodes = sorted(comp)
    rng = random.Random(seed)
    return [(rng.choice(nodes), rng.choice(nodes)) for _ in range(n)]


def _tracker_us(campus_map, planner, n_updates: int = 4000) -> float:
    from planner.tracker import PoseInput, RouteTracker

    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    rng = random.Random(0)
    poses = []
    steps = max(int(route.length_m / 0.25), 2)
    for i in range(n_updates):
        s = (i % steps) * route.length_m / steps
        x, y = route.point_at(s)
        h = route.heading_between(max(s - 0.5, 0.0), min(s + 0.5, route.length_m)) or 0.0
        poses.append(PoseInput(x + rng.gauss(0, 0.3), y + rng.gauss(0, 0.3), h, 1.0, 0.3, i * 0.1))
    times = []
    tracker = RouteTracker(campus_map, route, planner=planner)
    for i, p in enumerate(poses):
        if i % steps == 0:
            tracker = RouteTracker(campus_map, route, planner=planner)
        t0 = time.perf_counter()
        tracker.update(p)
        times.append((time.perf_counter() - t0) * 1e6)
    return statistics.median(times)


def run_bench(queries: int = 200, real_maps: str | None = None, nodes: int = 100_000) -> dict:
    """Run every planner benchmark; returns the JSON-ready results (times in ms / us, medians)."""
    from maps import load_map
    from maps.synthetic import street_grid
    from planner.planner import Planner

    res: dict = {}
    campus = load_map()
    planner = Planner(campus)
    pairs = _pairs(planner, queries, 1)
    res["route_campus_ms"] = round(statistics.median(_time_routes(planner, pairs, "campus")), 3)
    res["campus_search"] = planner.search_name
    res["tracker_update_us"] = round(_tracker_us(campus, planner), 2)

    paths = sorted(Path(real_maps).glob("*.osm*")) if real_maps else default_real_maps()
    loaded = [load_map(p) for p in paths]
    if loaded:
        per_map = {}
        for i, rm in enumerate(loaded):
            rp = Planner(rm)
            per_map[rm.name] = round(statistics.median(_time_routes(rp, _pairs(rp, queries, 2 + i), rm.name)), 3)
        big = max(loaded, key=lambda m: m.graph.number_of_nodes())
        res["route_real_ms"] = per_map[big.name]
        res["real_map"] = f"{big.name} ({big.graph.number_of_nodes()} nodes, {big.graph.number_of_edges()} edges)"
        res["route_real_by_map_ms"] = per_map
    else:
        res["route_real_ms"] = None
        res["real_map"] = f"no .osm or .osm.bz2 map in {real_maps or ROOT / 'tests' / 'data'}"

    t0 = time.perf_counter()
    grid = street_grid(nodes)
    gp = Planner(grid)
    gp.compiled.variant(False).csr()
    gp.compiled.variant(False).landmarks()  # ALT tables: K full Dijkstra trees, once per graph
    res["graph_100k"] = (f"{grid.graph.number_of_nodes()} nodes, {grid.graph.number_of_edges()} edges "
                         f"(built + compiled in {time.perf_counter() - t0:.1f} s)")  # fmt: skip
    gpairs = _pairs(gp, max(queries // 2, 10), 3)
    gp.plan(*gpairs[0])
    cpu: list[float] = []
    times = sorted(_time_routes(gp, gpairs, "100k", cpu))
    res["route_100k_ms"] = round(statistics.median(times), 3)
    res["route_100k_cpu_ms"] = round(statistics.median(cpu), 3)
    res["route_100k_p90_ms"] = round(times[int(0.9 * (len(times) - 1))], 3)
    res["route_100k_search"] = gp.search_name
    res["route_100k_baseline_networkx_astar_ms"] = round(_networkx_astar_ms(grid, gpairs[:5]), 1)
    res["route_100k_baseline_scipy_full_dijkstra_ms"] = round(_full_dijkstra_ms(gp, gpairs[:20]), 2)
    res["ratio_networkx_over_ours_100k"] = round(res["route_100k_baseline_networkx_astar_ms"] / res["route_100k_ms"], 1)
    res["targets"] = {"route_100k_ms": 20.0, "tracker_update_us": 50.0}
    res["targets_met"] = {
        "route_100k_ms": res["route_100k_ms"] <= 20.0,
        "tracker_update_us": res["tracker_update_us"] <= 50.0,
    }
    res["queries"] = queries
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    res["machine"] = (f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; load "
                      f"average {load} at the end: shared by several jobs while measured, so absolute times "
                      "are noisy (compare the ratios to the baselines measured in the same run)")  # fmt: skip
    res["command"] = "decision-nav bench planner --json --out results/bench"
    return res


def _networkx_astar_ms(grid, pairs) -> float:
    """Baseline: networkx A* (Euclidean heuristic) on the same graph."""
    import networkx as nx

    g = grid.graph

    def h(a, b):
        da, db = g.nodes[a], g.nodes[b]
        return math.hypot(da["x"] - db["x"], da["y"] - db["y"])

    times = []
    for a, b in pairs:
        t0 = time.perf_counter()
        nx.astar_path(g, a, b, heuristic=h, weight="length")
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def _full_dijkstra_ms(planner, pairs) -> float:
    """Baseline: one unbounded scipy Dijkstra tree from the origin (what a plain compiled search costs)."""
    from scipy.sparse.csgraph import dijkstra

    m = planner.compiled.variant(False).csr()
    times = []
    for a, _ in pairs:
        t0 = time.perf_counter()
        dijkstra(m, directed=True, indices=planner.compiled.index[a], return_predecessors=True)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def write_results(results: dict, out: str | Path) -> Path:
    """Write results to OUT (a .json file, or OUT/planner.json) plus a .md table beside it."""
    p = Path(out)
    if p.suffix != ".json":
        p = p / "planner.json"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    lines = ["# Planner benchmark", "", f"Command: `{results.get('command')}`", "", "| metric | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in results.items() if k != "command"]
    p.with_suffix(".md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p
