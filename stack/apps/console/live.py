"""The console's zenoh adapter: the subscriptions that feed `ConsoleModel`, and the operator's requests.

`ConsoleLink(bus, model)` subscribes to what the page shows (pose, the simulator's true pose, intention,
the controller's and the supervisor's commands, the supervisor's and the behaviours' states, camera
frames) and hands each message to the model under one lock; listeners (`add_listener`) are told after
every change, from zenoh's threads. When an intention names a route the model does not hold (a new
goal, a replan), a worker thread asks the planner's `status` once (a zenoh callback must not wait for a
query). The requests are the stack's own queryables, as `decision-nav goto` and `estop` send them:
`goto` / `cancel` on `goal`, `stop` (the supervisor's e-stop: never the route) and `control` (pause,
resume, release) on `supervisor/control`. `stop` touches neither the model nor its lock, so it works
while the rest of the console is stuck.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from stack.apps.console.model import ConsoleModel
from stack.apps.console.png import encode_png
from stack.runtime import messages as m
from stack.runtime.bus import Bus, BusError, DropCounter

log = logging.getLogger(__name__)
CONTROL_ACTIONS = ("estop", "pause", "resume", "release")
MAX_AGE_S = 5.0
"""Messages older than this are dropped (the page shows the age of what it has)."""


class ConsoleLink:
    """Bus -> model, and the operator's requests -> the stack (see the module docstring)."""

    def __init__(self, bus: Bus, model: ConsoleModel, request_timeout_s: float = 2.0) -> None:
        self.bus, self.model, self.request_timeout_s = bus, model, float(request_timeout_s)
        self.keys = bus.keys
        self.lock = threading.Lock()
        self.drops = DropCounter("console")
        self._listeners: list[Callable[[], None]] = []
        self._route_wanted = threading.Event()
        self._closed = threading.Event()
        self._worker: threading.Thread | None = None
        self._png: tuple[int, bytes] | None = None
        self.requests: list[tuple[float, str, dict]] = []
        """(wall time it was sent, what, reply) of every request, newest last (the last 100)."""

    # ------------------------------------------------------------------ bus -> model
    def start(self) -> ConsoleLink:
        k, b = self.keys, self.bus
        subs = ((k.pose, m.PoseEstimate, self.model.on_pose), (k.sim_truth, m.PoseEstimate, self.model.on_truth),
                (k.intention, m.Intention, self._on_intention), (k.cmd("controller"), m.Command, self.model.on_command),
                (k.cmd_safe, m.SafeCommand, self.model.on_safe),
                (k.supervisor_state, m.SupervisorState, self.model.on_supervisor),
                (k.controller_state, m.BehaviorState, self.model.on_behavior))
        for key, kind, handler in subs:
            b.subscribe(key, kind, self._update(handler), drops=self.drops, max_age_s=MAX_AGE_S)
        b.subscribe(k.camera_rgb, m.Frame, self._update(self.model.on_frame), drops=self.drops, max_age_s=MAX_AGE_S)
        self._worker = threading.Thread(target=self._fetch_routes, name="console-route", daemon=True)
        self._worker.start()
        self._route_wanted.set()  # the route of a goal set before the console started
        return self

    def add_listener(self, fn: Callable[[], None]) -> None:
        """`fn()` is called after every change of the model (from a zenoh thread: it must not block)."""
        self._listeners.append(fn)

    def remove_listener(self, fn: Callable[[], None]) -> None:
        if fn in self._listeners:
            self._listeners.remove(fn)

    def _notify(self) -> None:
        for fn in list(self._listeners):
            try:
                fn()
            except Exception:  # a closed page must not take the subscriptions down
                log.debug("console listener failed", exc_info=True)

    def _update(self, handler: Callable[[object], None]) -> Callable[[object], None]:
        def on_message(msg) -> None:
            with self.lock:
                handler(msg)
            self._notify()
        return on_message

    def _on_intention(self, msg: m.Intention) -> None:
        self.model.on_intention(msg)
        if self.model.wants_route():
            self._route_wanted.set()

    def _fetch_routes(self) -> None:
        while not self._closed.is_set():
            if not self._route_wanted.wait(0.5):
                continue
            self._route_wanted.clear()
            try:
                reply = self.bus.query(self.keys.status, timeout_s=self.request_timeout_s)
            except BusError as err:
                log.debug("console: no status: %s", err)
                continue
            with self.lock:
                self.model.on_status(reply, time.time())
            self._notify()

    def snapshot(self, with_route: bool = True) -> dict:
        with self.lock:
            return self.model.snapshot(time.time(), with_route)

    def frame_png(self) -> tuple[int, bytes] | None:
        """(frame version, PNG bytes) of the latest camera frame, encoded once per frame; None before one."""
        with self.lock:
            frame, version = self.model.frame, self.model.frame_version
        if frame is None:
            return None
        cached = self._png
        if cached is not None and cached[0] == version:
            return cached
        self._png = (version, encode_png(frame.image))
        return self._png

    # ------------------------------------------------------------------ requests
    def _request(self, what: str, key: str, payload: dict) -> dict:
        t_sent = time.time()
        try:
            reply = self.bus.query(key, payload, timeout_s=self.request_timeout_s)
        except BusError as err:
            reply = {"ok": False, "error": str(err)}
        if not isinstance(reply, dict):
            reply = {"ok": False, "error": f"unexpected reply {reply!r}"}
        self.requests.append((t_sent, what, reply))
        del self.requests[:-100]
        log.info("console: %s -> %s", what, reply)
        return reply

    def stop(self) -> dict:
        """The supervisor's e-stop (latched until an operator releases it); never the route, never the model."""
        reply = self._request("estop", self.keys.supervisor_control, {"action": "estop"})
        if self.lock.acquire(timeout=0.2):  # the log line only if the model is free: the stop is already sent
            try:
                self.model.log(time.time(), "request", "STOP: " + (
                    f"supervisor {reply.get('state')}" if reply.get("ok") else f"failed: {reply.get('error')}"))
            finally:
                self.lock.release()
            self._notify()
        return reply

    def control(self, action: str) -> dict:
        """A supervisor action: `estop`, `pause`, `resume` or `release` (the last two need an operator)."""
        if action not in CONTROL_ACTIONS:
            return {"ok": False, "error": f"unknown action {action!r}; valid: {', '.join(CONTROL_ACTIONS)}"}
        reply = self._request(action, self.keys.supervisor_control, {"action": action})
        self._log(f"{action}: " + (str(reply.get("state")) if reply.get("ok") else f"refused: {reply.get('error')}"))
        return reply

    def goto(self, place: str) -> dict:
        """Send the robot to `place` (anything `decision-nav goto` takes)."""
        if not isinstance(place, str) or not place.strip():
            return {"ok": False, "error": "goto needs a place name"}
        reply = self._request(f"goto {place}", self.keys.goal, {"place": place.strip()})
        self._log(f"goto {place}: " + ("ok" if reply.get("ok") else f"refused: {reply.get('error')}"))
        self._route_wanted.set()
        return reply

    def cancel(self) -> dict:
        reply = self._request("cancel", self.keys.goal, {"cancel": True})
        self._route_wanted.set()
        return reply

    def _log(self, text: str) -> None:
        with self.lock:
            self.model.log(time.time(), "request", text)
        self._notify()

    def close(self) -> None:
        self._closed.set()
        self._route_wanted.set()
        if self._worker is not None and self._worker is not threading.current_thread():
            self._worker.join(2.0)
        self.drops.flush()
