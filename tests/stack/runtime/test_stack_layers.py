"""The node cores around the real layers: planner + tracker on the bundled map, the particle filter."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

from core.modes import Mode
from stack.runtime import messages as m
from stack.runtime.nodes.localization import LocalizationCore, odom_delta
from stack.runtime.nodes.planner import PlannerCore

planner = pytest.importorskip("planner")
maps = pytest.importorskip("maps")


@pytest.fixture(scope="module")
def campus():
    return maps.load_map()


def _planner_core(campus):
    p = planner.Planner(campus, planner.PlannerConfig())
    return PlannerCore(p, lambda r: planner.RouteTracker(campus, r, planner.TrackerConfig()), planner.PoseInput)


def test_planner_core_emits_intentions_along_a_real_route(campus):
    core = _planner_core(campus)
    start = next(p for p in campus.places if p.name == "COM1 Lobby")
    node = campus.graph.nodes[start.node]
    pose = m.PoseEstimate(time.time(), 0, node["x"], node["y"], 0.0, node["level"])
    assert core.on_pose(pose) is None  # no goal yet: no intention
    info = core.set_goal("AdaComp Lab")
    assert info["planned"] and info["length_m"] > 10
    planned = {mv["mode"] for mv in info["maneuvers"]}
    assert {"turn-left", "turn-right"} <= planned
    seen, out = set(), None
    for x, y, level in _densify(core.route.polyline, 0.5):
        out = core.on_pose(m.PoseEstimate(time.time(), 0, x, y, 0.0, level, (0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.01)))
        assert isinstance(out, m.Intention)
        m.decode(m.Intention, m.encode(out).payload)  # every emitted intention is encodable
        seen.add(out.mode)
    assert {Mode.TURN_LEFT, Mode.TURN_RIGHT} <= seen
    assert out.arrived
    st = core.status()
    assert st["arrived"] and st["intentions_emitted"][0] in ("go-forward", "turn-left", "turn-right")
    with pytest.raises(planner.PlaceError):
        core.set_goal("Atlantis")
    assert core.destination == "AdaComp Lab" and core.route is not None  # a bad destination keeps the goal


def _densify(polyline, step):
    pts = []
    for (x0, y0, l0), (x1, y1, l1) in itertools.pairwise(polyline):
        n = max(1, int(math.hypot(x1 - x0, y1 - y0) / step))
        for i in range(n):
            t = i / n
            pts.append((x0 + t * (x1 - x0), y0 + t * (y1 - y0), l0 if t < 0.5 else l1))
    pts.append(tuple(polyline[-1]))
    return pts


def test_odom_delta_is_in_the_previous_body_frame():
    a = m.Odometry(0.0, 0, 1.0, 1.0, math.pi / 2)
    b = m.Odometry(0.1, 1, 1.0, 2.0, math.pi / 2 + 0.1)
    dx, dy, dyaw = odom_delta(a, b)
    assert dx == pytest.approx(1.0) and dy == pytest.approx(0.0, abs=1e-12) and dyaw == pytest.approx(0.1)


def test_no_odometry_step_is_taken_across_a_restarted_odometry_source(fakes):
    """A restarted robot group's odometry (its sequence numbers start again; a restarted sim world starts a
    new odom frame, here 5 m off) moves the estimate only by what it measures after the restart."""
    loc = fakes.FakeLocalizer()
    core = LocalizationCore(loc)
    for seq, x in enumerate((0.0, 0.5, 1.0)):
        core.on_odom(m.Odometry(float(seq), seq + 40, x, 0.0, 0.0))
    assert loc.x == pytest.approx(1.0)
    assert not core.on_odom(m.Odometry(4.0, 0, 6.0, 0.0, 0.0))  # the new source's first: no step from 1.0 to 6.0
    assert loc.x == pytest.approx(1.0)
    assert core.on_odom(m.Odometry(4.1, 1, 6.25, 0.0, 0.0))
    assert loc.x == pytest.approx(1.25)


def test_localization_core_with_the_particle_filter(campus):
    loc_mod = pytest.importorskip("localization")
    start = next(p for p in campus.places if p.name == "COM1 Lobby")
    node = campus.graph.nodes[start.node]
    loc = loc_mod.Localizer(campus, loc_mod.LocalizerConfig(), seed=0)
    t0 = time.time()
    loc.reset(node["x"], node["y"], 0.0, node["level"], 0.5, 0.1, t0)
    core = LocalizationCore(loc, campus)
    for i in range(10):
        core.on_odom(m.Odometry(t0 + 0.1 * i, i, node["x"], node["y"], 0.0))
    lat, lon = campus.to_geo(node["x"], node["y"])
    core.on_fix(m.Fix(t0 + 1.0, 0, lat, lon, 3.0))
    est = core.estimate(t0 + 1.0)
    assert math.hypot(est.x - node["x"], est.y - node["y"]) < 3.0
    assert 0.0 <= est.confidence <= 1.0 and len(est.covariance) == 9
    m.decode(m.PoseEstimate, m.encode(est).payload)
    assert np.isfinite(est.covariance).all()


def test_elevator_intentions_drive_the_localizers_level_change(campus, fakes):
    core = _planner_core(campus)
    start = next(p for p in campus.places if p.name == "COM1 Lobby")
    node = campus.graph.nodes[start.node]
    core.on_pose(m.PoseEstimate(time.time(), 0, node["x"], node["y"], 0.0, node["level"]))
    core.set_goal("COM1-02-04")
    loc = fakes.FakeLocalizer()
    lcore = LocalizationCore(loc, campus)
    levels = []
    for x, y, level in _densify(core.route.polyline, 0.5):
        out = core.on_pose(m.PoseEstimate(time.time(), 0, x, y, 0.0, level, (0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.01)))
        lcore.on_intention(out)
        levels.append((out.mode, loc.level, getattr(loc, "level_target", None)))
    assert any(mode == Mode.TAKE_ELEVATOR for mode, _, _ in levels)
    assert any(target == 2.0 for _, _, target in levels), "the ride to level 2 was never begun"
    assert loc.level == 2.0, "the ride never ended on level 2"


def _ride_heights(trace, rides: bool = True) -> np.ndarray:
    """An altimeter's z (m, 3.5 m a level) along a synthetic trace: the cabin moves in the middle third
    of each elevator dwell; with rides=False the robot stands the dwell out but the cabin never moves."""
    z = np.full(trace.t.size, 3.5 * (trace.level[0] - 1.0))
    begins = [k for k, kind, _ in trace.events if kind == "begin"]
    ends = [(k, lv) for k, kind, lv in trace.events if kind == "end"]
    for k0, (k1, to) in zip(begins, ends, strict=True):
        z0 = z[k0]
        a, b = k0 + (k1 - k0) // 3, k0 + 2 * (k1 - k0) // 3
        z1 = 3.5 * (to - 1.0) if rides else z0
        z[k0:a] = z0
        z[a:b] = np.linspace(z0, z1, b - a)
        z[b:] = z1
    return z


def _drive_synthetic_route(campus, start_node, goal, altimeter=None):
    """Odometry from a synthetic trace along the planned route, through the real Localizer, the
    localization core and the planner core (tracker) in a loop; (last intention, localizer, levels seen).
    altimeter: None (odometry z unknown) or a function of the trace giving z per step."""
    loc_mod = pytest.importorskip("localization")
    from localization import synth

    start = campus.graph.nodes[start_node]
    core = _planner_core(campus)
    t0 = 1000.0
    loc = loc_mod.Localizer(campus, loc_mod.LocalizerConfig(), seed=0)
    loc.reset(start["x"], start["y"], 0.0, start["level"], 0.3, 0.05, t0)
    lcore = LocalizationCore(loc, campus)
    core.on_pose(lcore.estimate(t0))
    core.set_goal(goal)
    noise = synth.TraceNoise(fix_period_s=1e6, lateral_wander_m=0.0)
    trace = synth.simulate(core.route.polyline, noise, np.random.default_rng(1))
    x, y, yaw, out, levels = trace.x[0], trace.y[0], trace.yaw[0], None, set()
    z = altimeter(trace) if altimeter is not None else np.full(trace.t.size, math.nan)
    for k in range(trace.t.size):
        if k:
            dx, dy, dyaw = trace.odom[k]
            x, y, yaw = (
                x + dx * math.cos(yaw) - dy * math.sin(yaw),
                y + dx * math.sin(yaw) + dy * math.cos(yaw),
                yaw + dyaw,
            )
        t = t0 + float(trace.t[k])
        lcore.on_odom(m.Odometry(t, k, x, y, yaw, z=float(z[k])))
        out = core.on_pose(lcore.estimate(t))
        lcore.on_intention(out)
        levels.add(loc.estimate().level)
        if out.arrived:
            break
    return core, out, loc, levels


def _edge_kinds(campus, nodes):
    return {d.get("kind") for u, v in itertools.pairwise(nodes) for d in campus.graph.get_edge_data(u, v).values()}


def test_stairs_climb_drives_the_real_localizers_level_change(campus):
    """A route over the stairs 14 -> 26 (to Vision Lab, level 2): the climb moves the filter to level 2
    and the goal is reached."""
    core, out, loc, levels = _drive_synthetic_route(campus, 12, "Vision Lab")  # node 12: level 1
    assert "stairs" in _edge_kinds(campus, core.route.nodes), "the test route must climb stairs"
    assert loc.estimate().level == 2.0, "the filter stayed on the level before the climb"
    assert out.arrived and out.replans == 0, out.reason
    assert levels == {1.0, 2.0}


def test_a_goal_at_the_elevator_exit_is_reached(campus):
    """COM1 Elevator Hall L2 lies 3 m from the lift: walking out of the cabin ends the ride, so the
    tracker (which needs the estimate on level 2 to leave take-elevator) reaches the goal."""
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    core, out, loc, _ = _drive_synthetic_route(campus, lobby.node, "COM1 Elevator Hall L2")
    assert "elevator" in _edge_kinds(campus, core.route.nodes)
    assert Mode.TAKE_ELEVATOR.label in [mode for _, mode in core.mode_changes]
    assert out.arrived and out.replans == 0, out.reason
    assert loc.estimate().level == 2.0


def test_with_an_altimeter_the_ride_ends_when_the_cabin_arrives(campus):
    """Odometry with z: the height rising 3.5 m in the cabin is the ride; the estimate is on level 2
    and the goal at the exit is reached."""
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    _, out, loc, _ = _drive_synthetic_route(campus, lobby.node, "COM1 Elevator Hall L2", _ride_heights)
    assert out.arrived and out.replans == 0, out.reason
    assert loc.estimate().level == 2.0


def test_with_an_altimeter_a_cabin_that_never_moved_is_no_ride(campus):
    """The robot stands its time in the cabin and walks out, but the height never changed (the doors did
    not close): with an altimeter the estimate stays on level 1 and the tracker does not declare the
    level-2 goal reached; without one (z unknown) the dwell is taken for the ride, the documented limit."""
    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    _, out, loc, levels = _drive_synthetic_route(campus, lobby.node, "COM1 Elevator Hall L2",
                                                    lambda tr: _ride_heights(tr, rides=False))
    assert levels == {1.0} and loc.estimate().level == 1.0
    assert not out.arrived and out.mode == Mode.TAKE_ELEVATOR
    _, blind, blind_loc, _ = _drive_synthetic_route(campus, lobby.node, "COM1 Elevator Hall L2")
    assert blind.arrived and blind_loc.estimate().level == 2.0


def test_run_plans_stair_free_routes_for_the_sim_robot_only(campus):
    """`decision-nav run --robot sim` builds a stair-free planner (the simulated Spot cannot climb);
    a real Spot keeps the planner that takes stairs."""
    from stack.runtime.launch import RunConfig, build

    sim = build(RunConfig(robot="sim"), ("planner",))
    spot = build(RunConfig(robot="spot", hostname="127.0.0.1"), ("planner",))
    assert "stairs" in _edge_kinds(campus, spot.planner.plan("Robotics Lab", "Vision Lab").nodes)
    route = sim.planner.plan("Robotics Lab", "Vision Lab")
    assert "stairs" not in _edge_kinds(campus, route.nodes)
    assert route.avoid_stairs
    tracker = sim.make_tracker(route)  # replans of the tracker keep avoiding stairs
    assert tracker.route.avoid_stairs


def test_start_pose_of_a_place_and_a_clear_error_for_an_unknown_one(campus):
    from stack.runtime.compose import start_pose
    from stack.runtime.launch import LaunchError

    lobby = next(p for p in campus.places if p.name == "COM1 Lobby")
    (x, y, yaw, level), node = start_pose(campus, "COM1 Lobby")
    n = campus.graph.nodes[lobby.node]
    assert node == lobby.node and (x, y, level) == (n["x"], n["y"], n["level"]) and math.isfinite(yaw)
    assert start_pose(campus, None)[1] == campus.places[0].node
    with pytest.raises(LaunchError, match="unknown start place 'Atlantis'"):
        start_pose(campus, "Atlantis")


def test_start_pose_takes_what_route_takes(campus):
    """`run --start` reads places like `route --from`: partial names, node ids, coordinates."""
    from stack.runtime.compose import start_pose
    from stack.runtime.launch import LaunchError

    vending = next(p for p in campus.places if p.name == "Vending Machine")
    assert start_pose(campus, "vending")[1] == vending.node
    assert start_pose(campus, f"node:{vending.node}")[1] == vending.node
    n = campus.graph.nodes[vending.node]
    (x, y, _, level), node = start_pose(campus, f"xy:{n['x'] + 0.4:.2f},{n['y']:.2f},{n['level']:g}")
    assert node in campus.graph and level == n["level"] and math.hypot(x - n["x"], y - n["y"]) < 30
    with pytest.raises(LaunchError, match=r"unknown start place '-34.60,-58.38': .* km from the map campus"):
        start_pose(campus, "-34.60,-58.38")


def test_the_controller_group_alone_builds_without_the_map(monkeypatch):
    """A restarted controller process needs only its policy: loading the map cost it about a third
    of its start under a CPU cap."""
    import maps
    from stack.runtime import compose, launch

    def no_map(*_a, **_k):
        raise AssertionError("the controller group loaded the map")

    monkeypatch.setattr(maps, "load_map", no_map)
    monkeypatch.setattr(compose, "load_policy", lambda checkpoint: "policy")
    comps = launch.build(launch.RunConfig(robot="sim"), ("controller",))
    assert comps.policy == "policy" and comps.campus_map is None
