"""The collaborators the stack's node cores call, as structural types (`typing.Protocol`).

Anything with these methods fits: the real `controller.Policy`, `planner.Planner`, `planner.RouteTracker`,
`localization.Localizer` and `supervisor.backends.RobotBackend`, or a test's stand-in (the oracle
controller, a recording robot). They are for readers and type checkers; nothing checks them at run time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from core.modes import Mode


class Steering(Protocol):
    """A policy's command (`controller.Command`); `velocity_std` / `yaw_rate_std`, when it has them, its spread
    (read with `getattr`, 0 without)."""

    @property
    def velocity(self) -> float: ...  # m/s forward

    @property
    def yaw_rate(self) -> float: ...  # rad/s, counter-clockwise


class Policy(Protocol):
    """Drives from camera frames and the current intention (`controller.Policy`). A `step_hz` attribute,
    when it has one, is the rate it was trained at (the controller node steps it at that rate)."""

    def reset(self) -> None:
        """Forget the memory: a new route starts."""

    def step(self, frame: np.ndarray, mode: Mode) -> Steering:
        """The command for one (H, W, 3) uint8 camera frame under intention `mode`."""


class RoutePlanner(Protocol):
    """Plans routes on a map (`planner.Planner`). A `resolve(destination)` method, when it has one, checks
    a destination before any pose is known (raising for an unknown place)."""

    def plan(self, origin: tuple[float, float, float], destination: str, *, heading: float | None = None) -> Any:
        """A route (`planner.Route`) from (x, y, level) to a place name, ref or node id; raises when there is none."""


class Tracker(Protocol):
    """Follows one route (`planner.RouteTracker`): a pose in, the route status (`planner.RouteStatus`) out."""

    @property
    def route(self) -> Any: ...  # the route it follows now (a replan replaces it)

    def update(self, pose: Any) -> Any:
        """The route status at `pose` (a `planner.PoseInput`)."""


class Localizer(Protocol):
    """A pose filter on a map (`localization.Localizer`); stamps are seconds, positions metres."""

    def predict(self, dx: float, dy: float, dyaw: float, stamp: float) -> bool:
        """Apply an odometry delta (m, m, rad) in the robot's previous body frame; False when rejected."""

    def update_fix(self, x: float, y: float, sigma_m: float, stamp: float) -> bool:
        """Fuse a coarse position fix (map metres, 1-sigma m); False when gated out or rejected."""

    def estimate(self) -> Any:
        """The current pose estimate (`localization.PoseEstimate`)."""

    def begin_level_change(self, target_level: float) -> None:
        """The robot starts riding an elevator or climbing stairs to `target_level`."""

    def end_level_change(self, level: float | None = None) -> None:
        """The ride or climb is over, on `level` (None: the begun target)."""


class VelocityBackend(Protocol):
    """The part of a robot backend (`supervisor.backends.RobotBackend`) the supervisor node drives."""

    def send_velocity(self, velocity: float, yaw_rate: float, duration_s: float,
                      expires_at: float | None = None) -> bool:
        """Drive (m/s, rad/s) for at most `duration_s` and never past `expires_at` (`time.monotonic()`); False
        when the robot did not take it. Never raises."""

    def stop(self) -> None:
        """Stop moving now (best effort; never raises)."""
