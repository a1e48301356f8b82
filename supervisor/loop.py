"""`SupervisedRobot`: one control-loop step = backend health -> supervisor tick -> robot command.

The supervisor node calls `step(time.monotonic())` (the clock of the stamps, and of the backend's
`expires_at`) at the control rate (10-20 Hz) after
feeding the `Supervisor` its inputs; a backend fault (lease lost, e-stop, link) becomes the
supervisor fault `robot` with the backend's reason, so the state published always says why
the robot is stopped.
"""

from __future__ import annotations

import logging

from supervisor.backends.base import RobotBackend
from supervisor.core import SafeCommand, Supervisor, SupervisorState

log = logging.getLogger(__name__)


class SupervisedRobot:
    """Drives `backend` with the output of `supervisor`; each command lasts `duration_s` (<= 0.6 s)."""

    def __init__(self, supervisor: Supervisor, backend: RobotBackend, duration_s: float = 0.3) -> None:
        if not 0.0 < duration_s <= 0.6:
            raise ValueError(f"SupervisedRobot duration_s must be in (0, 0.6], got {duration_s}")
        self.supervisor = supervisor
        self.backend = backend
        self.duration_s = duration_s
        self._was_moving = False

    def step(self, now: float) -> tuple[SafeCommand, SupervisorState]:
        """Check the backend, tick the supervisor at `now`, send the command; returns the tick's result."""
        status = self.backend.status()
        if status.ok:
            self.supervisor.clear_fault("robot")
        else:
            self.supervisor.fault("robot", status.reason)
        cmd, state = self.supervisor.tick(now)
        if cmd.is_stop:
            if self._was_moving:
                self.backend.stop()
            self._was_moving = False
            if status.ok:  # a zero command with an end time keeps the robot standing and the link checked
                self.backend.send_velocity(0.0, 0.0, self.duration_s)
        else:  # never past the followed command's stamp + the staleness limit (a stalled loop extends nothing)
            expires = self.supervisor.expires_at
            duration = self.duration_s if expires is None else min(self.duration_s, expires - now)
            if duration <= 0.0:
                self.backend.stop()
                self._was_moving = False
            else:
                self._was_moving = self.backend.send_velocity(cmd.velocity, cmd.yaw_rate, duration,
                                                              expires_at=expires)
        return cmd, state

    def shutdown(self) -> None:
        """Stop the robot (first) and close the backend."""
        try:
            self.backend.stop()
        finally:
            self.backend.close()
