"""The composition root: the stack's parts built from its configuration, with no bus and no threads.

Every way of starting the stack builds its parts here, from one `RunConfig`: its `components` (the
`ComponentConfigs` of the config tree: `--config FILE`, `--set a.b=v`, `configs/stack/default.yaml`)
and the few run settings the parts need (`robot`, `map_path`, `start`, `goal`, `seed`, `checkpoint`,
`rate_hz`, `behaviors`, and a restarted group's `init_pose`, `estop`, `paused`):

| part | built by | from |
|---|---|---|
| campus map | `load_campus_map` | `map_path`, `components.map` |
| start pose and node | `start_pose` | `start` (a place, node id or coordinate) |
| localizer | `make_localizer` | `components.localizer`, `seed`, the start pose (or `init_pose`), a `LocalizerStart` |
| planner, tracker factory, pose factory | `make_planner` | `components.planner` (stair-free for `robot: sim`), `components.tracker` |
| supervisor gate | `make_gate` | `components.supervisor`, `estop`, `paused` |
| controller policy | `load_policy` | `checkpoint` (default the shipped one) |
| camera and controller node settings | `camera_config`, `controller_config` | `rate_hz`, `components.camera`, `components.controller`, `behaviors` |

`compose(cfg, nodes)` puts the parts of the given nodes together into `Components` and starts nothing; the
robot backend is the one thing each runner brings (`backend=`: a factory called last, once all else is
ready; none by default):

| runner | calls |
|---|---|
| `decision-nav run` (and each `--split` group's process) | `stack.runtime.launch.build`: `compose(cfg, nodes, backend=make_backend)` (`stack.runtime.robots`: the real-time sim world or a Spot) |
| lockstep runs (`stack.runtime.lockstep.from_map`) | `compose(cfg, backend=lockstep_world(), localizer_start=SIMULATED_START, t0=0.0)` (the simulated world, stepped by the caller; the simulated clock) |
| `decision-nav demo` (both drivers, `stack.apps.demo.setup`) | `compose(cfg, nodes, localizer_start=SIMULATED_START)` with no backend: the demo builds its world (scene, pedestrians) on the route the composed planner plans |
| `decision-nav replay --through`, `--png` | `make_gate`, `controller_config`, `load_policy`, `load_campus_map` |

The node cores and their adapters stay pure and thin: the adapters get the parts (`launch.start_nodes`),
the lockstep runner gets them in-process (`LockstepStack.of`). The one deliberate difference between the
runners' parts is named here, `LocalizerStart`: `LAUNCHER_START` for `decision-nav run`,
`SIMULATED_START` for the runs that put the simulated robot exactly on its start pose.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stack.runtime.robots import planner_for_robot
from stack.runtime.runconfig import LaunchError, RunConfig

log = logging.getLogger(__name__)

NODES = ("supervisor", "camera", "localization", "planner", "controller")
"""Every node of the stack, the supervisor first (so the robot is gated from the start)."""


@dataclass(frozen=True)
class LocalizerStart:
    """How the localizer starts: a Gaussian cloud of `sigma_xy_m` and `sigma_yaw_rad` around the start pose."""

    sigma_xy_m: float
    sigma_yaw_rad: float


LAUNCHER_START = LocalizerStart(1.0, 0.2)
"""`decision-nav run` (sim or Spot): a robot told it stands at a place's graph node, which it may only be near."""
SIMULATED_START = LocalizerStart(0.5, 0.1)
"""Lockstep runs and the demo: the simulator puts the robot exactly on the start pose, so the cloud is tighter."""


@dataclass
class Components:
    """The real parts of one stack (each None when its node does not run in this process)."""

    campus_map: Any = None
    backend: Any = None
    localizer: Any = None
    planner: Any = None
    make_tracker: Any = None
    make_pose: Any = None
    policy: Any = None
    gate: Any = None
    start_pose: tuple[float, float, float, float] | None = None
    start_node: int | None = None
    fix_source: Any = None
    truth_source: Any = None
    """The simulator's true pose `() -> (x, y, yaw, level)`, published on `sim/truth` (None on a robot)."""
    session: Any = None
    """The simulator's session (`sim.mapworld.map_session`) where this process runs the world (None on a robot)."""
    closers: list = field(default_factory=list)

    def close(self) -> None:
        for fn in reversed(self.closers):
            with contextlib.suppress(Exception):
                fn()


