"""The supervisor node: every command source in, `SafeCommand` out, to the robot and on the bus.

Wraps `supervisor.Supervisor` (the gate) and a robot backend. It listens only
to the keys of the command sources the gate is configured with
(`cmd/controller`, `cmd/teleop`, never `cmd/*`), and drops a command whose
`source` field differs from its key. At every tick (`rate_hz`, default 20) it
sends the gated command to the robot with an end time at most `send_duration_s`
ahead and never later than the followed command's stamp plus the gate's
`command_timeout_s` (`Supervisor.expires_at`): the robot stops by itself if the
supervisor dies or stalls, within the staleness limit of the last command's
stamp. It publishes the command on `cmd/safe` together with `supervisor/state`.
A backend call that fails latches a `robot` fault (stop). Stamps are wall-clock on the wire; they are converted
to this process's monotonic clock, age preserved, before the gate sees them.

On an authenticated bus every command and `supervisor/control` request comes with its verified
sender; the access policy (`stack.runtime.access.AccessPolicy`) refuses a command on `cmd/controller`
that the controller did not sign, on `cmd/teleop` that no operator signed, and releasing the
e-stop or resuming by anyone but an operator. Stopping (`estop`, `pause`) is honoured from anyone.
Each refusal is logged and counted in the published state (`refused:<what> from <sender>`).
"""

from __future__ import annotations

import contextlib
import logging
import time
from typing import TYPE_CHECKING

from core.protocols import VelocityBackend
from stack.runtime import messages as m
from stack.runtime.access import AccessPolicy, AccessRefusedError, Refusals
from stack.runtime.bus import Bus, DropCounter
from stack.runtime.busauth import Sender
from stack.runtime.nodes.common import NodeAdapter, wall_to_monotonic

if TYPE_CHECKING:
    from supervisor.core import Supervisor

log = logging.getLogger(__name__)


class SupervisorCore:
    """Gate + backend (`core.protocols.VelocityBackend`), without a bus. `backend` may be None (gate only:
    tests, replay)."""

    def __init__(self, supervisor: Supervisor, backend: VelocityBackend | None = None, send_duration_s: float = 0.5,
                 drops: DropCounter | None = None, monotonic: bool = True, policy: AccessPolicy | None = None) -> None:
        """`monotonic`: `tick`'s `now_mono` is `time.monotonic()` (the live node), so the backend is also
        given the command's expiry on that clock (`expires_at`); False for a simulated clock (lockstep).
        `policy`: who may send which command and request (checked when a sender is given)."""
        if not 0.0 < send_duration_s <= 0.6:
            raise ValueError(f"send_duration_s must be in (0, 0.6] (Spot's end-time guard), got {send_duration_s!r}")
        self.gate, self.backend, self.send_duration_s = supervisor, backend, send_duration_s
        self.monotonic = monotonic
        self.drops = drops or DropCounter("supervisor")
        self.last_out = (0.0, 0.0)
        self.moving_since: float | None = None
        self.backend_errors = 0
        self.policy = policy or AccessPolicy()
        self.refusals = Refusals("supervisor")

    @property
    def sources(self) -> tuple[str, ...]:
        cfg = self.gate.config
        return (*cfg.controller_sources, *cfg.teleop_sources)

    def on_command(self, key_source: str, msg: m.Command, now_mono: float, now_wall: float,
                   sender: Sender | None = None) -> bool:
        """Offer a command that arrived on `cmd/<key_source>` from `sender` (None: not checked)."""
        if msg.source != key_source:
            self.drops.drop("source_mismatch", f"command on cmd/{key_source} claims source {msg.source!r}")
            return False
        why = self.policy.command(key_source, sender)
        if why is not None:
            self.refusals.refuse(f"cmd/{key_source}", sender, why)
            return False
        stamp = wall_to_monotonic(msg.stamp, now_mono, now_wall)
        return bool(self.gate.on_command(msg.source, msg.velocity, msg.yaw_rate, stamp, now_mono,
                                         msg.velocity_std, msg.yaw_rate_std))

    def on_frame(self, msg: m.Frame, now_mono: float, now_wall: float) -> bool:
        return bool(self.gate.on_frame(min(now_mono, wall_to_monotonic(msg.stamp, now_mono, now_wall))))

    def on_pose(self, msg: m.PoseEstimate, now_mono: float, now_wall: float) -> bool:
        conf = 0.0 if msg.lost else msg.confidence
        return bool(self.gate.on_pose(conf, min(now_mono, wall_to_monotonic(msg.stamp, now_mono, now_wall))))

    def control(self, action: str, sender: Sender | None = None) -> None:
        """Operator action: `estop`, `release`, `pause`, `resume`; AccessRefusedError when `sender` may not."""
        actions = {"estop": self.gate.estop, "release": self.gate.release_estop, "pause": self.gate.pause,
                   "resume": self.gate.resume}
        if action not in actions:
            raise ValueError(f"unknown supervisor action {action!r}; valid: {', '.join(actions)}")
        why = self.policy.supervisor_action(action, sender)
        if why is not None:
            self.refusals.refuse(action, sender, why)
            raise AccessRefusedError(why)
        if action == "estop" and sender is not None:
            actions[action](f"requested {sender.describe()}")
            return
        actions[action]()

    def tick(self, now_mono: float, now_wall: float) -> tuple[m.SafeCommand, m.SupervisorState]:
        """Gate at `now_mono`, send to the robot, and the two messages to publish."""
        self._check_backend()
        out, state = self.gate.tick(now_mono)
        v, w = float(out.velocity), float(out.yaw_rate)
        if self.backend is not None:
            try:
                expires = getattr(self.gate, "expires_at", None)
                duration = self.send_duration_s if expires is None else min(self.send_duration_s, expires - now_mono)
                if (v == 0.0 and w == 0.0) or duration <= 0.0:
                    self.backend.stop()
                    v = w = 0.0
                elif self._send(v, w, duration, expires) is False:
                    raise RuntimeError("the robot refused the command")
            except Exception as err:  # any backend failure is a stop
                self.backend_errors += 1
                self.gate.fault("robot", f"{type(err).__name__}: {err}")
                self.stop_robot()
                v = w = 0.0
                out, state = self.gate.tick(now_mono)
        self.last_out = (v, w)
        if v != 0.0 or w != 0.0:
            self.moving_since = self.moving_since or now_mono
        else:
            self.moving_since = None
        counters = {k: int(c) for k, c in state.counters.items()}
        counters.update({f"dropped_{k}": int(c) for k, c in self.drops.snapshot().items()})
        counters["backend_errors"] = self.backend_errors
        counters.update(self.refusals.counters())
        status = getattr(state.state, "value", str(state.state))
        return (m.SafeCommand(now_wall, 0, v, w),
                m.SupervisorState(now_wall, 0, status, state.reason, state.active_source or "", v, w, counters))

    def _send(self, v: float, w: float, duration: float, expires: float | None):
        if self.monotonic and expires is not None:
            return self.backend.send_velocity(v, w, duration, expires_at=expires)
        return self.backend.send_velocity(v, w, duration)

    def _check_backend(self) -> None:
        """Latch a `robot` fault while the backend reports it cannot move (lease lost, e-stop, clock skew...)."""
        status = getattr(self.backend, "status", None)
        if not callable(status):
            return
        try:
            st = status()
        except Exception as err:  # a backend that cannot even say how it is: stop
            self.gate.fault("robot", f"status failed: {type(err).__name__}: {err}")
            return
        if getattr(st, "ok", True):
            self.gate.clear_fault("robot")
        else:
            self.gate.fault("robot", str(getattr(st, "reason", "backend not ok")))

    def stop_robot(self) -> None:
        """Stop the robot now (never raises)."""
        self.last_out = (0.0, 0.0)
        if self.backend is None:
            return
        try:
            self.backend.stop()
        except Exception:  # nothing more can be done from here; the end-time guard stops it
            log.error("supervisor: robot stop failed", exc_info=True)


