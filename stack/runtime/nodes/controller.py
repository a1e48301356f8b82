"""The controller node: camera frames + the planner's intention (+ pose, odometry, supervisor state) in,
`Command(source="controller")` and `BehaviorState` out.

The core runs the policy while a fresh intention says where to go, at the
rate it was trained at: on every `round(frame_hz / policy.step_hz)`-th frame
(a policy trained at 7.5 Hz on a 15 Hz camera steps on every 2nd frame; the
held command is re-sent, with the new frame's stamp, on the others; a mode
change steps at once); with no intention (no goal, planner gone: older than `intention_timeout_s`)
it publishes nothing, so the supervisor's watchdog stops the robot; once
arrived it publishes zero commands. The policy's memory is reset when a new
route starts.

In front of the policy sits the behaviour arbiter (`stack.runtime.arbiter.Arbiter`, `stack.runtime.behaviors`):
a route that starts behind the robot begins with a turn in place, and a robot that makes no
progress backs up, rotates and retries, then gives up (`stuck`, zero commands). Their commands are
ordinary `cmd/controller` commands, so the supervisor gates them like the policy's; while one
drives, the policy does not step, and it starts with a fresh memory when the robot is handed back.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

from core.config import ConfigError
from core.modes import Mode
from core.protocols import Policy
from stack.runtime import messages as m
from stack.runtime.arbiter import Arbiter
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.bus import Bus, DropCounter
from stack.runtime.nodes.common import NodeAdapter

log = logging.getLogger(__name__)
SOURCE = "controller"


@dataclass(frozen=True)
class ControllerNodeConfig:
    """`intention_timeout_s`: an intention received longer ago than this (monotonic clock) no longer drives; `source`: our identity;
    `frame_hz`: the camera's frame rate (with the policy's `step_hz` it sets how often the policy steps);
    `behaviors`: turn in place and recovery (`BehaviorConfig.off()`: the policy alone)."""

    intention_timeout_s: float = 1.0
    source: str = SOURCE
    frame_hz: float = 15.0
    behaviors: BehaviorConfig = field(default_factory=BehaviorConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.behaviors, BehaviorConfig):
            raise ConfigError(f"ControllerNodeConfig.behaviors must be a BehaviorConfig, got {self.behaviors!r}")
        if not (math.isfinite(self.frame_hz) and self.frame_hz > 0):
            raise ConfigError(f"ControllerNodeConfig.frame_hz must be > 0, got {self.frame_hz!r}")
        if not (math.isfinite(self.intention_timeout_s) and self.intention_timeout_s > 0):
            raise ConfigError(f"ControllerNodeConfig.intention_timeout_s must be > 0, got {self.intention_timeout_s!r}")


class ControllerCore:
    """Policy wrapper: `policy.step(image (H, W, 3) uint8, mode) -> Command-like`, `policy.reset()`
    (`core.protocols.Policy`); `behaviors` (an Arbiter) may drive instead (turn in place, recovery)."""

    def __init__(self, policy: Policy, config: ControllerNodeConfig | None = None,
                 drops: DropCounter | None = None) -> None:
        self.policy, self.config = policy, config or ControllerNodeConfig()
        self.drops = drops or DropCounter("controller")
        self.intention: m.Intention | None = None
        self._intention_wall: float = -math.inf
        self.steps = 0
        self.model_time_s: list[float] = []
        step_hz = getattr(policy, "step_hz", None)
        ok = isinstance(step_hz, int | float) and math.isfinite(step_hz) and step_hz > 0
        self.every = max(1, round(self.config.frame_hz / step_hz)) if ok else 1
        """The policy steps on every `every`-th driving frame (1 when the policy has no `step_hz`)."""
        self._frames = 0
        self._held: tuple[Mode, float, float, float, float] | None = None
        self.behaviors = Arbiter(self.config.behaviors)
        self.route_epoch = 0
        """Counts the routes started (a new goal, a new tracker): the arbiter starts again on each."""

    def on_intention(self, msg: m.Intention, now_wall: float | None = None) -> bool:
        # `now_wall` (here and in `on_frame`, `mode`): the receipt time, on one clock for all three
        # calls; the default is time.monotonic() (the intention timeout is a watchdog); the lockstep
        # stack passes its simulated time.
        """Take a new intention; False (dropped, counted) when its route numbers are not finite
        (only `dist_to_maneuver_m` may be +inf: no maneuver ahead)."""
        finite = (msg.dist_remaining_m, msg.eta_s, msg.off_route_m)
        if math.isnan(msg.dist_to_maneuver_m) or not all(math.isfinite(v) for v in finite):
            self.drops.drop("intention", f"intention seq {msg.seq} carries non-finite route numbers")
            return False
        prev = self.intention
        if (prev is None or (prev.arrived and not msg.arrived) or msg.replans < prev.replans
                or msg.goal_id != prev.goal_id):
            self.policy.reset()
            self._frames, self._held = 0, None
            self.route_epoch += 1
        self.intention = msg
        self._intention_wall = time.monotonic() if now_wall is None else now_wall
        self.behaviors.on_route(self.route_epoch, msg.replans, msg.route_yaw, msg.dist_remaining_m)
        return True

    def on_pose(self, msg: m.PoseEstimate, now_wall: float | None = None) -> None:
        """Take the latest pose estimate (for the behaviours: heading error, progress)."""
        now = time.monotonic() if now_wall is None else now_wall
        self.behaviors.on_pose(msg.x, msg.y, msg.yaw, now, lost=msg.lost)

    def on_odom(self, msg: m.Odometry, now_wall: float | None = None) -> None:
        """Take the robot's odometry: how far the body moved (the stall watch in take-elevator)."""
        now = time.monotonic() if now_wall is None else now_wall
        self.behaviors.on_odom(msg.x, msg.y, msg.yaw, now)

    def on_supervisor(self, msg: m.SupervisorState, now_wall: float | None = None) -> None:
        """Take the supervisor's state: behaviour timers run only while it executes our commands; the
        velocity it sent the robot tells a stall in take-elevator (commanded motion, no displacement)."""
        now = time.monotonic() if now_wall is None else now_wall
        self.behaviors.on_supervisor(msg.state == "active" and msg.active_source == self.config.source, now,
                                     msg.velocity)

    def behavior_state(self, now_wall: float, now: float | None = None) -> m.BehaviorState:
        """The behaviours' state stamped `now_wall`; event times (this core's clock, whose present is
        `now`, default time.monotonic()) become wall-clock stamps."""
        now = time.monotonic() if now is None else now
        snap = self.behaviors.snapshot()
        events = tuple((now_wall - (now - e.t), e.kind, e.reason) for e in snap.events)
        return m.BehaviorState(now_wall, 0, snap.state, snap.reason, snap.attempts, events)

    def mode(self, now_wall: float) -> Mode | None:
        it = self.intention
        if it is None or now_wall - self._intention_wall > self.config.intention_timeout_s:
            return None
        return it.mode

    def on_frame(self, msg: m.Frame, now_wall: float | None = None) -> m.Command | None:
        """The command for this frame, or None (no fresh intention)."""
        now_wall = time.monotonic() if now_wall is None else now_wall
        mode = self.mode(now_wall)
        if mode is None:
            self.behaviors.idle("no fresh intention")
            return None
        if self.intention is not None and self.intention.arrived:
            self.behaviors.idle("arrived")
            return m.Command(msg.stamp, 0, self.config.source, 0.0, 0.0)
        behavior = self.behaviors.command(now_wall, mode)
        if behavior is not None:  # a behaviour drives: the policy waits
            self._frames, self._held = 0, None
            self.behaviors.on_command(behavior[0])
            return m.Command(msg.stamp, 0, self.config.source, behavior[0], behavior[1])
        if self.behaviors.take_fresh_memory():
            self.policy.reset()
        held = self._held
        self._frames += 1
        if held is not None and held[0] == mode and (self._frames - 1) % self.every != 0:
            _, v, w, vs, ws = held  # between policy steps: the held command, stamped with this frame
            self.behaviors.on_command(v)
            return m.Command(msg.stamp, 0, self.config.source, v, w, vs, ws)
        self._frames = 1
        t0 = time.perf_counter()
        out = self.policy.step(msg.image, mode)
        self.model_time_s.append(time.perf_counter() - t0)
        if len(self.model_time_s) > 10_000:
            del self.model_time_s[:5_000]
        self.steps += 1
        v, w = float(out.velocity), float(out.yaw_rate)
        vs, ws = float(getattr(out, "velocity_std", 0.0)), float(getattr(out, "yaw_rate_std", 0.0))
        self._held = (mode, v, w, vs, ws)
        self.behaviors.on_command(v)
        # stamped with the frame's time: the supervisor judges the age of what the command is based on
        return m.Command(msg.stamp, 0, self.config.source, v, w, vs, ws)


