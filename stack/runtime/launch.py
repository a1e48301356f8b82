"""Building the stack from its layers and running it: one process, or one process per node group.

`build(cfg)` makes the real components (map, robot backend, localizer,
planner, policy, gate) through the composition root (`stack.runtime.compose.compose`, which the lockstep
runner and the demo use too) and `start_nodes` starts the node adapters on a bus.
`run(cfg)` is `decision-nav run`: it opens the bus (listening on the stack
endpoint so that `goto`, `status` and `teleop` can reach it), records every
message, starts the nodes and waits for SIGINT or `--duration`; shutdown
stops the robot first. With `split=True` the calling process is the bus hub
and the recorder, and each node group runs in its own process
(`stack.runtime.split`: `python -m stack.runtime.split --node NAME ...`):

| group        | nodes               | why together                      | a restart (`restart_argv`) starts it with              |
|--------------|---------------------|-----------------------------------|--------------------------------------------------------|
| robot        | supervisor + camera | one owner of the robot connection | its e-stop or pause; sim: the robot where it was; spot: its lease taken back |
| localization | localization        |                                   | the last pose estimate                                 |
| planner      | planner             |                                   | the current destination                                |
| controller   | controller          |                                   |                                                        |

A group whose process dies is restarted with backoff (`RESPAWN`; `--no-respawn`: none); while the robot
group is down nothing drives the robot (`_wait` says why).

From the command line the bus is authenticated by default (`stack.runtime.config.StackConfig.run_config`): the
launcher's session is the hub (it logs in as `robot`, checks every other login against the
credentials file and enforces the access control), and with `--split` each group's process is a
zenoh client of it, logged in as its role (`GROUP_ROLES`). `RunConfig()` itself defaults to an
unauthenticated bus (library use and tests); `--no-bus-auth` asks for that on the command line.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.errors import UserError
from stack.runtime.bus import DEFAULT_ENDPOINT, Bus, BusConfig, BusError
from stack.runtime.compose import (
    Components,
    camera_config,
    check_goal,
    compose,
    controller_config,
    load_campus_map,
)
from stack.runtime.groups import GroupProcesses, child_argv, stop_groups
from stack.runtime.robots import fix_reader, make_backend
from stack.runtime.runconfig import GROUP_ROLES, GROUPS, LaunchError, RunConfig

log = logging.getLogger(__name__)


def build(cfg: RunConfig, nodes: tuple[str, ...]) -> Components:
    """The components the given nodes need: `stack.runtime.compose.compose` with the robot of `cfg.robot`
    (`stack.runtime.robots.make_backend`: the real-time sim world, or a Spot)."""
    return compose(cfg, nodes, backend=make_backend)


def start_nodes(bus: Bus, comps: Components, nodes: tuple[str, ...], cfg: RunConfig) -> dict[str, Any]:
    """Start the node adapters named in `nodes` (supervisor first, so the robot is gated from the start), on
    the parts `comps` (`build`, `stack.runtime.compose.compose`) with the node settings of `cfg`
    (`stack.runtime.compose.camera_config`, `controller_config`)."""
    from stack.runtime.nodes.camera import CameraCore, CameraNode
    from stack.runtime.nodes.controller import ControllerCore, ControllerNode
    from stack.runtime.nodes.localization import LocalizationCore, LocalizationNode
    from stack.runtime.nodes.planner import PlannerCore, PlannerNode
    from stack.runtime.nodes.supervisor import SupervisorCore, SupervisorNode

    started: dict[str, Any] = {}
    b = comps.backend
    makers = {
        "supervisor": lambda: SupervisorNode(bus, SupervisorCore(comps.gate, b)),
        "camera": lambda: CameraNode(bus, CameraCore(b.latest_frame, b.odometry, fix_reader(comps),
                                                read_truth=comps.truth_source), camera_config(cfg)),
        "localization": lambda: LocalizationNode(bus, LocalizationCore(comps.localizer, comps.campus_map)),
        "planner": lambda: PlannerNode(bus, PlannerCore(comps.planner, comps.make_tracker, comps.make_pose)),
        "controller": lambda: ControllerNode(bus, ControllerCore(comps.policy, controller_config(cfg))),
    }
    for name in ("supervisor", "camera", "localization", "planner", "controller"):
        if name in nodes:
            started[name] = makers[name]().start()
    return started


def close_nodes(started: dict[str, Any]) -> None:
    """Stop the robot first (the supervisor), then the rest."""
    for name in ("supervisor", "camera", "controller", "planner", "localization"):
        node = started.pop(name, None)
        if node is not None:
            with contextlib.suppress(Exception):
                node.close()


@contextlib.contextmanager
def sigint_event() -> Iterator[threading.Event]:
    stop = threading.Event()
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(_sig, _frame):
        stop.set()
    for s in old:
        signal.signal(s, handler)
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)


ConsoleStarter = Callable[[RunConfig, BusConfig, Bus, Any], AbstractContextManager[Any]]
"""How `run --console` serves the operator console from the launcher: called with the run's config, the
`BusConfig` of the console's own session, that session (a `Bus`) and the campus map (None for a split run,
whose map is in the groups' processes), it returns a context manager whose value has the console's `url`. The console is an app
above the running stack, so the launcher never imports it: `decision-nav run` (`stack.apps.commands`) passes
`stack.apps.console.server.launcher_console`."""


def run(cfg: RunConfig, console: ConsoleStarter | None = None) -> int:
    """`decision-nav run`: the whole stack until SIGINT or the duration; 0 on a clean shutdown.

    The components are built first (a missing checkpoint or an unreachable robot fails before any
    bag is created), then the bus, the recorder and the nodes start. With `cfg.console_port` set,
    `console` serves the operator console beside them (`ConsoleStarter`); LaunchError without one.
    """
    from stack.runtime.record import Recorder, default_bag_path

    if cfg.console_port is not None and console is None:
        raise LaunchError("RunConfig.console_port is set but run() was given no console to serve "
                          "(decision-nav run --console passes stack.apps.console.server.launcher_console)")
    check_logins(cfg)
    record_path = Path(cfg.record) if cfg.record else default_bag_path()
    nodes = tuple(n for g in GROUPS.values() for n in g)
    comps = None if cfg.split else build(cfg, nodes)
    if comps is None and cfg.goal is not None:  # split: the planner's process would refuse it, after the bag began
        check_goal(load_campus_map(cfg), cfg.goal)
    try:
        with sigint_event() as stop, Bus.open(cfg.bus, cfg.name, "launcher") as bus, \
                Recorder(bus, record_path) as recorder:
            if comps is None:
                groups = GroupProcesses(lambda name: _child_argv(cfg, name)).start(GROUPS)
                try:
                    with _console(cfg, None, console):
                        _wait(cfg, stop, bus, groups)
                finally:
                    stop_groups(groups.procs)
            else:
                started = start_nodes(bus, comps, nodes, cfg)
                try:
                    with _console(cfg, comps.campus_map, console):
                        _wait(cfg, stop, bus, None)
                finally:
                    close_nodes(started)
    finally:
        if comps is not None:
            comps.close()
    print(f"recorded {recorder.count} messages to {record_path}")
    return 0


RESPAWN = ("robot", "localization", "planner", "controller")
"""The groups the launcher restarts when their process dies (`--no-respawn`: none)."""


@contextlib.contextmanager
def _console(cfg: RunConfig, campus_map, console: ConsoleStarter | None) -> Iterator[None]:
    """`run --console`: the operator console (`console`) served from a thread of the launcher, on its own zenoh
    session (a client of the hub, logged in as the file's operator on an authenticated bus); its URL is printed."""
    if cfg.console_port is None or console is None:
        yield
        return
    from stack.runtime.bus import free_endpoint

    auth = cfg.bus.auth
    if auth is not None:
        from stack.runtime.busauth import BusAuth

        user = auth.credentials.user_for("operator")
        if user is None:
            raise LaunchError(f"--console logs in as an operator, and {auth.credentials.path} has none: "
                              f"decision-nav bus add-user operator --file {auth.credentials.path}")
        bus = BusConfig(mode="client", connect=(_hub(cfg),), auth=BusAuth(auth.credentials, user))
    else:
        bus = BusConfig(listen=(free_endpoint(),), connect=(_hub(cfg),))
    with Bus.open(bus, cfg.name, "console") as console_bus, console(cfg, bus, console_bus, campus_map) as server:
        print(f"console: {server.url}", flush=True)
        yield


def check_logins(cfg: RunConfig) -> None:
    """On an authenticated bus the launcher's file must hold a `robot` login (the hub's own) and a
    `controller` one (the controller node signs its commands with it); LaunchError naming the fix."""
    auth = cfg.bus.auth
    if auth is None:
        return
    from stack.runtime.credentials import role_of

    path = auth.credentials.path
    if role_of(auth.user) != "robot":
        raise LaunchError(f"the stack logs in as a robot user, not {auth.user!r} (drop --user, or pick a robot@... one)")
    if auth.credentials.user_for("controller") is None:
        raise LaunchError(f"bus credentials {path} have no controller login (the controller node signs its "
                          f"commands with it): decision-nav bus add-user controller --file {path}")


def _child_argv(cfg: RunConfig, name: str, init_pose=None) -> list[str]:
    return child_argv(cfg, name, _hub(cfg), init_pose=init_pose)


@dataclass
class Heard:
    """What the launcher heard last, for the groups it restarts: the pose estimate, the simulator's true pose
    (`sim/truth`), and whether the supervisor was e-stopped (`estop`: the reason) or paused. A pause is
    kept until the supervisor is seen driving (`active`, `teleop`): an e-stop or a fault hides it."""

    pose: Any = None
    truth: Any = None
    estop: str | None = None
    paused: bool = False

    def listen(self, bus: Bus) -> Heard:
        from stack.runtime import messages as m

        bus.subscribe(bus.keys.pose, m.PoseEstimate, lambda msg: setattr(self, "pose", msg), max_age_s=None)
        bus.subscribe(bus.keys.sim_truth, m.PoseEstimate, lambda msg: setattr(self, "truth", msg), max_age_s=None)
        bus.subscribe(bus.keys.supervisor_state, m.SupervisorState, self.on_supervisor, max_age_s=None)
        return self

    def on_supervisor(self, msg) -> None:
        from supervisor.core import Status

        if msg.state == Status.ESTOP.value:
            self.estop = msg.reason.removeprefix("e-stop: ") or "e-stop"
            return
        self.estop = None
        if msg.state == Status.PAUSED.value:
            self.paused = True
        elif msg.state in (Status.ACTIVE.value, Status.TELEOP.value):
            self.paused = False


def _as_init_pose(pose) -> tuple[float, float, float, float] | None:
    return None if pose is None else (pose.x, pose.y, pose.yaw, pose.level)


def restart_argv(cfg: RunConfig, name: str, heard: Heard) -> list[str]:
    """The command line of a restarted group: localization starts from the last pose estimate; the robot
    group's supervisor starts e-stopped or paused as it was, and its robot (sim) starts where it was: the
    simulator's last true pose, else the last estimate; on spot it takes back its crashed predecessor's
    body lease (`reclaim_lease`; anyone else's lease, the tablet's, it leaves alone)."""
    if name == "localization":
        return _child_argv(cfg, name, init_pose=_as_init_pose(heard.pose))
    if name != "robot":
        return _child_argv(cfg, name)
    cfg = _with(cfg, estop=heard.estop, paused=heard.paused, reclaim_lease=cfg.robot == "spot")
    return _child_argv(cfg, name, init_pose=_as_init_pose(heard.truth or heard.pose) if cfg.robot == "sim" else None)


def _wait(cfg: RunConfig, stop: threading.Event, bus: Bus, groups=None) -> None:
    """Until SIGINT or the duration: send the goal once the planner answers; with `--split` (`groups`, a
    `stack.runtime.groups.GroupProcesses`), restart a group of `RESPAWN` that died, with backoff, as `restart_argv`
    says (the planner gets the current destination again: the goal not sent yet, else what its `status`
    said last).

    While the robot group is down nothing drives the robot. On sim the world runs in that process and is
    gone with it. On spot every velocity command the dead supervisor sent ends by itself: its end time is at
    most `send_duration_s` (0.5 s) ahead and never past the followed command's stamp plus the gate's
    `command_timeout_s` (`SupervisorCore.tick`, capped at 0.6 s again by `SpotBackend.send_velocity`), and
    no other process talks to the robot; the stack's E-Stop endpoint, where it registered one, stops
    checking in, so the robot's E-Stop trips after that endpoint's timeout."""
    t_end = None if cfg.duration_s is None else time.monotonic() + cfg.duration_s
    goal = cfg.goal
    if groups is not None:
        heard = Heard().listen(bus)
        state = {"cfg": cfg}
        groups.argv = lambda name: restart_argv(state["cfg"], name, heard)
    next_status = time.monotonic()
    while not stop.is_set():
        now = time.monotonic()
        if t_end is not None and now >= t_end:
            break
        if goal is not None:
            try:
                reply = bus.query(bus.keys.goal, {"place": goal}, timeout_s=1.0)
            except BusError:  # no answer yet: the planner is still starting; ask again
                reply = None
            if reply is not None:
                if not reply.get("ok"):  # answered, and refused: asking again would only repeat it
                    raise LaunchError(f"goal {goal!r} refused: {reply.get('error')}")
                log.info("goal %s set: %s", goal, reply)
                goal = None
        if groups is not None:
            # remember the destination, for a planner restart; not while a goal waits to be sent (a planner
            # that is still starting answers `status` with none)
            if now >= next_status and goal is None:
                next_status = now + 1.0
                with contextlib.suppress(UserError):
                    cfg = _with(cfg, goal=bus.query(bus.keys.status, timeout_s=0.5).get("route", {}).get("destination"))
                    state["cfg"] = cfg
            restartable = RESPAWN if cfg.respawn and not stop.is_set() else ()
            if "planner" in groups.check(restartable) and cfg.goal:
                goal = cfg.goal
        stop.wait(0.2)


def _with(cfg: RunConfig, **kw) -> RunConfig:
    from dataclasses import replace

    return replace(cfg, **kw)


def _hub(cfg: RunConfig) -> str:
    return cfg.bus.listen[0] if cfg.bus.listen else DEFAULT_ENDPOINT


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """A RunConfig from `decision-nav run` arguments: the defaults, then `--config FILE` and `--set a.b=v`
    (`stack.runtime.config.StackConfig.load`), then the other options, which win (`--no-turn-in-place`,
    `--no-recovery` switch the controller's behaviours off)."""
    from stack.runtime.config import StackConfig  # here: the config tree loads the map and planner layers

    return StackConfig.from_args(args).with_args(args).run_config()


__all__ = ["GROUPS", "GROUP_ROLES", "RESPAWN", "ConsoleStarter", "Heard", "LaunchError", "RunConfig", "build",
           "close_nodes", "config_from_args", "restart_argv", "run", "sigint_event", "start_nodes"]
