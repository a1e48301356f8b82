"""A Spot emulator for tests and demos: the real `bosdyn-client` drives a simulated Spot over gRPC/TLS."""

from supervisor.emulator.robot import EmulatedRobot, EmulatorConfig
from supervisor.emulator.server import FAULTS, SpotEmulator

__all__ = ["FAULTS", "EmulatedRobot", "EmulatorConfig", "SpotEmulator"]
