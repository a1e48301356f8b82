"""Planner-to-controller handoff: noisy pose traces along campus routes give the expected intentions.

Each test asserts the route's maneuvers, then feeds the trace to the tracker and checks the mode at
every step against the maneuver windows (steps within 1 m of a window edge are not judged), and the
compressed intention sequence exactly.
"""

from __future__ import annotations

import itertools
import math

import pytest

from core.config import ConfigError
from core.modes import Mode
from planner import PoseInput, RouteTracker, TrackerConfig

F, L, R, E = Mode.GO_FORWARD, Mode.TURN_LEFT, Mode.TURN_RIGHT, Mode.TAKE_ELEVATOR
BAND = 1.0


def windows(route, cfg: TrackerConfig):
    """[(start_m, end_m, mode)] of the intentions along the route (true progress)."""
    out = []
    for m in route.maneuvers:
        if m.mode == E:
            out.append((m.at_m - cfg.elevator_approach_m, m.end_m + cfg.elevator_exit_m, m.mode))
        else:
            out.append((m.at_m - cfg.turn_lead_m, m.at_m + cfg.turn_exit_m, m.mode))
    # a window cannot start before the previous one has ended
    for i in range(1, len(out)):
        if out[i][0] < out[i - 1][1]:
            out[i] = (out[i - 1][1], out[i][1], out[i][2])
    return out


def expected_mode(s, wins):
    """The mode at true progress s, or None within BAND of a window edge."""
    for a, b, _ in wins:
        if abs(s - a) < BAND or abs(s - b) < BAND:
            return None
    for a, b, mode in wins:
        if a <= s <= b:
            return mode
    return F


def compress(modes):
    out = []
    for m in modes:
        if not out or out[-1] != m:
            out.append(m)
    return out


def run(campus, planner, route, trace, cfg=None):
    tracker = RouteTracker(campus, route, cfg or TrackerConfig(), planner=planner)
    return tracker, [(s, tracker.update(p)) for s, p in trace]


def check_steps(route, statuses, cfg=None):
    wins = windows(route, cfg or TrackerConfig())
    judged = 0
    for s, st in statuses:
        want = expected_mode(s, wins)
        if want is not None:
            judged += 1
            assert st.mode == want, f"at true s={s:.2f} m: mode {st.mode.label}, expected {want.label}"
    assert judged > 0.7 * len(statuses)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_elevator_ride_with_left_turns(campus, planner, trace, seed):
    route = planner.plan("COM1 Lobby", "Vision Lab", avoid_stairs=True)
    assert [m.mode for m in route.maneuvers] == [L, E, L]
    ride = route.maneuvers[1]
    assert (ride.level, ride.to_level) == (1.0, 2.0) and campus.graph.nodes[ride.exit_node]["level"] == 2.0
    _tracker, sts = run(campus, planner, route, trace(route, seed=seed))
    check_steps(route, sts)
    assert compress([st.mode for _, st in sts]) == [F, L, F, E, L, F]
    # in the car, across the level change, the intention stays take-elevator
    in_car = [st for s, st in sts if abs(s - ride.at_m) < 1e-5]
    assert len(in_car) >= 24 and all(st.mode == E for st in in_car)
    last = sts[-1][1]
    assert last.arrived and last.replans == 0 and last.dist_remaining_m == 0.0
    assert all(not st.replanned for _, st in sts)


@pytest.mark.parametrize("seed", [0, 3])
def test_right_and_left_turns_outdoors(campus, planner, trace, seed):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    assert [m.mode for m in route.maneuvers] == [R, L, R]
    _tracker, sts = run(campus, planner, route, trace(route, seed=seed))
    check_steps(route, sts)
    assert compress([st.mode for _, st in sts]) == [F, R, F, L, F, R, F]
    assert sts[-1][1].arrived


def test_way_form_elevator_and_stairs_in_go_forward(campus, planner, trace):
    route = planner.plan("COM2 Lobby", "AdaComp Lab", avoid_stairs=True)
    assert [m.mode for m in route.maneuvers] == [L, E, R, R]
    _, sts = run(campus, planner, route, trace(route, seed=4))
    check_steps(route, sts)
    assert compress([st.mode for _, st in sts]) == [F, L, F, E, F, R, F, R, F]
    stairs = planner.plan("COM3 Lobby", "Hardware Lab")
    assert "stairs" in stairs.seg_kind and [m.mode for m in stairs.maneuvers] == [R]
    _, sts = run(campus, planner, stairs, trace(stairs, seed=5))
    on_stairs = [st for s, st in sts if stairs.seg_kind[_seg_at(stairs, s)] == "stairs"]
    assert on_stairs and all(st.mode == F for st in on_stairs)
    assert compress([st.mode for _, st in sts]) == [F, R, F]


