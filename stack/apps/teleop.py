"""`decision-nav teleop`: drive from the terminal, through the supervisor, and record demonstrations.

Keys (like the Spot SDK's wasd example): `w`/`s` faster / slower (backwards
below zero), `a`/`d` turn left / right, space stops, `1`-`4` pick the
intention (go-forward, turn-left, turn-right, take-elevator), `p` follows the
planner's intention again, `r` starts / ends a recorded episode, `e` e-stop,
`q` or Ctrl-C quits (the robot stops). Commands go on `cmd/teleop` at 15 Hz,
which the supervisor obeys over the controller; a key press holds for
`hold_s` and then the command decays to zero.
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import threading
import time
from dataclasses import dataclass

from core.config import check
from core.modes import Mode
from stack.apps.demos import DemoWriter, Episode
from stack.runtime import messages as m
from stack.runtime.bus import Bus

log = logging.getLogger(__name__)
SOURCE = "teleop"


@dataclass(frozen=True)
class TeleopConfig:
    """Steps per key press and how long a press holds."""

    velocity_step: float = 0.2
    yaw_rate_step: float = 0.3
    max_velocity: float = 1.0
    max_yaw_rate: float = 1.0
    hold_s: float = 0.6

    def __post_init__(self) -> None:
        for name in ("velocity_step", "yaw_rate_step", "max_velocity", "max_yaw_rate", "hold_s"):
            v = getattr(self, name)
            check(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                  "TeleopConfig", name, v, "expected a finite number > 0")


class TeleopCore:
    """Key presses -> (velocity, yaw_rate) and the intention to record, without a terminal or a bus."""

    def __init__(self, config: TeleopConfig | None = None) -> None:
        self.config = config or TeleopConfig()
        self.velocity = self.yaw_rate = 0.0
        self.last_key = -math.inf
        self.typed_mode: Mode | None = None
        self.planner_mode: Mode | None = None
        self.quit = self.toggle_record = self.estop = False

    def key(self, ch: str, now: float) -> None:
        c = self.config
        if ch == "w":
            self.velocity = min(self.velocity + c.velocity_step, c.max_velocity)
        elif ch == "s":
            self.velocity = max(self.velocity - c.velocity_step, -c.max_velocity)
        elif ch == "a":
            self.yaw_rate = min(self.yaw_rate + c.yaw_rate_step, c.max_yaw_rate)
        elif ch == "d":
            self.yaw_rate = max(self.yaw_rate - c.yaw_rate_step, -c.max_yaw_rate)
        elif ch == " ":
            self.velocity = self.yaw_rate = 0.0
        elif ch in "1234":
            self.typed_mode = Mode(int(ch) - 1)
        elif ch == "p":
            self.typed_mode = None
        elif ch == "r":
            self.toggle_record = True
        elif ch == "e":
            self.estop = True
        elif ch in ("q", "\x03", "\x1b"):
            self.quit = True
        else:
            return
        self.last_key = now

    def command(self, now: float) -> tuple[float, float]:
        """The command to send now (zero once `hold_s` has passed since the last key)."""
        if now - self.last_key > self.config.hold_s:
            self.velocity = self.yaw_rate = 0.0
        return self.velocity, self.yaw_rate

    @property
    def mode(self) -> Mode:
        """The intention recorded with the demonstration: typed by the user, else the planner's."""
        if self.typed_mode is not None:
            return self.typed_mode
        return self.planner_mode if self.planner_mode is not None else Mode.GO_FORWARD


@contextlib.contextmanager
def raw_terminal():
    """The terminal in cbreak mode (keys without Enter), restored on exit."""
    import termios
    import tty

    fd = sys.stdin.fileno()
    old = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, old)


def read_key(timeout_s: float) -> str | None:
    import select

    ready, _, _ = select.select([sys.stdin], [], [], timeout_s)
    return sys.stdin.read(1) if ready else None