class ControllerNode(NodeAdapter):
    """Subscribes camera/rgb, intention, pose, odom and supervisor/state; publishes cmd/<source>, and
    controller/state (`BehaviorState`) every `state_period_s`. Frames are processed newest-first:
    a frame that arrives while the model runs replaces any waiting one (no queue build-up)."""

    name = "controller"

    def __init__(self, bus: Bus, core: ControllerCore, state_period_s: float = 0.5) -> None:
        super().__init__(bus)
        self.state_period_s = state_period_s
        self.core = core
        self.core.drops = self.drops
        self._pending: m.Frame | None = None
        self._busy = False
        self.skipped = 0

    def start(self) -> ControllerNode:
        self.pub = self.bus.publisher(self.keys.cmd(self.core.config.source))
        self.bus.subscribe(self.keys.intention, m.Intention, self._on_intention, drops=self.drops)
        self.bus.subscribe(self.keys.camera_rgb, m.Frame, self._on_frame, drops=self.drops, max_age_s=0.5)
        self.bus.subscribe(self.keys.pose, m.PoseEstimate, self._on_pose, drops=self.drops)
        self.bus.subscribe(self.keys.odom, m.Odometry, self._on_odom, drops=self.drops)
        self.bus.subscribe(self.keys.supervisor_state, m.SupervisorState, self._on_supervisor, drops=self.drops)
        self.pub_state = self.bus.publisher(self.keys.controller_state)
        self.every(self.state_period_s, self._publish_state)
        return self

    def _on_intention(self, msg: m.Intention) -> None:
        with self.lock:
            self.core.on_intention(msg)

    def _on_pose(self, msg: m.PoseEstimate) -> None:
        with self.lock:
            self.core.on_pose(msg)

    def _on_odom(self, msg: m.Odometry) -> None:
        with self.lock:
            self.core.on_odom(msg)

    def _on_supervisor(self, msg: m.SupervisorState) -> None:
        with self.lock:
            self.core.on_supervisor(msg)

    def _publish_state(self, now: float) -> None:
        if self.closed:
            return
        with self.lock:
            state = self.core.behavior_state(time.time(), now)
        self.pub_state.put(state)

    def _on_frame(self, msg: m.Frame) -> None:
        with self.lock:
            if self._busy:
                if self._pending is not None:
                    self.skipped += 1
                self._pending = msg
                return
            self._busy = True
        try:
            while msg is not None and not self.closed:
                cmd = self.core.on_frame(msg)
                if cmd is not None:
                    self.pub.put(cmd)
                with self.lock:
                    msg, self._pending = self._pending, None
        finally:
            with self.lock:
                self._busy = False
