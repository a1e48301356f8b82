"""The demo's two drivers: `drive_lockstep` (`--fast`) and `drive_realtime` (`--realtime`).

drive_lockstep: `stack.runtime.lockstep.LockstepStack`, the node cores in lockstep with the simulator (one
control period per step, simulated time; frames, intentions and commands strictly in order).
drive_realtime: the node adapters of `decision-nav run --robot sim` (`stack.runtime.launch.start_nodes`) on
the local zenoh bus in this process, the simulator advancing in wall-clock time, the goal set through
the planner's `goal` queryable; the loop here only watches at 15 Hz. Both drive the parts the composition
root built (`stack.apps.demo.setup`: `stack.runtime.compose.compose`, with the demo's world as the robot) and
fill a `stack.apps.demo.Trace` (true pose, estimates, frames, collisions, interventions, intentions) through
an `Observer`.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import replace
from types import SimpleNamespace

from stack.apps.demo_errors import DemoError

log = logging.getLogger(__name__)
NODES = ("supervisor", "camera", "localization", "planner", "controller")
"""The nodes the demo runs (`stack.runtime.compose.NODES`: all five)."""


class Observer:
    """Per-step bookkeeping shared by both ways of running: truth, collisions, interventions, frames."""

    def __init__(self, cfg, su, trace) -> None:
        self.cfg, self.su, self.trace = cfg, su, trace
        self._colliding = False
        self._was_active = False
        self._next_frame = 0.0

    def observe(self, t: float, state, frame, mode: str | None, pose, colliding: bool, near: str | None) -> None:
        tr = self.trace
        tr.truth.append((t, *pose))
        if colliding and not self._colliding:
            tr.collisions.append((t, near or "wall"))
        self._colliding = colliding
        if state is not None:
            active = state.state == "active"
            if self._was_active and not active:
                tr.interventions.append((t, state.reason or state.state))
            self._was_active = active
        if frame is not None and mode is not None and t >= self._next_frame:
            self._next_frame = t + self.cfg.keep_frame_s
            tr.frames.append((t, frame.copy(), mode))
            if len(tr.frames) > 2000:  # keep memory bounded on very long runs: thin out every other one
                del tr.frames[1::2]
                self.cfg = replace(self.cfg, keep_frame_s=self.cfg.keep_frame_s * 2)


def drive_lockstep(cfg, su, bus, trace, stop: threading.Event) -> dict:
    """The cores in lockstep with the simulator until arrival, a give-up (`stuck`), timeout (simulated
    time) or `stop`."""
    from stack.runtime.lockstep import LockstepStack

    su.parts.backend.connect()
    stack = LockstepStack.of(su.parts, su.run, bus=bus)  # the composed parts, on the demo's world
    session = su.parts.session
    estimate = stack.localization.estimate

    def recording_estimate(stamp):
        pose = estimate(stamp)
        trace.estimates.append((stamp, pose.x, pose.y, pose.level))
        return pose
    stack.localization.estimate = recording_estimate
    attach = getattr(su.parts.policy, "attach", None)
    if callable(attach):
        attach(stack)
    obs = Observer(cfg, su, trace)
    reply = stack.set_goal(cfg.goal)
    log.info("demo: goal %s: %s", cfg.goal, reply)
    stopped_by = "timeout"
    while stack.t < cfg.timeout_s:
        if stop.is_set():
            stopped_by = "interrupted"
            break
        frame = su.parts.backend.latest_frame()
        _, state = stack.step()
        mode = stack.last_intention.mode.label if stack.last_intention is not None else None
        cl = session.clearance()
        near = cl.obstacle_name if cl.obstacle_m < session.config.collision_distance_m else None
        obs.observe(stack.t, state, frame, mode, session.pose(), session.collision(), near)
        if stack.planner.arrived:
            stopped_by = "arrived"
            break
        if stack.controller.behaviors.state == "stuck":
            stopped_by = "stuck"
            break
    su.parts.backend.stop()
    stack.flush_warnings()
    trace.intentions = [(t, label) for t, label in stack.planner.mode_changes]
    events, end = stack.behavior_summary()
    return {"reached": stack.planner.arrived, "time_s": stack.t, "stopped_by": stopped_by, "behaviors": events,
            "behavior": end}


def drive_realtime(cfg, su, bus, trace, stop: threading.Event) -> dict:
    """Run the nodes until arrival, a give-up (`stuck`), `cfg.timeout_s` (wall-clock) or `stop`; supervisor
    closed first."""
    from stack.runtime.launch import close_nodes, start_nodes

    backend, session = su.parts.backend, su.parts.session
    backend.connect()
    wall0, mono0 = time.time(), time.monotonic()  # the simulated clock starts now (it advances in wall-clock time)

    def poll_fix():
        with backend.lock:
            return session.poll_fix()
    su.parts.fix_source = poll_fix
    started = start_nodes(bus, su.parts, NODES, su.run)  # the composed parts, on the demo's world
    planner_core, arbiter = started["planner"].core, started["controller"].core.behaviors
    try:
        attach = getattr(su.parts.policy, "attach", None)
        if callable(attach):
            attach(SimpleNamespace(session=session, planner=planner_core, backend=backend))
        reply = bus.query(bus.keys.goal, {"place": cfg.goal}, timeout_s=5.0)
        if not reply.get("ok"):
            raise DemoError(f"goal {cfg.goal!r} refused: {reply.get('error')}")
        obs = Observer(cfg, su, trace)
        period = 1.0 / cfg.rate_hz
        t0 = time.monotonic()
        next_t = t0
        stopped_by = "timeout"
        last_est = None
        while time.monotonic() - t0 < cfg.timeout_s:
            if stop.wait(max(0.0, next_t - time.monotonic())):
                stopped_by = "interrupted"
                break
            next_t += period
            frame = backend.latest_frame()
            with backend.lock:
                t = session.time_s
                pose = session.pose()
                colliding = session.collision()
                cl = session.clearance()
            near = cl.obstacle_name if cl.obstacle_m < session.config.collision_distance_m else None
            state = getattr(started["supervisor"], "last_state", None)
            it, est = planner_core.last, planner_core.pose
            if est is not None and est is not last_est:
                last_est = est
                trace.estimates.append((t, est.x, est.y, est.level))
            obs.observe(t, state, frame, it.mode.label if it is not None else None, pose, colliding, near)
            if planner_core.arrived:
                stopped_by = "arrived"
                break
            if arbiter.state == "stuck":
                stopped_by = "stuck"
                break
        with started["planner"].lock:
            trace.intentions = [(max(0.0, ts - wall0), label) for ts, label in planner_core.mode_changes]
        snap = arbiter.snapshot()  # event times are the controller node's monotonic clock
        events = [{"t_s": round(e.t - mono0, 2), "kind": e.kind, "reason": e.reason} for e in arbiter.history]
        return {"reached": bool(planner_core.arrived), "time_s": time.monotonic() - t0, "stopped_by": stopped_by,
                "behaviors": events, "behavior": snap.state + (f": {snap.reason}" if snap.state == "stuck" else "")}
    finally:
        close_nodes(started)  # the supervisor first: the robot stops before anything else goes


__all__ = ["NODES", "Observer", "drive_lockstep", "drive_realtime"]
