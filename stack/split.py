"""`--split`: each node group of `decision-nav run` in its own process (`python -m stack.split --node NAME`).

The launcher (`stack.launch.run`) is the bus hub and the recorder; `GroupProcesses` starts one process
per group of `stack.launch.GROUPS` and restarts the ones that die, with backoff (`RestartPolicy`);
`stop_groups` stops them (the robot group first), and `run_group` is the child side.

A child's command line passes every value as `--opt=value` (`child_argv`), so that a value starting
with '-' (a negative pose, a start `x,y` west of the origin) is never read as an option. On an
authenticated bus the child gets the credentials file (`--credentials=PATH`) and logs in as its
group's role (`stack.launch.GROUP_ROLES`) as a zenoh client of the launcher; else `--no-bus-auth`. A child's
stderr goes through the launcher: its last line is the reason logged when it exits, once per reason
(not once per restart); while a group keeps failing its output is held back until it runs healthy.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import logging
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass, field
from typing import IO

from core.errors import UserError
from stack.behaviors import BehaviorConfig
from stack.bus import Bus, BusConfig, free_endpoint
from stack.cli import NavArgumentParser
from stack.launch import (
    GROUP_ROLES,
    GROUPS,
    ROBOTS,
    LaunchError,
    RunConfig,
    _sigint_event,
    build,
    close_nodes,
    start_nodes,
)

log = logging.getLogger(__name__)


def child_argv(cfg: RunConfig, group: str, hub: str, init_pose=None) -> list[str]:
    """The command line of one group's process (`init_pose`: where a restarted localizer, or a restarted sim
    world's robot, starts; `cfg.reclaim_lease`, `cfg.estop`, `cfg.paused`: a restarted robot group's).
    Values are passed as `--opt=value`: a value that starts with '-' stays a value."""
    argv = [sys.executable, "-m", "stack.split", f"--node={group}", f"--robot={cfg.robot}", f"--name={cfg.name}",
            f"--connect={hub}", f"--seed={cfg.seed}"]
    for opt, value in (("--map", cfg.map_path), ("--start", cfg.start), ("--hostname", cfg.hostname),
                       ("--checkpoint", cfg.checkpoint), ("--spot-port", cfg.spot_port), ("--spot-ca", cfg.spot_ca)):
        if value:
            argv.append(f"{opt}={value}")
    if cfg.take_lease:
        argv.append("--take-lease")
    if cfg.reclaim_lease:
        argv.append("--reclaim-lease")
    if cfg.estop is not None:
        argv.append(f"--estop={cfg.estop}")
    if cfg.paused:
        argv.append("--paused")
    auth = cfg.bus.auth
    argv.append(f"--credentials={auth.credentials.path}" if auth is not None else "--no-bus-auth")
    if init_pose is not None:
        argv.append("--init-pose=" + ",".join(f"{float(v):.6f}" for v in init_pose))
    if cfg.behaviors != BehaviorConfig():
        argv.append("--behaviors=" + json.dumps(cfg.behaviors.to_dict()))
    if cfg.components is not None and cfg.components != type(cfg.components)():
        argv.append("--components=" + json.dumps(cfg.components.to_dict()))
    return argv


@dataclass(frozen=True)
class RestartPolicy:
    """When a dead node group is started again: after `initial_s`, doubling (`factor`) with each
    consecutive failure up to `max_s`; a group that has run `healthy_s` counts as healthy again
    (its next failure waits `initial_s`)."""

    initial_s: float = 0.5
    max_s: float = 30.0
    factor: float = 2.0
    healthy_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("initial_s", "max_s", "healthy_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise LaunchError(f"RestartPolicy.{name} must be a finite number > 0, got {v!r}")
        if not (isinstance(self.factor, int | float) and math.isfinite(self.factor) and self.factor >= 1):
            raise LaunchError(f"RestartPolicy.factor must be a finite number >= 1, got {self.factor!r}")
        if self.max_s < self.initial_s:
            raise LaunchError(f"RestartPolicy.max_s must be >= initial_s ({self.initial_s}), got {self.max_s!r}")

    def delay(self, failures: int) -> float:
        """Seconds to wait before the restart that follows `failures` (>= 1) consecutive failures."""
        return min(self.max_s, self.initial_s * self.factor ** min(max(failures, 1) - 1, 64))


class StderrTail:
    """Reads a child's stderr on a daemon thread: keeps its last lines, and echoes them to `out` at
    once (`hold=False`) or only after `release()` (a group that keeps failing is quiet)."""

    def __init__(self, stream: IO[str], out: IO[str] | None, hold: bool = False, keep: int = 200) -> None:
        self._stream, self._out = stream, out
        self._lock = threading.Lock()
        self._held: collections.deque[str] = collections.deque(maxlen=keep)
        self._hold = hold
        self._last = ""
        self._thread = threading.Thread(target=self._read, name="child-stderr", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            for line in self._stream:
                with self._lock:
                    if line.strip():
                        self._last = line.strip()
                    if self._hold:
                        self._held.append(line)
                    else:
                        self._write(line)

    def _write(self, text: str) -> None:
        if self._out is not None:
            with contextlib.suppress(OSError, ValueError):
                self._out.write(text)
                self._out.flush()

    def release(self) -> None:
        """Echo what was held back, and from now on every line as it comes."""
        with self._lock:
            self._hold = False
            while self._held:
                self._write(self._held.popleft())

    def last_line(self, wait_s: float = 1.0) -> str:
        """The last non-empty line the child wrote (after its stream ended, or `wait_s`)."""
        self._thread.join(wait_s)
        with self._lock:
            return self._last


@dataclass
class _Group:
    proc: subprocess.Popen
    tail: StderrTail | None
    started: float
    failures: int = 0  # consecutive exits without a healthy run in between
    due: float | None = None  # when the pending restart is due (None: none pending)
    said: str = ""  # the exit reason last logged (a reason is logged once, not once per restart)
    restarts: int = 0
    delays: list[float] = field(default_factory=list)


class GroupProcesses:
    """The node groups' processes of a `--split` stack, restarted with backoff when they die.

    `argv(name)` gives a group's command line (called again at each restart: a restarted localizer
    gets the last pose); `clock` is monotonic; `popen` starts a process (tests pass their own). Call
    `check(restartable)` periodically: it notices exits, logs each distinct reason once (the last line
    of the child's stderr), schedules restarts by `policy` and starts the due ones.
    """

    def __init__(self, argv: Callable[[str], list[str]], policy: RestartPolicy | None = None,
                 clock: Callable[[], float] = time.monotonic, popen: Callable[..., subprocess.Popen] = subprocess.Popen,
                 echo: IO[str] | None = None) -> None:
        self.argv, self.policy, self.clock, self._popen = argv, policy or RestartPolicy(), clock, popen
        self._echo = echo if echo is not None else sys.stderr
        self.groups: dict[str, _Group] = {}
        self._reported: set[str] = set()

    @property
    def procs(self) -> dict[str, subprocess.Popen]:
        return {name: g.proc for name, g in self.groups.items()}

    def _spawn(self, name: str, hold: bool) -> tuple[subprocess.Popen, StderrTail | None]:
        proc = self._popen(self.argv(name), stderr=subprocess.PIPE, text=True, errors="replace")
        tail = StderrTail(proc.stderr, self._echo, hold=hold) if proc.stderr is not None else None
        return proc, tail

    def start(self, names: Iterable[str]) -> GroupProcesses:
        for name in names:
            proc, tail = self._spawn(name, hold=False)
            self.groups[name] = _Group(proc, tail, self.clock())
        return self

    def check(self, restartable: Collection[str] = ()) -> list[str]:
        """Notice exits, schedule and run restarts of the `restartable` groups; the names restarted now."""
        now = self.clock()
        restarted = []
        for name, g in self.groups.items():
            if g.due is None and g.proc.poll() is None:
                if g.failures and now - g.started >= self.policy.healthy_s:
                    log.info("node group %s running again (%d restarts)", name, g.restarts)
                    g.failures, g.said = 0, ""
                    if g.tail is not None:
                        g.tail.release()
                continue
            if name not in restartable:
                if name not in self._reported:
                    self._reported.add(name)
                    log.warning("node group %s exited with code %s%s", name, g.proc.returncode, self._why(g))
                continue
            if g.due is None:  # it has just exited
                if now - g.started >= self.policy.healthy_s:
                    g.failures = 0
                g.failures += 1
                delay = self.policy.delay(g.failures)
                g.due = now + delay
                g.delays.append(delay)
                why = self._why(g)
                if why != g.said:
                    g.said = why
                    more = "" if g.failures == 1 else f" ({g.failures} failures in a row; said once)"
                    log.warning("node group %s exited with code %s%s; restarting it in %.1f s, backing off up to "
                                "%.0f s%s", name, g.proc.returncode, why, delay, self.policy.max_s, more)
                else:
                    log.debug("node group %s exited again (code %s); restart in %.1f s", name, g.proc.returncode, delay)
            if now >= g.due:
                g.proc, g.tail = self._spawn(name, hold=g.failures > 0)
                g.started, g.due = now, None
                g.restarts += 1
                restarted.append(name)
        return restarted

    @staticmethod
    def _why(g: _Group) -> str:
        last = g.tail.last_line() if g.tail is not None else ""
        return f": {last}" if last else ""


def stop_groups(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT to the robot group first (it stops the robot), then to the others; kill after 5 s."""
    for name in ("robot", *[g for g in procs if g != "robot"]):
        p = procs.get(name)
        if p is not None and p.poll() is None:
            p.send_signal(signal.SIGINT)
            if name == "robot":
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(5.0)
    for p in procs.values():
        try:
            p.wait(5.0)
        except subprocess.TimeoutExpired:
            p.kill()


def run_group(cfg: RunConfig, group: str) -> int:
    """One node group in this process (the child side of `--split`), until SIGINT or until the launcher
    that started it is gone (a killed launcher leaves no orphans driving the robot)."""
    nodes = GROUPS[group]
    parent = os.getppid()
    with _sigint_event() as stop, Bus.open(cfg.bus, cfg.name, group) as bus:
        comps = build(cfg, nodes)
        started = start_nodes(bus, comps, nodes, cfg)
        try:
            while not stop.is_set():
                if os.getppid() != parent:
                    log.warning("%s: the launcher is gone; shutting down", group)
                    break
                stop.wait(0.2)
        finally:
            close_nodes(started)
            comps.close()
    return 0


def parser() -> argparse.ArgumentParser:
    """The command line of a `--split` child process (what `child_argv` writes)."""
    p = NavArgumentParser(prog="python -m stack.split", description="one node group of a split stack")
    p.add_argument("--node", required=True, choices=sorted(GROUPS))
    p.add_argument("--robot", default="sim", choices=ROBOTS)
    p.add_argument("--name", default="spot")
    p.add_argument("--connect", required=True)
    p.add_argument("--map")
    p.add_argument("--start")
    p.add_argument("--hostname")
    p.add_argument("--spot-port", type=int)
    p.add_argument("--spot-ca")
    p.add_argument("--checkpoint")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--take-lease", action="store_true")
    p.add_argument("--reclaim-lease", action="store_true",
                   help="take the body lease from this program's crashed predecessor only (a restarted robot group)")
    p.add_argument("--init-pose", help="x,y,yaw,level the localizer, or the sim world's robot, starts from (a restart)")
    p.add_argument("--estop", help="start with the supervisor's e-stop latched, for this reason (a restart)")
    p.add_argument("--paused", action="store_true", help="start with the supervisor paused (a restart)")
    p.add_argument("--behaviors", help="the controller's behaviours as JSON (BehaviorConfig.to_dict)")
    p.add_argument("--components", help="the components' configs as JSON (stack.config.ComponentConfigs.to_dict)")
    auth = p.add_mutually_exclusive_group()
    auth.add_argument("--credentials", help="bus credentials file: log in as the group's role (a client of --connect)")
    auth.add_argument("--no-bus-auth", action="store_true", help="unauthenticated bus (a listening peer)")
    return p


def child_bus(a: argparse.Namespace) -> BusConfig:
    """A child's session: a client of the launcher logged in as its group's role, or (`--no-bus-auth`, or
    neither option: an old command line) an unauthenticated peer that listens on a free loopback port."""
    if a.credentials:
        from stack.busauth import BusAuth
        from stack.credentials import CredentialsError, load_credentials

        creds, role = load_credentials(a.credentials), GROUP_ROLES[a.node]
        user = creds.user_for(role)
        if user is None:
            raise CredentialsError(f"bus credentials {creds.path} have no {role} login for the {a.node} group")
        return BusConfig(mode="client", connect=(a.connect,), auth=BusAuth(creds, user))
    return BusConfig(listen=(free_endpoint(),), connect=(a.connect,))


def _components(text: str | None):
    """The `--components` JSON as `stack.config.ComponentConfigs` (None: not given, the defaults)."""
    if text is None:
        return None
    from core.config import ConfigError, from_dict
    from stack.config import ComponentConfigs

    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError(f"--components is not JSON: {err}") from None
    return from_dict(ComponentConfigs, data, "--components")


def main(argv: list[str] | None = None) -> int:
    """Entry of a `--split` child process."""
    a = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format=f"%(levelname)s {a.node} %(name)s: %(message)s")
    try:
        bus = child_bus(a)
    except UserError as err:
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2
    try:
        components = _components(a.components)
    except UserError as err:
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2
    cfg = RunConfig(robot=a.robot, components=components, name=a.name, map_path=a.map, start=a.start, bus=bus, hostname=a.hostname,
                    spot_port=a.spot_port, spot_ca=a.spot_ca, checkpoint=a.checkpoint, seed=a.seed,
                    take_lease=a.take_lease, reclaim_lease=a.reclaim_lease, estop=a.estop, paused=a.paused,
                    init_pose=tuple(float(v) for v in a.init_pose.split(",")) if a.init_pose else None,
                    behaviors=BehaviorConfig.from_dict(json.loads(a.behaviors)) if a.behaviors else BehaviorConfig())
    from supervisor.errors import SupervisorError

    try:
        return run_group(cfg, a.node)
    except (UserError, SupervisorError) as err:  # one line: the launcher logs it as the reason
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
