"""Property-based tests (hypothesis) over random origin/destination pairs, campus and real maps."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import OffMapError, Planner, PlannerConfig, UnreachableError

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
_PLANNERS: dict = {}


def check_route(planner: Planner, route) -> None:
    """Connected, no shorter than the straight line, maneuvers only at junctions or elevators."""
    g = planner.map.graph
    for a, b in zip(route.nodes, route.nodes[1:]):
        assert g.has_edge(a, b), (a, b)
    for (_, _, l0), (_, _, l1), seg, (lo, hi) in zip(route.polyline, route.polyline[1:], route.seg_edge,
                                                     route.seg_levels):  # fmt: skip
        assert g.has_edge(*seg) or seg[0] == seg[1], seg  # every segment lies on a graph edge
        assert lo <= min(l0, l1) and max(l0, l1) <= hi
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(route.polyline, route.polyline[1:])]
    assert sum(steps) == pytest.approx(route.length_m, abs=1e-6)
    o, d = route.origin, route.destination
    assert route.length_m >= math.hypot(d.x - o.x, d.y - o.y) - 1e-6
    assert route.polyline[0][:2] == pytest.approx((o.x, o.y), abs=1e-6)
    assert route.polyline[-1][:2] == pytest.approx((d.x, d.y), abs=1e-6)
    assert all(b >= a - 1e-9 for a, b in zip(route.cum_s, route.cum_s[1:]))  # time never decreases
    elevator_nodes = {n for n, data in g.nodes(data=True) if data.get("elevator")}
    for m in route.maneuvers:
        assert m.node in planner.junctions or m.node in elevator_nodes, m
        if m.mode.label == "take-elevator":
            assert m.node in elevator_nodes and m.exit_node in elevator_nodes and m.level != m.to_level
        else:
            assert m.node in planner.junctions and abs(m.turn_deg) >= planner.config.turn_threshold_deg


def _planner(key, loader):
    if key not in _PLANNERS:
        m = loader()
        _PLANNERS[key] = (Planner(m), Planner(m, PlannerConfig(search="csgraph")), sorted(m.graph.nodes))
    return _PLANNERS[key]


@SETTINGS
@given(data=st.data(), avoid=st.booleans())
def test_campus_routes_between_places(campus, data, avoid):
    p, c, _ = _planner("campus", lambda: campus)
    names = sorted({pl.ref or pl.name for pl in campus.places if pl.ref or pl.name != "Pantry"})
    a = data.draw(st.sampled_from(names))
    b = data.draw(st.sampled_from(names))
    try:
        r = p.plan(a, b, avoid_stairs=avoid)
    except UnreachableError:
        assert avoid  # only COM3's upper level needs the stairs
        with pytest.raises(UnreachableError):
            c.plan(a, b, avoid_stairs=avoid)
        return
    check_route(p, r)
    assert c.plan(a, b, avoid_stairs=avoid).eta_s == pytest.approx(r.eta_s)
    if avoid:
        assert "stairs" not in r.seg_kind


@SETTINGS
@given(fx=st.floats(0, 1), fy=st.floats(0, 1), gx=st.floats(0, 1), gy=st.floats(0, 1), level=st.sampled_from([1, 2]))
def test_campus_routes_between_coordinates(campus, fx, fy, gx, gy, level):
    p, _, _ = _planner("campus", lambda: campus)
    xmin, ymin, xmax, ymax = campus.bounds()
    a = (xmin + fx * (xmax - xmin), ymin + fy * (ymax - ymin), level)
    b = (xmin + gx * (xmax - xmin), ymin + gy * (ymax - ymin))
    try:
        r = p.plan(a, b)
    except OffMapError as err:
        assert "off the map" in str(err)
        return
    check_route(p, r)


@pytest.mark.parametrize("name", ["West-Oakland.osm.bz2", "MC_Rockville_campus.osm", "Berlin_Hbf_indoor.osm"])
def test_real_map_routes(real_map, name):
    m = real_map(name)
    p, c, nodes = _planner(name, lambda: m)

    @SETTINGS
    @given(i=st.integers(0, len(nodes) - 1), j=st.integers(0, len(nodes) - 1), avoid=st.booleans())
    def prop(i, j, avoid):
        try:
            r = p.plan(nodes[i], nodes[j], avoid_stairs=avoid)
        except UnreachableError:
            with pytest.raises(UnreachableError):
                c.plan(nodes[i], nodes[j], avoid_stairs=avoid)
            return
        check_route(p, r)
        assert c.plan(nodes[i], nodes[j], avoid_stairs=avoid).eta_s == pytest.approx(r.eta_s)

    prop()
