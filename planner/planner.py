"""The global planner: resolve origin and destination, search, and turn the path into a `Route`."""

from __future__ import annotations

import bisect
import itertools
import logging
import math
from dataclasses import dataclass

from shapely.geometry import LineString
from shapely.ops import substring

from core.config import ConfigError
from core.modes import Mode
from maps import CampusMap, format_level
from planner.errors import UnreachableError
from planner.places import Endpoint, PlaceResolver
from planner.route import Maneuver, Route, merge_close_turns
from planner.search import SEARCHES, CompiledGraph, CostModel, SearchResult, get_search

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlannerConfig:
    """Route search and maneuver options.

    Costs: walking at walk_speed_mps, stairs at stairs_speed_mps, an elevator ride costs
    elevator_wait_s + elevator_s_per_level per level. Turns: a route turn of at least
    turn_threshold_deg at a junction (3+ neighbours), headings measured over heading_window_m either
    side. max_snap_m: how far a coordinate may lie from the nearest walkable way. search: "auto"
    (A* up to astar_max_nodes nodes, compiled Dijkstra above), "astar" or "csgraph".
    uturn_penalty_s: added to the direction behind the robot when planning from a heading.
    merge_turns_m: turns whose junctions are closer than this are merged (`merge_close_turns`): a
    left-right jog becomes go-forward, a left-left pair one left turn; 0 keeps every turn.
    """

    walk_speed_mps: float = 1.0
    stairs_speed_mps: float = 0.5
    elevator_wait_s: float = 20.0
    elevator_s_per_level: float = 6.0
    turn_threshold_deg: float = 35.0
    heading_window_m: float = 3.0
    max_snap_m: float = 25.0
    search: str = "auto"
    astar_max_nodes: int = 2_000
    uturn_penalty_s: float = 10.0
    merge_turns_m: float = 8.0

    def __post_init__(self) -> None:
        for name in ("walk_speed_mps", "stairs_speed_mps", "heading_window_m", "max_snap_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"PlannerConfig.{name} must be a positive number, got {value!r}")
        for name in ("elevator_wait_s", "elevator_s_per_level", "uturn_penalty_s", "merge_turns_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"PlannerConfig.{name} must be >= 0, got {value!r}")
        if not 0 < self.turn_threshold_deg < 180:
            raise ConfigError(f"PlannerConfig.turn_threshold_deg must be in (0, 180), got {self.turn_threshold_deg!r}")
        if self.search != "auto" and self.search not in SEARCHES:
            raise ConfigError(
                f"PlannerConfig.search must be one of auto, {', '.join(sorted(SEARCHES))}; got {self.search!r}"
            )
        if self.astar_max_nodes < 0:
            raise ConfigError(f"PlannerConfig.astar_max_nodes must be >= 0, got {self.astar_max_nodes!r}")

    @property
    def costs(self) -> CostModel:
        """The edge cost model."""
        return CostModel(self.walk_speed_mps, self.stairs_speed_mps, self.elevator_wait_s, self.elevator_s_per_level)


class Planner:
    """Plans routes on one map. `plan(origin, destination, avoid_stairs=False, heading=None) -> Route`."""

    def __init__(self, campus_map: CampusMap, config: PlannerConfig | None = None) -> None:
        self.map = campus_map
        self.config = config or PlannerConfig()
        self.resolver = PlaceResolver(campus_map, self.config.max_snap_m)
        self.compiled = CompiledGraph(campus_map, self.config.costs)
        g = campus_map.graph
        self.junctions = {n for n in g if len((set(g.successors(n)) | set(g.predecessors(n))) - {n}) >= 3}
        name = self.config.search
        if name == "auto":
            name = "astar" if g.number_of_nodes() <= self.config.astar_max_nodes else "csgraph"
        self.search_name = name
        self._search = get_search(name)

    def resolve(self, spec: object) -> Endpoint:
        """An origin/destination spec as an `Endpoint` (see `PlaceResolver.resolve`)."""
        return self.resolver.resolve(spec)

    def plan(self, origin: object, destination: object, *, avoid_stairs: bool = False,
             heading: float | None = None) -> Route:  # fmt: skip
        """The fastest route from origin to destination (place name/ref, node id, `lat,lon`, `x,y[,level]`).

        heading (rad, optional): the robot's yaw at the origin; turning back costs uturn_penalty_s.
        Raises PlaceError subclasses for bad places and UnreachableError when no route exists.
        """
        o, d = self.resolve(origin), self.resolve(destination)
        cg = self.compiled
        var = cg.variant(avoid_stairs)
        sources = self._offsets(o, origin=True, heading=heading)
        targets = self._offsets(d, origin=False)
        banned: frozenset[tuple[int, int]] = frozenset()
        if o.edge is not None:  # never travel the whole origin edge: starting from its end is shorter
            iu, iv = cg.index[o.edge[0]], cg.index[o.edge[1]]
            banned = frozenset({(iu, iv), (iv, iu)})
        result = self._search(cg, var, sources, targets, (d.x, d.y), banned)
        direct = self._direct(o, d)
        if direct is not None and (result is None or direct <= result.cost_s):
            return self._assemble(o, d, None, avoid_stairs)
        if result is None:
            why = " without stairs (try again allowing stairs)" if avoid_stairs else ""
            raise UnreachableError(
                f"no route from {o.label} (level {format_level(o.level)}) to {d.label} "
                f"(level {format_level(d.level)}) on {self.map.name}{why}"
            )
        return self._assemble(o, d, result, avoid_stairs)

    # -- search set-up -----------------------------------------------------------------------------
    def _edge_rate(self, edge: tuple[int, int, int]) -> tuple[float, float]:
        data = self.map.graph.edges[edge]
        return float(data["length"]), self.config.costs.rate(data.get("kind", "walk"))

    def _offsets(self, e: Endpoint, *, origin: bool, heading: float | None = None) -> dict[int, float]:
        idx = self.compiled.index
        if e.node is not None:
            return {idx[e.node]: 0.0}
        u, v, _ = e.edge
        length, rate = self._edge_rate(e.edge)
        to_u, to_v = e.along_m * rate, max(length - e.along_m, 0.0) * rate
        if origin and heading is not None:
            geom = self.map.edge_geometry(*e.edge)
            p0 = geom.interpolate(max(e.along_m - 0.5, 0.0))
            p1 = geom.interpolate(min(e.along_m + 0.5, length))
            forward = math.cos(heading) * (p1.x - p0.x) + math.sin(heading) * (p1.y - p0.y)
            if forward >= 0:
                to_u += self.config.uturn_penalty_s
            else:
                to_v += self.config.uturn_penalty_s
        out = {idx[u]: to_u}
        out[idx[v]] = min(out.get(idx[v], math.inf), to_v)
        return out

    def _direct(self, o: Endpoint, d: Endpoint) -> float | None:
        """The cost along one edge when origin and destination share it (None otherwise)."""
        if o.node is not None and d.node is not None and o.node == d.node:
            return 0.0
        if o.edge is None or d.edge is None:
            return None
        (u, v, k), (p, q, kq) = o.edge, d.edge
        length, rate = self._edge_rate(o.edge)
        if (u, v, k) == (p, q, kq):
            b = d.along_m
        elif (u, v) == (q, p) and abs(float(self.map.graph.edges[d.edge]["length"]) - length) < 1e-6:
            b = length - d.along_m
        else:
            return None
        return abs(b - o.along_m) * rate

    # -- assembly ----------------------------------------------------------------------------------
    def _assemble(self, o: Endpoint, d: Endpoint, result: SearchResult | None, avoid_stairs: bool) -> Route:
        g, cg = self.map.graph, self.compiled
        var = cg.variant(avoid_stairs)
        costs = self.config.costs
        legs: list[tuple[list, tuple[int, int, int], str, float, float, float, int | None]] = []
        if result is None:  # same edge, or same node
            if o.node is not None:
                legs.append(([(o.x, o.y), (d.x, d.y)], (o.node, o.node, 0), "walk", o.level, d.level, 0.0, None))
            else:
                geom = self.map.edge_geometry(*o.edge)
                length, rate = self._edge_rate(o.edge)
                b = d.along_m if d.edge == o.edge else length - d.along_m
                part = _part(geom, o.along_m, b)
                kind = g.edges[o.edge].get("kind", "walk")
                legs.append((part, o.edge, kind, o.level, d.level, abs(b - o.along_m) * rate, None))
            nodes: list[int] = []
        else:
            nodes = [cg.ids[i] for i in result.path]
            if o.node is None:
                u, v, k = o.edge
                geom = self.map.edge_geometry(u, v, k)
                length, rate = self._edge_rate(o.edge)
                kind = g.edges[o.edge].get("kind", "walk")
                if nodes[0] == v:
                    legs.append((_part(geom, o.along_m, length), (u, v, k), kind, o.level,
                                 g.nodes[v]["level"], (length - o.along_m) * rate, v))  # fmt: skip
                else:
                    kr = var.key.get((cg.index[v], cg.index[u]), k)
                    legs.append((_part(geom, o.along_m, 0.0), (v, u, kr), kind, o.level, g.nodes[u]["level"],
                                 o.along_m * rate, u))  # fmt: skip
            else:
                legs.append(([(o.x, o.y)], (o.node, o.node, 0), "walk", o.level, o.level, 0.0, o.node))
            for a, b in itertools.pairwise(nodes):
                k = var.key[(cg.index[a], cg.index[b])]
                data = g.edges[a, b, k]
                kind = data.get("kind", "walk")
                la, lb = float(g.nodes[a]["level"]), float(g.nodes[b]["level"])
                cost = costs.edge_cost(kind, float(data["length"]), lb - la)
                if data.get("geometry") is None:
                    na, nb = g.nodes[a], g.nodes[b]
                    coords = [(na["x"], na["y"]), (nb["x"], nb["y"])]
                else:
                    coords = list(self.map.edge_geometry(a, b, k).coords)
                legs.append((coords, (a, b, k), kind, la, lb, cost, b))
            if d.node is None:
                p, q, k = d.edge
                geom = self.map.edge_geometry(p, q, k)
                length, rate = self._edge_rate(d.edge)
                kind = g.edges[d.edge].get("kind", "walk")
                t = nodes[-1]
                if t == p:
                    legs.append((_part(geom, 0.0, d.along_m), (p, q, k), kind, g.nodes[p]["level"], d.level,
                                 d.along_m * rate, None))  # fmt: skip
                else:
                    kr = var.key.get((cg.index[q], cg.index[p]), k)
                    legs.append((_part(geom, length, d.along_m), (q, p, kr), kind, g.nodes[q]["level"], d.level,
                                 (length - d.along_m) * rate, None))  # fmt: skip
        route = _polyline(o, d, legs, avoid_stairs)
        route.seg_highway = [str(g.edges[e].get("highway", "")) if g.has_edge(*e) else "" for e in route.seg_edge]
        route.maneuvers = merge_close_turns(self._maneuvers(route), self.config.merge_turns_m,
                                            self.config.turn_threshold_deg)  # fmt: skip
        return route

    def _maneuvers(self, route: Route) -> list[Maneuver]:
        g, cfg = self.map.graph, self.config
        out: list[Maneuver] = []
        node_idx = {}
        for i, n in enumerate(route.nodes):
            node_idx.setdefault(n, i)
        # elevator rides: maximal runs of elevator segments
        i, nseg = 0, len(route.seg_kind)
        while i < nseg:
            if route.seg_kind[i] != "elevator":
                i += 1
                continue
            j = i
            while j + 1 < nseg and route.seg_kind[j + 1] == "elevator":
                j += 1
            a, b = route.seg_edge[i][0], route.seg_edge[j][1]
            out.append(Maneuver(Mode.TAKE_ELEVATOR, route.cum_m[i], a, float(g.nodes[a]["level"]), 0.0,
                                route.cum_m[j + 1], float(g.nodes[b]["level"]), b))  # fmt: skip
            i = j + 1
        elevator_nodes = {e for m in out for e in (m.node, m.exit_node)}
        # turns at junctions
        junction_m = [s for n, s in zip(route.nodes, route.node_m) if n in self.junctions]
        total = route.length_m
        w = cfg.heading_window_m
        pl, cm = route.polyline, route.cum_m
        for n, s, vi in zip(route.nodes, route.node_m, route.node_vertex):
            if n not in self.junctions or n in elevator_nodes or s < 0.5 or s > total - 0.5:
                continue
            j = bisect.bisect_left(junction_m, s - 1e-6)
            prev = junction_m[j - 1] if j > 0 else 0.0
            j = bisect.bisect_right(junction_m, s + 1e-6)
            nxt = junction_m[j] if j < len(junction_m) else total
            w_in, w_out = max(min(w, s - prev), 0.5), max(min(w, nxt - s), 0.5)
            if 0 < vi < len(pl) - 1 and cm[vi] - cm[vi - 1] >= w_in and cm[vi + 1] - cm[vi] >= w_out:
                # both windows lie on the adjacent straight segments: headings of those segments
                h_in = math.atan2(pl[vi][1] - pl[vi - 1][1], pl[vi][0] - pl[vi - 1][0])
                h_out = math.atan2(pl[vi + 1][1] - pl[vi][1], pl[vi + 1][0] - pl[vi][0])
            else:
                h_in, h_out = route.heading_between(s - w_in, s), route.heading_between(s, s + w_out)
            if h_in is None or h_out is None:
                continue
            turn = math.degrees(math.atan2(math.sin(h_out - h_in), math.cos(h_out - h_in)))
            if abs(turn) >= cfg.turn_threshold_deg:
                mode = Mode.TURN_LEFT if turn > 0 else Mode.TURN_RIGHT
                lv = float(g.nodes[n]["level"])
                out.append(Maneuver(mode, s, n, lv, turn, s, lv, n))
        out.sort(key=lambda m: m.at_m)
        return out


def _part(geom: LineString, a: float, b: float) -> list[tuple[float, float]]:
    """Coordinates of the geometry from distance a to distance b (reversed when b < a)."""
    lo, hi = (a, b) if a <= b else (b, a)
    if hi - lo <= 1e-9:
        p = geom.interpolate(lo)
        return [(p.x, p.y), (p.x, p.y)]
    coords = list(substring(geom, lo, hi).coords)
    return coords if a <= b else coords[::-1]


def _polyline(o: Endpoint, d: Endpoint, legs: list, avoid_stairs: bool) -> Route:
    pts: list[tuple[float, float, float]] = []
    cum_m: list[float] = []
    cum_s: list[float] = []
    seg_edge, seg_kind, seg_levels = [], [], []
    nodes, node_m, node_vertex = [], [], []
    for coords, edge, kind, la, lb, cost, end_node in legs:
        la, lb = float(la), float(lb)
        lo, hi = min(la, lb), max(la, lb)
        leg_len = sum(math.hypot(x1 - x0, y1 - y0) for (x0, y0), (x1, y1) in itertools.pairwise(coords))
        verts = [(float(x), float(y), la) for x, y in coords[:-1]] + [(float(coords[-1][0]), float(coords[-1][1]), lb)]
        start_s, start_t = (cum_m[-1], cum_s[-1]) if cum_m else (0.0, 0.0)
        acc = 0.0
        for k, vtx in enumerate(verts):
            if pts and k == 0 and _same(pts[-1], vtx):
                continue
            if pts:
                step = math.hypot(vtx[0] - pts[-1][0], vtx[1] - pts[-1][1])
                acc += step
                seg_edge.append(edge)
                seg_kind.append(kind)
                seg_levels.append((lo, hi))
                frac = acc / leg_len if leg_len > 1e-9 else (1.0 if k == len(verts) - 1 else 0.0)
                cum_m.append(start_s + acc)
                cum_s.append(start_t + cost * frac)
            else:
                cum_m.append(0.0)
                cum_s.append(0.0)
            pts.append(vtx)
        if end_node is not None:
            nodes.append(end_node)
            node_m.append(cum_m[-1])
            node_vertex.append(len(pts) - 1)
    if len(pts) == 1:
        pts.append(pts[0])
        cum_m.append(0.0)
        cum_s.append(0.0)
        seg_edge.append(legs[0][1])
        seg_kind.append("walk")
        seg_levels.append((pts[0][2], pts[0][2]))
    return Route(o, d, pts, cum_m, cum_s, seg_edge, seg_kind, seg_levels, nodes, node_m, [], avoid_stairs,
                 node_vertex)  # fmt: skip


def _same(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    return abs(a[0] - b[0]) < 1e-6 and abs(a[1] - b[1]) < 1e-6 and abs(a[2] - b[2]) < 1e-9
