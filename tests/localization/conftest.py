"""Fixtures of the localization tests: a small CampusMap-like map and the bundled campus map."""

from __future__ import annotations

import math
from collections import namedtuple

import networkx as nx
import pytest
import shapely
from shapely.geometry import LineString, Point

NearestPoint = namedtuple("NearestPoint", "x y edge along_m distance_m")
Elevator = namedtuple("Elevator", "id x y nodes")


class FakeCampusMap:
    """Two levels: a 3x3 grid of 40 m corridors on level 1 (X and T junctions), a loop on
    level 2, an elevator at (0, 0) and stairs from (80, 40) on level 1 to (65, 40) on level 2."""

    def __init__(self) -> None:
        g = nx.MultiDiGraph()
        for i in range(3):
            for j in range(3):
                g.add_node(f"a{i}{j}", x=40.0 * i, y=40.0 * j, level=1.0)
        l2 = {"b00": (0, 0), "b10": (40, 0), "b11": (40, 40), "b01": (0, 40), "b21": (65, 40)}
        for n, (x, y) in l2.items():
            g.add_node(n, x=float(x), y=float(y), level=2.0)
        walk = []
        for i in range(3):
            for j in range(3):
                if i < 2:
                    walk.append((f"a{i}{j}", f"a{i + 1}{j}"))
                if j < 2:
                    walk.append((f"a{i}{j}", f"a{i}{j + 1}"))
        walk += [("b00", "b10"), ("b10", "b11"), ("b11", "b01"), ("b01", "b00"), ("b11", "b21")]
        for u, v in walk:
            self._add(g, u, v, "walk", 2.5)
        self._add(g, "a21", "b21", "stairs", 1.5)
        self._add(g, "a00", "b00", "elevator", 1.5)
        self.graph = g
        self.levels = (1.0, 2.0)
        self.elevators = (Elevator("E1", 0.0, 0.0, {1.0: "a00", 2.0: "b00"}),)
        self.places = ()

    @staticmethod
    def _add(g, u, v, kind, width):
        pu, pv = (g.nodes[u]["x"], g.nodes[u]["y"]), (g.nodes[v]["x"], g.nodes[v]["y"])
        length = math.dist(pu, pv) if kind != "elevator" else 5.0
        for a, b, pa, pb in ((u, v, pu, pv), (v, u, pv, pu)):
            attrs = dict(length=length, kind=kind, width=width, level=g.nodes[a]["level"])
            if kind != "elevator":
                attrs["geometry"] = LineString([pa, pb])
            g.add_edge(a, b, **attrs)

    def _level_edges(self, level):
        for u, v, k, d in self.graph.edges(keys=True, data=True):
            if d["kind"] == "elevator":
                continue
            levels = {self.graph.nodes[u]["level"], self.graph.nodes[v]["level"]}
            if float(level) in levels:
                yield (u, v, k), d

    def corridors(self, level):
        if float(level) not in self.levels:
            raise ValueError(f"unknown level {level}")
        return shapely.union_all([d["geometry"].buffer(d["width"] / 2) for _, d in self._level_edges(level)])

    def nearest_walkable(self, x, y, level):
        p = Point(x, y)
        best = None
        for key, d in self._level_edges(level):
            dist = d["geometry"].distance(p)
            if best is None or dist < best[0]:
                best = (dist, key, d["geometry"])
        dist, key, line = best
        along = line.project(p)
        q = line.interpolate(along)
        return NearestPoint(q.x, q.y, key, along, dist)


@pytest.fixture(scope="session")
def fake_map():
    return FakeCampusMap()


@pytest.fixture(scope="session")
def campus_map():
    """The bundled campus map; skipped until the maps layer provides load_map."""
    maps = pytest.importorskip("maps")
    if not hasattr(maps, "load_map"):
        pytest.skip("maps.load_map is not available yet")
    return maps.load_map()
