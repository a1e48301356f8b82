"""SR/CR, step accounting and collision on hand-made trajectories with known answers."""

import math

import numpy as np
import pytest

from sim.metrics import StepTracker, TrialResult, completion_rate, success_rate
from sim.session import SimSession
from sim.world import Obstacle, World, rect


def test_sr_cr_paper_definition():
    trials = [TrialResult("t", 5, 5), TrialResult("t", 5, 3), TrialResult("t", 4, 0), TrialResult("t", 15, 15)]
    assert success_rate(trials) == pytest.approx(0.5)
    assert completion_rate(trials) == pytest.approx((1 + 0.6 + 0 + 1) / 4)
    with pytest.raises(ValueError):
        TrialResult("t", 3, 4)
    with pytest.raises(ValueError):
        success_rate([])


def test_step_tracker_unresolved_steps_fail():
    tr = StepTracker(n_steps=4)
    tr.ok(1.0, "a")
    tr.fail(2.0, "b")
    res = tr.result("elevator")
    assert (res.n_steps, res.steps_done, res.success) == (4, 1, False)
    assert res.events == ("1.00:step_ok:a", "2.00:step_fail:b")


def _session(obstacles=()):
    world = World({1.0: rect(0, -1.25, 20, 1.25)}, obstacles=list(obstacles))
    return SimSession(world, start=(2.0, 0.0, 0.0, 1.0), seed=0, render=False)


def test_collision_is_closer_than_20cm():
    s = _session([Obstacle("b", "basket", 5.0, 0.0, radius_m=0.13)])
    # front of the footprint at x + 0.55; basket surface at 5 - 0.13 = 4.87
    s.teleport(4.87 - 0.55 - 0.21, 0.0, 0.0)
    assert not s.collision()
    s.teleport(4.87 - 0.55 - 0.19, 0.0, 0.0)
    assert s.collision()
    assert s.clearance().obstacle_name == "b"
    # walls: 5 cm; the corridor half-width is 1.25, the footprint half-width 0.25
    s.teleport(2.0, 1.25 - 0.25 - 0.06, 0.0)
    assert not s.collision()
    s.teleport(2.0, 1.25 - 0.25 - 0.04, 0.0)
    assert s.collision()


def test_kinematics_limits_lag_and_walls_block():
    s = _session()
    s.apply_command(5.0, 3.0)  # clipped to 1.2 m/s, 1 rad/s
    assert (s.spot.cmd_v, s.spot.cmd_w) == (1.2, 1.0)
    s.advance(1.0 / 15)
    v, w = s.velocity()
    assert 0 < v < 1.2 and 0 < w < 1.0  # lag and acceleration limits
    s.apply_command(0.2, -3.0)  # a tight circle that stays clear of the walls
    for _ in range(60):
        s.advance(1.0 / 15)
    assert s.velocity() == pytest.approx((0.2, -1.0), abs=1e-3)
    s2 = _session()
    s2.teleport(2.0, 0.0, math.pi / 2)  # facing the wall 1.25 m away
    s2.apply_command(1.0, 0.0)
    for _ in range(60):
        s2.advance()
    _x, y, _, _ = s2.pose()
    assert y + 0.55 <= 1.25 + 1e-6 and s2.blocked


def test_optional_deadband_like_the_real_spot():
    from sim.config import SessionConfig, SpotBodyConfig

    world = World({1.0: rect(0, -1.25, 20, 1.25)})
    s = SimSession(
        world,
        SessionConfig(spot=SpotBodyConfig(deadband_v=0.3, deadband_yaw_rate=0.3)),
        start=(2.0, 0.0, 0.0, 1.0),
        render=False,
    )
    assert s.apply_command(0.2, 0.2) == (0.0, 0.0)
    assert s.apply_command(0.4, -0.5) == (0.4, -0.5)


def test_odometry_drifts_but_starts_true_and_fixes_are_noisy():
    s = _session()
    assert s.odometry() == pytest.approx(s.pose()[:3])
    s.apply_command(0.8, 0.1)
    fixes = []
    for _ in range(15 * 10):
        s.advance()
        f = s.poll_fix()
        if f is not None:
            fixes.append((f, s.pose()))
    ox, oy, _ = s.odometry()
    x, y, _, _ = s.pose()
    assert 0 < math.hypot(ox - x, oy - y) < 1.0
    assert len(fixes) == 5  # one every 2 s
    errs = [math.hypot(f[0] - p[0], f[1] - p[1]) for f, p in fixes]
    assert max(errs) > 0.05


def test_blindspot_steps_on_a_scripted_trajectory():
    """Drive straight down the centre: every basket on the centreline is hit (intervention, step failed)."""
    from sim.env import make_env

    env = make_env("blindspot", render=False, basket_lateral_m=0.0, n_baskets=3)
    env.reset(seed=5)
    while True:
        _, _, term, trunc, info = env.step(np.array([0.8, 0.0]))
        if term or trunc:
            break
    res = info["result"]
    assert term and res.n_steps == 3 and res.steps_done == 0
    assert sum("intervention" in e for e in res.events) == 3


def test_loop_missed_turns_fail_each_step():
    """Driving straight misses each turn: 4 failed steps (each followed by an intervention)."""
    from sim.env import make_env

    env = make_env("loop", render=False)
    env.reset(seed=2)
    while True:
        _, _, term, trunc, info = env.step(np.array([0.8, 0.0]))
        if term or trunc:
            break
    res = info["result"]
    assert res.n_steps == 4 and res.steps_done == 0 and term


def test_a_robot_placed_in_a_wall_can_back_out_but_not_go_further():
    s = _session()
    s.teleport(2.0, 1.25 - 0.1, math.pi / 2)  # front half inside the wall
    s.apply_command(0.5, 0.0)
    for _ in range(10):
        s.advance()
    assert s.pose()[1] == pytest.approx(1.15) and s.blocked
    s.apply_command(-0.5, 0.0)
    for _ in range(30):
        s.advance()
    assert s.pose()[1] < 1.25 - 0.55


def test_wilson_interval_matches_known_values_and_rejects_bad_counts():
    from sim.metrics import wilson_interval

    assert wilson_interval(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)
    assert wilson_interval(10, 20) == pytest.approx((0.2993, 0.7007), abs=1e-4)
    lo, hi = wilson_interval(5, 20)
    assert lo < 0.25 < hi and hi - lo > 0.3  # N = 20: a 15-point difference is inside the interval
    assert wilson_interval(60, 60) == pytest.approx((0.9398, 1.0), abs=1e-4)
    with pytest.raises(ValueError, match="successes = 3, n = 2"):
        wilson_interval(3, 2)
