"""The launcher's side of a split run: one child process per node group (`python -m stack.runtime.split`),
restarted with backoff when it dies (`GroupProcesses`, `RestartPolicy`), and their command lines
(`child_argv`). The children's side is `stack.runtime.split`.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import math
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass, field
from typing import IO

from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.runconfig import LaunchError, RunConfig

log = logging.getLogger(__name__)


def child_argv(cfg: RunConfig, group: str, hub: str, init_pose=None) -> list[str]:
    """The command line of one group's process (`init_pose`: where a restarted localizer, or a restarted sim
    world's robot, starts; `cfg.reclaim_lease`, `cfg.estop`, `cfg.paused`: a restarted robot group's).
    Values are passed as `--opt=value`: a value that starts with '-' stays a value."""
    argv = [sys.executable, "-m", "stack.runtime.split", f"--node={group}", f"--robot={cfg.robot}", f"--name={cfg.name}",
            f"--connect={hub}", f"--seed={cfg.seed}"]
    for opt, value in (("--map", cfg.map_path), ("--start", cfg.start), ("--hostname", cfg.hostname),
                       ("--checkpoint", cfg.checkpoint), ("--spot-port", cfg.spot_port), ("--spot-ca", cfg.spot_ca)):
        if value:
            argv.append(f"{opt}={value}")
    if cfg.rate_hz != RunConfig.rate_hz:
        argv.append(f"--rate-hz={cfg.rate_hz!r}")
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
