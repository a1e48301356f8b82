"""The camera node: reads frames, odometry and (optionally) coarse fixes from the robot, publishes them.

In simulation it also publishes the simulator's true pose on `sim/truth` (`read_truth`), for tools
such as the operator console; no node subscribes to it.

The core turns whatever the backend returns into stack messages; it skips a
frame it has already published (same object or same backend stamp) and drops
malformed ones (wrong shape or dtype), counting why.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.config import check
from stack.runtime import messages as m
from stack.runtime.bus import Bus, DropCounter
from stack.runtime.nodes.common import NodeAdapter

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CameraNodeConfig:
    """Rates of the camera node (Hz); the fix rate may be 0 (no fixes)."""

    frame_hz: float = 15.0
    fix_hz: float = 1.0

    def __post_init__(self) -> None:
        check(math.isfinite(self.frame_hz) and self.frame_hz > 0, "CameraNodeConfig", "frame_hz", self.frame_hz,
              "expected a rate > 0 Hz")
        check(math.isfinite(self.fix_hz) and self.fix_hz >= 0, "CameraNodeConfig", "fix_hz", self.fix_hz,
              "expected a rate >= 0 Hz (0: no fixes)")


def as_image(frame: Any) -> np.ndarray | None:
    """The (H, W, 3) uint8 image of a backend frame (an array, a `(image, stamp)` pair or an object with `.image`)."""
    if frame is None:
        return None
    if isinstance(frame, tuple):
        frame = frame[0]
    image = getattr(frame, "image", frame)
    return image if isinstance(image, np.ndarray) else None


def as_odometry(odo: Any) -> tuple[float, float, float, float, float, float] | None:
    """(x, y, yaw, velocity, yaw_rate, z) from a backend odometry value (a tuple in that order or an
    object with those attributes), None if unusable; z is NaN (unknown) when the value has none."""
    if odo is None:
        return None
    if isinstance(odo, (tuple, list, np.ndarray)):
        vals = [float(v) for v in odo][:6]
    else:
        vals = [float(getattr(odo, k, d)) for k, d in zip(("x", "y", "yaw", "velocity", "yaw_rate", "z"),
                                                           (0.0,) * 5 + (math.nan,), strict=True)]
    if len(vals) < 3:
        return None
    vals += [0.0, 0.0, math.nan][len(vals) - 3:]  # pad: velocity and yaw rate 0, z unknown
    return tuple(vals)  # type: ignore[return-value]


class CameraCore:
    """Backend reads -> messages. `read_frame()`, `read_odometry()`, `read_fix() -> (lat, lon, sigma_m)`,
    `read_truth() -> (x, y, yaw, level)` (the simulator's true pose; None on a real robot)."""

    def __init__(self, read_frame: Callable[[], Any], read_odometry: Callable[[], Any] | None = None,
                 read_fix: Callable[[], Any] | None = None, drops: DropCounter | None = None,
                 read_truth: Callable[[], Any] | None = None) -> None:
        self.read_frame, self.read_odometry, self.read_fix = read_frame, read_odometry, read_fix
        self.read_truth = read_truth
        self.drops = drops or DropCounter("camera")
        self._last_image: Any = None  # held, so that a new array cannot reuse its id
        self.frames = 0

    def frame(self, stamp: float) -> m.Frame | None:
        """The next Frame to publish, None when there is no new or no valid frame."""
        raw = self.read_frame()
        image = as_image(raw)
        if image is None:
            return None
        if image is self._last_image:  # the backend has no new frame since the last read
            return None
        self._last_image = image
        try:
            msg = m.Frame(stamp, 0, image)
        except m.MessageError as err:
            self.drops.drop("frame", str(err))
            return None
        self.frames += 1
        return msg

    def odometry(self, stamp: float) -> m.Odometry | None:
        if self.read_odometry is None:
            return None
        try:
            vals = as_odometry(self.read_odometry())
        except (TypeError, ValueError) as err:
            self.drops.drop("odometry", str(err))
            return None
        if vals is None:
            return None
        if not all(math.isfinite(v) for v in vals[:5]) or math.isinf(vals[5]):
            self.drops.drop("odometry", f"non-finite odometry {vals}")
            return None
        x, y, yaw, v, w, z = vals
        return m.Odometry(stamp, 0, x, y, yaw, v, w, z=z)

    def fix(self, stamp: float) -> m.Fix | None:
        if self.read_fix is None:
            return None
        value = self.read_fix()
        if value is None:
            return None
        lat, lon, sigma = (float(v) for v in value)
        if not all(math.isfinite(v) for v in (lat, lon, sigma)):
            self.drops.drop("fix", f"non-finite fix {value}")
            return None
        return m.Fix(stamp, 0, lat, lon, sigma)

    def truth(self, stamp: float) -> m.PoseEstimate | None:
        """The simulator's true pose as a `PoseEstimate` of frame `truth` (None without `read_truth`)."""
        if self.read_truth is None:
            return None
        try:
            x, y, yaw, level = (float(v) for v in self.read_truth())
        except (TypeError, ValueError) as err:
            self.drops.drop("truth", str(err))
            return None
        if not all(math.isfinite(v) for v in (x, y, yaw, level)):
            self.drops.drop("truth", f"non-finite true pose {(x, y, yaw, level)}")
            return None
        return m.PoseEstimate(stamp, 0, x, y, yaw, level, frame_id="truth")


class CameraNode(NodeAdapter):
    """Publishes camera/rgb and odom at `frame_hz` (and sim/truth in simulation), fix at `fix_hz`."""

    name = "camera"

    def __init__(self, bus: Bus, core: CameraCore, config: CameraNodeConfig | None = None) -> None:
        super().__init__(bus)
        self.core, self.config = core, config or CameraNodeConfig()
        self.core.drops = self.drops

    def start(self) -> CameraNode:
        self.pub_frame = self.bus.publisher(self.keys.camera_rgb)
        self.pub_odom = self.bus.publisher(self.keys.odom)
        self.pub_fix = self.bus.publisher(self.keys.fix)
        self.pub_truth = self.bus.publisher(self.keys.sim_truth) if self.core.read_truth is not None else None
        self.every(1.0 / self.config.frame_hz, self._tick)
        if self.config.fix_hz > 0 and self.core.read_fix is not None:
            self.every(1.0 / self.config.fix_hz, self._tick_fix)
        return self

    def _tick(self, _now: float) -> None:
        with self.lock:
            stamp = time.time()
            odo = self.core.odometry(stamp)
            frame = self.core.frame(stamp)
            truth = self.core.truth(stamp) if self.pub_truth is not None else None
        if truth is not None:
            self.pub_truth.put(truth)
        if odo is not None:
            self.pub_odom.put(odo)
        if frame is not None:
            self.pub_frame.put(frame)

    def _tick_fix(self, _now: float) -> None:
        with self.lock:
            fix = self.core.fix(time.time())
        if fix is not None:
            self.pub_fix.put(fix)
