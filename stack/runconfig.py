"""What one run of the stack is: `RunConfig` (what `decision-nav run` needs), its node groups (`GROUPS`,
`GROUP_ROLES`), the robots (`ROBOTS`), `LaunchError`, and the components' configs (`ComponentConfigs`,
`stack_supervisor_config`).

The module both the launcher (`stack.launch`, `stack.split`) and the config tree (`stack.config`) import,
so neither imports the other back: `stack.config` builds a `RunConfig`, `stack.launch` reads
`stack.config.StackConfig`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from core.config import check
from core.errors import UserError
from localization.config import LocalizerConfig
from maps.loader import MapConfig
from planner.planner import PlannerConfig
from planner.tracker import TrackerConfig
from stack.behaviors import BehaviorConfig
from stack.bus import DEFAULT_ENDPOINT, BusConfig
from supervisor.config import SupervisorConfig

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
    """Serve the operator console (`stack.console`) on this loopback port too (0: a free one); None: no console."""
    components: Any = None
    """The components' configs (`ComponentConfigs`: map, planner, tracker, localizer, supervisor,
    controller, camera); None: their defaults."""

    def parts(self):
        """`components`, or the defaults (`ComponentConfigs()`)."""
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


def stack_supervisor_config(**overrides: Any):
    """The gate's configuration in the running stack: watchdogs tight enough that a dead node
    (controller, camera, localization) stops the robot within 0.5 s at a 20 Hz tick."""
    base = {"command_timeout_s": 0.3, "frame_timeout_s": 0.35, "pose_timeout_s": 0.35}
    base.update(overrides)
    return SupervisorConfig(**base)


@dataclass(frozen=True)
class ControllerSection:
    """The controller node (ControllerNodeConfig): an intention older than `intention_timeout_s` no longer drives."""

    intention_timeout_s: float = 1.0

    def __post_init__(self) -> None:
        v = self.intention_timeout_s
        check(math.isfinite(v) and v > 0, "controller", "intention_timeout_s", v, "expected a number > 0")


@dataclass(frozen=True)
class CameraSection:
    """The camera node (CameraConfig): `fix_hz` GNSS fixes a second (0: none); frames come at `run.rate_hz`."""

    fix_hz: float = 1.0

    def __post_init__(self) -> None:
        check(math.isfinite(self.fix_hz) and self.fix_hz >= 0, "camera", "fix_hz", self.fix_hz, "expected a number >= 0")


@dataclass(frozen=True)
class ComponentConfigs:
    """The components' configs `stack.launch.build` and `start_nodes` pass on (RunConfig.components)."""

    map: MapConfig = field(default_factory=MapConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)
    supervisor: SupervisorConfig = field(default_factory=stack_supervisor_config)
    controller: ControllerSection = field(default_factory=ControllerSection)
    camera: CameraSection = field(default_factory=CameraSection)

    def to_dict(self) -> dict:
        """The plain mapping `from_dict(ComponentConfigs, ...)` reads (a split child's `--components`)."""
        return asdict(self)
