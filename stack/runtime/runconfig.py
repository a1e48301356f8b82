"""What one run of the stack is: `RunConfig` (what `decision-nav run` needs: the run's own settings,
`RunSection`, which is also the `run` section of the config tree, and what the launcher adds), its node
groups (`GROUPS`, `GROUP_ROLES`), the robots (`ROBOTS`) and `LaunchError`.

The module both the launcher (`stack.runtime.launch`, `stack.runtime.groups`, `stack.runtime.split`) and the
config tree (`stack.runtime.config`) import, so neither imports the other back: `stack.runtime.config` builds a
`RunConfig`, `stack.runtime.launch` reads `stack.runtime.config.StackConfig`. Light: the components' configs
(`stack.runtime.components`, which load the map and planner layers) come with `RunConfig.parts()`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from core.config import check
from core.errors import UserError
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.bus import DEFAULT_ENDPOINT, BusConfig
from stack.runtime.keys import DEFAULT_ROBOT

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
class RunSection:
    """The run's own settings: the `run` section of the config tree (`stack.runtime.config.StackConfig`), the
    `decision-nav run` options of the same names. `robot` is the backend (`sim`, `spot`); `name` the namespace."""

    robot: str = "sim"
    name: str = DEFAULT_ROBOT
    map_path: str | None = None
    goal: str | None = None
    start: str | None = None
    split: bool = False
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
    console_port: int | None = None
    """Serve the operator console (`stack.apps.console`) on this loopback port too (0: a free one); None: no console."""

    def __post_init__(self) -> None:
        check(self.robot in ROBOTS, "run", "robot", self.robot, f"expected one of {', '.join(ROBOTS)}")
        d = self.duration_s
        check(d is None or (math.isfinite(d) and d > 0), "run", "duration_s", d, "expected null or a number > 0")
        check(math.isfinite(self.rate_hz) and 1 <= self.rate_hz <= 50, "run", "rate_hz", self.rate_hz,
              "expected a number in [1, 50]")
        p = self.console_port
        check(p is None or (isinstance(p, int) and 0 <= p <= 65535), "run", "console_port", p,
              "expected null or a port in 0-65535")


@dataclass(frozen=True)
class RunConfig(RunSection):
    """Everything `decision-nav run` needs: the run's own settings (`RunSection`, the fields above, checked
    there) and what the launcher adds: the bus session, the controller's `behaviors` (turn in place and
    recovery; `BehaviorConfig.off()`: none), the components' configs, and a restarted group's state."""

    bus: BusConfig = field(default_factory=lambda: BusConfig(listen=(DEFAULT_ENDPOINT,)))
    reclaim_lease: bool = False
    """`--robot spot`: take the body lease from this program's crashed predecessor only (a restarted robot group)."""
    init_pose: tuple[float, float, float, float] | None = None
    """Where a restarted group starts: the localizer's first estimate; the sim world's robot (x, y, yaw, level)."""
    estop: str | None = None
    """The supervisor starts with its e-stop latched for this reason (a restarted robot group that was e-stopped)."""
    paused: bool = False
    """The supervisor starts paused (a restarted robot group that was paused)."""
    behaviors: BehaviorConfig = field(default_factory=BehaviorConfig)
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
        super().__post_init__()
        if not isinstance(self.behaviors, BehaviorConfig):
            raise LaunchError(f"RunConfig.behaviors must be a BehaviorConfig, got {self.behaviors!r}")
        if self.robot == "spot" and not self.hostname:
            raise LaunchError("--robot spot needs --hostname (the robot's address, or 127.0.0.1 for the emulator)")
