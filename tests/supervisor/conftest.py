"""Fixtures of the supervisor tests: a kinematic unicycle world with a plain camera."""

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
