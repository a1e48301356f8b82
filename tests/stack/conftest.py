"""Fakes and a whole in-process stack over a real zenoh bus (fake robot, policy, planner, localizer)."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from core.modes import Mode
from stack.runtime.bus import Bus, BusConfig, free_endpoint
from stack.runtime.nodes.camera import CameraCore, CameraNode, CameraNodeConfig
from stack.runtime.nodes.controller import ControllerCore, ControllerNode
from stack.runtime.nodes.localization import LocalizationCore, LocalizationNode
from stack.runtime.nodes.planner import PlannerCore, PlannerNode
from stack.runtime.nodes.supervisor import SupervisorCore, SupervisorNode
from supervisor.config import SupervisorConfig
from supervisor.core import Supervisor


class FakeRobot:
    """A backend: integrates the commanded velocity (honouring the end time and `expires_at`), renders noise frames."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.x = self.y = self.yaw = 0.0
        self.v = self.w = 0.0
        self.until = 0.0
        self.t = time.monotonic()
        self.log: list[tuple[float, float, float]] = []  # (monotonic, v, w) of every call
        self.ends: list[float] = []  # per velocity command: the monotonic time it stops being executed
        self.rng = np.random.default_rng(0)
        self.fail_next = False

    def _advance(self) -> None:
        now = time.monotonic()
        dt, self.t = now - self.t, now
        if now > self.until:
            self.v = self.w = 0.0
        self.yaw += self.w * dt
        self.x += self.v * dt * math.cos(self.yaw)
        self.y += self.v * dt * math.sin(self.yaw)

    def send_velocity(self, v: float, w: float, duration_s: float, expires_at: float | None = None) -> None:
        with self.lock:
            if self.fail_next:
                self.fail_next = False
                raise RuntimeError("link dropped")
            self._advance()
            until = time.monotonic() + duration_s
            self.v, self.w, self.until = v, w, until if expires_at is None else min(until, expires_at)
            self.log.append((time.monotonic(), v, w))
            self.ends.append(self.until)

    def stop(self) -> None:
        with self.lock:
            self._advance()
            self.v = self.w = 0.0
            self.log.append((time.monotonic(), 0.0, 0.0))

    def latest_frame(self):
        return self.rng.integers(0, 255, (16, 16, 3), dtype=np.uint8)

    def odometry(self):
        with self.lock:
            self._advance()
            return (self.x, self.y, self.yaw)

    def moving(self) -> bool:
        with self.lock:
            return bool(self.log) and (self.log[-1][1] != 0.0 or self.log[-1][2] != 0.0)

    def moves_until(self) -> float:
        """The latest monotonic time any velocity command sent so far lets the robot move (its end time)."""
        with self.lock:
            return max(self.ends, default=-math.inf)

    def last_stop_after(self, t0: float) -> float | None:
        """Monotonic time of the first zero command after t0 (None if none)."""
        with self.lock:
            for t, v, w in self.log:
                if t >= t0 and v == 0.0 and w == 0.0:
                    return t
        return None


class FakePolicy:
    def __init__(self, velocity: float = 0.5, yaw_rate: float = 0.1) -> None:
        self.velocity, self.yaw_rate = velocity, yaw_rate
        self.steps: list[Mode] = []
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def step(self, frame, mode):
        if not (isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.ndim == 3):
            raise TypeError("bad frame")
        self.steps.append(Mode(mode))
        return SimpleNamespace(velocity=self.velocity, yaw_rate=self.yaw_rate, velocity_std=0.0, yaw_rate_std=0.0)


@dataclass
class FakeRoute:
    length_m: float = 20.0
    eta_s: float = 30.0
    maneuvers: list = field(
        default_factory=lambda: [SimpleNamespace(mode=Mode.TURN_LEFT, at_m=10.0, node=2, level=1.0)]
    )


class FakePlanner:
    def __init__(self) -> None:
        self.calls: list = []

    def plan(self, origin, destination, heading=None):
        if destination == "nowhere":
            raise ValueError("unknown place 'nowhere'")
        self.calls.append((origin, destination))
        return FakeRoute()


class FakeTracker:
    """Turns left between x = 5 and 8, arrives at x >= `goal_x`."""

    def __init__(self, route, goal_x: float = 1e9) -> None:
        self.route, self.goal_x = route, goal_x

    def update(self, p):
        mode = Mode.TURN_LEFT if 5.0 <= p.x < 8.0 else Mode.GO_FORWARD
        arrived = p.x >= self.goal_x
        return SimpleNamespace(
            mode=mode,
            last_node=1,
            next_node=2,
            edge=(1, 2),
            dist_to_maneuver_m=3.0,
            next_maneuver_mode=Mode.TURN_LEFT,
            dist_remaining_m=max(self.goal_x - p.x, 0.0),
            eta_s=10.0,
            arrived=arrived,
            replanned=False,
            replans=0,
            off_route_m=0.0,
            reason="",
        )


