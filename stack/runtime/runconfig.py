"""What one run of the stack is: `RunConfig` (what `decision-nav run` needs), its node groups (`GROUPS`,
`GROUP_ROLES`), the robots (`ROBOTS`) and `LaunchError`.

The module both the launcher (`stack.runtime.launch`, `stack.runtime.groups`, `stack.runtime.split`) and the
config tree (`stack.runtime.config`) import, so neither imports the other back: `stack.runtime.config` builds a
`RunConfig`, `stack.runtime.launch` reads `stack.runtime.config.StackConfig`. Light: the components' configs
(`stack.runtime.components`, which load the map and planner layers) come with `RunConfig.parts()`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from core.errors import UserError
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.bus import DEFAULT_ENDPOINT, BusConfig

GROUPS: dict[str, tuple[str, ...]] = {
    "robot": ("supervisor", "camera"),
    "localization": ("localization",),
    "planner": ("planner",),
    "controller": ("controller",),
}
ROBOTS = ("sim", "spot")
GROUP_ROLES = {"robot": "robot", "localization": "robot", "planner": "robot", "controller": "controller"}
"""The login role of each group's process on an authenticated bus."""


class LaunchError(UserError):
    """The stack cannot be started as asked (a missing layer, a bad option)."""


@dataclass(frozen=True)
class RunConfig:
    """Everything `decision-nav run` needs. `robot` is the backend (`sim`, `spot`); `name` the namespace;
    `behaviors`: the controller node's turn in place and recovery (`BehaviorConfig.off()`: none)."""

    robot: str = "sim"
    name: str = "spot"
    map_path: str | None = None
    goal: str | None = None
    start: str | None = None
    split: bool = False
    bus: BusConfig = field(default_factory=lambda: BusConfig(listen=(DEFAULT_ENDPOINT,)))
    hostname: str | None = None
    spot_port: int | None = None
    spot_ca: str | None = None
    checkpoint: str | None = None
    record: str | None = None
    duration_s: float | None = None
    seed: int = 0
    rate_hz: float = 15.0
    respawn: bool = True
    take_lease: bool = False
    """`--robot spot`: take the body lease even when another client (a crashed run, the tablet) holds it."""
    reclaim_lease: bool = False
    """`--robot spot`: take the body lease from this program's crashed predecessor only (a restarted robot group)."""
    init_pose: tuple[float, float, float, float] | None = None
    """Where a restarted group starts: the localizer's first estimate; the sim world's robot (x, y, yaw, level)."""
    estop: str | None = None
    """The supervisor starts with its e-stop latched for this reason (a restarted robot group that was e-stopped)."""
    paused: bool = False
    """The supervisor starts paused (a restarted robot group that was paused)."""
    behaviors: BehaviorConfig = field(default_factory=BehaviorConfig)
    console_port: int | None = None
    """Serve the operator console (`stack.apps.console`) on this loopback port too (0: a free one); None: no console."""
    components: Any = None
    """The components' configs (`stack.runtime.components.ComponentConfigs`: map, planner, tracker, localizer,
    supervisor, controller, camera); None: their defaults."""

    def parts(self):
        """`components`, or the defaults (`stack.runtime.components.ComponentConfigs()`)."""
        from stack.runtime.components import (
            ComponentConfigs,  # here: the components' configs load the map and planner layers
        )

        return self.components if self.components is not None else ComponentConfigs()

    def __post_init__(self) -> None:
        if self.console_port is not None and not (isinstance(self.console_port, int) and 0 <= self.console_port <= 65535):
            raise LaunchError(f"RunConfig.console_port must be in 0-65535, got {self.console_port!r}")
        if not isinstance(self.behaviors, BehaviorConfig):
            raise LaunchError(f"RunConfig.behaviors must be a BehaviorConfig, got {self.behaviors!r}")
        if self.robot not in ROBOTS:
            raise LaunchError(f"RunConfig.robot must be one of {', '.join(ROBOTS)}, got {self.robot!r}")
        if self.robot == "spot" and not self.hostname:
            raise LaunchError("--robot spot needs --hostname (the robot's address, or 127.0.0.1 for the emulator)")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise LaunchError(f"RunConfig.duration_s must be > 0, got {self.duration_s!r}")
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 50.0):
            raise LaunchError(f"RunConfig.rate_hz must be in [1, 50], got {self.rate_hz!r}")
