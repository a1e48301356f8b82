"""Behaviours in front of the controller's policy: turning round toward the route, and recovery.

`stack.runtime.arbiter.Arbiter` decides on every camera frame who drives, in this order:

1. **turn in place** (`TurnInPlace`, like Nav2's Spin): a new route or a replan whose bearing ahead
   (`Intention.route_yaw`) is more than `TurnConfig.trigger_deg` off the pose estimate's yaw (a goal
   behind the robot, a dead end), or an error beyond it that lasts `recheck_s` while driving
   go-forward, starts a turn: yaw rate toward the bearing, zero forward speed, until within
   `tolerance_deg`;
2. **recovery** (`ProgressMonitor` + `Recovery`): neither the pose estimate nor the route's remaining
   distance has progressed for `RecoveryConfig.window_s` of driving: back up, rotate, retry; the
   next no-progress after `max_attempts` recoveries gives up: state `stuck`, zero command, until a
   new route (a new goal). In `take-elevator` standing still is part of the maneuver (waiting for
   the car, riding it), so time without progress counts for nothing there; instead a **stall**
   starts a recovery: the robot's odometry ends up `elevator_stall_m` from where the velocities
   sent to it should have taken it (pressing into a wall or a closed door; standing with a zero
   command never stalls), and the recovery's rotation only turns toward the route's bearing. A
   `take-elevator` longer than `elevator_timeout_s` gives up at once;
3. otherwise the **controller** (`command` returns None: the policy drives).

Pure: no bus, no threads, no clock of its own. The caller feeds poses (and odometry), the route's
state and whether the supervisor executes the controller's commands (and the velocity it sent),
with a monotonic `now`. Behaviour timers count driving time only (the supervisor active, at most `max_step_s` per
call), so a pause, an e-stop or teleop freezes them.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from core.config import ConfigError

log = logging.getLogger(__name__)


def wrap(a: float) -> float:
    """`a` (rad) wrapped to [-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def _number(owner: str, name: str, value: Any, *, low: float = 0.0, open_low: bool = False,
            high: float = math.inf) -> None:
    """ConfigError naming `owner.name` and the value unless it is a finite number in range."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if open_low else value >= low) and value <= high
    if not ok:
        bound = f"> {low:g}" if open_low else f">= {low:g}"
        bound += "" if high == math.inf else f" and <= {high:g}"
        raise ConfigError(f"{owner}.{name} must be a finite number {bound}, got {value!r}")


def _flag(owner: str, name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ConfigError(f"{owner}.{name} must be true or false, got {value!r}")


def _build(kind: type, data: Any, where: str):
    """`kind(**data)`; ConfigError naming unknown keys."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a mapping, got {data!r}")
    known = {f.name for f in fields(kind)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"unknown {where} keys {unknown}; valid keys: {', '.join(sorted(known))}")
    return kind(**data)


@dataclass(frozen=True)
class TurnConfig:
    """Turning round in place (degrees, rad/s, seconds of driving time).

    trigger_deg: a new route or replan whose bearing ahead is further than this from the pose's yaw
    starts with a turn; tolerance_deg: the turn ends within this of the bearing; yaw_rate: its speed
    (Spot does not move below about 0.3 rad/s); timeout_s: a longer turn hands over anyway;
    recheck_s: while driving go-forward, an error beyond trigger_deg for this long also starts a
    turn (0: only at route starts).
    """

    enabled: bool = True
    trigger_deg: float = 100.0
    tolerance_deg: float = 15.0
    yaw_rate: float = 0.6
    timeout_s: float = 20.0
    recheck_s: float = 2.0

    def __post_init__(self) -> None:
        _flag("TurnConfig", "enabled", self.enabled)
        _number("TurnConfig", "trigger_deg", self.trigger_deg, open_low=True, high=180.0)
        _number("TurnConfig", "tolerance_deg", self.tolerance_deg, open_low=True, high=180.0)
        if self.tolerance_deg >= self.trigger_deg:
            raise ConfigError(f"TurnConfig.tolerance_deg must be < trigger_deg ({self.trigger_deg!r}), "
                             f"got {self.tolerance_deg!r}")
        _number("TurnConfig", "yaw_rate", self.yaw_rate, open_low=True)
        _number("TurnConfig", "timeout_s", self.timeout_s, open_low=True)
        _number("TurnConfig", "recheck_s", self.recheck_s)