def _need(what: str, fn):
    """Call a layer's factory; a layer that does not provide it yet becomes one clear error."""
    try:
        return fn()
    except (ImportError, AttributeError, TypeError) as err:
        raise LaunchError(f"cannot build the {what}: {type(err).__name__}: {err}") from None


def load_campus_map(cfg: RunConfig):
    """The campus map of `cfg.map_path` (None: the bundled one), loaded as `components.map` says."""
    from maps import load_map

    return load_map(cfg.map_path, cfg.parts().map)


def start_pose(campus_map, start: str | None) -> tuple[tuple[float, float, float, float], int]:
    """Where a run starts: ((x, y, yaw, level), node) of `start` (anything `route --from` takes: a
    place's name or ref, a node id, `lat,lon[,level]`, `xy:X,Y[,level]`; None: the map's first place),
    at its graph node (the nearer end of the way for a coordinate), heading along its first edge on
    that level (`maps.CampusMap.node_pose`). LaunchError (with the planner's reason) for an unknown or
    off-map start, or a map without places and no start."""
    from planner import PlaceError, PlaceResolver

    try:
        node = PlaceResolver(campus_map).start_node(start)
    except PlaceError as err:
        raise LaunchError(str(err)) from None
    return campus_map.node_pose(node), node


def check_goal(campus_map, goal: str) -> None:
    """LaunchError, with the planner's reason (its "did you mean" suggestions), for a goal that names no
    place of the map: refused before the robot, the bus or a bag is started (whether a route to it exists
    is the planner's to say once the pose is known)."""
    from planner import PlaceError, PlaceResolver

    try:
        PlaceResolver(campus_map).resolve(goal)
    except PlaceError as err:
        raise LaunchError(f"goal {goal!r} refused: {err}") from None


def make_gate(cfg: RunConfig):
    """The supervisor's gate (`components.supervisor`), e-stopped (`cfg.estop`) or paused (`cfg.paused`) as
    its predecessor was."""
    from supervisor.core import Supervisor

    gate = Supervisor(cfg.parts().supervisor)
    if cfg.estop is not None:
        gate.estop(cfg.estop)
        log.warning("the supervisor starts e-stopped (%s), as it was before the restart", cfg.estop)
    if cfg.paused:
        gate.pause()
        log.warning("the supervisor starts paused, as it was before the restart")
    return gate


def make_localizer(cfg: RunConfig, campus_map, pose: tuple[float, float, float, float],
                   start: LocalizerStart = LAUNCHER_START, t0: float | None = None):
    """The particle filter (`components.localizer`, seeded by `cfg.seed`), started around `cfg.init_pose`
    (a restarted group: the last estimate) or else `pose`, as `start` says, stamped `t0` (None: now)."""
    from localization import Localizer

    loc = Localizer(campus_map, cfg.parts().localizer, seed=cfg.seed)
    x, y, yaw, level = cfg.init_pose or pose
    loc.reset(x, y, yaw, level, start.sigma_xy_m, start.sigma_yaw_rad, time.time() if t0 is None else t0)
    return loc


def make_planner(cfg: RunConfig, campus_map) -> tuple[Any, Callable[[Any], Any], Callable[..., Any]]:
    """(planner, make_tracker, make_pose): the route planner (`components.planner`; stair-free for the
    simulated robot, `planner_for_robot`), the route tracker of a route (`components.tracker`), its pose input."""
    import planner as pl

    parts = cfg.parts()
    route_planner = planner_for_robot(cfg.robot, pl.Planner(campus_map, parts.planner))
    return route_planner, lambda route: pl.RouteTracker(campus_map, route, parts.tracker), pl.PoseInput


