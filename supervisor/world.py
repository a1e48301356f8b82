"""The slice of a simulator the sim backend and the Spot emulator drive (`sim.SimSession` fits it).

Only these four calls are used, so any world with them can stand behind the emulator:
`apply_command(velocity, yaw_rate)`, `advance(dt)`, `render() -> (H, W, 3) uint8` and
`odometry()` (a pose: an object with `x`, `y`, `yaw` attributes, a mapping with those keys, or
a sequence `(x, y, yaw, ...)`). A world may also have `altitude()` (the height of the robot's floor,
m): the sim backend reports it as the odometry's z (the localizer's check that an elevator ride
happened); without it z is unknown (NaN).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class SimWorld(Protocol):
    """A simulated robot and its camera."""

    def apply_command(self, velocity: float, yaw_rate: float) -> None:
        """Set the commanded forward velocity (m/s) and yaw rate (rad/s)."""

    def advance(self, dt: float) -> Any:
        """Step the world by `dt` seconds."""

    def render(self) -> np.ndarray:
        """The forward camera image, (H, W, 3) uint8."""

    def odometry(self) -> Any:
        """The odometry pose (x, y, yaw) in the odometry frame."""


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: x, y in metres, yaw in radians."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


def read_pose(value: Any) -> Pose2D:
    """A `Pose2D` from whatever a world's `odometry()` returns (see the module docstring).

    Raises ValueError when it has no finite x, y, yaw.
    """
    if isinstance(value, Pose2D):
        return value
    if isinstance(value, Mapping):
        x, y, yaw = (value.get(k) for k in ("x", "y", "yaw"))
    elif all(hasattr(value, k) for k in ("x", "y", "yaw")):
        x, y, yaw = value.x, value.y, value.yaw
    elif hasattr(value, "pose") and not callable(value.pose):
        return read_pose(value.pose)
    elif isinstance(value, Sequence | np.ndarray) and len(value) >= 3:
        x, y, yaw = value[0], value[1], value[2]
    else:
        raise ValueError(f"cannot read a pose (x, y, yaw) from {type(value).__name__}")
    try:
        pose = Pose2D(float(x), float(y), float(yaw))
    except (TypeError, ValueError) as err:
        raise ValueError(f"cannot read a pose (x, y, yaw) from {value!r}") from err
    if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
        raise ValueError(f"non-finite pose {pose}")
    return pose


def as_rgb_frame(image: Any) -> np.ndarray:
    """A (H, W, 3) uint8 array from a rendered image (greyscale and RGBA are converted).

    Raises ValueError for anything else.
    """
    arr = np.asarray(image)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4) or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"expected an (H, W, 3) image, got shape {arr.shape}")
    arr = arr[:, :, :3]
    if arr.dtype != np.uint8:
        if np.issubdtype(arr.dtype, np.floating) and arr.size and float(np.nanmax(arr)) <= 1.0:
            arr = arr * 255.0
        arr = np.clip(np.nan_to_num(arr), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(arr)
