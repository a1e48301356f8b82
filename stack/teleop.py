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

from stack import messages as m
from stack.bus import Bus
from stack.demos import DemoWriter, Episode
from stack.modes import Mode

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
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"TeleopConfig.{name} must be > 0, got {v!r}")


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


def run_teleop(bus: Bus, config: TeleopConfig | None = None, record_dir: str | None = None,
               rate_hz: float = 15.0) -> int:
    """The interactive loop; returns when the user quits."""
    core = TeleopCore(config)
    pub = bus.publisher(bus.keys.cmd(SOURCE))
    lock = threading.Lock()
    writer = DemoWriter(record_dir) if record_dir else None
    episode: Episode | None = None
    latest = {"safe": (0.0, 0.0), "pose": (math.nan,) * 4, "state": ""}

    def on_frame(msg: m.Frame) -> None:
        with lock:
            if episode is not None and writer is not None:
                writer.add_step(episode, msg.image, core.mode, core.command(time.monotonic()), latest["safe"],
                                latest["pose"], msg.stamp)

    def on_intention(msg: m.Intention) -> None:
        core.planner_mode = msg.mode

    def on_safe(msg: m.SafeCommand) -> None:
        latest["safe"] = (msg.velocity, msg.yaw_rate)

    def on_pose(msg: m.PoseEstimate) -> None:
        latest["pose"] = (msg.x, msg.y, msg.yaw, msg.level)

    def on_state(msg: m.SupervisorState) -> None:
        latest["state"] = f"{msg.state}: {msg.reason}"

    bus.subscribe(bus.keys.camera_rgb, m.Frame, on_frame)
    bus.subscribe(bus.keys.intention, m.Intention, on_intention)
    bus.subscribe(bus.keys.cmd_safe, m.SafeCommand, on_safe)
    bus.subscribe(bus.keys.pose, m.PoseEstimate, on_pose)
    bus.subscribe(bus.keys.supervisor_state, m.SupervisorState, on_state)
    print(__doc__.split("\n\n")[1], file=sys.stderr)
    period = 1.0 / rate_hz
    next_t = time.monotonic()
    with raw_terminal():
        try:
            while not core.quit:
                ch = read_key(max(0.0, next_t - time.monotonic()))
                now = time.monotonic()
                if ch is not None:
                    with lock:
                        core.key(ch.lower(), now)
                if core.estop:
                    core.estop = False
                    with contextlib.suppress(Exception):
                        bus.query(bus.keys.supervisor_control, {"action": "estop"}, timeout_s=0.5)
                if core.toggle_record and writer is not None:
                    core.toggle_record = False
                    with lock:
                        if episode is None:
                            episode = Episode()
                        else:
                            path = writer.write(episode)
                            episode = None
                            print(f"\r\nsaved {path}", file=sys.stderr)
                if now >= next_t:
                    v, w = core.command(now)
                    pub.put(m.Command(time.time(), 0, SOURCE, v, w))
                    rec = " REC" if episode is not None else ""
                    print(f"\rv {v:+.2f} m/s  w {w:+.2f} rad/s  mode {core.mode.label:<13}{rec} "
                          f"| {latest['state'][:50]:<50}", end="", file=sys.stderr)
                    next_t += period
                    if now > next_t:
                        next_t = now + period
        finally:
            for _ in range(3):
                pub.put(m.Command(time.time(), 0, SOURCE, 0.0, 0.0))
            if episode is not None and writer is not None:
                writer.write(episode)
            print(file=sys.stderr)
    return 0
