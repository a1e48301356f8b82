"""`SpotEmulator`: the emulated Spot on a loopback gRPC server with TLS, plus its physics thread.

with SpotEmulator(world) as emu:
    sdk = bosdyn.client.create_standard_sdk("me")
    sdk.load_robot_cert(str(emu.ca_path))
    robot = sdk.create_robot("127.0.0.1")
    robot.update_secure_channel_port(emu.port)
    robot.authenticate("user", "password")
    ...
    emu.inject("lease_revoked")
"""

from __future__ import annotations

import logging
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent import futures
from pathlib import Path

import grpc

from supervisor.emulator.config import EmulatorConfig
from supervisor.emulator.robot import EmulatedRobot
from supervisor.emulator.services import add_all
from supervisor.emulator.tls import generate_tls
from supervisor.errors import SupervisorError
from supervisor.world import SimWorld

log = logging.getLogger(__name__)

FAULTS = ("lease_revoked", "estop_tripped", "clock_skew", "dropped_link")
"""Faults `SpotEmulator.inject` knows."""


class SpotEmulator:
    """A Spot the real `bosdyn-client` can talk to, backed by a `SimWorld` (see the module docstring)."""

    def __init__(
        self,
        world: SimWorld | Callable[[], SimWorld],
        config: EmulatorConfig | None = None,
        cert_dir: str | Path | None = None,
    ):
        """`world` or a factory called in the physics thread (MuJoCo GL contexts belong to one thread)."""
        self.config = config or EmulatorConfig()
        self.robot = EmulatedRobot(None, self.config)
        self._world = world
        self._ready = threading.Event()
        self._world_error: BaseException | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix="spot-emulator-") if cert_dir is None else None
        self.tls = generate_tls(cert_dir if cert_dir is not None else self._tmp.name)
        self._server: grpc.Server | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.port = 0

    @property
    def ca_path(self) -> Path:
        """The CA certificate clients load with `sdk.load_robot_cert(...)`."""
        assert self.tls.ca_path is not None  # always written by __init__
        return self.tls.ca_path

    def start(self) -> SpotEmulator:
        """Start the server and the physics thread; `port` is then the bound port."""
        if self._server is not None:
            return self
        server = grpc.server(futures.ThreadPoolExecutor(max_workers=8, thread_name_prefix="spot-emulator"))
        add_all(server, self.robot)
        creds = grpc.ssl_server_credentials([(self.tls.server_key, self.tls.server_cert)])
        address = f"{self.config.host}:{self.config.port}"
        try:
            port = server.add_secure_port(address, creds)
        except RuntimeError as err:
            raise SupervisorError(f"Spot emulator cannot listen on {address}: {err}") from err
        if port == 0:
            raise SupervisorError(f"Spot emulator cannot listen on {address} (port in use?)")
        self._stop.clear()
        self._ready.clear()
        self._thread = threading.Thread(target=self._physics, name="spot-emulator-physics", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._world_error is not None:
            self._stop.set()
            raise SupervisorError(f"Spot emulator: the simulator failed to start: {self._world_error}")
        server.start()
        self._server, self.port = server, port
        log.info("Spot emulator listening on %s:%d", self.config.host, port)
        return self

    def _physics(self) -> None:
        world = self._world
        is_world = all(callable(getattr(world, m, None)) for m in ("apply_command", "advance", "odometry"))
        try:
            self.robot.attach(world if is_world else world())
        except Exception as err:  # reported by start() as a clear error
            self._world_error = err
            self._ready.set()
            return
        self._ready.set()
        period = 1.0 / self.config.physics_rate_hz
        last = time.monotonic()
        next_t = last + period
        while not self._stop.wait(max(0.0, next_t - time.monotonic())):
            now = time.monotonic()
            self.robot.step(min(now - last, 5 * period))
            last = now
            next_t += period
            if next_t < now:  # fell behind (a stalled machine): do not try to catch up
                next_t = now + period

    def stop(self) -> None:
        """Stop the physics thread and the server."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._server is not None:
            self._server.stop(grace=0.2).wait(2.0)
            self._server = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> SpotEmulator:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def inject(self, fault: str, value: float = 5.0) -> None:
        """Inject a fault: `lease_revoked`, `estop_tripped`, `clock_skew` (jump the robot clock by
        `value` seconds), `dropped_link` (every RPC fails until `clear("dropped_link")`)."""
        r = self.robot
        if fault == "lease_revoked":
            r.revoke_lease("lease revoked (fault injection)")
        elif fault == "estop_tripped":
            r.trip_estop()
        elif fault == "clock_skew":
            r.skew_clock(value)
        elif fault == "dropped_link":
            with r.lock:
                r.link_dropped = True
                r.events.append("link dropped")
        else:
            raise SupervisorError(f"unknown fault {fault!r}; valid faults: {', '.join(FAULTS)}")

    def clear(self, fault: str) -> None:
        """Undo a fault where that makes sense (e-stop trip, dropped link, clock skew)."""
        r = self.robot
        if fault == "estop_tripped":
            r.release_estop_trip()
        elif fault == "dropped_link":
            with r.lock:
                r.link_dropped = False
        elif fault == "clock_skew":
            with r.lock:
                r.clock_skew = 0.0
        elif fault not in FAULTS:
            raise SupervisorError(f"unknown fault {fault!r}; valid faults: {', '.join(FAULTS)}")
