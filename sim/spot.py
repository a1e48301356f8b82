"""The kinematic Spot (limits, acceleration limits, first-order lag), drifting odometry, coarse fixes."""

from __future__ import annotations

import math

import numpy as np

from sim.config import FixConfig, OdometryConfig, SpotBodyConfig


def wrap_angle(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class KinematicSpot:
    """A planar body following commanded (velocity, yaw rate) like Spot's velocity interface.

    The command is clipped to the limits; the actual velocities follow it with a first-order lag
    (`lag_s`) whose rate of change is bounded by the acceleration limits.
    """

    def __init__(self, config: SpotBodyConfig, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        self.config = config
        self.x, self.y, self.yaw = float(x), float(y), float(yaw)
        self.v = 0.0
        self.w = 0.0
        self.cmd_v = 0.0
        self.cmd_w = 0.0

    def command(self, v: float, yaw_rate: float) -> tuple[float, float]:
        """Set the command (clipped to the limits; non-finite values mean stop). Returns the clipped one."""
        c = self.config
        v = float(v) if math.isfinite(v) else 0.0
        yaw_rate = float(yaw_rate) if math.isfinite(yaw_rate) else 0.0
        self.cmd_v = min(max(v, c.v_min), c.v_max)
        self.cmd_w = min(max(yaw_rate, -c.yaw_rate_max), c.yaw_rate_max)
        if abs(self.cmd_v) < c.deadband_v:
            self.cmd_v = 0.0
        if abs(self.cmd_w) < c.deadband_yaw_rate:
            self.cmd_w = 0.0
        return self.cmd_v, self.cmd_w

    def velocity_step(self, dt: float) -> None:
        """Advance the actual velocities by dt toward the command."""
        c = self.config
        alpha = 1.0 - math.exp(-dt / c.lag_s) if c.lag_s > 0 else 1.0
        dv = alpha * (self.cmd_v - self.v)
        dw = alpha * (self.cmd_w - self.w)
        self.v += min(max(dv, -c.accel_max * dt), c.accel_max * dt)
        self.w += min(max(dw, -c.yaw_accel_max * dt), c.yaw_accel_max * dt)

    def pose_after(self, dt: float) -> tuple[float, float, float]:
        """The pose after moving dt with the current velocities (midpoint yaw), without moving."""
        mid = self.yaw + 0.5 * self.w * dt
        return (
            self.x + self.v * dt * math.cos(mid),
            self.y + self.v * dt * math.sin(mid),
            wrap_angle(self.yaw + self.w * dt),
        )

    def stop(self) -> None:
        """Zero the actual velocities (blocked by a wall)."""
        self.v = 0.0
        self.w = 0.0


class Odometry:
    """Dead reckoning from the body velocities with per-episode scale/bias errors and white noise.

    Starts at the true start pose (so odometry, fixes and truth share the world frame).
    """

    def __init__(self, config: OdometryConfig, rng: np.random.Generator, x: float, y: float, yaw: float) -> None:
        self.config = config
        self.rng = rng
        self.x, self.y, self.yaw = float(x), float(y), float(yaw)
        self.scale = 1.0 + rng.normal(0.0, config.velocity_scale_std) if config.velocity_scale_std > 0 else 1.0
        self.bias = rng.normal(0.0, config.yaw_rate_bias_std) if config.yaw_rate_bias_std > 0 else 0.0

    def integrate(self, v: float, w: float, dt: float, dt_ref: float) -> None:
        """Add a motion of dt at body velocities (v, w); noise std is per `dt_ref` seconds."""
        c = self.config
        k = math.sqrt(dt_ref / dt) if dt > 0 else 1.0  # white noise: averaging over dt
        vm = v * self.scale + (self.rng.normal(0.0, c.velocity_noise_std * k) if c.velocity_noise_std > 0 else 0.0)
        wm = w + self.bias + (self.rng.normal(0.0, c.yaw_rate_noise_std * k) if c.yaw_rate_noise_std > 0 else 0.0)
        if abs(v) < 1e-6 and abs(w) < 1e-6:  # standing still: no drift (Spot's odometry does not creep)
            return
        mid = self.yaw + 0.5 * wm * dt
        self.x += vm * dt * math.cos(mid)
        self.y += vm * dt * math.sin(mid)
        self.yaw = wrap_angle(self.yaw + wm * dt)

    def shift(self, dx: float, dy: float, dyaw: float) -> None:
        """Apply a displacement the robot did not make itself (a human carried it): same world delta."""
        self.x += dx
        self.y += dy
        self.yaw = wrap_angle(self.yaw + dyaw)


class FixSource:
    """Coarse position fixes: one every `period_s`, Gaussian noise, occasional outliers."""

    def __init__(self, config: FixConfig, rng: np.random.Generator, t0: float = 0.0) -> None:
        self.config = config
        self.rng = rng
        self.next_t = t0 + config.period_s

    def poll(self, t: float, x: float, y: float) -> tuple[float, float] | None:
        """A fix (x, y) in world metres if one is due at time t, else None."""
        c = self.config
        if not c.enabled or t + 1e-9 < self.next_t:
            return None
        self.next_t += c.period_s
        std = c.outlier_std_m if self.rng.random() < c.outlier_prob else c.noise_std_m
        return (float(x + self.rng.normal(0.0, std)), float(y + self.rng.normal(0.0, std)))
