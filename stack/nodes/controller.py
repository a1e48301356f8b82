"""The controller node: camera frames + the planner's intention in, `Command(source="controller")` out.

The core runs the policy on every frame while a fresh intention says where to
go; with no intention (no goal, planner gone: older than `intention_timeout_s`)
it publishes nothing, so the supervisor's watchdog stops the robot; once
arrived it publishes zero commands. The policy's memory is reset when a new
route starts.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

from stack import messages as m
from stack.bus import Bus, DropCounter
from stack.modes import Mode
from stack.nodes.common import NodeAdapter

log = logging.getLogger(__name__)
SOURCE = "controller"


@dataclass(frozen=True)
class ControllerNodeConfig:
    """`intention_timeout_s`: an intention older than this (wall clock) no longer drives; `source`: our identity."""

    intention_timeout_s: float = 1.0
    source: str = SOURCE

    def __post_init__(self) -> None:
        if not (math.isfinite(self.intention_timeout_s) and self.intention_timeout_s > 0):
            raise ValueError(f"ControllerNodeConfig.intention_timeout_s must be > 0, got {self.intention_timeout_s!r}")


class ControllerCore:
    """Policy wrapper: `policy.step(image (H, W, 3) uint8, mode) -> Command-like`, `policy.reset()`."""

    def __init__(self, policy: Any, config: ControllerNodeConfig | None = None,
                 drops: DropCounter | None = None) -> None:
        self.policy, self.config = policy, config or ControllerNodeConfig()
        self.drops = drops or DropCounter("controller")
        self.intention: m.Intention | None = None
        self._intention_wall: float = -math.inf
        self.steps = 0
        self.model_time_s: list[float] = []

    def on_intention(self, msg: m.Intention, now_wall: float | None = None) -> None:
        if self.intention is None or (self.intention.arrived and not msg.arrived) or msg.replans < self.intention.replans:
            self.policy.reset()
        self.intention = msg
        self._intention_wall = time.time() if now_wall is None else now_wall

    def mode(self, now_wall: float) -> Mode | None:
        it = self.intention
        if it is None or now_wall - self._intention_wall > self.config.intention_timeout_s:
            return None
        return it.mode

    def on_frame(self, msg: m.Frame, now_wall: float | None = None) -> m.Command | None:
        """The command for this frame, or None (no fresh intention)."""
        now_wall = time.time() if now_wall is None else now_wall
        mode = self.mode(now_wall)
        if mode is None:
            return None
        if self.intention is not None and self.intention.arrived:
            return m.Command(msg.stamp, 0, self.config.source, 0.0, 0.0)
        t0 = time.perf_counter()
        out = self.policy.step(msg.image, mode)
        self.model_time_s.append(time.perf_counter() - t0)
        if len(self.model_time_s) > 10_000:
            del self.model_time_s[:5_000]
        self.steps += 1
        v, w = float(out.velocity), float(out.yaw_rate)
        vs, ws = float(getattr(out, "velocity_std", 0.0)), float(getattr(out, "yaw_rate_std", 0.0))
        # stamped with the frame's time: the supervisor judges the age of what the command is based on
        return m.Command(msg.stamp, 0, self.config.source, v, w, vs, ws)


class ControllerNode(NodeAdapter):
    """Subscribes camera/rgb and intention; publishes cmd/<source>. Frames are processed newest-first:
    a frame that arrives while the model runs replaces any waiting one (no queue build-up)."""

    name = "controller"

    def __init__(self, bus: Bus, core: ControllerCore) -> None:
        super().__init__(bus)
        self.core = core
        self.core.drops = self.drops
        self._pending: m.Frame | None = None
        self._busy = False
        self.skipped = 0

    def start(self) -> ControllerNode:
        self.pub = self.bus.publisher(self.keys.cmd(self.core.config.source))
        self.bus.subscribe(self.keys.intention, m.Intention, self._on_intention, drops=self.drops)
        self.bus.subscribe(self.keys.camera_rgb, m.Frame, self._on_frame, drops=self.drops, max_age_s=0.5)
        return self

    def _on_intention(self, msg: m.Intention) -> None:
        with self.lock:
            self.core.on_intention(msg)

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