@dataclass(frozen=True)
class RecoveryConfig:
    """Recovery when no progress is made (metres, m/s, degrees, rad/s, seconds of driving time).

    window_s: no progress for this long starts a recovery. Progress: the pose estimate moved
    min_pose_progress_m from where it last progressed, or the route's remaining distance shrank by
    min_route_progress_m. A recovery backs up backup_m at backup_speed, rotates rotate_deg at
    rotate_rate (toward the route's bearing; to alternating sides when the robot roughly faces it),
    then the controller retries. max_attempts: recoveries before the next no-progress gives up
    (`stuck`); the count restarts once the robot is free_m from where it was last stuck.

    In take-elevator (standing still while waiting for or riding the car is no stall, so window_s
    does not apply): elevator_stall_m: the robot (its odometry, else the pose estimate) is this
    many metres from where the velocity commands sent to it since it last moved min_pose_progress_m
    should have taken it (each command along the heading it had; commands slower than
    elevator_min_speed count as standing): a stall (pressing into a wall or a closed door, where
    the commands add up and the robot stays), which starts a recovery like no progress does (its
    rotation only toward the route's bearing, never away from the door), with the same attempts;
    0: off. elevator_timeout_s: a take-elevator maneuver that has lasted this long (driving time)
    gives up (`stuck`); 0: no limit.
    """

    enabled: bool = True
    window_s: float = 6.0
    min_pose_progress_m: float = 0.5
    min_route_progress_m: float = 0.5
    backup_m: float = 0.5
    backup_speed: float = 0.3
    rotate_deg: float = 60.0
    rotate_rate: float = 0.6
    max_attempts: int = 3
    free_m: float = 2.0
    elevator_stall_m: float = 0.5
    elevator_min_speed: float = 0.02
    elevator_timeout_s: float = 180.0

    def __post_init__(self) -> None:
        _flag("RecoveryConfig", "enabled", self.enabled)
        for name in ("window_s", "min_pose_progress_m", "min_route_progress_m", "backup_speed", "rotate_rate",
                     "free_m"):
            _number("RecoveryConfig", name, getattr(self, name), open_low=True)
        for name in ("backup_m", "elevator_stall_m", "elevator_min_speed", "elevator_timeout_s"):
            _number("RecoveryConfig", name, getattr(self, name))
        _number("RecoveryConfig", "rotate_deg", self.rotate_deg, high=360.0)
        if not (isinstance(self.max_attempts, int) and not isinstance(self.max_attempts, bool)
                and self.max_attempts >= 0):
            raise ConfigError(f"RecoveryConfig.max_attempts must be an int >= 0, got {self.max_attempts!r}")
        if 0 < self.elevator_stall_m < 0.2:  # the robot's lag behind its commands alone comes near this
            raise ConfigError(f"RecoveryConfig.elevator_stall_m must be 0 (off) or >= 0.2, got {self.elevator_stall_m!r}")


