"""Robot backends for the launcher: the simulated campus world (real time) and a Spot through the SDK."""

from __future__ import annotations

import contextlib
import os
from typing import Any


def _release_gl_context() -> None:
    """Release this thread's EGL context so that another thread can make it current (EGL contexts are
    current in at most one thread; the session's renderer made it current here when it was built)."""
    if os.environ.get("MUJOCO_GL", "").lower() != "egl":
        return
    with contextlib.suppress(ImportError, AttributeError):
        import mujoco.egl

        mujoco.egl.EGL.eglReleaseThread()


class StairFreePlanner:
    """A `planner.Planner` whose routes avoid stairs (the simulated Spot rides elevators, it does not climb)."""

    def __init__(self, planner: Any) -> None:
        self._planner = planner

    def plan(self, origin, destination, *, heading=None, avoid_stairs: bool = True):
        return self._planner.plan(origin, destination, avoid_stairs=True, heading=heading)

    def __getattr__(self, name: str):
        return getattr(self._planner, name)


def planner_for_robot(robot: str, planner: Any) -> Any:
    """The planner a robot backend can follow: stair-free (`StairFreePlanner`) for `sim`, `planner` itself otherwise."""
    return StairFreePlanner(planner) if robot == "sim" else planner


class MapWorld:
    """A map session as the sim backend's world: `advance` also runs the automatic elevators."""

    def __init__(self, session, release_gl: bool = True) -> None:
        self.session = session
        if release_gl:
            _release_gl_context()  # frames are rendered on the camera thread, not on this one

    def apply_command(self, velocity: float, yaw_rate: float) -> None:
        self.session.apply_command(velocity, yaw_rate)

    def advance(self, dt: float) -> None:
        self.session.advance(dt)
        auto = getattr(self.session, "auto_elevators", None)
        if auto is not None:
            auto.update()

    def render(self):
        return self.session.render()

    def odometry(self):
        return self.session.odometry()

    def altitude(self) -> float:
        return self.session.altitude()

    def velocity(self):
        return self.session.velocity()


def sim_backend_config(cfg: Any):
    """The real-time sim backend's settings: its camera renders at the run's control rate `cfg.rate_hz`."""
    from supervisor.backends.sim import SimBackendConfig

    return SimBackendConfig(realtime=True, camera_rate_hz=cfg.rate_hz)


def make_backend(cfg: Any, c: Any):
    """The robot backend of `cfg.robot`, connected (the sim one advances in real time): `decision-nav run`'s robot
    (`stack.runtime.compose.compose`'s default `backend`). The sim world puts its robot at `cfg.init_pose` when
    set (a restarted robot group: where the robot was), else at the start."""
    def make():
        from supervisor.backends import create_backend

        if cfg.robot == "sim":
            from sim.mapworld import map_session

            yaw = c.start_pose[2]
            session = map_session(c.campus_map, c.start_node, heading=yaw, pose=getattr(cfg, "init_pose", None),
                                  seed=cfg.seed)
            backend = create_backend("sim", world=MapWorld(session), config=sim_backend_config(cfg))
            c.session = session

            def poll_fix():
                with backend.lock:
                    return session.poll_fix()
            c.fix_source = poll_fix

            def true_pose():
                with backend.lock:
                    return session.pose()
            c.truth_source = true_pose
        else:
            from supervisor.backends.spot import SpotConfig

            backend = create_backend("spot", config=SpotConfig(hostname=cfg.hostname, port=cfg.spot_port,
                                                               ca_cert=cfg.spot_ca,
                                                               take_lease=getattr(cfg, "take_lease", False),
                                                               reclaim_lease=getattr(cfg, "reclaim_lease", False)))
        backend.connect()
        return backend
    return make()


def fix_reader(comps: Any):
    """Fixes as (lat, lon, sigma_m) from the backend's local (x, y) fixes, if it has any."""
    poll = comps.fix_source
    if poll is None:
        return None

    def read():
        fix = poll()
        if fix is None:
            return None
        x, y = fix[0], fix[1]
        sigma = fix[2] if len(fix) > 2 else 3.0
        lat, lon = comps.campus_map.to_geo(x, y)
        return lat, lon, sigma
    return read