class FakeLocalizer:
    """Dead reckoning, like the Localizer API."""

    def __init__(self) -> None:
        self.x = self.y = self.yaw = 0.0
        self.level = 1.0
        self.fixes = 0

    def predict(self, dx, dy, dyaw, stamp):
        if not all(math.isfinite(v) for v in (dx, dy, dyaw)):
            return False
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self.x += c * dx - s * dy
        self.y += s * dx + c * dy
        self.yaw += dyaw
        return True

    def update_fix(self, x, y, sigma, stamp):
        self.fixes += 1
        return True

    def begin_level_change(self, level):
        self.level_target = level

    def end_level_change(self, level=None):
        self.level = level if level is not None else self.level_target

    def estimate(self):
        return SimpleNamespace(
            x=self.x,
            y=self.y,
            yaw=self.yaw,
            level=self.level,
            cov=np.eye(3) * 0.01,
            edge=(1, 2, 0),
            along_m=self.x,
            confidence=0.9,
            lost=False,
            stamp=0.0,
        )


def make_pose(x, y, yaw, level, sigma_m, stamp):
    return SimpleNamespace(x=x, y=y, yaw=yaw, level=level, sigma_m=sigma_m, stamp=stamp)


def stack_supervisor_config(**kw) -> SupervisorConfig:
    base = dict(command_timeout_s=0.3, frame_timeout_s=0.35, pose_timeout_s=0.35, max_accel=10.0, max_yaw_accel=10.0)
    base.update(kw)
    return SupervisorConfig(**base)


class Harness:
    """A whole stack in this process: every node on its own bus view of one session."""

    def __init__(self, bus: Bus, goal_x: float = 1e9) -> None:
        self.bus, self.robot, self.policy = bus, FakeRobot(), FakePolicy()
        self.planner = FakePlanner()
        self.loc = FakeLocalizer()
        self.goal_x = goal_x
        self.nodes: dict[str, object] = {}
        self.gate = Supervisor(stack_supervisor_config())
        self.sup_core = SupervisorCore(self.gate, self.robot, send_duration_s=0.5)

    def start(self, name: str):
        make = {
            "camera": lambda: CameraNode(
                self.bus,
                CameraCore(self.robot.latest_frame, self.robot.odometry),
                CameraNodeConfig(frame_hz=15.0, fix_hz=0.0),
            ),
            "localization": lambda: LocalizationNode(self.bus, LocalizationCore(self.loc)),
            "planner": lambda: PlannerNode(
                self.bus, PlannerCore(self.planner, lambda r: FakeTracker(r, self.goal_x), make_pose)
            ),
            "controller": lambda: ControllerNode(self.bus, ControllerCore(self.policy)),
            "supervisor": lambda: SupervisorNode(self.bus, self.sup_core),
        }
        node = make[name]().start()
        self.nodes[name] = node
        return node

    def kill(self, name: str) -> None:
        self.nodes.pop(name).close()

    def close(self) -> None:
        for name in ("supervisor", "controller", "planner", "localization", "camera"):
            if name in self.nodes:
                self.kill(name)


@pytest.fixture(autouse=True)
def _patient_queries(monkeypatch):
    """In-process `Bus.query` calls wait up to 30 s for their answer: the 2 s default suits a person at a
    terminal, not a test on a loaded machine (an answer that comes at once still returns at once)."""
    import inspect

    assert list(inspect.signature(Bus.query).parameters)[-1] == "timeout_s"
    monkeypatch.setattr(Bus.query, "__defaults__", (*Bus.query.__defaults__[:-1], 30.0))


@pytest.fixture
def endpoint() -> str:
    return free_endpoint()


@pytest.fixture
def bus(endpoint):
    with Bus.open(BusConfig(listen=(endpoint,)), "testbot", "test") as b:
        yield b


@pytest.fixture
def harness(bus):
    h = Harness(bus)
    for name in ("supervisor", "camera", "localization", "planner", "controller"):
        h.start(name)
    yield h
    h.close()


@pytest.fixture
def fakes(wait_until):
    """The fake classes, for tests that build their own set-up (and `wait_until`, from tests/conftest.py)."""
    return SimpleNamespace(
        FakeRobot=FakeRobot,
        FakePolicy=FakePolicy,
        FakePlanner=FakePlanner,
        FakeTracker=FakeTracker,
        FakeLocalizer=FakeLocalizer,
        make_pose=make_pose,
        Harness=Harness,
        wait_until=wait_until,
        stack_supervisor_config=stack_supervisor_config,
    )
