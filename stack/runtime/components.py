"""The components' configs of a run (`RunConfig.components`): `ComponentConfigs` (map, planner, tracker,
localizer, supervisor, controller and camera sections) and `stack_supervisor_config` (the gate's
watchdogs in the running stack). It imports the map, planner, localization and supervisor configs, and
nothing of the launcher's.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from core.config import check
from localization.config import LocalizerConfig
from maps.loader import MapConfig
from planner.planner import PlannerConfig
from planner.tracker import TrackerConfig
from supervisor.config import SupervisorConfig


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
    """The camera node (CameraNodeConfig): `fix_hz` GNSS fixes a second (0: none); frames come at `run.rate_hz`."""

    fix_hz: float = 1.0

    def __post_init__(self) -> None:
        check(math.isfinite(self.fix_hz) and self.fix_hz >= 0, "camera", "fix_hz", self.fix_hz, "expected a number >= 0")


@dataclass(frozen=True)
class ComponentConfigs:
    """The components' configs `stack.runtime.launch.build` and `start_nodes` pass on (RunConfig.components)."""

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
