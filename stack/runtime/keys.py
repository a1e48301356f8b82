"""Every zenoh key expression of the stack, under one robot namespace `decision/<robot>/...`.

| key                                   | message / use                               |
|---------------------------------------|---------------------------------------------|
| `decision/<robot>/camera/rgb`         | `Frame` (sensor_msgs/Image)                 |
| `decision/<robot>/odom`               | `Odometry` (nav_msgs/Odometry)              |
| `decision/<robot>/fix`                | `Fix` (sensor_msgs/NavSatFix)               |
| `decision/<robot>/pose`               | `PoseEstimate`                              |
| `decision/<robot>/intention`          | `Intention`                                 |
| `decision/<robot>/cmd/<source>`       | `Command` from one source (`controller`, `teleop`) |
| `decision/<robot>/cmd/safe`           | `SafeCommand` (geometry_msgs/TwistStamped)  |
| `decision/<robot>/supervisor/state`   | `SupervisorState`                           |
| `decision/<robot>/controller/state`   | `BehaviorState` (turn in place, recovery)   |
| `decision/<robot>/sim/truth`          | `PoseEstimate` (frame `truth`): the simulator's true pose, for tools (the console) and the launcher (where a restarted sim world starts); in simulation only, no node reads it |
| `decision/<robot>/goal`               | queryable: set / cancel the destination     |
| `decision/<robot>/status`             | queryable: route, supervisor state, intention |
| `decision/<robot>/supervisor/control` | queryable: e-stop, pause, resume            |

`safe` is reserved and never a command source, so that the supervisor's own
output can never be mistaken for an input. The supervisor subscribes to each
configured source's key one by one (never `cmd/*`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from core.errors import UserError

ROOT = "decision"
DEFAULT_ROBOT = "spot"
RESERVED_SOURCES = frozenset({"safe"})
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


class KeyNameError(UserError):
    """A robot name or command source that cannot be used in a key expression."""


def check_name(what: str, value: str) -> str:
    """`value` if it is a valid single key chunk (letters, digits, `_.-`), else KeyNameError naming it."""
    if not isinstance(value, str) or not _NAME.match(value):
        raise KeyNameError(f"{what} must be 1-64 characters of letters, digits, '_', '.', '-' "
                        f"(no '/', '*', '$', '#', '?'), got {value!r}")
    return value


def check_source(source: str) -> str:
    """A valid command source name (not reserved)."""
    check_name("command source", source)
    if source in RESERVED_SOURCES:
        raise KeyNameError(f"command source {source!r} is reserved; use e.g. 'controller' or 'teleop'")
    return source


@dataclass(frozen=True)
class Keys:
    """The key expressions of one robot."""

    robot: str = DEFAULT_ROBOT

    def __post_init__(self) -> None:
        check_name("robot name", self.robot)

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.robot}"

    @property
    def all(self) -> str:
        """Everything of this robot (for the recorder)."""
        return f"{self.prefix}/**"

    @property
    def camera_rgb(self) -> str:
        return f"{self.prefix}/camera/rgb"

    @property
    def odom(self) -> str:
        return f"{self.prefix}/odom"

    @property
    def fix(self) -> str:
        return f"{self.prefix}/fix"

    @property
    def pose(self) -> str:
        return f"{self.prefix}/pose"

    @property
    def intention(self) -> str:
        return f"{self.prefix}/intention"

    def cmd(self, source: str) -> str:
        """The key of the commands of one source."""
        return f"{self.prefix}/cmd/{check_source(source)}"

    def is_command(self, key: str) -> bool:
        """Whether `key` is a command key of this robot (`cmd/<source>`, `cmd/safe`): signed on an authenticated bus."""
        return key.startswith(f"{self.prefix}/cmd/")

    @property
    def cmd_safe(self) -> str:
        return f"{self.prefix}/cmd/safe"

    @property
    def supervisor_state(self) -> str:
        return f"{self.prefix}/supervisor/state"

    @property
    def controller_state(self) -> str:
        return f"{self.prefix}/controller/state"

    @property
    def sim_truth(self) -> str:
        """The simulator's true pose (a `PoseEstimate` of frame `truth`), for tools and the launcher: no node subscribes."""
        return f"{self.prefix}/sim/truth"

    @property
    def goal(self) -> str:
        return f"{self.prefix}/goal"

    @property
    def status(self) -> str:
        return f"{self.prefix}/status"

    @property
    def supervisor_control(self) -> str:
        return f"{self.prefix}/supervisor/control"

    def topic_of(self, key: str) -> str | None:
        """The ROS 2 style topic name of a key of this robot (`/spot/camera/rgb`), None if foreign."""
        pre = self.prefix + "/"
        if not key.startswith(pre):
            return None
        return f"/{self.robot}/{key[len(pre):]}"

    def kind_of(self, key: str):
        """The message class published on `key`, None for keys that carry no stack message."""
        from stack.runtime import messages as m

        table = {
            self.camera_rgb: m.Frame, self.odom: m.Odometry, self.fix: m.Fix, self.pose: m.PoseEstimate,
            self.intention: m.Intention, self.cmd_safe: m.SafeCommand, self.supervisor_state: m.SupervisorState,
            self.controller_state: m.BehaviorState, self.sim_truth: m.PoseEstimate,
        }
        if key in table:
            return table[key]
        if key.startswith(f"{self.prefix}/cmd/"):
            return m.Command
        return None
