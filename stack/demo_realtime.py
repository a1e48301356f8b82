"""`decision-nav demo --realtime`: the node adapters on the local zenoh bus, the simulator in wall-clock time.

The same nodes as `decision-nav run --robot sim` (`stack.launch.start_nodes`), in this process, with the
demo's scene, its stairs-free planner and its policy; the goal is set through the planner's `goal`
queryable. This loop only watches (15 Hz): the true pose, collisions, the supervisor's state, the
camera frames and the planner's intention, for the summary and the pictures.
"""

from __future__ import annotations

import logging
import threading
import time
from types import SimpleNamespace

log = logging.getLogger(__name__)
NODES = ("supervisor", "camera", "localization", "planner", "controller")


def drive_realtime(cfg, su, bus, trace, stop: threading.Event) -> dict:
    """Run the nodes until arrival, `cfg.timeout_s` (wall-clock) or `stop`; supervisor closed first."""
    from localization import Localizer, LocalizerConfig
    from planner import PoseInput, RouteTracker, TrackerConfig
    from stack.bus import BusConfig
    from stack.demo import DemoError, Observer
    from stack.launch import Components, RunConfig, close_nodes, stack_supervisor_config, start_nodes
    from supervisor.core import Supervisor

    m, backend, session = su.campus_map, su.backend, su.session
    backend.connect()
    wall0 = time.time()  # the simulated clock starts now (it advances in wall-clock time)
    x, y, yaw, level = su.start_pose
    loc = Localizer(m, LocalizerConfig(), seed=cfg.seed)
    loc.reset(x, y, yaw, level, 0.5, 0.1, time.time())

    def poll_fix():
        with backend.lock:
            return session.poll_fix()
    comps = Components(campus_map=m, backend=backend, localizer=loc, planner=su.planner,
                       make_tracker=lambda route: RouteTracker(m, route, TrackerConfig()), make_pose=PoseInput,
                       policy=su.policy, gate=Supervisor(stack_supervisor_config()), start_pose=su.start_pose,
                       fix_source=poll_fix)
    run_cfg = RunConfig(robot="sim", bus=BusConfig(), seed=cfg.seed, rate_hz=cfg.rate_hz)
    started = start_nodes(bus, comps, NODES, run_cfg)
    planner_core = started["planner"].core
    try:
        attach = getattr(su.policy, "attach", None)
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
        with started["planner"].lock:
            trace.intentions = [(max(0.0, ts - wall0), label) for ts, label in planner_core.mode_changes]
        return {"reached": bool(planner_core.arrived), "time_s": time.monotonic() - t0, "stopped_by": stopped_by}
    finally:
        close_nodes(started)  # the supervisor first: the robot stops before anything else goes


__all__ = ["drive_realtime"]