class SupervisorNode(NodeAdapter):
    """Subscribes cmd/<each configured source>, camera/rgb and pose; publishes cmd/safe and
    supervisor/state at `rate_hz`; serves `supervisor/control` ({"action": "estop"|"release"|"pause"|"resume"})."""

    name = "supervisor"

    def __init__(self, bus: Bus, core: SupervisorCore, rate_hz: float = 20.0) -> None:
        super().__init__(bus)
        self.core, self.rate_hz = core, rate_hz
        self.core.drops = self.drops
        self.last_state: m.SupervisorState | None = None

    def start(self) -> SupervisorNode:
        self.pub_safe = self.bus.publisher(self.keys.cmd_safe)
        self.pub_state = self.bus.publisher(self.keys.supervisor_state)
        for source in self.core.sources:
            self.bus.subscribe(self.keys.cmd(source), m.Command, self._on_command(source), drops=self.drops,
                               max_age_s=None, with_sender=True)  # the gate judges command age itself, and says why
        self.bus.subscribe(self.keys.camera_rgb, m.Frame, self._on_frame, drops=self.drops, max_age_s=1.0)
        self.bus.subscribe(self.keys.pose, m.PoseEstimate, self._on_pose, drops=self.drops, max_age_s=2.0)
        self.bus.queryable(self.keys.supervisor_control, self._on_control, with_sender=True)
        self.every(1.0 / self.rate_hz, self._tick)
        return self

    def _on_command(self, source: str):
        def handle(msg: m.Command, sender: Sender | None) -> None:
            with self.lock:
                self.core.on_command(source, msg, time.monotonic(), time.time(), sender)
        return handle

    def _on_frame(self, msg: m.Frame) -> None:
        with self.lock:
            self.core.on_frame(msg, time.monotonic(), time.time())

    def _on_pose(self, msg: m.PoseEstimate) -> None:
        with self.lock:
            self.core.on_pose(msg, time.monotonic(), time.time())

    def _on_control(self, request: dict, sender: Sender | None) -> dict:
        with self.lock:
            try:
                self.core.control(str(request.get("action")), sender)
            finally:  # a refusal is published at once too
                out, state = self.core.tick(time.monotonic(), time.time())
                self.pub_safe.put(out)
                self.pub_state.put(state)
        return {"ok": True, "state": state.state, "reason": state.reason}

    def _tick(self, _scheduled: float) -> None:
        if self.closed:
            return
        with self.lock:  # the clock read under the lock: a control request may have ticked while this waited
            out, state = self.core.tick(time.monotonic(), time.time())
        self.last_state = state
        self.pub_safe.put(out)
        self.pub_state.put(state)

    def close(self) -> None:
        """Stop the robot first, then the loop and the subscriptions; the last messages say so."""
        with self.lock:
            self.core.stop_robot()
            self.closed = True
        for t in self._tickers:
            t.stop()
        with self.lock, contextlib.suppress(Exception):
            self.core.stop_robot()
            self.core.gate.fault("shutdown", "the stack is shutting down")
            out, state = self.core.tick(time.monotonic(), time.time())
            self.pub_safe.put(out)
            self.pub_state.put(state)
        super().close()
