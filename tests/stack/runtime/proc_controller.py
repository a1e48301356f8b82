"""A controller node in its own process (fixed-output policy), for the process-kill test.

Usage: python proc_controller.py ENDPOINT ROBOT
"""

import signal
import sys
import threading
from types import SimpleNamespace

from stack.runtime.bus import Bus, BusConfig, free_endpoint
from stack.runtime.nodes.controller import ControllerCore, ControllerNode


class Policy:
    def reset(self):
        pass

    def step(self, frame, mode):
        return SimpleNamespace(velocity=0.5, yaw_rate=0.0, velocity_std=0.0, yaw_rate_std=0.0)


def main() -> int:
    endpoint, robot = sys.argv[1], sys.argv[2]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with (
        Bus.open(BusConfig(listen=(free_endpoint(),), connect=(endpoint,)), robot, "proc") as bus,
        ControllerNode(bus, ControllerCore(Policy())),
    ):
        print("ready", flush=True)
        stop.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
