"""A Spot emulator for tests and demos: the real `bosdyn-client` drives a simulated Spot over gRPC/TLS."""

from supervisor.emulator.config import EmulatorConfig
from supervisor.emulator.robot import EmulatedRobot
from supervisor.emulator.server import FAULTS, SpotEmulator

__all__ = ["FAULTS", "EmulatedRobot", "EmulatorConfig", "SpotEmulator"]
