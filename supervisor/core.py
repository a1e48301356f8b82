"""The command gate: a pure function of its inputs and a monotonic `now` (no bus, no threads).

Feed it what arrives (`on_command`, `on_frame`, `on_pose`, operator actions) and call
`tick(now)` at the control rate: it returns the command the robot may execute and the
supervisor's state with the reason. Every failure ends in an exact zero command.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from enum import Enum

from supervisor.config import SupervisorConfig

log = logging.getLogger(__name__)


class Status(str, Enum):
    """What the supervisor is doing."""

    STOPPED = "stopped"
    """Failing safe: no valid or fresh command, a watchdog fired, or a fault is latched."""
    ACTIVE = "active"
    """Driving on the controller's commands (possibly slowed down)."""
    TELEOP = "teleop"
    """A human operator has priority (the robot holds still between their commands)."""
    PAUSED = "paused"
    """Paused by the operator; `resume()` and a fresh command restart."""
    ESTOP = "estop"
    """E-stop latched; `release_estop()` and a fresh command restart."""


@dataclass(frozen=True)
class SafeCommand:
    """A command the robot may execute: forward velocity (m/s) and yaw rate (rad/s, + = left)."""

    velocity: float = 0.0
    yaw_rate: float = 0.0

    @property
    def is_stop(self) -> bool:
        """True for the exact zero command."""
        return self.velocity == 0.0 and self.yaw_rate == 0.0


STOP = SafeCommand(0.0, 0.0)


@dataclass(frozen=True)
class SupervisorState:
    """The supervisor's state as published on `.../supervisor/state`."""

    state: Status
    reason: str
    active_source: str | None
    counters: dict[str, int]
    speed_factor: float = 1.0
    """Slowdown applied to the command (1 = none, 0 = stopped)."""
    last_rejection: str = ""
    """Why the most recent input was dropped (empty if none was)."""

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return {
            "state": self.state.value,
            "reason": self.reason,
            "active_source": self.active_source,
            "counters": dict(self.counters),
            "speed_factor": self.speed_factor,
            "last_rejection": self.last_rejection,
        }


@dataclass
class _Command:
    source: str
    velocity: float
    yaw_rate: float
    stamp: float
    uncertainty: float
    error: str = ""  # non-empty: the last command from this source was rejected; stop until a valid one


@dataclass(frozen=True)
class _Decision:
    status: Status
    kind: str  # a stable key of the reason, for logging transitions
    reason: str
    source: str | None = None
    command: _Command | None = None  # None: stop
    factor: float = 0.0


_COUNTERS = (
    "ticks",
    "commands_received",
    "commands_accepted",
    "rejected_unknown_source",
    "rejected_invalid",
    "rejected_stale",
    "rejected_out_of_order",
    "overridden_by_teleop",
    "clamped",
    "frames",
    "frames_rejected",
    "poses",
    "poses_rejected",
    "stops",
    "estops",
    "pauses",
    "clock_errors",
)


def _finite(*values: float) -> bool:
    try:
        return all(math.isfinite(v) for v in values)
    except TypeError:
        return False


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _ramp(x: float, start: float, stop: float, min_factor: float) -> float:
    """1 at or before `start`, linear down to `min_factor` just before `stop`, 0 at or past it."""
    if start < stop:  # rising quantity (uncertainty): slow above start, stop at stop
        if x <= start:
            return 1.0
        if x >= stop:
            return 0.0
        t = (x - start) / (stop - start)
    else:  # falling quantity (confidence): slow below start, stop at stop
        if x >= start:
            return 1.0
        if x <= stop:
            return 0.0
        t = (start - x) / (start - stop)
    return 1.0 - t * (1.0 - min_factor)


