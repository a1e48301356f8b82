"""The behaviour arbiter in front of the controller's policy: turn in place, recovery, or the controller.

See `stack.runtime.behaviors` for what each behaviour does and when; this module decides between them on
every frame and keeps their state and events. Pure: no bus, no threads, the caller's monotonic `now`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from core.modes import Mode
from stack.runtime.behaviors import BehaviorConfig, ProgressMonitor, Recovery, TurnInPlace, wrap

log = logging.getLogger(__name__)

IDLE, DRIVING, TURNING, RECOVERING, STUCK = "idle", "driving", "turning", "recovering", "stuck"
STATES = (IDLE, DRIVING, TURNING, RECOVERING, STUCK)
MAX_EVENTS = 100
"""The event list of a route keeps the latest this many."""


@dataclass(frozen=True)
class BehaviorEvent:
    """One behaviour that took over: `t` (the caller's clock), `kind` (`turn`, `recovery`, `stuck`), why."""

    t: float
    kind: str
    reason: str

    def label(self, t0: float = 0.0) -> str:
        """`kind@T` with T = t - t0 in seconds, e.g. `recovery@46.8s`."""
        return f"{self.kind}@{self.t - t0:.1f}s"


@dataclass(frozen=True)
class Snapshot:
    """What the arbiter is doing: state (one of STATES), reason, recoveries since last free, events."""

    state: str
    reason: str
    attempts: int
    events: tuple[BehaviorEvent, ...]


class Arbiter:
    """Who drives now: a turn in place, a recovery, or the controller (when and how: `stack.runtime.behaviors`).

    Inputs: `on_pose`, `on_route`, `on_supervisor`, `on_odom`, `on_command`, `idle`; output:
    `command(now, mode)` on every frame, `take_fresh_memory()` (the policy should start afresh),
    `snapshot()`.
    """

    def __init__(self, config: BehaviorConfig | None = None) -> None:
        self.config = config or BehaviorConfig()
        self.turn = TurnInPlace(self.config.turn)
        self.monitor = ProgressMonitor(self.config.recovery)
        self.recovery = Recovery(self.config.recovery)
        self.state, self.reason = IDLE, "no route yet"
        self.events: list[BehaviorEvent] = []
        """The events of the current route (the latest MAX_EVENTS)."""
        self.history: list[BehaviorEvent] = []
        """Every event since this arbiter was made, across routes (the latest 10 * MAX_EVENTS)."""
        self._pose: tuple[float, float, float, float] | None = None  # x, y, yaw, received at
        self._route: tuple[int, int, float, float] | None = None  # epoch, replans, route_yaw, remaining
        self._sup: tuple[bool, float, float] | None = None  # executing, as of, the velocity sent
        self._sent_v = 0.0  # the velocity we last commanded (when no supervisor state says what was sent)
        self._odom: tuple[float, float, float, float] | None = None  # x, y, yaw (odometry frame), received at
        self._in_elevator = False
        self._elevator_s = 0.0  # driving time of the current take-elevator maneuver
        self._epoch: int | None = None
        self._replans = 0
        self._check = False
        self._behind_s = 0.0
        self._last_now: float | None = None
        self._fresh = False

    # ------------------------------------------------------------------ inputs
    def on_pose(self, x: float, y: float, yaw: float, now: float, lost: bool = False) -> None:
        """The latest pose estimate (received at `now`); a lost or non-finite one is unknown."""
        ok = not lost and all(isinstance(v, int | float) and math.isfinite(v) for v in (x, y, yaw))
        self._pose = (float(x), float(y), float(yaw), float(now)) if ok else None

    def on_route(self, epoch: int, replans: int, route_yaw: float, remaining: float) -> None:
        """The route now: `epoch` changes with every new route, `replans` counts its replans, `route_yaw`
        is its bearing ahead of the robot (rad; NaN: unknown), `remaining` the metres to go."""
        self._route = (int(epoch), int(replans), float(route_yaw), float(remaining))

    def on_supervisor(self, executing: bool, now: float, velocity: float = 0.0) -> None:
        """Whether the supervisor executes our commands (state active on our source), as of `now`, and
        the velocity (m/s) it sent the robot then."""
        self._sup = (bool(executing), float(now), float(velocity))

    def on_odom(self, x: float, y: float, yaw: float, now: float) -> None:
        """The robot's odometry pose (its own frame, received at `now`): how far the body moved, for
        the stall watch in take-elevator (the estimate also moves with fixes while the robot stands)."""
        ok = all(isinstance(v, int | float) and math.isfinite(v) for v in (x, y, yaw))
        self._odom = (float(x), float(y), float(yaw), float(now)) if ok else None

    def on_command(self, velocity: float) -> None:
        """The velocity we commanded (policy or behaviour); what was sent, until a supervisor state says."""
        self._sent_v = float(velocity)

    def idle(self, reason: str) -> None:
        """Not driving now (no fresh intention, arrived); a `stuck` state stays."""
        if self.state != STUCK:
            self.state, self.reason = IDLE, reason
        self._last_now = None

    def take_fresh_memory(self) -> bool:
        """True once after a behaviour handed the robot back to the controller."""
        fresh, self._fresh = self._fresh, False
        return fresh

    def heading_error(self, now: float) -> float | None:
        """Route bearing minus the pose's yaw (rad, + = the route is to the left); None if unknown."""
        pose, route = self._fresh_pose(now), self._route
        if pose is None or route is None or not math.isfinite(route[2]):
            return None
        return wrap(route[2] - pose[2])

    def _fresh_pose(self, now: float) -> tuple[float, float, float, float] | None:
        p = self._pose
        return p if p is not None and now - p[3] <= self.config.pose_timeout_s else None

    def _executing(self, now: float) -> bool:
        s = self._sup
        return s is None or (s[0] and now - s[1] <= self.config.supervisor_timeout_s)

    def _sent_velocity(self) -> float:
        """The velocity the robot was last sent: the supervisor's, else (no supervisor state) our command."""
        s = self._sup
        return self._sent_v if s is None else s[2]

    # ------------------------------------------------------------------ decision
    def command(self, now: float, mode: Mode | int) -> tuple[float, float] | None:
        """The (velocity, yaw_rate) a behaviour commands now, or None: the controller drives."""
        last, self._last_now = self._last_now, now
        dt = 0.0 if last is None else min(max(now - last, 0.0), self.config.max_step_s)
        dt = dt if self._executing(now) else 0.0
        self._follow_route()
        if self.state == STUCK:
            return (0.0, 0.0)
        if self.state == IDLE:
            self._drive("resumed")
            self._check = True
        mode = Mode.parse(mode)
        elevator = mode == Mode.TAKE_ELEVATOR
        if elevator != self._in_elevator:  # in and out of take-elevator: each has its own progress measure
            self._in_elevator, self._elevator_s = elevator, 0.0
            self.monitor.reset()
        if elevator:
            self._elevator_s += dt
            limit = self.config.recovery.elevator_timeout_s
            if self.config.recovery.enabled and 0 < limit <= self._elevator_s:
                return self._give_up(now, f"take-elevator unfinished after {self._elevator_s:.0f} s of driving "
                                          f"(elevator_timeout_s {limit:g})")
        err, pose = self.heading_error(now), self._fresh_pose(now)
        if self.state == TURNING:
            out = None if elevator else self.turn.step(dt, err)
            if out is not None:
                return out
            if elevator:
                self.turn.ended = "take-elevator began"
            self._drive(f"turn ended: {self.turn.ended}")
        if self.state == RECOVERING:
            out = None if pose is None else self.recovery.step(dt, pose[0], pose[1], pose[2], err)
            if out is not None:
                return out
            if not elevator and self.turn.wanted(err):
                return self._start_turn(now, err, "a dead end: the route lies behind after the recovery")
            self._drive("recovery done" if pose is not None else "recovery ended: the pose estimate is unknown")
        route = self._route
        if pose is None or route is None:
            return None
        if elevator:
            self._check, self._behind_s = False, 0.0
            return self._watch_elevator(now, dt, pose, route[3], err) if self.config.recovery.enabled else None
        if self._check:
            self._check = False
            if self.turn.wanted(err):
                return self._start_turn(now, err, "the route starts behind the robot")
        if mode == Mode.GO_FORWARD and self.config.turn.recheck_s > 0 and self.turn.wanted(err):
            self._behind_s += dt
            if self._behind_s >= self.config.turn.recheck_s:
                return self._start_turn(now, err, f"the route has been behind the robot for {self._behind_s:.1f} s")
        else:
            self._behind_s = 0.0
        return self._watch_progress(now, dt, pose, route[3], err) if self.config.recovery.enabled else None

    def _watch_progress(self, now: float, dt: float, pose, remaining: float, err: float | None):
        x, y, _, _ = pose
        if self.recovery.check_free(x, y, remaining):
            log.info("behaviours: the robot is free again; recovery attempts restart")
        if not self.monitor.update(dt, x, y, remaining):
            return None
        return self._recover(now, pose, remaining, err, f"no progress for {self.monitor.idle_s:.1f} s")

    def _watch_elevator(self, now: float, dt: float, pose, remaining: float, err: float | None):
        """take-elevator: no time window (waiting and riding stand still); a stall (commands that
        should have moved the robot did not) recovers (`command` gives up past elevator_timeout_s)."""
        x, y, yaw, _ = pose
        if self.recovery.check_free(x, y, remaining):
            log.info("behaviours: the robot is free again; recovery attempts restart")
        odo = self._odom
        if odo is not None and now - odo[3] <= self.config.pose_timeout_s:  # the body's own motion
            stalled = self.monitor.stall(dt, odo[0], odo[1], odo[2], self._sent_velocity(), "odom")
        else:
            stalled = self.monitor.stall(dt, x, y, yaw, self._sent_velocity(), "pose")
        if not stalled:
            return None
        mon = self.monitor
        why = (f"take-elevator: the commands would have moved the robot {mon.commanded_m:.2f} m, it moved "
               f"{mon.moved_m:.2f} m and is {mon.short_m:.2f} m short (pressing into something)")
        return self._recover(now, pose, remaining, err, why, toward_route=True)

    def _recover(self, now: float, pose, remaining: float, err: float | None, why: str,
                 toward_route: bool = False):
        x, y, yaw, _ = pose
        self.monitor.reset()
        if not self.recovery.start(x, y, yaw, remaining, toward_route=toward_route):
            return self._give_up(now, f"{why} after {self.recovery.attempts} recoveries")
        self.state, self.reason = RECOVERING, why
        self._event(now, "recovery", f"attempt {self.recovery.attempts}/{self.config.recovery.max_attempts}: {why}")
        out = self.recovery.step(0.0, x, y, yaw, err)
        if out is not None:
            return out
        self._drive("recovery done")
        return None

    def _give_up(self, now: float, why: str) -> tuple[float, float]:
        self.state = STUCK
        self.reason = f"{why}; stopped (a new goal starts again)"
        self._event(now, "stuck", self.reason)
        log.warning("behaviours: gave up: %s", self.reason)
        return (0.0, 0.0)

    def _follow_route(self) -> None:
        route = self._route
        if route is None:
            return
        epoch, replans, _, remaining = route
        if epoch != self._epoch:  # a new route: everything starts again
            self._epoch, self._replans = epoch, replans
            self.monitor.reset()
            self.recovery = Recovery(self.config.recovery)
            self.events.clear()
            self._elevator_s = 0.0
            self.state, self.reason = DRIVING, "the controller drives"
            self._check, self._behind_s, self._fresh = True, 0.0, False
        elif replans != self._replans:
            self._replans = replans
            self.monitor.rebase(remaining)
            self.recovery.rebase(remaining)
            self._check = True

    def _start_turn(self, now: float, err: float, why: str) -> tuple[float, float]:
        self.state = TURNING
        self.reason = f"turning in place toward the route: {why} ({math.degrees(err):+.0f} deg)"
        self._event(now, "turn", f"{why} ({math.degrees(err):+.0f} deg)")
        return self.turn.start(err)

    def _drive(self, why: str) -> None:
        if self.state in (TURNING, RECOVERING):
            self._fresh = True
            log.info("behaviours: %s; the controller drives", why)
        self.state, self.reason = DRIVING, "the controller drives"
        self.monitor.reset()
        self._behind_s = 0.0

    def _event(self, now: float, kind: str, reason: str) -> None:
        event = BehaviorEvent(now, kind, reason)
        self.events.append(event)
        del self.events[:-MAX_EVENTS]
        self.history.append(event)
        del self.history[:-10 * MAX_EVENTS]
        if kind != "stuck":
            log.info("behaviours: %s: %s", kind, reason)

    def snapshot(self) -> Snapshot:
        """The state, its reason (with the recovery's phase, or how long take-elevator has lasted), the
        attempts and every event of this route."""
        reason = self.reason
        if self.state == RECOVERING:
            n, of = self.recovery.attempts, self.config.recovery.max_attempts
            reason = f"recovery {n}/{of}: {self.recovery.phase or 'done'} ({self.reason})"
        elif self.state == DRIVING and self._in_elevator:
            cfg = self.config.recovery
            limit = f" of {cfg.elevator_timeout_s:g}" if cfg.enabled and cfg.elevator_timeout_s > 0 else ""
            reason = f"{reason} (take-elevator for {self._elevator_s:.0f} s{limit})"
        return Snapshot(self.state, reason, self.recovery.attempts, tuple(self.events))


__all__ = ["STATES", "Arbiter", "BehaviorEvent", "Snapshot"]