def _seg_at(route, s):
    import bisect

    return max(0, min(bisect.bisect_right(route.cum_m, s) - 1, len(route.seg_kind) - 1))


def test_status_fields_along_the_route(campus, planner, trace):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    tracker = RouteTracker(campus, route, planner=planner)
    x, y = route.point_at(10.0)
    st = tracker.update(PoseInput(x, y, 0.0, 1.0, 0.0, 1.0))
    turn = route.maneuvers[0]
    assert st.mode == F and st.next_maneuver_mode == R
    assert st.dist_to_maneuver_m == pytest.approx(turn.at_m - 10.0, abs=1e-6)
    assert st.dist_remaining_m == pytest.approx(route.length_m - 10.0, abs=1e-6)
    assert st.eta_s == pytest.approx(route.eta_s - route.time_at(10.0), abs=1e-6)
    passed = [n for n, m in zip(route.nodes, route.node_m) if m <= 10.0]
    assert st.last_node == passed[-1] and st.next_node == turn.node and len(passed) >= 2
    assert campus.graph.has_edge(*st.edge) and st.off_route_m == pytest.approx(0.0, abs=1e-6)
    assert "turn-right at node" in st.reason and st.stamp == 1.0
    x, y = route.point_at(13.0)
    assert tracker.update(PoseInput(x, y, 0.0, 1.0)).mode == R
    assert st.to_json()["mode"] == "go-forward"


def test_hysteresis_stops_chatter_at_the_turn_start(campus, planner, trace):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    turn = route.maneuvers[0]
    start = turn.at_m - TrackerConfig().turn_lead_m
    import random

    rng = random.Random(7)
    poses = [PoseInput(*route.point_at(start - 3.0 + 0.2 * i), 0.0, 1.0, 0.0, i * 0.1) for i in range(10)]
    for i in range(200):  # the estimate jitters +-0.45 m around the start of the turn window
        x, y = route.point_at(start + 0.3 + rng.uniform(-0.45, 0.45))
        poses.append(PoseInput(x, y, 0.0, 1.0, 0.0, i * 0.1))

    def changes(cfg):
        tracker = RouteTracker(campus, route, cfg, planner=planner)
        modes = [tracker.update(p).mode for p in poses]
        return sum(a != b for a, b in itertools.pairwise(modes)), modes

    n, modes = changes(TrackerConfig(sigma_k=0.0))
    assert n == 1 and modes[-1] == R
    n_raw, _ = changes(TrackerConfig(sigma_k=0.0, hysteresis_m=0.0))
    assert n_raw > 5  # without the hysteresis band the same jitter chatters


def test_missed_turn_replans_from_where_the_robot_is(campus, planner, trace):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    turn = route.maneuvers[0]
    assert turn.mode == R
    poses = trace(route, seed=8, upto=turn.at_m)
    jx, jy = route.point_at(turn.at_m)
    heading = route.heading_between(turn.at_m - 3, turn.at_m)
    import random

    rng = random.Random(9)
    for i in range(1, 40):  # the robot drives straight on past the junction
        d = 0.2 * i
        p = PoseInput(jx + d * math.cos(heading) + rng.gauss(0, 0.2), jy + d * math.sin(heading) + rng.gauss(0, 0.2),
                      heading, 1.0, 0.2, 100 + i)  # fmt: skip
        poses.append((None, p))
    tracker = RouteTracker(campus, route, planner=planner)
    sts = [tracker.update(p) for _, p in poses]
    replans = [i for i, st in enumerate(sts) if st.replanned]
    assert len(replans) == 1, [st.reason for st in sts if st.replanned]
    st = sts[replans[0]]
    assert st.reason.startswith("replanned: missed turn-right at node") and st.replans == 1
    assert all(s.mode == R for s in sts[replans[0] - 5 : replans[0]])
    # the new route turns back to the junction and takes it (now a left turn), to the same goal
    new = tracker.route
    assert new is not route and new.destination == route.destination
    assert new.maneuvers[0].node == turn.node and new.maneuvers[0].mode == L
    assert st.next_maneuver_mode == L and sts[-1].replans == 1
    # following the new route from there brings the robot to the goal
    rest = trace(new, seed=10)
    after = [tracker.update(p) for _, p in rest]
    assert after[-1].arrived and after[-1].replans == 1
    assert compress([a.mode for a in after])[:2] in ([F, L], [L, F])


