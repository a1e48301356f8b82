"""Configuration of the coarse localizer (one validated dataclass)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from core.config import ConfigError


class LocalizationError(ValueError):
    """A caller error the localizer cannot accept (bad config, unknown level, reset with NaN).

    Stream data (odometry, fixes) never raises: bad samples are rejected, logged,
    and reported through the return value and `Localizer.last_rejection`.
    """


class LocalizerConfigError(LocalizationError, ConfigError):
    """A LocalizerConfig value is invalid: a user error (one line naming the field and the value)."""


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise LocalizerConfigError(f"LocalizerConfig.{name} must be a finite number > 0, got {value!r}")


def _fraction(name: str, value: float, *, closed_low: bool = True) -> None:
    ok = isinstance(value, (int, float)) and math.isfinite(value) and value <= 1
    ok = ok and (value >= 0 if closed_low else value > 0)
    if not ok:
        bound = "[0, 1]" if closed_low else "(0, 1]"
        raise LocalizerConfigError(f"LocalizerConfig.{name} must be in {bound}, got {value!r}")


@dataclass(frozen=True)
class LocalizerConfig:
    """Tuning of the particle filter. Distances in metres, angles in radians, times in seconds.

    Motion (per odometry delta of length d and rotation r, particle i with calibration
    states scale_i and drift_i): translation scaled by scale_i with white noise
    `odom_scale_sigma * d` along and `odom_lateral_sigma * d` across plus
    `odom_trans_floor_m`; heading r + drift_i * d with white noise `odom_rot_sigma * |r| +
    odom_yaw_drift_per_m * d + odom_yaw_floor_rad`. scale_i ~ N(1, scale_prior_sigma^2),
    drift_i ~ N(0, drift_prior_sigma^2) at reset, random walks per metre travelled.
    """

    num_particles: int = 400
    # motion model: white noise per delta ...
    odom_scale_sigma: float = 0.02
    odom_lateral_sigma: float = 0.03
    odom_trans_floor_m: float = 0.005
    odom_rot_sigma: float = 0.05
    odom_yaw_drift_per_m: float = 0.004
    odom_yaw_floor_rad: float = 0.002
    # ... and per-particle calibration states (odometry scale factor, heading drift per metre)
    # drawn at reset and random-walking per metre, so that fixes learn a biased odometry
    scale_prior_sigma: float = 0.04
    scale_walk_per_m: float = 0.001
    drift_prior_sigma: float = 0.008
    drift_walk_per_m: float = 0.0002
    max_odom_step_m: float = 3.0
    max_odom_step_rad: float = 1.5
    # map prior
    grid_resolution_m: float = 0.25
    grid_margin_m: float = 30.0  # the grid's distances are exact within this of the walkable area
    wall_sigma_m: float = 0.35
    wall_floor: float = 1e-3
    map_prior_ref_m: float = 0.5
    # fixes
    gate_chi2: float = 13.8
    gate_min_support: float = 0.01
    surprise_support: float = 0.5
    fix_outlier_prob: float = 0.05
    max_fix_sigma_m: float = 50.0
    max_fix_off_map_m: float = 25.0
    max_fix_latency_s: float = 1.0
    # resampling
    resample_ess_frac: float = 0.5
    roughen_xy_m: float = 0.05
    roughen_yaw_rad: float = 0.01
    regularize_frac: float = 0.0
    regularize_max_m: float = 1.0
    # recovery: a gated fix injects a small group of hypotheses around itself
    inject_fraction: float = 0.25
    inject_weight: float = 0.2  # 0.1 until 2026-12-17 (results/bench/localization-ab/README.md)
    surprise_weight: float = 0.1  # weight of the group an accepted but surprising fix injects
    # an accepted fix while the cloud sits off the corridors (map likelihood below offmap_consistency)
    # re-seeds part of it around the fix and weighs the cloud against the map at once: a tight cloud
    # that drifted off a corridor is moved back by fixes even while the robot stands still
    offmap_consistency: float = 0.3
    offmap_weight: float = 0.5
    reseed_sigma_factor: float = 1.2
    reseed_uniform_yaw: float = 0.2
    cluster_radius_m: float = 8.0
    lost_inject_fraction: float = 0.75  # share of the cloud a fix re-seeds while lost (1 = all)
    lost_map_likelihood: float = 0.02
    lost_after_m: float = 3.0
    lost_spread_m: float = 15.0
    widen_sigma_m: float = 1.5
    route_reseed_window_m: float = 30.0
    # confidence
    confidence_scale_m: float = 4.0

    def __post_init__(self) -> None:
        if not (isinstance(self.num_particles, int) and 10 <= self.num_particles <= 1_000_000):
            raise LocalizerConfigError(
                f"LocalizerConfig.num_particles must be an int in [10, 1000000], got {self.num_particles!r}"
            )
        for name in (
            "odom_scale_sigma",
            "odom_lateral_sigma",
            "odom_trans_floor_m",
            "odom_rot_sigma",
            "odom_yaw_drift_per_m",
            "odom_yaw_floor_rad",
            "scale_prior_sigma",
            "scale_walk_per_m",
            "drift_prior_sigma",
            "drift_walk_per_m",
            "roughen_xy_m",
            "roughen_yaw_rad",
            "regularize_frac",
            "regularize_max_m",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise LocalizerConfigError(f"LocalizerConfig.{name} must be a finite number >= 0, got {value!r}")
        for name in (
            "max_odom_step_m",
            "max_odom_step_rad",
            "grid_resolution_m",
            "grid_margin_m",
            "wall_sigma_m",
            "map_prior_ref_m",
            "gate_chi2",
            "max_fix_sigma_m",
            "max_fix_off_map_m",
            "max_fix_latency_s",
            "cluster_radius_m",
            "reseed_sigma_factor",
            "lost_after_m",
            "lost_spread_m",
            "widen_sigma_m",
            "route_reseed_window_m",
            "confidence_scale_m",
        ):
            _positive(name, getattr(self, name))
        _fraction("wall_floor", self.wall_floor, closed_low=False)
        _fraction("fix_outlier_prob", self.fix_outlier_prob)
        _fraction("resample_ess_frac", self.resample_ess_frac, closed_low=False)
        _fraction("lost_map_likelihood", self.lost_map_likelihood)
        _fraction("lost_inject_fraction", self.lost_inject_fraction)
        _fraction("gate_min_support", self.gate_min_support)
        _fraction("surprise_support", self.surprise_support)
        _fraction("inject_fraction", self.inject_fraction, closed_low=False)
        _fraction("inject_weight", self.inject_weight, closed_low=False)
        _fraction("surprise_weight", self.surprise_weight, closed_low=False)
        _fraction("offmap_consistency", self.offmap_consistency)
        _fraction("offmap_weight", self.offmap_weight, closed_low=False)
        _fraction("reseed_uniform_yaw", self.reseed_uniform_yaw)
        if self.grid_margin_m < self.max_fix_off_map_m:
            raise LocalizerConfigError(
                f"LocalizerConfig.grid_margin_m ({self.grid_margin_m!r}) must be >= max_fix_off_map_m "
                f"({self.max_fix_off_map_m!r}): the map prior's distances are exact only within grid_margin_m"
            )
        if self.grid_resolution_m > 2.0:
            raise LocalizerConfigError(
                f"LocalizerConfig.grid_resolution_m must be <= 2.0 m (corridors are ~2 m wide), "
                f"got {self.grid_resolution_m!r}"
            )

    def to_dict(self) -> dict:
        """The config as a plain dict (JSON/YAML friendly)."""
        return asdict(self)