def shipped_checkpoint() -> Path | None:
    """The checkpoint shipped with the controller package (`controller/checkpoints/*/config.json`), if any."""
    import controller

    root = Path(controller.__file__).parent / "checkpoints"
    found = sorted(p.parent for p in root.glob("*/config.json"))
    preferred = [p for p in found if p.name in ("default", "decision")]
    return (preferred or found or [None])[0]


def load_policy(checkpoint: str | Path | None):
    """The controller policy of `checkpoint` (None: the shipped one), on the runtime the machine has, one thread."""
    from controller import Policy

    path = checkpoint or shipped_checkpoint()
    if path is None:
        raise LaunchError("no controller checkpoint is shipped yet; pass --checkpoint DIR "
                          "(a directory with model.pt and config.json, as `decision-nav train` writes)")
    return Policy.load(path, runtime="auto", threads=1)


def camera_config(cfg: RunConfig):
    """The camera node's settings: frames at `cfg.rate_hz`, fixes at `components.camera.fix_hz` (0: none)."""
    from stack.runtime.nodes.camera import CameraNodeConfig

    return CameraNodeConfig(frame_hz=cfg.rate_hz, fix_hz=cfg.parts().camera.fix_hz)


def controller_config(cfg: RunConfig):
    """The controller node's settings: frames at `cfg.rate_hz`, `cfg.behaviors`, `components.controller`."""
    from stack.runtime.nodes.controller import ControllerNodeConfig

    return ControllerNodeConfig(frame_hz=cfg.rate_hz, behaviors=cfg.behaviors,
                                intention_timeout_s=cfg.parts().controller.intention_timeout_s)


Backend = Callable[[RunConfig, Components], Any]
"""A runner's robot: called with the config and the parts built so far (map, start pose and node set), it
returns the backend, connected, and may set the parts' `fix_source`, `truth_source` and `session`."""


def compose(cfg: RunConfig, nodes: Iterable[str] = NODES, *, backend: Backend | None = None,
            campus_map: Any = None, policy: Any = None, localizer_start: LocalizerStart = LAUNCHER_START,
            t0: float | None = None) -> Components:
    """The parts the given nodes need (module docstring), built from `cfg`.

    `backend`: the robot's factory (`decision-nav run`'s: `stack.runtime.robots.make_backend`), called last,
    for the supervisor or the camera; None: none is built (the caller brings its own). `campus_map`,
    `policy`: use these instead of loading them. `localizer_start`, `t0`: the localizer's start cloud and
    the clock it starts on (None: the wall clock now; a lockstep run's simulated clock starts at 0).
    A goal (`cfg.goal`) that names no place of the map is refused here, before the policy or the robot.
    """
    nodes = tuple(nodes)
    c = Components()
    if set(nodes) - {"controller"}:  # the controller alone needs no map (a restarted controller starts sooner)
        c.campus_map = campus_map if campus_map is not None else _need("map", lambda: load_campus_map(cfg))
        c.start_pose, c.start_node = start_pose(c.campus_map, cfg.start)
    if cfg.goal is not None and "planner" in nodes:
        check_goal(c.campus_map, cfg.goal)
    if "supervisor" in nodes:
        c.gate = _need("supervisor", lambda: make_gate(cfg))
    if "localization" in nodes:
        c.localizer = _need("localizer", lambda: make_localizer(cfg, c.campus_map, c.start_pose, localizer_start, t0))
    if "planner" in nodes:
        c.planner, c.make_tracker, c.make_pose = _need("planner", lambda: make_planner(cfg, c.campus_map))
    if "controller" in nodes:
        c.policy = policy if policy is not None else _need("controller policy", lambda: load_policy(cfg.checkpoint))
    if backend is not None and ("supervisor" in nodes or "camera" in nodes):  # last: the robot connects once all else is ready
        c.backend = _need(f"{cfg.robot} robot backend", lambda: backend(cfg, c))
        c.closers.append(c.backend.close)
    return c


__all__ = ["LAUNCHER_START", "NODES", "SIMULATED_START", "Backend", "Components", "LocalizerStart", "camera_config",
           "check_goal", "compose", "controller_config", "load_campus_map", "load_policy", "make_gate",
           "make_localizer", "make_planner", "shipped_checkpoint", "start_pose"]