class Supervisor:
    """Gates every command on limits, freshness, operator state and confidence.

    Times (`now`, `stamp`) are seconds on one monotonic clock (e.g. `time.monotonic()`).
    """

    def __init__(self, config: SupervisorConfig | None = None) -> None:
        self.config = config or SupervisorConfig()
        self._commands: dict[str, _Command] = {}
        self._last_frame: float | None = None
        self._last_pose: float | None = None
        self._confidence: float = 0.0
        self._estop_reason: str | None = None
        self._paused = False
        self._faults: dict[str, str] = {}
        self._out = STOP
        self._expires_at: float | None = None
        self._last_now: float | None = None
        self._counters = dict.fromkeys(_COUNTERS, 0)
        self._last_rejection = ""
        self._state = SupervisorState(Status.STOPPED, "starting: no command yet", None, dict(self._counters))
        self._kind = ""

    # ---------------------------------------------------------------- inputs
    def _reject(self, counter: str, why: str) -> bool:
        self._counters[counter] += 1
        self._last_rejection = why
        log.debug("rejected: %s", why)
        return False

    def on_command(
        self,
        source: str,
        velocity: float,
        yaw_rate: float,
        stamp: float,
        now: float,
        velocity_std: float = 0.0,
        yaw_rate_std: float = 0.0,
    ) -> bool:
        """Offer a command stamped `stamp` (same clock as `now`); True if accepted.

        `velocity_std` / `yaw_rate_std` are the controller's output spread (MC dropout).
        Unknown sources are dropped (and counted); an invalid command from a known source
        latches a stop for that source until its next valid command.
        """
        cfg = self.config
        self._counters["commands_received"] += 1
        if not isinstance(source, str) or source not in (*cfg.controller_sources, *cfg.teleop_sources):
            allowed = ", ".join((*cfg.controller_sources, *cfg.teleop_sources))
            return self._reject(
                "rejected_unknown_source", f"command from unknown source {source!r} (allowed: {allowed})"
            )
        previous = self._commands.get(source)
        error = ""
        if not _finite(velocity, yaw_rate):
            error = f"non-finite command ({velocity!r}, {yaw_rate!r})"
        elif not _finite(stamp, now):
            error = f"non-finite stamp or clock ({stamp!r}, {now!r})"
        elif not _finite(velocity_std, yaw_rate_std) or velocity_std < 0 or yaw_rate_std < 0:
            error = f"invalid uncertainty ({velocity_std!r}, {yaw_rate_std!r})"
        elif stamp > now + cfg.future_tolerance_s:
            error = f"command stamped {stamp - now:.3f} s in the future"
        if error:
            when = float(now) if _finite(now) else (previous.stamp if previous else -math.inf)
            base = previous or _Command(source, 0.0, 0.0, when, 0.0)
            self._commands[source] = _Command(
                source, 0.0, 0.0, max(base.stamp, when), 0.0, error=f"rejected {error} from {source}"
            )
            return self._reject("rejected_invalid", f"{error} from {source}")
        velocity, yaw_rate, stamp, now = float(velocity), float(yaw_rate), float(stamp), float(now)
        if previous is not None and not previous.error and stamp < previous.stamp:
            return self._reject(
                "rejected_out_of_order", f"command from {source} older than the last one ({stamp} < {previous.stamp})"
            )
        age = now - stamp
        if age > cfg.command_timeout_s:
            return self._reject(
                "rejected_stale", f"command from {source} arrived {age:.3f} s old (> {cfg.command_timeout_s} s)"
            )
        v = _clamp(velocity, cfg.min_velocity, cfg.max_velocity)
        w = _clamp(yaw_rate, -cfg.max_yaw_rate, cfg.max_yaw_rate)
        if v != velocity or w != yaw_rate:
            self._counters["clamped"] += 1
        self._commands[source] = _Command(source, v, w, stamp, max(float(velocity_std), float(yaw_rate_std)))
        self._counters["commands_accepted"] += 1
        if source in cfg.controller_sources:
            tele = self._latest(cfg.teleop_sources)
            if tele is not None and 0.0 <= now - tele.stamp <= cfg.teleop_hold_s:
                self._counters["overridden_by_teleop"] += 1
        return True

    def on_frame(self, now: float) -> bool:
        """A camera frame arrived at `now`; True if accepted."""
        if not _finite(now):
            return self._reject("frames_rejected", f"frame with non-finite time {now!r}")
        self._last_frame = float(now) if self._last_frame is None else max(self._last_frame, float(now))
        self._counters["frames"] += 1
        return True

    def on_pose(self, confidence: float, now: float) -> bool:
        """A pose estimate with localization `confidence` in [0, 1] arrived at `now`; True if accepted."""
        if not _finite(confidence, now) or not 0.0 <= confidence <= 1.0:
            return self._reject("poses_rejected", f"pose with invalid confidence/time ({confidence!r}, {now!r})")
        if self._last_pose is None or now >= self._last_pose:  # an older estimate does not overwrite a newer one
            self._last_pose = float(now)
            self._confidence = float(confidence)
        self._counters["poses"] += 1
        return True

    # ------------------------------------------------------ operator actions
    def estop(self, reason: str = "operator e-stop") -> None:
        """Latch the e-stop: zero output until `release_estop()` and a fresh command."""
        if self._estop_reason is None:
            self._counters["estops"] += 1
        self._estop_reason = str(reason)

    def release_estop(self) -> None:
        """Release the e-stop; commands received before now are forgotten."""
        self._estop_reason = None
        self._commands.clear()

    def pause(self) -> None:
        """Pause: zero output until `resume()` and a fresh command."""
        if not self._paused:
            self._counters["pauses"] += 1
        self._paused = True

    def resume(self) -> None:
        """Resume after a pause; commands received before now are forgotten."""
        self._paused = False
        self._commands.clear()

    def fault(self, name: str, reason: str) -> None:
        """Latch a named fault (e.g. `robot`: "lease revoked"): zero output until `clear_fault(name)`."""
        self._faults[str(name)] = str(reason)

    def clear_fault(self, name: str) -> None:
        """Clear a named fault (no-op if it is not set)."""
        self._faults.pop(str(name), None)

    @property
    def estopped(self) -> bool:
        """Whether the e-stop is latched."""
        return self._estop_reason is not None

    @property
    def state(self) -> SupervisorState:
        """The state returned by the last tick."""
        return self._state

    @property
    def expires_at(self) -> float | None:
        """When the last tick's output must stop being executed: the stamp of the command it follows plus
        `command_timeout_s` (same clock as `now`); None when that output is a stop. A robot told to
        execute it must be given an end time no later than this (a dead supervisor extends nothing)."""
        return self._expires_at

    # ------------------------------------------------------------------ tick
    def _latest(self, sources: tuple[str, ...]) -> _Command | None:
        cands = [self._commands[s] for s in sources if s in self._commands]
        return max(cands, key=lambda c: c.stamp) if cands else None

    def _decide(self, now: float) -> _Decision:
        """What to do at `now`: a stop (command None) with its reason, or the command to follow."""
        cfg = self.config
        if self._estop_reason is not None:
            return _Decision(Status.ESTOP, "estop", f"e-stop: {self._estop_reason}")
        if self._faults:
            name, why = sorted(self._faults.items())[0]
            return _Decision(Status.STOPPED, f"fault:{name}", f"fault: {name}: {why}")
        if self._paused:
            return _Decision(Status.PAUSED, "paused", "paused by operator")
        tele = self._latest(cfg.teleop_sources)
        if tele is not None and -cfg.future_tolerance_s <= now - tele.stamp <= cfg.teleop_hold_s:
            src = tele.source
            if tele.error:
                return _Decision(Status.TELEOP, "teleop-invalid", tele.error, src)
            if now - tele.stamp > cfg.command_timeout_s:
                return _Decision(Status.TELEOP, "teleop-hold", f"teleop {src} holding still (no fresh command)", src)
            return _Decision(Status.TELEOP, "teleop", f"teleop {src}", src, tele, 1.0)
        cmd = self._latest(cfg.controller_sources)
        if cmd is None:
            return _Decision(Status.STOPPED, "no-command", "no command yet")
        src = cmd.source
        if cmd.error:
            return _Decision(Status.STOPPED, "invalid", cmd.error, src)
        age = now - cmd.stamp
        if age > cfg.command_timeout_s or age < -cfg.future_tolerance_s:
            why = f"command from {src} stale ({age:.2f} s, limit {cfg.command_timeout_s} s)"
            return _Decision(Status.STOPPED, "command-stale", why, src)
        if cfg.require_frames:
            if self._last_frame is None:
                return _Decision(Status.STOPPED, "no-frame", "no camera frame yet", src)
            gap = now - self._last_frame
            if gap > cfg.frame_timeout_s:
                why = f"camera frames stale ({gap:.2f} s, limit {cfg.frame_timeout_s} s)"
                return _Decision(Status.STOPPED, "frame-stale", why, src)
        factor, notes = 1.0, []
        if cfg.require_pose:
            if self._last_pose is None:
                return _Decision(Status.STOPPED, "no-pose", "no pose estimate yet", src)
            gap = now - self._last_pose
            if gap > cfg.pose_timeout_s:
                why = f"pose estimate stale ({gap:.2f} s, limit {cfg.pose_timeout_s} s)"
                return _Decision(Status.STOPPED, "pose-stale", why, src)
            f_loc = _ramp(self._confidence, cfg.confidence_slow, cfg.confidence_stop, cfg.min_slow_factor)
            if f_loc == 0.0:
                why = f"localization confidence {self._confidence:.2f} <= {cfg.confidence_stop}"
                return _Decision(Status.STOPPED, "low-confidence", why, src)
            if f_loc < 1.0:
                notes.append(f"localization confidence {self._confidence:.2f}")
            factor = min(factor, f_loc)
        f_unc = _ramp(cmd.uncertainty, cfg.uncertainty_slow_std, cfg.uncertainty_stop_std, cfg.min_slow_factor)
        if f_unc == 0.0:
            why = f"controller uncertainty {cmd.uncertainty:.2f} >= {cfg.uncertainty_stop_std}"
            return _Decision(Status.STOPPED, "uncertain", why, src)
        if f_unc < 1.0:
            notes.append(f"controller uncertainty {cmd.uncertainty:.2f}")
        factor = min(factor, f_unc)
        if notes:
            return _Decision(Status.ACTIVE, "slowed", f"slowed to x{factor:.2f}: " + ", ".join(notes), src, cmd, factor)
        return _Decision(Status.ACTIVE, "ok", f"driving on {src}", src, cmd, factor)

    def _limit_rate(self, target: SafeCommand, dt: float) -> SafeCommand:
        cfg = self.config
        v0, w0 = self._out.velocity, self._out.yaw_rate
        slowing = target.velocity * v0 < 0 or abs(target.velocity) < abs(v0)
        dv_max = (cfg.max_decel if slowing else cfg.max_accel) * dt
        v = v0 + _clamp(target.velocity - v0, -dv_max, dv_max)
        dw_max = cfg.max_yaw_accel * dt
        w = w0 + _clamp(target.yaw_rate - w0, -dw_max, dw_max)
        return SafeCommand(
            _clamp(v, cfg.min_velocity, cfg.max_velocity), _clamp(w, -cfg.max_yaw_rate, cfg.max_yaw_rate)
        )

    def tick(self, now: float) -> tuple[SafeCommand, SupervisorState]:
        """The command to execute now and the state; call it at the control rate."""
        cfg = self.config
        self._counters["ticks"] += 1
        if not _finite(now) or (self._last_now is not None and now < self._last_now):
            self._counters["clock_errors"] += 1
            why = (
                f"invalid clock value {now!r}"
                if not _finite(now)
                else f"clock went backwards ({now} < {self._last_now})"
            )
            return self._finish(Status.STOPPED, "clock", why, None, STOP, 0.0)
        now = float(now)
        dt = 0.0 if self._last_now is None else min(now - self._last_now, cfg.max_tick_dt)
        self._last_now = now
        d = self._decide(now)
        if d.command is None:
            return self._finish(d.status, d.kind, d.reason, d.source, STOP, 0.0)
        self._expires_at = d.command.stamp + cfg.command_timeout_s
        target = SafeCommand(d.command.velocity * d.factor, d.command.yaw_rate * d.factor)
        return self._finish(d.status, d.kind, d.reason, d.source, self._limit_rate(target, dt), d.factor)

    def _finish(
        self, status: Status, kind: str, reason: str, source: str | None, out: SafeCommand, factor: float
    ) -> tuple[SafeCommand, SupervisorState]:
        if kind != self._kind:
            stopped_now = status in (Status.STOPPED, Status.ESTOP, Status.PAUSED)
            if stopped_now and self._state.state in (Status.ACTIVE, Status.TELEOP):
                self._counters["stops"] += 1
            level = logging.WARNING if stopped_now and self._kind not in ("", "no-command") else logging.INFO
            log.log(level, "supervisor %s: %s", status.value, reason)
            self._kind = kind
        self._out = out
        if out.is_stop:
            self._expires_at = None
        self._state = SupervisorState(status, reason, source, dict(self._counters), factor, self._last_rejection)
        return out, self._state


__all__ = ["STOP", "SafeCommand", "Status", "Supervisor", "SupervisorState"]
