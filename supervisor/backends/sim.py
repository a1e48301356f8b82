"""The `sim` backend: the simulator's kinematic Spot and camera (`sim.SimSession` or any `SimWorld`).

Two ways to run it: lockstep (the caller calls `step(dt)`; deterministic, for the demo and
tests) or real time (`SimBackendConfig(realtime=True)`: a thread advances the world at
`physics_rate_hz` in wall-clock time). Either way a velocity command lasts at most its
`duration_s` of simulated time, like a Spot command's end time.

MuJoCo's GL context belongs to the thread that created it. In real-time mode every world call,
rendering included, happens in the backend's thread, so pass a factory
(`world=lambda: SimSession(...)`) that the thread calls; `latest_frame()` then returns the
frame that thread rendered (at `camera_rate_hz`). A world built elsewhere still moves, but its
frames cannot be rendered there (reported as the fault `camera`).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.config import check
from supervisor.backends.base import Odometry, RobotBackend
from supervisor.errors import BackendError
from supervisor.world import SimWorld, as_rgb_frame, read_pose

log = logging.getLogger(__name__)

_METHODS = ("apply_command", "advance", "render", "odometry")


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
            check(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                  "SimBackendConfig", name, v, "expected a finite number > 0")


def _is_world(obj) -> bool:
    return all(callable(getattr(obj, m, None)) for m in _METHODS)


class SimBackend(RobotBackend):
    """A simulated Spot (see the module docstring): `world` is a `SimWorld` or a factory of one."""

    name = "sim"

    def __init__(
        self, world: SimWorld | Callable[[], SimWorld] | None = None, config: SimBackendConfig | None = None
    ) -> None:
        super().__init__()
        if world is None:
            raise BackendError(
                "the sim backend needs a simulator session: create_backend('sim', world=SimSession(...)) "
                "or world=a function returning one"
            )
        if not _is_world(world) and not callable(world):
            missing = next(m for m in _METHODS if not callable(getattr(world, m, None)))
            raise BackendError(f"the sim backend's world has no {missing}() (see supervisor.world.SimWorld)")
        self._world_arg = world
        self.world: SimWorld | None = world if _is_world(world) else None
        self.config = config or SimBackendConfig()
        self.lock = threading.RLock()
        self.time_s = 0.0
        self._cmd = (0.0, 0.0)
        self._deadline = -math.inf
        self._frame: np.ndarray | None = None
        self._frame_time = -math.inf
        self._thread: threading.Thread | None = None
        self._stop_evt = threading.Event()
        self._ready = threading.Event()
        self._start_error: BaseException | None = None
        self._owns_world = self.world is None

    def _make_world(self) -> SimWorld:
        world = self._world_arg()
        if not _is_world(world):
            raise BackendError(f"the sim backend's world factory returned {type(world).__name__}, not a SimWorld")
        return world

    def connect(self) -> None:
        """Build the world if a factory was given, start the real-time thread if configured."""
        if self.config.realtime:
            if self._thread is None:
                self._stop_evt.clear()
                self._ready.clear()
                self._thread = threading.Thread(target=self._run, name="sim-backend", daemon=True)
                self._thread.start()
                self._ready.wait()
                if self._start_error is not None:
                    self._thread = None
                    raise BackendError(f"the simulator failed to start: {self._start_error}")
        elif self.world is None:
            self.world = self._make_world()
        with self.lock:
            self.world.apply_command(0.0, 0.0)
            self._connected = True

    def send_velocity(self, velocity: float, yaw_rate: float, duration_s: float,
                      expires_at: float | None = None) -> bool:
        """Command the simulated Spot for min(duration_s, max_duration_s) of simulated time; in real time
        also never past `expires_at` (`time.monotonic()`)."""
        if not self._connected:
            self._set_fault("connection", "send_velocity before connect()")
            return False
        if not all(math.isfinite(float(x)) for x in (velocity, yaw_rate, duration_s)) or duration_s <= 0:
            log.warning("sim backend: refused command (%r, %r, %r)", velocity, yaw_rate, duration_s)
            return False
        duration = min(float(duration_s), self.config.max_duration_s)
        if expires_at is not None and self.config.realtime:
            duration = min(duration, float(expires_at) - time.monotonic())
            if not duration > 0.0:  # expired on the way here (NaN too): a stop
                self.stop()
                return True
        with self.lock:
            self._cmd = (float(velocity), float(yaw_rate))
            self._deadline = self.time_s + duration
        return True

    def stop(self) -> None:
        with self.lock:
            self._cmd = (0.0, 0.0)
            self._deadline = -math.inf
            if self.world is not None and not self.config.realtime:
                self.world.apply_command(0.0, 0.0)  # in real time the thread applies it at its next step

    def step(self, dt: float) -> None:
        """Advance the world by `dt` s under the current command (zero once its duration has passed)."""
        with self.lock:
            v, w = self._cmd if self.time_s < self._deadline else (0.0, 0.0)
            self.world.apply_command(v, w)
            self.world.advance(dt)
            self.time_s += dt

    def _render_into_cache(self) -> None:
        try:
            frame = as_rgb_frame(self.world.render())
        except (RuntimeError, ValueError) as err:  # EGL_BAD_ACCESS and friends are RuntimeErrors
            self._set_fault("camera", f"render failed ({type(err).__name__}: {err}); pass world=a factory")
            return
        self._clear_fault("camera")
        self._frame, self._frame_time = frame, self.time_s

    def _run(self) -> None:
        try:
            if self.world is None:
                self.world = self._make_world()
        except Exception as err:  # reported by connect() as a clear error
            self._start_error = err
            self._ready.set()
            return
        self._ready.set()
        period = 1.0 / self.config.physics_rate_hz
        last = time.monotonic()
        while not self._stop_evt.wait(period):
            now = time.monotonic()
            try:
                self.step(min(now - last, 5 * period))
                with self.lock:
                    if self.time_s - self._frame_time >= 1.0 / self.config.camera_rate_hz - 1e-9:
                        self._render_into_cache()
            except (RuntimeError, ValueError) as err:
                self._set_fault("simulator", f"step failed: {err}")
                break
            last = now
        self._close_world()

    def _close_world(self) -> None:
        close = getattr(self.world, "close", None)
        if self._owns_world and callable(close):
            close()  # in the thread that made it (GL contexts)

    def latest_frame(self) -> np.ndarray | None:
        """The camera frame, at most 1 / camera_rate_hz of simulated time old (None before the first)."""
        with self.lock:
            if self.world is None:
                return None
            if not self.config.realtime and (
                self._frame is None or self.time_s - self._frame_time >= 1.0 / self.config.camera_rate_hz - 1e-9
            ):
                self._render_into_cache()
            return self._frame

    def odometry(self) -> Odometry | None:
        with self.lock:
            if self.world is None:
                return None
            pose = read_pose(self.world.odometry())
            vel = getattr(self.world, "velocity", None)
            v, w = vel() if callable(vel) else (self._cmd if self.time_s < self._deadline else (0.0, 0.0))
            alt = getattr(self.world, "altitude", None)
            z = float(alt()) if callable(alt) else math.nan
        return Odometry(pose.x, pose.y, pose.yaw, float(v), float(w), time.monotonic(), z)

    def close(self) -> None:
        self._stop_evt.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._connected:
            self.stop()
            if not self.config.realtime:
                self._close_world()
        self._connected = False
