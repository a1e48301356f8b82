"""Shortest-time search on a compiled copy of the map graph: A* (pure Python) and scipy Dijkstra.

The networkx graph stays the model; `CompiledGraph` holds integer-indexed adjacency lists and a CSR
matrix per option set (with or without stairs). Sources and targets carry offsets (seconds), so an
origin or destination part-way along an edge costs exactly the part of the edge it uses.
"""

from __future__ import annotations

import heapq
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.config import ConfigError
from maps import CampusMap

INF = math.inf


@dataclass(frozen=True)
class CostModel:
    """Edge costs in seconds: walking and stairs by speed, elevators by wait plus ride time."""

    walk_speed_mps: float = 1.0
    stairs_speed_mps: float = 0.5
    elevator_wait_s: float = 20.0
    elevator_s_per_level: float = 6.0

    def rate(self, kind: str) -> float:
        """Seconds per metre on an edge of this kind (elevators: walking the car's length)."""
        return 1.0 / (self.stairs_speed_mps if kind == "stairs" else self.walk_speed_mps)

    def edge_cost(self, kind: str, length: float, dlevel: float) -> float:
        """The cost of one edge, seconds."""
        if kind == "elevator":
            return self.elevator_wait_s + self.elevator_s_per_level * abs(dlevel) + length / self.walk_speed_mps
        return length * self.rate(kind)

    @property
    def max_speed(self) -> float:
        """The fastest speed of any edge kind (for an admissible heuristic)."""
        return max(self.walk_speed_mps, self.stairs_speed_mps)


@dataclass
class SearchResult:
    """A search's answer: total cost (s), the source and target used, and the node path (ids)."""

    cost_s: float
    path: list[int]
    expanded: int = 0


class CompiledGraph:
    """Integer-indexed adjacency of a map graph for one cost model; `variant(avoid_stairs)`."""

    def __init__(self, campus_map: CampusMap, costs: CostModel) -> None:
        g = campus_map.graph
        self.map = campus_map
        self.costs = costs
        self.ids: list[int] = list(g.nodes)
        self.index = {n: i for i, n in enumerate(self.ids)}
        self.xs = [float(g.nodes[n]["x"]) for n in self.ids]
        self.ys = [float(g.nodes[n]["y"]) for n in self.ids]
        self.levels = [float(g.nodes[n]["level"]) for n in self.ids]
        self.edges = []  # (i, j, cost, key, kind)
        for u, v, k, d in g.edges(keys=True, data=True):
            i, j = self.index[u], self.index[v]
            kind = d.get("kind", "walk")
            c = costs.edge_cost(kind, float(d["length"]), self.levels[j] - self.levels[i])
            self.edges.append((i, j, c, k, kind))
        self._variants: dict[bool, _Variant] = {}
        self._lock = threading.Lock()

    def variant(self, avoid_stairs: bool) -> _Variant:
        """The adjacency without stairs edges (`avoid_stairs=True`) or with all edges."""
        with self._lock:
            if avoid_stairs not in self._variants:
                self._variants[avoid_stairs] = _Variant(self, avoid_stairs)
            return self._variants[avoid_stairs]


class _Variant:
    def __init__(self, cg: CompiledGraph, avoid_stairs: bool) -> None:
        n = len(cg.ids)
        best: dict[tuple[int, int], tuple[float, int]] = {}
        for i, j, c, k, kind in cg.edges:
            if avoid_stairs and kind == "stairs":
                continue
            if i == j:
                continue
            old = best.get((i, j))
            if old is None or c < old[0]:
                best[(i, j)] = (c, k)
        self.adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        self.key: dict[tuple[int, int], int] = {}
        for (i, j), (c, k) in best.items():
            self.adj[i].append((j, c))
            self.key[(i, j)] = k
        self.n = n
        self.cg = cg
        self._csr = None
        self._alt = None

    def csr(self):
        """The CSR matrix (N+1, N+1); row N is a virtual source with two slots at the end."""
        if self._csr is None:
            import scipy.sparse as sp

            rows = [i for i in range(self.n) for _ in self.adj[i]]
            cols = [j for i in range(self.n) for j, _ in self.adj[i]]
            vals = [c for i in range(self.n) for _, c in self.adj[i]]
            indptr = np.zeros(self.n + 2, dtype=np.int32)
            np.add.at(indptr, np.asarray(rows, dtype=np.int64) + 1, 1)
            indptr = np.cumsum(indptr).astype(np.int32)
            indptr[-1] = indptr[-2] + 2
            order = np.argsort(np.asarray(rows, dtype=np.int64), kind="stable")
            indices = np.concatenate([np.asarray(cols, dtype=np.int32)[order], np.array([self.n, self.n], np.int32)])
            data = np.concatenate([np.asarray(vals, dtype=np.float64)[order], np.array([1.0, 1.0])])
            self._csr = sp.csr_matrix((data, indices, indptr), shape=(self.n + 1, self.n + 1))
            self.total_cost = float(np.sum(data[:-2])) + 1.0
            self.indptr, self.indices, self.base = self._csr.indptr, self._csr.indices, self._csr.data.copy()
            self.base[-2:] = 0.0
            self.rows = np.repeat(np.arange(self.n + 1, dtype=np.int64), np.diff(self.indptr))
            self.cols = self.indices.astype(np.int64)
            self.X = np.asarray(self.cg.xs)
            self.Y = np.asarray(self.cg.ys)
        return self._csr


