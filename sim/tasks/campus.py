"""`campus`: corridor driving in the world of a real map (the bundled campus by default), for training.

The synthetic `corridor` task has clean 90-degree junctions with a dead-end stub straight ahead, so
a model can learn to turn where the wall ends instead of where the intention says. The map world
has what a building has: junctions that continue straight and to both sides, side branches passed
in `go-forward`, corridor widths of the map's ways. Each episode draws a route on one level between
two nodes of the map's walk graph (no stairs, no elevators), between `min_route_m` and
`max_route_m` long with at least `min_turns` turns; collinear map vertices are merged, so a turn is
a change of heading of at least `turn_min_deg`. Steps: every turn (as in `corridor`).

With `destination: elevator` (scenario `campus_elevator`) every route ends at the door of one of the
level's elevators, so the last turn is the one into the elevator's side branch that a route through
an elevator takes (the ride itself is the `elevator` task).

The world is the map cropped `margin_m` around the route. A crop closes every corridor it cuts with
a wall, so a small margin puts a dead end a few metres past the route's last junction, a cue the
map's building does not have: a model trained with the margin at 8 m learned to turn where that wall
was and missed the same junction in the uncropped world of `decision-nav demo`
(lab/results/decision-fullworld/). The default keeps the crop 60 m out, beyond where the camera resolves a wall.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import ClassVar

import networkx as nx
import numpy as np
from shapely.geometry import LineString

from sim.errors import SimError
from sim.scenario import Param
from sim.tasks.route import RouteTask
from sim.world import World

CLEARANCE_M = 0.45
"""The route's straight lines keep this far inside the map's corridors (Spot is 0.5 m wide)."""


@functools.cache
def _bundled_map():
    """The bundled campus map (loaded once per process: it is immutable)."""
    from maps import load_map

    return load_map()


@functools.cache
def _walk_graph(level: float) -> nx.Graph:
    """The bundled map's walk edges on one level (built once per process; do not mutate)."""
    m = _bundled_map()
    g = nx.Graph()
    for u, v, k, d in m.graph.edges(keys=True, data=True):
        if d.get("kind") == "walk" and d.get("level") == level:
            g.add_edge(u, v, length=float(d["length"]), width=float(d.get("width", 2.0)), key=(u, v, k))
    return g


@functools.lru_cache(maxsize=1024)
def _shortest_paths(level: float, source) -> tuple[dict, dict]:
    """Dijkstra distances and paths from `source` on `_walk_graph(level)` (cached; do not mutate)."""
    return nx.single_source_dijkstra(_walk_graph(level), source, weight="length")


def _turn_deg(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    u, v = b - a, c - b
    return abs(math.degrees(math.atan2(u[0] * v[1] - u[1] * v[0], float(u @ v))))


def merge_collinear(pts: list[np.ndarray], min_deg: float) -> list[np.ndarray]:
    """`pts` without the interior vertices where the heading changes by less than `min_deg`."""
    out = [pts[0]]
    for i in range(1, len(pts) - 1):
        if _turn_deg(out[-1], pts[i], pts[i + 1]) >= min_deg:
            out.append(pts[i])
    out.append(pts[-1])
    return out


class CampusTask(RouteTask):
    """Training data: a random one-level route in the bundled campus map's world (n = its turns)."""

    name = "campus"
    stubs = False
    DEFAULTS: ClassVar[dict[str, object]] = {"time_limit_s": 240.0, "clutter": 0}
    PARAMS: ClassVar[dict[str, Param]] = {
        "level": Param("choice", ["1", "2"], choices=("1", "2"), help="map level of the route (drawn per episode)"),
        "min_route_m": Param("float", 25.0, 5.0, 500.0, help="shortest route drawn"),
        "max_route_m": Param("float", 70.0, 5.0, 500.0, help="longest route drawn"),
        "min_turns": Param("int", 1, 0, 10, help="fewest turns on a route"),
        "turn_min_deg": Param("float", 35.0, 5.0, 120.0, help="a heading change at least this large is a turn"),
        "min_segment_m": Param("float", 4.0, 2.0, 20.0, help="shortest straight between two turns"),
        "margin_m": Param("float", 60.0, 2.0, 500.0,
                          help="map area kept around the route (the rest is cropped; a crop closes the corridors "
                               "with a wall, which looks like a dead end, so keep it far beyond the route)"),
        "turn_announce_m": Param("float", 3.0, 0.5, 10.0, help="the turn mode starts this far before a junction"),
        "destination": Param("choice", "any", choices=("any", "elevator"),
                             help="where routes end: any node, or the door of one of the level's elevators"),
    }

    def route(self):
        m = _bundled_map()
        lv = float(self.sample("level"))
        g = _walk_graph(lv)
        if g.number_of_nodes() < 2:
            raise SimError(f"campus: level {lv:g} of map {m.name} has no walk edges")
        to_elevator = self.sample("destination") == "elevator"
        nodes = sorted(e.nodes[lv] for e in m.elevators if e.nodes.get(lv) in g) if to_elevator else sorted(g.nodes)
        if not nodes:
            raise SimError(f"campus: destination elevator, but level {lv:g} of map {m.name} has no elevator "
                           "on its walk graph; use destination: any")
        lo, hi = self.p["min_route_m"], self.p["max_route_m"]
        if lo > hi:
            raise SimError(f"campus: min_route_m {lo} > max_route_m {hi}")
        for _ in range(200):
            a = nodes[int(self.rng.integers(len(nodes)))]
            dist, paths = _shortest_paths(lv, a)
            far = sorted(n for n, d in dist.items() if lo <= d <= hi)
            if not far:
                continue
            path = paths[far[int(self.rng.integers(len(far)))]]
            if to_elevator:  # drawn from the elevator outwards; driven towards it
                path = path[::-1]
            xy = [np.array((m.graph.nodes[path[0]]["x"], m.graph.nodes[path[0]]["y"]), float)]
            for u, v in itertools.pairwise(path):
                line = list(m.edge_geometry(*g.edges[u, v]["key"]).coords)
                if g.edges[u, v]["key"][0] != u:
                    line.reverse()
                xy += [np.array(c[:2], float) for c in line[1:]]
            pts = merge_collinear(xy, self.p["turn_min_deg"])
            segs = [float(np.linalg.norm(q - p)) for p, q in itertools.pairwise(pts)]
            if len(pts) - 2 < self.p["min_turns"] or min(segs) < self.p["min_segment_m"]:
                continue
            # the straight segments must stay in the corridors (a merged bend could cut a corner)
            if not LineString([tuple(p) for p in pts]).buffer(CLEARANCE_M).within(m.corridors(lv)):
                continue
            self.level = lv
            self._width = min(g.edges[u, v]["width"] for u, v in itertools.pairwise(path))
            return [tuple(p) for p in pts]
        raise SimError(f"campus: no route of {lo}-{hi} m with >= {self.p['min_turns']} turns on level {lv:g} "
                       f"of map {m.name} in 200 draws; widen the length range or lower min_turns")

    def route_width(self, sampled: float) -> float:
        """The narrowest map way on the route (the map sets the corridors, not `corridor_width_m`)."""
        return self._width

    def make_world(self, pts, width, stub_len) -> World:
        from sim.mapworld import world_from_map

        xy = np.asarray(pts)
        mg = self.p["margin_m"]
        bounds = (*(xy.min(axis=0) - mg), *(xy.max(axis=0) + mg))
        return world_from_map(_bundled_map(), levels=(self.level,), bounds=tuple(float(b) for b in bounds),
                              lighting=self.lighting(), appearance=self.appearance())