class TeleopSession:
    """Teleop on a bus without a terminal: `key(ch)` and `tick()` (call at `rate_hz`); `close()` stops.

    While an episode is being recorded, every camera frame becomes a step: the frame, the
    intention (typed or the planner's), the operator's command (`actions`), the supervisor's
    `cmd/safe` (`executed`) and the pose estimate.
    """

    def __init__(self, bus: Bus, config: TeleopConfig | None = None, record_dir: str | None = None) -> None:
        self.bus, self.core = bus, TeleopCore(config)
        self.pub = bus.publisher(bus.keys.cmd(SOURCE))
        self.lock = threading.Lock()
        self.writer = DemoWriter(record_dir) if record_dir else None
        self.episode: Episode | None = None
        self.saved: list = []
        self.safe, self.pose, self.state = (0.0, 0.0), (math.nan,) * 4, ""
        k = bus.keys
        bus.subscribe(k.camera_rgb, m.Frame, self._on_frame)
        bus.subscribe(k.intention, m.Intention, self._on_intention)
        bus.subscribe(k.cmd_safe, m.SafeCommand, self._on_safe)
        bus.subscribe(k.pose, m.PoseEstimate, self._on_pose)
        bus.subscribe(k.supervisor_state, m.SupervisorState, self._on_state)

    def _on_frame(self, msg: m.Frame) -> None:
        with self.lock:
            if self.episode is not None and self.writer is not None:
                self.writer.add_step(self.episode, msg.image, self.core.mode, self.core.command(time.monotonic()),
                                     self.safe, self.pose, msg.stamp)

    def _on_intention(self, msg: m.Intention) -> None:
        self.core.planner_mode = msg.mode

    def _on_safe(self, msg: m.SafeCommand) -> None:
        self.safe = (msg.velocity, msg.yaw_rate)

    def _on_pose(self, msg: m.PoseEstimate) -> None:
        self.pose = (msg.x, msg.y, msg.yaw, msg.level)

    def _on_state(self, msg: m.SupervisorState) -> None:
        self.state = f"{msg.state}: {msg.reason}"

    @property
    def recording(self) -> bool:
        return self.episode is not None

    def key(self, ch: str) -> None:
        with self.lock:
            self.core.key(ch.lower(), time.monotonic())
        if self.core.estop:
            self.core.estop = False
            with contextlib.suppress(Exception):
                self.bus.query(self.bus.keys.supervisor_control, {"action": "estop"}, timeout_s=0.5)
        if self.core.toggle_record:
            self.core.toggle_record = False
            if self.writer is None:
                log.warning("teleop: not recording (start with --record DIR)")
            else:
                self._toggle()

    def _toggle(self) -> None:
        with self.lock:
            if self.episode is None:
                self.episode = Episode()
                return
            ep, self.episode = self.episode, None
        path = self.writer.write(ep)
        if path is not None:
            self.saved.append(path)

    def tick(self) -> tuple[float, float]:
        """Publish the current command; returns it."""
        with self.lock:
            v, w = self.core.command(time.monotonic())
        self.pub.put(m.Command(time.time(), 0, SOURCE, v, w))
        return v, w

    def close(self) -> None:
        """Zero commands, and the open episode written."""
        for _ in range(3):
            self.pub.put(m.Command(time.time(), 0, SOURCE, 0.0, 0.0))
        if self.episode is not None and self.writer is not None:
            self._toggle()


def run_teleop(bus: Bus, config: TeleopConfig | None = None, record_dir: str | None = None,
               rate_hz: float = 15.0) -> int:
    """The interactive terminal loop; returns when the user quits."""
    session = TeleopSession(bus, config, record_dir)
    print(__doc__.split("\n\n")[1], file=sys.stderr)
    period = 1.0 / rate_hz
    next_t = time.monotonic()
    with raw_terminal():
        try:
            while not session.core.quit:
                ch = read_key(max(0.0, next_t - time.monotonic()))
                if ch is not None:
                    session.key(ch)
                now = time.monotonic()
                if now >= next_t:
                    v, w = session.tick()
                    rec = " REC" if session.recording else ""
                    print(f"\rv {v:+.2f} m/s  w {w:+.2f} rad/s  mode {session.core.mode.label:<13}{rec} "
                          f"| {session.state[:50]:<50}", end="", file=sys.stderr)
                    next_t = max(next_t + period, now)
        finally:
            session.close()
            for path in session.saved:
                print(f"\nsaved {path}", file=sys.stderr)
            print(file=sys.stderr)
    return 0
