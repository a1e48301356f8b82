"""Typed configuration of the simulated Spot, its camera, odometry and position fixes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from sim.errors import SimError


def _check(cond: bool, name: str, value: object, what: str) -> None:
    if not cond:
        raise SimError(f"{name} = {value!r}: {what}")


def _finite(name: str, value: float) -> None:
    _check(isinstance(value, (int, float)) and math.isfinite(value), name, value, "must be a finite number")


@dataclass
class SpotBodyConfig:
    """Kinematic Spot: command limits, acceleration limits, first-order lag, footprint."""

    v_min: float = -0.5  # m/s (backwards)
    v_max: float = 1.2  # m/s
    yaw_rate_max: float = 1.0  # rad/s, symmetric
    accel_max: float = 1.5  # m/s^2
    yaw_accel_max: float = 3.0  # rad/s^2
    lag_s: float = 0.15  # first-order time constant of the velocity response
    length_m: float = 1.1  # footprint along the body x axis
    width_m: float = 0.5  # footprint across
    substep_s: float = 1.0 / 60.0  # integration step inside advance(dt)
    deadband_v: float = 0.0  # |velocity| commands below this do not move the robot (real Spot: ~0.3 m/s)
    deadband_yaw_rate: float = 0.0  # same for the yaw rate (real Spot: ~0.3 rad/s)

    def __post_init__(self) -> None:
        for f in fields(self):
            _finite(f"spot.{f.name}", getattr(self, f.name))
        _check(self.v_min <= 0.0 < self.v_max, "spot.v_max", (self.v_min, self.v_max), "need v_min <= 0 < v_max")
        for name in ("yaw_rate_max", "accel_max", "yaw_accel_max", "length_m", "width_m", "substep_s"):
            _check(getattr(self, name) > 0, f"spot.{name}", getattr(self, name), "must be > 0")
        _check(self.lag_s >= 0, "spot.lag_s", self.lag_s, "must be >= 0")
        _check(0 <= self.deadband_v < self.v_max, "spot.deadband_v", self.deadband_v, "must be in [0, v_max)")
        _check(
            0 <= self.deadband_yaw_rate < self.yaw_rate_max,
            "spot.deadband_yaw_rate",
            self.deadband_yaw_rate,
            "must be in [0, yaw_rate_max)",
        )


@dataclass
class CameraConfig:
    """The forward camera (RealSense D435i-like). Position is in the body frame (x forward, z up)."""

    width: int = 112
    height: int = 112
    hfov_deg: float = 69.0  # horizontal field of view
    x_m: float = 0.55  # at the front of the footprint
    z_m: float = 0.7  # height above the floor (on top of the body front)
    pitch_deg: float = 0.0  # negative looks down; level at 0.7 m: a 20 cm basket whose centre is
    # closer than ~0.6 m to the camera is entirely below the view

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            _check(isinstance(v, int) and 8 <= v <= 2048, f"camera.{name}", v, "must be an int in [8, 2048]")
        _check(10.0 <= self.hfov_deg <= 150.0, "camera.hfov_deg", self.hfov_deg, "must be in [10, 150]")
        _check(0.05 <= self.z_m <= 2.0, "camera.z_m", self.z_m, "must be in [0.05, 2.0]")
        _check(-60.0 <= self.pitch_deg <= 60.0, "camera.pitch_deg", self.pitch_deg, "must be in [-60, 60]")
        _finite("camera.x_m", self.x_m)

    @property
    def vfov_deg(self) -> float:
        """The vertical field of view implied by hfov and the aspect ratio (MuJoCo's fovy)."""
        half = math.radians(self.hfov_deg) / 2.0
        return math.degrees(2.0 * math.atan(math.tan(half) * self.height / self.width))


@dataclass
class OdometryConfig:
    """Odometry drift: per-episode scale and bias errors plus per-step white noise."""

    velocity_scale_std: float = 0.02  # relative, drawn once per episode
    yaw_rate_bias_std: float = 0.005  # rad/s, drawn once per episode
    velocity_noise_std: float = 0.02  # m/s, per step
    yaw_rate_noise_std: float = 0.01  # rad/s, per step

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            _finite(f"odometry.{f.name}", v)
            _check(v >= 0, f"odometry.{f.name}", v, "must be >= 0")


@dataclass
class FixConfig:
    """Coarse position fixes (GPS-like): period, Gaussian noise, outliers."""

    enabled: bool = True
    period_s: float = 2.0
    noise_std_m: float = 2.0
    outlier_prob: float = 0.05
    outlier_std_m: float = 15.0

    def __post_init__(self) -> None:
        _check(isinstance(self.enabled, bool), "fix.enabled", self.enabled, "must be true or false")
        _check(self.period_s > 0, "fix.period_s", self.period_s, "must be > 0")
        _check(self.noise_std_m >= 0, "fix.noise_std_m", self.noise_std_m, "must be >= 0")
        _check(0.0 <= self.outlier_prob <= 1.0, "fix.outlier_prob", self.outlier_prob, "must be in [0, 1]")
        _check(self.outlier_std_m >= 0, "fix.outlier_std_m", self.outlier_std_m, "must be >= 0")


@dataclass
class SessionConfig:
    """One simulation session: control period, collision distances and the parts above."""

    dt_s: float = 1.0 / 15.0  # control period (15 Hz)
    collision_distance_m: float = 0.2  # obstacles (baskets, people) closer than this = collision
    wall_collision_distance_m: float = 0.05  # walls closer than this = collision
    spot: SpotBodyConfig = field(default_factory=SpotBodyConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    fix: FixConfig = field(default_factory=FixConfig)

    def __post_init__(self) -> None:
        _check(0.001 <= self.dt_s <= 1.0, "dt_s", self.dt_s, "must be in [0.001, 1.0] s")
        _check(self.collision_distance_m >= 0, "collision_distance_m", self.collision_distance_m, "must be >= 0")
        _check(
            self.wall_collision_distance_m >= 0,
            "wall_collision_distance_m",
            self.wall_collision_distance_m,
            "must be >= 0",
        )
