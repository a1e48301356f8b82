"""Settings of the Spot emulator."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.config import check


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
        c = "EmulatorConfig"
        check(bool(self.username), c, "username", self.username, "must be non-empty")
        check(bool(self.password), c, "password", self.password, "must be non-empty")  # only an empty one is shown
        check(_number(self.port) and self.port == int(self.port) and 0 <= self.port <= 65535, c, "port", self.port,
              "expected a TCP port in 0..65535 (0 picks a free one)")
        check(_number(self.physics_rate_hz) and 1.0 <= self.physics_rate_hz <= 1000.0, c, "physics_rate_hz",
              self.physics_rate_hz, "expected a rate in [1, 1000] Hz")
        for name in ("max_command_horizon_s", "camera_rate_hz"):
            v = getattr(self, name)
            check(_number(v) and v > 0, c, name, v, "expected a finite number > 0")
        check(bool(self.image_sources) and all(isinstance(s, str) and s for s in self.image_sources), c,
              "image_sources", self.image_sources, "expected a non-empty list of source names")


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
