"""The robot backend interface the supervisor drives (sim or a real Spot)."""

from __future__ import annotations

import abc
import math
import threading
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Odometry:
    """Odometry pose and body velocity; `stamp` is `time.monotonic()` when it was read."""

    x: float
    y: float
    yaw: float
    velocity: float = 0.0
    yaw_rate: float = 0.0
    stamp: float = 0.0
    z: float = math.nan  # height (m) where the robot has an altimeter; NaN: unknown


@dataclass(frozen=True)
class BackendStatus:
    """Whether the robot can move now, and why not."""

    connected: bool
    ok: bool
    reason: str
    """"ok", or why the robot cannot move (e.g. "lease lost: ...", "clock skew: ...")."""
    faults: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"connected": self.connected, "ok": self.ok, "reason": self.reason, "faults": list(self.faults)}


class RobotBackend(abc.ABC):
    """One robot: velocity out; camera frames and odometry in. A context manager (connect ... close).

    `send_velocity` is called at the control rate (10-20 Hz) with a short `duration_s`: the
    robot must stop by itself when no new command arrives within it. `expires_at`, when given, is
    the `time.monotonic()` at which the command stops being valid (its stamp plus the supervisor's
    staleness limit): the robot must not execute it past that either, whatever `duration_s` says.
    Any failure is reported through `status()` and never raised from `send_velocity` / `stop`.
    """

    name: str = ""

    def __init__(self) -> None:
        self._faults: dict[str, str] = {}
        self._faults_lock = threading.Lock()
        self._connected = False

    # -- fault bookkeeping shared by the backends
    def _set_fault(self, key: str, reason: str) -> None:
        with self._faults_lock:
            new = self._faults.get(key) != reason
            self._faults[key] = reason
        if new:
            import logging

            logging.getLogger(type(self).__module__).warning("%s backend: %s", self.name, reason)

    def _clear_fault(self, key: str) -> None:
        with self._faults_lock:
            self._faults.pop(key, None)

    def status(self) -> BackendStatus:
        """Connected, able to move, and the reason when not."""
        with self._faults_lock:
            faults = tuple(f"{k}: {v}" for k, v in sorted(self._faults.items()))
        if not self._connected:
            return BackendStatus(False, False, "not connected", faults)
        return BackendStatus(True, not faults, "; ".join(faults) if faults else "ok", faults)

    @abc.abstractmethod
    def connect(self) -> None:
        """Bring the robot to a state where it accepts velocity commands (standing)."""

    @abc.abstractmethod
    def send_velocity(self, velocity: float, yaw_rate: float, duration_s: float,
                      expires_at: float | None = None) -> bool:
        """Command (m/s, rad/s) for at most `duration_s` seconds and never past `expires_at`
        (`time.monotonic()`; None: no bound but `duration_s`); False when the robot did not take it."""

    @abc.abstractmethod
    def stop(self) -> None:
        """Stop moving now (best effort; never raises)."""

    @abc.abstractmethod
    def latest_frame(self) -> np.ndarray | None:
        """The newest camera frame, (H, W, 3) uint8, or None if none arrived yet."""

    @abc.abstractmethod
    def odometry(self) -> Odometry | None:
        """The newest odometry, or None if none arrived yet."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop and release the robot (idempotent)."""

    def __enter__(self) -> RobotBackend:
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.stop()
        finally:
            self.close()
