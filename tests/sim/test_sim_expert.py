"""The privileged expert solves every task: SR 100 % over 20 seeded trials (headless)."""

import pytest

from sim.collect import evaluate_expert
from sim.metrics import completion_rate, success_rate


@pytest.mark.parametrize("task", ["pedestrian", "blindspot", "elevator", "loop", "corridor"])
def test_expert_sr_100_over_20_trials(task):
    results = evaluate_expert(task, 20, seed=1000, render=False)
    failed = [(r.seed, r.steps_done, r.n_steps, r.events) for r in results if not r.success]
    assert success_rate(results) == 1.0, failed
    assert completion_rate(results) == 1.0
    assert all(
        r.n_steps >= {"pedestrian": 8, "blindspot": 5, "elevator": 4, "loop": 4, "corridor": 1}[task] for r in results
    )


def test_swerve_config_is_validated():
    from sim.errors import SimError
    from sim.expert import ExpertConfig

    with pytest.raises(SimError, match="swerve_full_m"):
        ExpertConfig(swerve_start_m=1.0, swerve_full_m=1.5)


def test_the_swerve_around_a_basket_starts_where_the_controller_can_see_it():
    """The demonstrated swerve must start where a basket is a few pixels wide in the 64 x 64 input
    (4.8 m out before 2026-12-17: 2.5 px), and be full before the basket leaves the view."""
    import math

    from controller.config import ModelConfig
    from sim.config import CameraConfig
    from sim.expert import ExpertConfig
    from sim.tasks.route import BASKET_RADIUS_M

    e, cam = ExpertConfig(), CameraConfig()
    f_px = ModelConfig().image_size / 2 / math.tan(math.radians(cam.hfov_deg) / 2)
    onset = e.swerve_start_m + e.lookahead_m - cam.x_m  # basket distance from the camera at the onset
    assert 2 * BASKET_RADIUS_M / onset * f_px >= 3.5
    # full offset while the basket is still in view (its top leaves the view at (z - 0.2) / tan(vfov / 2))
    leaves = (cam.z_m - 0.2) / math.tan(math.radians(cam.vfov_deg) / 2)
    assert e.swerve_full_m + e.lookahead_m - cam.x_m > leaves  # the camera is at the body's front
