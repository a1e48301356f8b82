"""Settings of the Spot emulator."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class EmulatorConfig:
    """Settings of the emulated robot and its server."""

    username: str = "user"
    password: str = "password"
    serial_number: str = "EMU-SPOT-0001"
    nickname: str = "spot-emulator"
    host: str = "127.0.0.1"
    port: int = 0
    """TCP port; 0 picks a free one."""
    physics_rate_hz: float = 50.0
    max_command_horizon_s: float = 3.0
    """A velocity command ending further ahead of the robot clock than this is TOO_DISTANT."""
    image_sources: tuple[str, ...] = ("frontleft_fisheye_image",)
    """Names under which the world's camera is served (RGB, raw)."""
    camera_rate_hz: float = 15.0
    """Frames are rendered (in the physics thread) at most this often, and only while requested."""

    def __post_init__(self) -> None:
        if not self.username or not self.password:
            raise ValueError("EmulatorConfig.username and password must be non-empty")
        if not 0 <= int(self.port) <= 65535:
            raise ValueError(f"EmulatorConfig.port must be in [0, 65535], got {self.port}")
        if not (math.isfinite(self.physics_rate_hz) and 1.0 <= self.physics_rate_hz <= 1000.0):
            raise ValueError(f"EmulatorConfig.physics_rate_hz must be in [1, 1000], got {self.physics_rate_hz}")
        if not (math.isfinite(self.max_command_horizon_s) and self.max_command_horizon_s > 0):
            raise ValueError(f"EmulatorConfig.max_command_horizon_s must be > 0, got {self.max_command_horizon_s}")
        if not (math.isfinite(self.camera_rate_hz) and self.camera_rate_hz > 0):
            raise ValueError(f"EmulatorConfig.camera_rate_hz must be > 0, got {self.camera_rate_hz}")
        if not self.image_sources or not all(isinstance(s, str) and s for s in self.image_sources):
            raise ValueError(f"EmulatorConfig.image_sources must be non-empty names, got {self.image_sources!r}")