def test_leaving_the_route_replans(campus, planner, trace):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    tracker = RouteTracker(campus, route, planner=planner)
    s = 60.0  # the long outdoor stretch
    x, y = route.point_at(s)
    for i in range(20):
        tracker.update(PoseInput(*route.point_at(s - 4 + 0.2 * i), 0.0, 1.0, 0.0, i))
    st = None
    for i in range(10):  # pushed sideways 9 m off the footway, onto the other footway's side
        st = tracker.update(PoseInput(x, y + 9.0, 0.0, 1.0, 0.0, 30 + i))
        if st.replanned:
            break
    assert st is not None and st.replanned and st.reason.startswith("replanned: off route by")
    assert st.replans == 1 and tracker.route.destination == route.destination


def test_no_replan_when_uncertain_and_failed_replan_is_reported(campus, planner, trace):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    tracker = RouteTracker(campus, route, planner=planner)
    x, y = route.point_at(60.0)
    tracker.update(PoseInput(x, y, 0.0, 1.0))
    # 6 m off the route, but sigma 5 m: within the inflated threshold, no replan
    for _i in range(5):
        st = tracker.update(PoseInput(x, y + 6.0, 0.0, 1.0, 5.0))
    assert not st.replanned and st.replans == 0
    # 300 m away: off the map, the replan fails and says why
    for _i in range(3):
        st = tracker.update(PoseInput(x, y + 300.0, 0.0, 1.0, 0.0))
    assert not st.replanned and "replan failed" in st.reason and "off the map" in st.reason


def test_tracker_config_is_validated():
    with pytest.raises(ConfigError, match=r"TrackerConfig.turn_lead_m must be a number >= 0, got -1"):
        TrackerConfig(turn_lead_m=-1)
    with pytest.raises(ConfigError, match=r"replan_after must be an int >= 1"):
        TrackerConfig(replan_after=0)


def test_unknown_level_and_yaw(campus, planner, trace):
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    poses = [PoseInput(p.x, p.y, None, None, p.sigma_m, p.stamp) for _, p in trace(route, seed=11)]
    tracker = RouteTracker(campus, route, planner=planner)
    modes = [tracker.update(p).mode for p in poses]
    assert compress(modes) == [F, R, F, L, F, R, F] and tracker.replans == 0


def test_pose_input_is_validated():
    with pytest.raises(ValueError, match=r"PoseInput.x and .y must be finite, got \(nan, 1.0\)"):
        PoseInput(float("nan"), 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"PoseInput.sigma_m must be a finite number >= 0, got -1"):
        PoseInput(0.0, 1.0, 0.0, 1.0, -1)


def test_replan_from_a_level_between_levels(campus, planner):
    route = planner.plan("COM1 Lobby", "Vision Lab", avoid_stairs=True)
    tracker = RouteTracker(campus, route, planner=planner)
    x, y = route.point_at(10.0)
    tracker.update(PoseInput(x, y, 0.0, 1.0))
    for _ in range(3):  # 8 m off the corridor, level estimate 1.4: replans from level 1
        st = tracker.update(PoseInput(x, y + 8.0, 0.0, 1.4))
    assert st.replans == 1 and tracker.route.origin.level == 1.0


def test_an_uncertain_estimate_does_not_arrive_far_short_of_the_goal(campus, planner):
    """Arrival within arrive_m of the end, widened by the pose's sigma only up to arrive_sigma_max_m:
    with sigma 3.6 m (a fix had split the cloud) the demo's stack once arrived 4.2 m short."""
    route = planner.plan("COM1 Lobby", "Bus Stop COM2")
    cfg = TrackerConfig()
    end = route.length_m

    def pose(s, sigma):
        (x0, y0), (x1, y1) = route.point_at(s), route.point_at(min(s + 0.5, end))
        return PoseInput(x0, y0, math.atan2(y1 - y0, x1 - x0), 1.0, sigma, s)

    def drive_to(stop_m):
        tracker = RouteTracker(campus, route, cfg, planner=planner)
        for s in [float(k) for k in range(int(stop_m))] + [stop_m]:
            st = tracker.update(pose(s, 0.0))
        return tracker, st

    tracker, st = drive_to(end - 4.0)
    assert not st.arrived and not tracker.update(pose(end - 4.0, 3.6)).arrived
    reach = cfg.arrive_m + cfg.arrive_sigma_max_m
    tracker, st = drive_to(end - reach + 0.3)
    assert not st.arrived  # not there with sigma 0 ...
    assert tracker.update(pose(end - reach + 0.3, 3.6)).arrived  # ... the capped widening still helps
    assert drive_to(end - 0.5)[1].arrived
