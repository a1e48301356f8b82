"""Unit behaviour of the Localizer on a small fake map: motion, map prior, fixes, bad input, levels."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from localization import LocalizationError, Localizer, LocalizerConfig, PoseEstimate

CFG = LocalizerConfig(num_particles=300)


@pytest.fixture
def loc(fake_map):
    lz = Localizer(fake_map, CFG, seed=3)
    lz.reset(0.0, 5.0, math.pi / 2, 1.0, sigma_xy=0.3, sigma_yaw=0.05, stamp=0.0)
    return lz


def drive(lz, n, step=0.12, dt=0.1, t0=0.0, dyaw=0.0):
    t = t0
    for _ in range(n):
        t += dt
        assert lz.predict(step, 0.0, dyaw, t)
    return t


def test_config_errors_name_the_field():
    with pytest.raises(LocalizationError, match="num_particles"):
        LocalizerConfig(num_particles=3)
    with pytest.raises(LocalizationError, match=r"wall_sigma_m.*-1"):
        LocalizerConfig(wall_sigma_m=-1)
    with pytest.raises(LocalizationError, match="inject_weight"):
        LocalizerConfig(inject_weight=1.5)


def test_reset_rejects_unknown_level_and_nan(fake_map):
    lz = Localizer(fake_map, CFG)
    with pytest.raises(LocalizationError, match=r"unknown level 7.*\[1.0, 2.0\]"):
        lz.reset(0, 0, 0, 7)
    with pytest.raises(LocalizationError, match="finite"):
        lz.reset(float("nan"), 0, 0, 1)
    with pytest.raises(LocalizationError, match="before reset"):
        lz.estimate()


def test_estimate_fields(loc):
    est = loc.estimate()
    assert isinstance(est, PoseEstimate)
    assert est.cov.shape == (3, 3) and np.all(np.linalg.eigvalsh(est.cov) >= -1e-12)
    assert est.level == 1.0 and not est.lost and 0.0 <= est.confidence <= 1.0
    assert set(est.edge[:2]) == {"a00", "a01"}
    assert est.along_m == pytest.approx(5.0, abs=0.5)
    assert est.to_dict()["edge"] == list(est.edge)


def test_odometry_moves_the_estimate_along_the_corridor(loc):
    drive(loc, 100)  # 12 m north
    est = loc.estimate()
    assert est.y == pytest.approx(17.0, abs=1.0) and abs(est.x) < 0.5
    assert abs(math.remainder(est.yaw - math.pi / 2, 2 * math.pi)) < 0.1


def test_map_prior_pulls_a_drifting_heading_back_into_the_corridor(loc):
    # odometry claims a heading 10 deg off the corridor; the map keeps the cloud inside it
    drive(loc, 1, dyaw=math.radians(-10))
    drive(loc, 150)
    est = loc.estimate()
    assert abs(est.x) < 1.25  # inside the 2.5 m corridor, not 18 m * sin(10 deg) = 3 m off
    assert est.y > 15


def test_nan_odometry_is_rejected_and_changes_nothing(loc, caplog):
    before = loc.particles
    with caplog.at_level(logging.WARNING):
        assert loc.predict(float("nan"), 0.0, 0.0, 0.1) is False
    assert "non-finite odometry" in loc.last_rejection and "non-finite" in caplog.text
    after = loc.particles
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])
    assert loc.stats["odom_rejected"] == 1


def test_backwards_and_implausible_odometry_rejected(loc):
    drive(loc, 5)
    assert loc.predict(0.1, 0, 0, 0.2) is False and "backwards" in loc.last_rejection
    assert loc.predict(25.0, 0, 0, 1.0) is False and "implausible" in loc.last_rejection
    assert loc.predict(0.1, 0, 0, 1.0) is True


def test_fix_far_off_the_map_rejected(loc):
    est0 = loc.estimate()
    assert loc.update_fix(500.0, 500.0, 3.0, 0.5) is False
    assert "off the map" in loc.last_rejection
    assert loc.estimate() == est0 and loc.stats["fix_rejected"] == 1


def test_bad_fixes_rejected(loc):
    assert loc.update_fix(0.0, 5.0, float("nan"), 0.5) is False
    assert loc.update_fix(0.0, 5.0, -1.0, 0.5) is False and "sigma" in loc.last_rejection
    assert loc.update_fix(0.0, 5.0, 3.0, 1.0) is True
    assert loc.update_fix(0.0, 5.0, 3.0, 0.9) is False and "backwards" in loc.last_rejection
    assert loc.stats["fix_rejected"] == 3 and loc.stats["fix_accepted"] == 1


def test_outlier_fix_is_gated_and_does_not_move_the_estimate(loc):
    est0 = loc.estimate()
    assert loc.update_fix(40.0, 40.0, 3.0, 0.5) is False  # 50 m away, on the map
    assert "gated" in loc.last_rejection
    est = loc.estimate()
    assert math.hypot(est.x - est0.x, est.y - est0.y) < 0.5
    assert not est.lost and est.confidence > 0.5


def test_consistent_fixes_correct_the_estimate(fake_map):
    lz = Localizer(fake_map, CFG, seed=1)
    lz.reset(0.0, 10.0, math.pi / 2, 1.0, sigma_xy=3.0, sigma_yaw=0.05)
    t = 0.0
    errors = []
    for _ in range(5):  # the truth started at y = 13 (1 sigma off); fixes agree with it
        t = drive(lz, 20, t0=t)
        assert lz.update_fix(0.0, 13.0 + t * 1.2, 2.0, t)
        errors.append(abs(lz.estimate().y - (13.0 + t * 1.2)))
    assert errors[-1] < 1.0


def test_level_change(loc):
    with pytest.raises(LocalizationError, match="unknown level"):
        loc.begin_level_change(9)
    loc.begin_level_change(2.0)
    drive(loc, 3, step=0.0, dyaw=0.3)
    loc.end_level_change()
    assert loc.estimate().level == 2.0
    loc.begin_level_change(1.0)
    loc.end_level_change(1.0)
    assert loc.estimate().level == 1.0


def test_global_seed_and_fixes_localize(fake_map):
    lz = Localizer(fake_map, LocalizerConfig(num_particles=2000), seed=5)
    lz.reset_global(level=1.0)
    assert lz.estimate().lost
    t = 0.0
    # truth: (40, 2) driving north; fixes every 5 m
    for i in range(1, 6):
        t = drive(lz, 40, t0=t)
        lz.update_fix(40.0, 2.0 + 4.8 * i, 2.0, t)
    est = lz.estimate()
    assert math.hypot(est.x - 40.0, est.y - 26.0) < 2.5
    assert not est.lost


def test_lost_cloud_widens_and_reseeds_from_route(fake_map):
    lz = Localizer(fake_map, CFG, seed=2)
    lz.reset(0.0, 5.0, math.pi / 2, 1.0, sigma_xy=0.2, sigma_yaw=0.02)
    lz.set_route([(0.0, 0.0, 1.0), (0.0, 40.0, 1.0), (40.0, 40.0, 1.0)])
    # odometry says we drive east, straight into the wall: the cloud leaves the corridors
    t = drive(lz, 4, step=0.0, dyaw=-math.pi / 8)
    t = drive(lz, 60, t0=t)
    assert lz.stats["widen"] >= 1 and lz.stats["reseeds"] >= 1
    est = lz.estimate()
    assert fake_map.nearest_walkable(est.x, est.y, 1.0).distance_m < 2.0
    # a fix then re-localizes
    assert lz.update_fix(0.0, 30.0, 2.0, t + 0.1)
    assert math.hypot(lz.estimate().x, lz.estimate().y - 30.0) < 4.0


def test_particles_are_copies(loc):
    p = loc.particles
    p["x"][:] = 1e6
    assert loc.estimate().x < 100


def test_lost_without_route_reseeds_around_the_last_fix(fake_map):
    lz = Localizer(fake_map, CFG, seed=2)
    lz.reset(0.0, 5.0, math.pi / 2, 1.0, sigma_xy=0.2, sigma_yaw=0.02)
    assert lz.update_fix(0.0, 5.5, 1.0, 0.05)
    t = drive(lz, 4, step=0.0, dyaw=-math.pi / 8, t0=0.05)
    t = drive(lz, 60, t0=t)  # 7.2 m east, into the wall
    assert lz.stats["widen"] >= 1 and lz.stats["reseeds"] >= 1
    p = lz.particles
    assert np.median(np.hypot(p["x"] - 0.0, p["y"] - 5.5)) < 8.0  # around the fix, grown by the travel
    est = lz.estimate()
    assert fake_map.nearest_walkable(est.x, est.y, 1.0).distance_m < 2.0


def _off_corridor_then_fixes(fake_map, cfg):
    """A tight cloud 1.5 m beside the 2.5 m corridor x = 0 (a drifted estimate), the robot standing at
    (0, 20) and a 3 m fix there every 2 s: the errors (m) after each fix and the last confidence."""
    lz = Localizer(fake_map, cfg, seed=5)
    lz.reset(2.75, 20.0, math.pi / 2, 1.0, sigma_xy=0.15, sigma_yaw=0.02, stamp=0.0)
    t = drive(lz, 3, step=0.02)  # a few centimetres: the map prior sees the cloud off the corridor
    errors = []
    rng = np.random.default_rng(0)
    for _ in range(4):
        for _ in range(20):  # standing still
            t += 0.1
            assert lz.predict(0.0, 0.0, 0.0, t)
        fx, fy = rng.normal(0.0, 1.0), 20.0 + rng.normal(0.0, 1.0)
        assert lz.update_fix(fx, fy, 3.0, t)
        est = lz.estimate()
        errors.append(math.hypot(est.x, est.y - 20.0))
    return errors, lz.estimate().confidence


def test_fixes_move_a_cloud_stuck_off_the_corridor_while_standing(fake_map):
    """Accepted fixes while the cloud sits off the corridors re-seed part of it on the corridor around
    the fix: back on the corridor by the 2nd fix, without any motion; with that switched off
    (offmap_consistency 0) the fixes cannot move the collapsed cloud."""
    errors, conf = _off_corridor_then_fixes(fake_map, CFG)
    assert max(errors[1:]) < 1.5, errors
    assert conf > 0.3
    stuck, _ = _off_corridor_then_fixes(fake_map, LocalizerConfig(num_particles=300, offmap_consistency=0.0))
    assert min(stuck) > 2.0, stuck