@dataclass(frozen=True)
class BehaviorConfig:
    """The controller node's behaviours: `turn` and `recovery` (each with `enabled`), and input ages.

    pose_timeout_s: an older pose estimate is unknown; supervisor_timeout_s: an older supervisor state
    means the commands are not executed; max_step_s: one call adds at most this much driving time.
    """

    turn: TurnConfig = field(default_factory=TurnConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    pose_timeout_s: float = 1.0
    supervisor_timeout_s: float = 1.0
    max_step_s: float = 0.5

    def __post_init__(self) -> None:
        for name, kind in (("turn", TurnConfig), ("recovery", RecoveryConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"BehaviorConfig.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        for name in ("pose_timeout_s", "supervisor_timeout_s", "max_step_s"):
            _number("BehaviorConfig", name, getattr(self, name), open_low=True)

    @classmethod
    def off(cls) -> BehaviorConfig:
        """Both behaviours disabled: the policy alone drives (as before they existed)."""
        return cls(TurnConfig(enabled=False), RecoveryConfig(enabled=False))

    def with_enabled(self, turn: bool = True, recovery: bool = True) -> BehaviorConfig:
        """This config with the turn and/or the recovery switched off (False); True keeps the setting."""
        return replace(self, turn=replace(self.turn, enabled=self.turn.enabled and turn),
                       recovery=replace(self.recovery, enabled=self.recovery.enabled and recovery))

    @classmethod
    def from_dict(cls, data: dict) -> BehaviorConfig:
        """From a plain mapping (`{"turn": {...}, "recovery": {...}, "pose_timeout_s": ...}`, e.g. YAML or
        JSON); ConfigError naming unknown keys or bad values."""
        d = dict(data) if isinstance(data, dict) else data
        if isinstance(d, dict):
            d["turn"] = _build(TurnConfig, d.get("turn", {}), "BehaviorConfig.turn")
            d["recovery"] = _build(RecoveryConfig, d.get("recovery", {}), "BehaviorConfig.recovery")
        return _build(cls, d, "BehaviorConfig")

    def to_dict(self) -> dict:
        """The plain mapping `from_dict` reads."""
        return asdict(self)


class ProgressMonitor:
    """Driving time without progress, and in take-elevator commanded travel without motion (see
    RecoveryConfig); `update` and `stall` say when either reaches its limit."""

    def __init__(self, config: RecoveryConfig) -> None:
        self.config = config
        self.idle_s = 0.0
        self._anchor: tuple[float, float, float] | None = None
        self._expected = (0.0, 0.0)  # where the commands sent since the anchor should have moved it (dx, dy)
        self.commanded_m = 0.0
        """How far from the stall anchor the commands sent since should have taken the robot (m)."""
        self.moved_m = 0.0
        """How far it moved from there meanwhile (m, < min_pose_progress_m)."""
        self.short_m = 0.0
        """How far it is from where the commands should have taken it (m)."""
        self._stall_at: tuple[float, float, str] | None = None

    def reset(self) -> None:
        """Start afresh: the next update (and the next stall) is where progress is measured from."""
        self.idle_s, self._anchor = 0.0, None
        self._expected, self.commanded_m, self.moved_m, self.short_m, self._stall_at = (0.0, 0.0), 0.0, 0.0, 0.0, None

    def rebase(self, remaining: float) -> None:
        """The route changed (a replan): measure route progress from `remaining` on, keep the time."""
        if self._anchor is not None:
            self._anchor = (self._anchor[0], self._anchor[1], remaining)

    def update(self, dt: float, x: float, y: float, remaining: float) -> bool:
        """Add `dt` s of driving at (x, y) with `remaining` m to go; True once idle_s >= window_s."""
        cfg, a = self.config, self._anchor
        if a is not None:
            gained = a[2] - remaining if math.isfinite(a[2]) and math.isfinite(remaining) else 0.0
            if math.hypot(x - a[0], y - a[1]) < cfg.min_pose_progress_m and gained < cfg.min_route_progress_m:
                self.idle_s += dt
                return self.idle_s >= cfg.window_s
        self.idle_s, self._anchor = 0.0, (x, y, remaining)
        return False

    def stall(self, dt: float, x: float, y: float, yaw: float, velocity: float, frame: str = "pose") -> bool:
        """Add `dt` s of driving at (x, y), heading `yaw`, under the sent `velocity` (m/s, along the
        heading); True once the robot is elevator_stall_m from where the commands since it last moved
        min_pose_progress_m should have taken it (never when elevator_stall_m is 0). Standing
        (|velocity| < elevator_min_speed) asks for nothing, so waiting and riding never stall; a robot
        that moves as commanded (turning round in the cabin included) is off only by its lag. `frame`
        names where the pose is measured (`odom`: the robot's odometry, `pose`: the estimate); a
        change of frame starts afresh."""
        cfg, a = self.config, self._stall_at
        if cfg.elevator_stall_m <= 0:
            return False
        moved = math.inf if a is None or a[2] != frame else math.hypot(x - a[0], y - a[1])
        if moved >= cfg.min_pose_progress_m:
            self._expected, self.commanded_m, self.moved_m, self.short_m = (0.0, 0.0), 0.0, 0.0, 0.0
            self._stall_at = (x, y, frame)
            return False
        if math.isfinite(velocity) and math.isfinite(yaw) and abs(velocity) >= cfg.elevator_min_speed:
            ex, ey = self._expected
            self._expected = (ex + velocity * dt * math.cos(yaw), ey + velocity * dt * math.sin(yaw))
        (ex, ey), (ax, ay) = self._expected, (x - a[0], y - a[1])
        self.commanded_m, self.moved_m, self.short_m = math.hypot(ex, ey), moved, math.hypot(ex - ax, ey - ay)
        return self.short_m >= cfg.elevator_stall_m


class Recovery:
    """Back up, then rotate, then hand back; counts attempts since the robot was last free.

    `start` begins the next attempt (False once max_attempts are used: give up); `step` returns the
    current phase's (velocity, yaw_rate), None once the sequence is done.
    """

    def __init__(self, config: RecoveryConfig) -> None:
        self.config = config
        self.attempts = 0
        self.phase: str | None = None
        self._stuck_at: tuple[float, float, float] | None = None
        self._t = self._yaw = self._turned = self._angle = 0.0
        self._from = (0.0, 0.0)
        self._dir = 1.0
        self._toward = False

    def start(self, x: float, y: float, yaw: float, remaining: float, toward_route: bool = False) -> bool:
        """Begin attempt `attempts + 1` at this pose; False (nothing begun) when none is left.
        `toward_route` (take-elevator): the rotation only turns toward the route's bearing (none when
        the robot faces it or the bearing is unknown), never to either side in turn."""
        if self.attempts >= self.config.max_attempts:
            return False
        self.attempts += 1
        self._stuck_at = (x, y, remaining)
        self._toward = toward_route
        self._begin("backing up", x, y, yaw)
        return True

    def _begin(self, phase: str, x: float, y: float, yaw: float) -> None:
        self.phase, self._t, self._from, self._yaw, self._turned = phase, 0.0, (x, y), yaw, 0.0

    def step(self, dt: float, x: float, y: float, yaw: float, err: float | None) -> tuple[float, float] | None:
        """The command for `dt` more seconds at this pose; `err`: heading error to the route (None: unknown)."""
        cfg = self.config
        self._t += dt
        if self.phase == "backing up":
            limit = cfg.backup_m / cfg.backup_speed * 1.5 + 0.5  # blocked behind too: give up the back-up
            if math.hypot(x - self._from[0], y - self._from[1]) < cfg.backup_m and self._t < limit:
                return (-cfg.backup_speed, 0.0)
            self._begin("rotating", x, y, yaw)
            rot = math.radians(cfg.rotate_deg)
            if self._toward:  # take-elevator: square up to the route (the door), never turn away from it
                self._dir, self._angle = (1.0, 0.0) if err is None else (math.copysign(1.0, err), min(rot, abs(err)))
            elif err is not None and abs(err) >= rot / 2:
                self._dir, self._angle = math.copysign(1.0, err), min(rot, abs(err))
            else:  # roughly facing the route yet blocked: try either side in turn
                self._dir, self._angle = (1.0 if self.attempts % 2 else -1.0), rot
        if self.phase == "rotating":
            self._turned += wrap(yaw - self._yaw)
            self._yaw = yaw
            limit = self._angle / cfg.rotate_rate * 1.5 + 0.5
            if abs(self._turned) < self._angle and self._t < limit:
                return (0.0, self._dir * cfg.rotate_rate)
        self.phase = None
        return None

    def rebase(self, remaining: float) -> None:
        """The route changed (a replan): measure being free along it from `remaining` on."""
        if self._stuck_at is not None:
            self._stuck_at = (self._stuck_at[0], self._stuck_at[1], remaining)

    def check_free(self, x: float, y: float, remaining: float) -> bool:
        """Restart the attempt count once the robot is free_m from where it was last stuck; True then."""
        if self._stuck_at is None or self.attempts == 0:
            return False
        sx, sy, srem = self._stuck_at
        gained = srem - remaining if math.isfinite(srem) and math.isfinite(remaining) else 0.0
        if math.hypot(x - sx, y - sy) < self.config.free_m and gained < self.config.free_m:
            return False
        self.attempts, self._stuck_at = 0, None
        return True


class TurnInPlace:
    """Yaw rate toward the route's bearing, zero forward speed, until within tolerance (or the timeout).

    The direction chosen at the start (the shorter way) is kept while the error exceeds 90 degrees, so
    estimate jitter around 180 degrees cannot make the turn dither."""

    def __init__(self, config: TurnConfig) -> None:
        self.config = config
        self.ended = ""
        self._t = 0.0
        self._dir = 1.0

    def wanted(self, err: float | None) -> bool:
        """Whether the heading error `err` (rad; None: unknown) asks for a turn."""
        return self.config.enabled and err is not None and abs(err) > math.radians(self.config.trigger_deg)

    def start(self, err: float) -> tuple[float, float]:
        """Begin a turn for the heading error `err` (rad); its first command."""
        self._t, self.ended, self._dir = 0.0, "", math.copysign(1.0, err)
        return (0.0, self._dir * self.config.yaw_rate)

    def step(self, dt: float, err: float | None) -> tuple[float, float] | None:
        """The command for `dt` more seconds; None once aligned, timed out or the error is unknown."""
        cfg = self.config
        self._t += dt
        if err is None:
            self.ended = "the route's bearing or the pose is unknown"
        elif abs(err) <= math.radians(cfg.tolerance_deg):
            self.ended = f"aligned with the route ({math.degrees(err):+.0f} deg)"
        elif self._t >= cfg.timeout_s:
            self.ended = f"timed out after {self._t:.0f} s, {math.degrees(err):+.0f} deg off"
            log.warning("behaviours: turn in place %s", self.ended)
        else:
            way = self._dir if abs(err) > math.pi / 2 else math.copysign(1.0, err)
            return (0.0, way * cfg.yaw_rate)
        return None


__all__ = ["BehaviorConfig", "ProgressMonitor", "Recovery", "RecoveryConfig", "TurnConfig", "TurnInPlace",
           "wrap"]