def _variant_landmarks(self: _Variant) -> np.ndarray | None:
    """(K, N) shortest times from K far-apart landmarks (None: graph too small or not symmetric)."""
    if self._alt is None:
        self._alt = False
        if self.n >= ALT_MIN_NODES:
            import scipy.sparse as sp
            from scipy.sparse.csgraph import dijkstra

            m = self.csr()
            a = sp.csr_matrix((self.base[:-2], m.indices[:-2], m.indptr[:-1]), shape=(self.n, self.n))
            if abs(a - a.T).max() <= 1e-9:
                table, nearest = [], None
                far = int(np.argmax(np.where(np.isfinite(d := dijkstra(a, indices=0)), d, -1.0)))
                for _ in range(ALT_LANDMARKS):
                    d = dijkstra(a, indices=far)
                    d[~np.isfinite(d)] = _FAR
                    table.append(d)
                    nearest = d if nearest is None else np.minimum(nearest, d)
                    far = int(np.argmax(np.where(nearest < _FAR, nearest, -1.0)))
                self._alt = np.array(table)
    return None if self._alt is False else self._alt


def _variant_potential(self: _Variant, targets: dict[int, float], goal: tuple[float, float]) -> np.ndarray:
    """(N,) a consistent lower bound of the time from each node to the destination."""
    table = self.landmarks()
    if table is None:
        h = np.hypot(self.X - goal[0], self.Y - goal[1])
        h *= 1.0 / self.cg.costs.max_speed
        return h
    out = None
    tmp = np.empty(self.n)
    for t, off in targets.items():
        h = np.zeros(self.n)
        for row in table:
            np.subtract(row, row[t], out=tmp)
            np.abs(tmp, out=tmp)
            np.maximum(h, tmp, out=h)
        h += off
        out = h if out is None else np.minimum(out, h)
    return out


_Variant.landmarks = _variant_landmarks
_Variant.potential = _variant_potential


def astar(
    cg: CompiledGraph,
    var: _Variant,
    sources: dict[int, float],
    targets: dict[int, float],
    goal: tuple[float, float],
    banned: frozenset[tuple[int, int]] = frozenset(),
) -> SearchResult | None:
    """A* from several sources (index -> start cost) to several targets (index -> finishing cost).

    Heuristic: straight-line distance to `goal` over the fastest speed (admissible and consistent).
    `banned`: directed index pairs not to use (the edge an origin lies on).
    """
    xs, ys, adj = cg.xs, cg.ys, var.adj
    override = {}
    for a, b in banned:
        override[a] = [(j, c) for j, c in override.get(a, adj[a]) if j != b]
    gx, gy = goal
    inv = 1.0 / cg.costs.max_speed
    hypot = math.hypot
    dist: dict[int, float] = {}
    parent: dict[int, int] = {}
    heap: list[tuple[float, float, int]] = []
    for s, c in sources.items():
        if c < dist.get(s, INF):
            dist[s] = c
            parent[s] = -1
            heap.append((c + hypot(xs[s] - gx, ys[s] - gy) * inv, c, s))
    heapq.heapify(heap)
    best, best_t, expanded = INF, -1, 0
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        f, gcost, n = pop(heap)
        if f >= best:
            break
        if gcost > dist[n]:
            continue
        expanded += 1
        off = targets.get(n)
        if off is not None and gcost + off < best:
            best, best_t = gcost + off, n
        for j, c in override[n] if n in override else adj[n]:
            ng = gcost + c
            if ng < dist.get(j, INF):
                dist[j] = ng
                parent[j] = n
                push(heap, (ng + hypot(xs[j] - gx, ys[j] - gy) * inv, ng, j))
    if best_t < 0:
        return None
    path = [best_t]
    while parent[path[-1]] >= 0:
        path.append(parent[path[-1]])
    path.reverse()
    return SearchResult(best, path, expanded)


