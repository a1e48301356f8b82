"""The `sim` backend: the simulator's kinematic Spot and camera (`sim.SimSession` or any `SimWorld`).

Two ways to run it: lockstep (the caller calls `step(dt)`; deterministic, for the demo and
tests) or real time (`SimBackendConfig(realtime=True)`: a thread advances the world at
`physics_rate_hz` in wall-clock time). Either way a velocity command lasts at most its
`duration_s` of simulated time, like a Spot command's end time.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from supervisor.backends.base import Odometry, RobotBackend
from supervisor.errors import BackendError
from supervisor.world import SimWorld, as_rgb_frame, read_pose

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimBackendConfig:
    """Settings of the sim backend."""

    max_duration_s: float = 0.6
    """Longest a single velocity command may last (the Spot guard)."""
    camera_rate_hz: float = 15.0
    """Frames are rendered at most this often (simulated time)."""
    realtime: bool = False
    """Advance the world from a thread in wall-clock time instead of via `step(dt)`."""
    physics_rate_hz: float = 50.0
    """Step rate of the real-time thread."""

    def __post_init__(self) -> None:
        for name in ("max_duration_s", "camera_rate_hz", "physics_rate_hz"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SimBackendConfig.{name} must be a positive number, got {v!r}")


class SimBackend(RobotBackend):
    """A simulated Spot (see the module docstring). `world` must follow `supervisor.world.SimWorld`."""

    name = "sim"

    def __init__(self, world: SimWorld | None = None, config: SimBackendConfig | None = None) -> None:
        super().__init__()
        if world is None:
            raise BackendError(
                "the sim backend needs a simulator session: create_backend('sim', world=SimSession(...))"
            )
        for method in ("apply_command", "advance", "render", "odometry"):
            if not callable(getattr(world, method, None)):
                raise BackendError(f"the sim backend's world has no {method}() (see supervisor.world.SimWorld)")
        self.world = world
        self.config = config or SimBackendConfig()
        self.lock = threading.RLock()
        self.time_s = 0.0
        self._cmd = (0.0, 0.0)
        self._deadline = -math.inf
        self._frame: np.ndarray | None = None
        self._frame_time = -math.inf
        self._thread: threading.Thread | None = None
        self._stop_evt = threading.Event()

    def connect(self) -> None:
        """Start (the real-time thread, if configured). A simulated Spot is always standing."""
        with self.lock:
            self._connected = True
            self.world.apply_command(0.0, 0.0)
        if self.config.realtime and self._thread is None:
            self._stop_evt.clear()
            self._thread = threading.Thread(target=self._run, name="sim-backend", daemon=True)
            self._thread.start()

    def send_velocity(self, velocity: float, yaw_rate: float, duration_s: float) -> bool:
        """Command the simulated Spot for min(duration_s, max_duration_s) of simulated time."""
        if not self._connected:
            self._set_fault("connection", "send_velocity before connect()")
            return False
        if not all(math.isfinite(float(x)) for x in (velocity, yaw_rate, duration_s)) or duration_s <= 0:
            log.warning("sim backend: refused command (%r, %r, %r)", velocity, yaw_rate, duration_s)
            return False
        with self.lock:
            self._cmd = (float(velocity), float(yaw_rate))
            self._deadline = self.time_s + min(float(duration_s), self.config.max_duration_s)
        return True

    def stop(self) -> None:
        with self.lock:
            self._cmd = (0.0, 0.0)
            self._deadline = -math.inf
            self.world.apply_command(0.0, 0.0)

    def step(self, dt: float) -> None:
        """Advance the world by `dt` s under the current command (zero once its duration has passed)."""
        with self.lock:
            v, w = self._cmd if self.time_s < self._deadline else (0.0, 0.0)
            self.world.apply_command(v, w)
            self.world.advance(dt)
            self.time_s += dt

    def _run(self) -> None:
        period = 1.0 / self.config.physics_rate_hz
        last = time.monotonic()
        while not self._stop_evt.wait(period):
            now = time.monotonic()
            try:
                self.step(min(now - last, 5 * period))
            except (RuntimeError, ValueError) as err:
                self._set_fault("simulator", f"step failed: {err}")
                return
            last = now

    def latest_frame(self) -> np.ndarray | None:
        """The camera frame, re-rendered when older than 1 / camera_rate_hz of simulated time."""
        with self.lock:
            if self._frame is None or self.time_s - self._frame_time >= 1.0 / self.config.camera_rate_hz - 1e-9:
                self._frame = as_rgb_frame(self.world.render())
                self._frame_time = self.time_s
            return self._frame

    def odometry(self) -> Odometry | None:
        with self.lock:
            pose = read_pose(self.world.odometry())
            vel = getattr(self.world, "velocity", None)
            v, w = vel() if callable(vel) else (self._cmd if self.time_s < self._deadline else (0.0, 0.0))
        return Odometry(pose.x, pose.y, pose.yaw, float(v), float(w), time.monotonic())

    def close(self) -> None:
        self._stop_evt.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._connected:
            self.stop()
        self._connected = False
