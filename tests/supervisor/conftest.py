"""Fixtures of the supervisor tests: a kinematic unicycle world with a plain camera, and the Spot
backend's settings for tests against the emulator on a loaded machine."""

from __future__ import annotations

import math

import numpy as np
import pytest


class FakeWorld:
    """A unicycle following (velocity, yaw rate) exactly, rendering a frame that encodes x."""

    def __init__(self, h: int = 48, w: int = 64) -> None:
        self.x = self.y = self.yaw = 0.0
        self.cmd = (0.0, 0.0)
        self.t = 0.0
        self.h, self.w = h, w
        self.commands: list[tuple[float, float, float]] = []  # (t, v, w) when nonzero

    def apply_command(self, velocity: float, yaw_rate: float) -> None:
        self.cmd = (float(velocity), float(yaw_rate))

    def advance(self, dt: float) -> None:
        v, w = self.cmd
        if v or w:
            self.commands.append((self.t, v, w))
        self.x += v * math.cos(self.yaw) * dt
        self.y += v * math.sin(self.yaw) * dt
        self.yaw += w * dt
        self.t += dt

    def render(self) -> np.ndarray:
        img = np.zeros((self.h, self.w, 3), np.uint8)
        img[..., 0] = int(self.x * 10) % 256
        img[..., 1] = 128
        return img

    def odometry(self):
        return (self.x, self.y, self.yaw)


@pytest.fixture
def fake_world() -> FakeWorld:
    return FakeWorld()


LONG_END_S = 2.5
"""The longest end time the emulator tests may give a command (the emulator refuses more than 3 s ahead)."""


@pytest.fixture
def spot_config(monkeypatch):
    """A maker of the `SpotConfig` that reaches an emulator, for tests of behaviour (not of speed).

    The robot's guard caps a command's end time at 0.6 s ahead and an RPC at 0.3 s: on a loaded
    machine a command can spend that long in the gRPC stack and arrive expired, which is then a
    correct clock fault, not the behaviour under test. Here the cap is `LONG_END_S` and the RPC
    limit 10 s; tests pass the end times they reason about. The 0.6 s cap itself is tested with a
    fake clock (test_supervisor_spot_expiry.py)."""
    from supervisor.backends import spot

    monkeypatch.setattr(spot, "MAX_END_TIME_S", LONG_END_S)

    def make(emu, **kw):
        kw = {"max_duration_s": LONG_END_S, "rpc_timeout_s": 10.0, **kw}
        return spot.SpotConfig("127.0.0.1", emu.port, str(emu.ca_path), **kw)

    return make