LIMIT_START = 0.15  # first bound on the excess over the straight-line time, as a fraction of it (+ 20 s)
LIMIT_START_ALT = 0.02  # the same with landmark potentials (much tighter)
LIMIT_GROWTH = 2.0  # bound growth per retry
ALT_MIN_NODES = 5_000  # graphs at least this big get landmark (ALT) potentials
ALT_LANDMARKS = 8
_FAR = 1e12  # stands for "unreachable" in landmark tables


def csgraph_astar(
    cg: CompiledGraph,
    var: _Variant,
    sources: dict[int, float],
    targets: dict[int, float],
    goal: tuple[float, float],
    banned: frozenset[tuple[int, int]] = frozenset(),
) -> SearchResult | None:
    """A* run as compiled Dijkstra (scipy.sparse.csgraph) on potential-reduced edge costs.

    With a consistent heuristic h (straight-line time to `goal`, or on large symmetric graphs the
    landmark bound max_L |d(L, t) - d(L, n)|, "ALT"), the costs c(u, v) - h(u) + h(v) are
    non-negative and a Dijkstra on them visits what A* visits. The search is bounded (`limit`)
    and widened until the best target is provably optimal, so only a narrow region is explored.
    Sources are joined through a virtual node (row N of the CSR matrix).
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    if len(sources) > 2:
        raise ValueError(f"csgraph search takes at most 2 sources, got {len(sources)}")
    var.csr()
    h = np.empty(var.n + 1)
    h[:-1] = var.potential(targets, goal)
    items = list(sources.items())
    h_virtual = min(c + h[s] for s, c in items)
    h[-1] = h_virtual
    data = var.base + h[var.cols] - h[var.rows]
    indices = var.indices.copy()
    items += [(var.n, 1.0)] * (2 - len(items))
    for slot, (s, c) in zip((-2, -1), items):
        indices[slot] = s
        data[slot] = c + h[s] - h_virtual if s != var.n else 1.0
    np.maximum(data, 0.0, out=data)
    for a, b in banned:
        lo, hi = var.indptr[a], var.indptr[a + 1]
        data[lo:hi][indices[lo:hi] == b] = np.inf
    m = sp.csr_matrix((data, indices, var.indptr), shape=(var.n + 1, var.n + 1), copy=False)
    limit = (LIMIT_START_ALT if var.landmarks() is not None else LIMIT_START) * h_virtual + 20.0
    while True:
        lim = limit if limit < var.total_cost else np.inf
        dist, pred = dijkstra(m, directed=True, indices=var.n, return_predecessors=True, limit=lim)
        best, best_t = INF, -1
        for t, off in targets.items():
            total = dist[t] + h_virtual - h[t] + off
            if total < best:
                best, best_t = float(total), t
        if (best_t >= 0 and best <= lim + h_virtual) or lim == np.inf:
            break
        limit *= LIMIT_GROWTH
    if best_t < 0 or not math.isfinite(best):
        return None
    path = [best_t]
    while True:
        p = int(pred[path[-1]])
        if p < 0 or p == var.n:
            break
        path.append(p)
    path.reverse()
    return SearchResult(best, path, int(np.isfinite(dist).sum()))


SearchFn = Callable[..., "SearchResult | None"]  # (cg, variant, sources, targets, goal, banned)
SEARCHES: dict[str, SearchFn] = {}


def register_search(name: str, fn: SearchFn) -> None:
    """Make a search function selectable by `PlannerConfig.search`."""
    SEARCHES[name] = fn


def get_search(name: str) -> SearchFn:
    """The registered search `name`; a ConfigError listing the valid names."""
    try:
        return SEARCHES[name]
    except KeyError:
        raise ConfigError(f"unknown search {name!r}; valid searches: auto, {', '.join(sorted(SEARCHES))}") from None


register_search("astar", astar)
register_search("csgraph", csgraph_astar)
