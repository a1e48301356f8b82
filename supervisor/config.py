"""The supervisor's configuration: limits, watchdog timeouts, allowed sources, slowdown thresholds."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from core.config import ConfigError


class SupervisorConfigError(ConfigError):
    """A supervisor configuration value is invalid (the message names the field and the value)."""


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise SupervisorConfigError(f"SupervisorConfig.{name} must be a number, got {value!r}") from err
    if not math.isfinite(v):
        raise SupervisorConfigError(f"SupervisorConfig.{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class SupervisorConfig:
    """Limits and policies of the command gate (all times in seconds on a monotonic clock).

    Velocity is the forward speed in m/s, yaw rate in rad/s (positive = counter-clockwise,
    i.e. turning left). A command outside the limits is clamped, never rejected.
    """

    min_velocity: float = -0.5
    """Most negative (backward) forward speed, m/s."""
    max_velocity: float = 1.2
    """Largest forward speed, m/s."""
    max_yaw_rate: float = 1.0
    """Largest |yaw rate|, rad/s (the range is symmetric)."""
    max_accel: float = 1.0
    """Largest increase of |velocity| per second, m/s^2."""
    max_decel: float = 2.0
    """Largest decrease of |velocity| per second while driving normally, m/s^2 (fault stops are immediate)."""
    max_yaw_accel: float = 3.0
    """Largest change of yaw rate per second, rad/s^2."""
    max_tick_dt: float = 0.2
    """A gap between ticks longer than this is treated as this long for the acceleration limits."""
    command_timeout_s: float = 0.3
    """A command older than this (now - its stamp) is stale: stop."""
    frame_timeout_s: float = 0.5
    """No camera frame for this long stops autonomous driving."""
    pose_timeout_s: float = 1.0
    """No pose estimate for this long stops autonomous driving."""
    require_frames: bool = True
    """Whether the frame watchdog gates the controller."""
    require_pose: bool = True
    """Whether the pose watchdog (and the localization confidence) gates the controller."""
    future_tolerance_s: float = 0.05
    """A command stamped further than this in the future is rejected (clock mismatch)."""
    controller_sources: tuple[str, ...] = ("controller",)
    """Identities whose commands drive the robot autonomously."""
    teleop_sources: tuple[str, ...] = ("teleop",)
    """Identities of human operators; they take priority over the controller."""
    teleop_hold_s: float = 2.0
    """Teleop keeps priority for this long after its last command (the robot holds still meanwhile)."""
    uncertainty_slow_std: float = 0.1
    """Controller output spread (MC-dropout std) above which the robot slows down."""
    uncertainty_stop_std: float = 0.4
    """Spread at or above which the robot stops."""
    confidence_slow: float = 0.5
    """Localization confidence below which the robot slows down."""
    confidence_stop: float = 0.15
    """Confidence at or below which the robot stops."""
    min_slow_factor: float = 0.3
    """Speed factor reached just before the stop threshold (the slowdown is linear in between)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_sources") or f.name.startswith("require_"):
                continue
            object.__setattr__(self, f.name, _finite(f.name, value))
        if not self.min_velocity <= 0.0 <= self.max_velocity:
            raise SupervisorConfigError(
                f"SupervisorConfig needs min_velocity <= 0 <= max_velocity, got "
                f"min_velocity={self.min_velocity}, max_velocity={self.max_velocity}"
            )
        positive = (
            "max_yaw_rate",
            "max_accel",
            "max_decel",
            "max_yaw_accel",
            "max_tick_dt",
            "command_timeout_s",
            "frame_timeout_s",
            "pose_timeout_s",
            "teleop_hold_s",
        )
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise SupervisorConfigError(f"SupervisorConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.future_tolerance_s < 0.0:
            raise SupervisorConfigError(
                f"SupervisorConfig.future_tolerance_s must be >= 0, got {self.future_tolerance_s}"
            )
        if not 0.0 <= self.uncertainty_slow_std < self.uncertainty_stop_std:
            raise SupervisorConfigError(
                "SupervisorConfig needs 0 <= uncertainty_slow_std < uncertainty_stop_std, got "
                f"{self.uncertainty_slow_std} and {self.uncertainty_stop_std}"
            )
        if not 0.0 <= self.confidence_stop < self.confidence_slow <= 1.0:
            raise SupervisorConfigError(
                "SupervisorConfig needs 0 <= confidence_stop < confidence_slow <= 1, got "
                f"{self.confidence_stop} and {self.confidence_slow}"
            )
        if not 0.0 < self.min_slow_factor <= 1.0:
            raise SupervisorConfigError(
                f"SupervisorConfig.min_slow_factor must be in (0, 1], got {self.min_slow_factor}"
            )
        for name in ("controller_sources", "teleop_sources"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(s, str) and s for s in value):
                raise SupervisorConfigError(
                    f"SupervisorConfig.{name} must be a tuple of non-empty names, got {value!r}"
                )
            object.__setattr__(self, name, tuple(value))
        both = set(self.controller_sources) & set(self.teleop_sources)
        if both:
            raise SupervisorConfigError(
                f"SupervisorConfig: sources {sorted(both)} are in both controller_sources and teleop_sources"
            )
        if not self.controller_sources and not self.teleop_sources:
            raise SupervisorConfigError("SupervisorConfig: no command source is allowed")

    @classmethod
    def from_dict(cls, data: dict) -> SupervisorConfig:
        """A config from a plain mapping (e.g. a YAML file); unknown keys raise an error naming them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SupervisorConfigError(
                f"unknown SupervisorConfig keys {unknown}; valid keys: {', '.join(sorted(known))}"
            )
        data = dict(data)
        for name in ("controller_sources", "teleop_sources"):
            if name in data and isinstance(data[name], list):
                data[name] = tuple(data[name])
        return cls(**data)
