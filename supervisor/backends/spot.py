"""The `spot` backend: a Boston Dynamics Spot through the official `bosdyn-client` SDK.

`connect()`: authenticate with BOSDYN_CLIENT_USERNAME / BOSDYN_CLIENT_PASSWORD (never logged),
time sync, an E-Stop endpoint with keep-alive, the body lease with keep-alive, power on, stand.
`send_velocity()` sends `synchro_velocity_command` with `end_time_secs = now + duration`
(at most 0.6 s ahead), and never later than the command's `expires_at` (its stamp plus the
supervisor's staleness limit, on `time.monotonic()`, converted to local wall time here and to robot
time by the SDK's time sync): a supervisor that dies or stalls cannot extend an old command. Call it
at 10-20 Hz. Expired / too-distant commands (clock skew), lease
loss, e-stop trips, motor power loss and link errors become faults in `status()`: the robot is
then not commanded to move, and stops by itself when its last command's end time passes.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from dataclasses import dataclass

import numpy as np

from core.config import check
from supervisor.backends.base import Odometry, RobotBackend
from supervisor.backends.camera import RealSenseCamera, decode_spot_image
from supervisor.backends.redact import RedactCredentials
from supervisor.errors import BackendError

log = logging.getLogger(__name__)

USERNAME_ENV, PASSWORD_ENV = "BOSDYN_CLIENT_USERNAME", "BOSDYN_CLIENT_PASSWORD"
MAX_END_TIME_S = 0.6
BLOCKING = ("estop", "power", "lease")  # faults that forbid sending motion until recover()


def _sdk_errors() -> tuple[type[Exception], ...]:
    """The SDK's exception bases (its lease module has its own)."""
    from bosdyn.client import exceptions, lease

    return (exceptions.Error, lease.Error)


@dataclass(frozen=True)
class SpotConfig:
    """How to reach and drive the robot."""

    hostname: str = "192.168.80.3"
    port: int | None = None
    """Secure-channel port (None: the SDK default, 443); the emulator prints its port."""
    ca_cert: str | None = None
    """Robot CA certificate file (None: the SDK's bundled Boston Dynamics CA)."""
    client_name: str = "decision-nav"
    max_duration_s: float = MAX_END_TIME_S
    """Velocity command end time = now + min(duration, this); at most 0.6 s."""
    rpc_timeout_s: float = 0.3
    estop_timeout_s: float = 5.0
    estop_role: str = "decision-nav"
    """The E-Stop slot the stack registers in, beside the operator's; it never replaces their configuration."""
    take_lease: bool = False
    """Take the lease even if another client holds it (otherwise fail with a clear error)."""
    reclaim_lease: bool = False
    """Take the lease when its holder is this same program on this machine under another process id (a
    crashed predecessor, as a restarted `--split` robot group finds it); any other holder is the clear error."""
    camera: str = "spot"
    """"spot" (the image service), "realsense" (pyrealsense2) or "none"."""
    camera_source: str = "frontleft_fisheye_image"
    camera_rate_hz: float = 15.0
    state_rate_hz: float = 10.0
    power_off_on_close: bool = True

    def __post_init__(self) -> None:
        c = "SpotConfig"
        check(isinstance(self.hostname, str) and bool(self.hostname), c, "hostname", self.hostname,
              "expected the robot's address, e.g. 192.168.80.3")
        check(self.port is None or (_number(self.port) and self.port == int(self.port) and 0 < self.port < 65536),
              c, "port", self.port, "expected a TCP port in 1..65535, or null for the SDK's 443")
        check(_number(self.max_duration_s) and 0 < self.max_duration_s <= MAX_END_TIME_S, c, "max_duration_s",
              self.max_duration_s, f"expected seconds in (0, {MAX_END_TIME_S}]")
        for name in ("rpc_timeout_s", "estop_timeout_s", "camera_rate_hz", "state_rate_hz"):
            v = getattr(self, name)
            check(_number(v) and v > 0, c, name, v, "expected a finite number > 0")
        check(self.camera in ("spot", "realsense", "none"), c, "camera", self.camera,
              "expected spot, realsense or none")


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def estop_plan(config, status, name: str, role: str):
    """How the stack joins the robot's E-Stop system without touching the operator's endpoints:
    ("register", slot, others): register in `slot` of the active `config` (a slot with the stack's
    `role`, the stack's own from an earlier run, or any slot nobody has registered);
    ("configure", None, []): no endpoint is registered, a configuration with the stack's endpoint alone
    deregisters nobody; ("share", None, others): the operator's endpoints are registered and there is
    no slot for the stack, so it adds none (setting a configuration forgets every registration).
    `others`: the names of the endpoints registered by other clients."""
    registered = {e.endpoint.unique_id: e.endpoint for e in status.endpoints if e.endpoint.name}
    others = [f"{ep.name!r}" for ep in registered.values() if ep.name != name]
    roles = [ep.role for ep in config.endpoints]

    def free(ep) -> bool:
        mine = registered.get(ep.unique_id)
        return roles.count(ep.role) == 1 and (mine is None or mine.name == name)
    slots = [ep for ep in config.endpoints if free(ep)]
    for rank in (lambda ep: ep.role == role,
                 lambda ep: ep.unique_id in registered,  # the stack's own (a crashed run's)
                 lambda ep: True):
        hits = [ep for ep in slots if rank(ep)]
        if hits:
            return "register", hits[0], others
    if not registered:
        return "configure", None, []
    return "share", None, others


def _predecessor(holder: str, mine: str) -> bool:
    """Whether the SDK client name `holder` is `mine` but for the process id (`PREFIX HOST:PROGRAM-PID`):
    the same program on the same machine, another process."""
    a, _, pid_a = holder.rpartition("-")
    b, _, pid_b = mine.rpartition("-")
    return bool(a) and a == b and pid_a.isdigit() and pid_b.isdigit() and pid_a != pid_b


class SpotBackend(RobotBackend):
    """A real (or emulated) Spot; see the module docstring."""

    name = "spot"

    def __init__(self, config: SpotConfig | None = None, **kwargs) -> None:
        super().__init__()
        if config is not None and kwargs:
            raise ValueError(f"SpotBackend: pass a SpotConfig or keyword settings, not both ({sorted(kwargs)})")
        self.config = config or SpotConfig(**kwargs)
        self.robot = None
        self._cmd = None
        self._state_client = None
        self._image_client = None
        self._estop_keepalive = None
        self._lease_keepalive = None
        self._realsense: RealSenseCamera | None = None
        self._frame: np.ndarray | None = None
        self._odom: Odometry | None = None
        self._lock = threading.Lock()
        self._stop_evt = threading.Event()
        self._resync = threading.Event()
        self._threads: list[threading.Thread] = []
        self.sent = 0  # velocity commands the robot accepted
        self.gaps = 0  # accepted commands that came after the previous one had already ended (stutter)
        self._last_end = 0.0  # monotonic end of the last accepted command
        self._last_estop = ""
        self.estop_mode = ""  # "register", "configure" or "share" (`estop_plan`), once connected
        self.estop_others: list[str] = []  # the other clients' E-Stop endpoints registered at connect

    # ------------------------------------------------------------ connect
    def connect(self) -> None:
        """Authenticate, time-sync, E-Stop, lease, power on and stand; BackendError saying which step failed."""
        if self._connected:
            return
        import bosdyn.client

        SdkError = _sdk_errors()

        username, password = os.environ.get(USERNAME_ENV), os.environ.get(PASSWORD_ENV)
        if not username or not password:
            raise BackendError(f"set {USERNAME_ENV} and {PASSWORD_ENV} to the robot's credentials")
        cfg = self.config
        step = "creating the SDK"
        try:
            sdk = bosdyn.client.create_standard_sdk(cfg.client_name)
            if cfg.ca_cert:
                step = f"loading the robot CA {cfg.ca_cert}"
                sdk.load_robot_cert(cfg.ca_cert)
            robot = sdk.create_robot(cfg.hostname)
            if cfg.port:
                robot.update_secure_channel_port(int(cfg.port))
            self.robot = robot
            step = "authenticating"
            self._redact_auth_logs(robot)
            robot.authenticate(username, password, timeout=5.0)
            step = "time sync"
            robot.time_sync.wait_for_sync(timeout_sec=5.0)
            self._setup_estop()
            step = "acquiring the lease"
            self._setup_lease()
            step = "powering on"
            robot.power_on(timeout_sec=20)
            step = "standing"
            self._stand()
        except BackendError:
            self._shutdown_keepalives()
            raise
        except (*SdkError, OSError, RuntimeError) as err:
            self._shutdown_keepalives()
            raise BackendError(f"Spot at {cfg.hostname}: {step} failed: {type(err).__name__}: {err}") from err
        self._connected = True
        if cfg.camera == "realsense":
            self._realsense = RealSenseCamera(fps=int(cfg.camera_rate_hz))
            self._realsense.open()
        self._start_threads()
        log.info("Spot %s connected, powered and standing", cfg.hostname)

    @staticmethod
    def _redact_auth_logs(robot) -> None:
        from bosdyn.client.auth import AuthClient

        authority = robot._bootstrap_service_authorities[AuthClient.default_service_name]
        client = robot.ensure_client(AuthClient.default_service_name, robot.ensure_secure_channel(authority))
        client.logger.getChild("GetAuthToken").addFilter(RedactCredentials())

    def _setup_estop(self) -> None:
        """The stack's own E-Stop endpoint, beside the operator's (never replacing them): see `estop_plan`."""
        from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive

        cfg = self.config
        client = self.robot.ensure_client(EstopClient.default_service_name)
        config, status = client.get_config(), client.get_status()
        action, slot, others = estop_plan(config, status, cfg.client_name, cfg.estop_role)
        self.estop_mode, self.estop_others = action, others
        if action == "register":  # a free slot of the active config: nobody else's registration changes
            timeout = slot.timeout.seconds + slot.timeout.nanos * 1e-9  # the slot's own, when it has one
            endpoint = EstopEndpoint(client, cfg.client_name, timeout or cfg.estop_timeout_s, role=slot.role)
            endpoint.register(config.unique_id)
            log.info("E-Stop: registered %r in the slot %r of the robot's configuration%s", cfg.client_name,
                     slot.role, f", beside {', '.join(others)}" if others else "")
        elif action == "configure":  # nobody is registered: a configuration of the stack's own loses nothing
            endpoint = EstopEndpoint(client, cfg.client_name, cfg.estop_timeout_s)
            endpoint.force_simple_setup()
            log.info("E-Stop: no endpoint was registered; configured %r as the robot's E-Stop", cfg.client_name)
        else:  # "share": a new configuration would deregister the operator's endpoints
            log.warning("E-Stop: %s registered and no free slot for the stack (role %r); the stack registers no "
                        "endpoint of its own (a new E-Stop configuration would deregister theirs)",
                        ", ".join(others), cfg.estop_role)
            return
        self._estop_keepalive = EstopKeepAlive(endpoint)

    def _setup_lease(self) -> None:
        """Acquire the body lease (take it with `take_lease`, or from this program's crashed predecessor with
        `reclaim_lease`); a lease held by anyone else is one clear error."""
        from bosdyn.client.lease import LeaseClient, LeaseKeepAlive, ResourceAlreadyClaimedError

        client = self.robot.ensure_client(LeaseClient.default_service_name)
        if self.config.take_lease:
            client.take()
            log.warning("Spot %s: took the body lease (--take-lease)", self.config.hostname)
        else:
            try:
                client.acquire()
            except ResourceAlreadyClaimedError as err:
                owner = getattr(getattr(err, "response", None), "lease_owner", None)
                holder = owner.client_name if owner is not None else ""
                if not (self.config.reclaim_lease and _predecessor(holder, self._client_name())):
                    who = f" ({holder})" if holder else ""
                    raise BackendError(f"Spot at {self.config.hostname}: the body lease is held by another "
                                       f"client{who} (a crashed run or the tablet); pass --take-lease to take it"
                                       ) from None
                client.take()
                log.warning("Spot %s: took back the body lease from %s (this program's crashed predecessor)",
                            self.config.hostname, holder)
        self._lease_keepalive = LeaseKeepAlive(
            client, must_acquire=True, return_at_exit=True, on_failure_callback=self._on_lease_failure
        )

    def _client_name(self) -> str:
        """The name this process's SDK sends to the robot (`bosdyn.client.sdk.generate_client_name`)."""
        from bosdyn.client.sdk import generate_client_name

        return generate_client_name(self.config.client_name)

    def _stand(self) -> None:
        from bosdyn.client.robot_command import RobotCommandClient, blocking_stand
        from bosdyn.client.robot_state import RobotStateClient

        self._cmd = self.robot.ensure_client(RobotCommandClient.default_service_name)
        self._state_client = self.robot.ensure_client(RobotStateClient.default_service_name)
        blocking_stand(self._cmd, timeout_sec=10, update_frequency=10)

    def _on_lease_failure(self, err: Exception) -> None:
        from bosdyn.client.exceptions import LeaseUseError, RpcError

        if isinstance(err, RpcError):
            self._set_fault("link", f"lease keep-alive failed: {type(err).__name__}")
        elif isinstance(err, LeaseUseError):
            self._set_fault("lease", "lease lost (revoked or taken by another client)")
        else:
            self._set_fault("lease", f"lease keep-alive failed: {type(err).__name__}: {err}")

    # ------------------------------------------------------------ command
    def send_velocity(self, velocity: float, yaw_rate: float, duration_s: float,
                      expires_at: float | None = None) -> bool:
        """One velocity command ending min(duration_s, max_duration_s) from now and no later than
        `expires_at` (`time.monotonic()`; a command already expired becomes a stop); False if not sent."""
        from bosdyn.client import exceptions as ex
        from bosdyn.client import robot_command as rc
        from bosdyn.client.lease import LeaseNotOwnedByWallet, NoSuchLease
        from bosdyn.client.time_sync import TimeSyncError

        if not self._connected or self._cmd is None:
            return False
        bounds = (duration_s,) if expires_at is None else (duration_s, expires_at)
        if not all(math.isfinite(float(x)) for x in (velocity, yaw_rate, *bounds)):
            log.warning("spot backend: refused a non-finite command")
            return False
        with self._faults_lock:
            blocked = [k for k in BLOCKING if k in self._faults]
        if blocked:
            return False
        duration = min(float(duration_s), self.config.max_duration_s)
        if duration <= 0.0:
            self.stop()
            return False
        mono, wall = time.monotonic(), time.time()
        if expires_at is not None:
            duration = min(duration, float(expires_at) - mono)
            if duration <= 0.0:
                log.debug("spot backend: command expired %.3f s before it could be sent; stopping", -duration)
                self.stop()
                return True
        command = rc.RobotCommandBuilder.synchro_velocity_command(v_x=float(velocity), v_y=0.0, v_rot=float(yaw_rate))
        try:
            self._cmd.robot_command(command, end_time_secs=wall + duration, timeout=self.config.rpc_timeout_s)
        except (rc.ExpiredError, rc.TooDistantError, rc.NoTimeSyncError, TimeSyncError) as err:
            self._set_fault("clock", f"robot clock skew: command rejected ({type(err).__name__}); re-syncing")
            self._resync.set()
            return False
        except (ex.LeaseUseError, LeaseNotOwnedByWallet, NoSuchLease):
            self._set_fault("lease", "lease lost (revoked or taken by another client)")
            return False
        except rc.NotPoweredOnError:
            self._set_fault("power", "motors are off (e-stop or power loss)")
            return False
        except ex.RpcError as err:
            self._set_fault("link", f"robot unreachable: {type(err).__name__}")
            return False
        except ex.Error as err:
            self._set_fault("command", f"command refused: {type(err).__name__}: {err}")
            return False
        self._clear_fault("link")
        self._clear_fault("command")
        self.sent += 1
        if self.sent > 1 and mono > self._last_end:
            self.gaps += 1
            log.debug("spot backend: %.3f s without a valid command (send at 10-20 Hz)", mono - self._last_end)
        self._last_end = mono + duration
        return True

    def stop(self) -> None:
        """Send a stop command (no end time needed); errors only logged."""
        SdkError = _sdk_errors()
        from bosdyn.client.robot_command import RobotCommandBuilder

        if self._cmd is None:
            return
        try:
            self._cmd.robot_command(RobotCommandBuilder.stop_command(), timeout=self.config.rpc_timeout_s)
        except SdkError as err:
            log.info(
                "spot backend: stop command not delivered (%s); the robot stops at the end time", type(err).__name__
            )

    def recover(self) -> bool:
        """Try to clear faults: re-acquire the lease, re-sync time, power on and stand. True if ok."""
        SdkError = _sdk_errors()
        from bosdyn.client.lease import LeaseClient

        if self.robot is None:
            return False
        try:
            if "lease" in self._faults:
                client = self.robot.ensure_client(LeaseClient.default_service_name)
                if self.config.take_lease:
                    client.take()
                else:
                    client.acquire()
                self._clear_fault("lease")
            self.robot.time_sync.endpoint.establish_timesync(max_samples=5)
            self._clear_fault("clock")
            if not self.robot.is_estopped() and not self.robot.is_powered_on():
                self.robot.power_on(timeout_sec=20)
                self._stand()
        except SdkError as err:
            self._set_fault("recover", f"recovery failed: {type(err).__name__}: {err}")
            return False
        self._clear_fault("recover")
        self._last_estop = ""
        self._poll_state()
        return self.status().ok

    # ------------------------------------------------------------ threads
    def _start_threads(self) -> None:
        self._stop_evt.clear()
        targets = [("spot-state", self._state_loop)]
        if self.config.camera == "spot":
            targets.append(("spot-camera", self._camera_loop))
        for name, target in targets:
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)

    def _poll_state(self) -> None:
        from bosdyn.api import robot_state_pb2

        SdkError = _sdk_errors()
        from bosdyn.client.exceptions import RpcError
        from bosdyn.client.frame_helpers import get_odom_tform_body
        from bosdyn.client.lease import LeaseNotOwnedByWallet, NoSuchLease

        try:
            state = self._state_client.get_robot_state(timeout=max(0.5, self.config.rpc_timeout_s))
        except RpcError as err:
            self._set_fault("link", f"robot unreachable: {type(err).__name__}")
            return
        except SdkError as err:
            log.warning("spot backend: robot state failed: %s", err)
            return
        self._clear_fault("link")
        ks = state.kinematic_state
        try:
            pose = get_odom_tform_body(ks.transforms_snapshot)
            yaw = pose.rotation.to_yaw()
            vel = ks.velocity_of_body_in_odom
            v = math.cos(yaw) * vel.linear.x + math.sin(yaw) * vel.linear.y
            with self._lock:
                self._odom = Odometry(pose.x, pose.y, yaw, v, vel.angular.z, time.monotonic())
        except (ValueError, AttributeError) as err:
            log.warning("spot backend: bad odometry: %s", err)
        E = robot_state_pb2.EStopState
        stopped = [e.state_description or e.name for e in state.estop_states if e.state == E.STATE_ESTOPPED]
        if stopped:
            self._last_estop = "e-stop tripped: " + ", ".join(stopped)
            self._set_fault("estop", self._last_estop)
        else:
            self._clear_fault("estop")
        P = robot_state_pb2.PowerState
        if state.power_state.motor_power_state != P.MOTOR_POWER_STATE_ON:
            self._set_fault("power", "motors are off" + (f" (after {self._last_estop})" if self._last_estop else ""))
        elif "power" in self._faults and not stopped:
            self._clear_fault("power")
        try:
            self.robot.lease_wallet.get_lease()
        except (LeaseNotOwnedByWallet, NoSuchLease):
            self._set_fault("lease", "lease lost (revoked or taken by another client)")
        ka = self._estop_keepalive
        while ka is not None and not ka.status_queue.empty():
            status, msg = ka.status_queue.get_nowait()
            if status != ka.KeepAliveStatus.OK:
                self._set_fault("estop-keepalive", f"e-stop check-in failing: {msg.splitlines()[0] if msg else status}")
            else:
                self._clear_fault("estop-keepalive")

    def _state_loop(self) -> None:
        SdkError = _sdk_errors()

        period = 1.0 / self.config.state_rate_hz
        while not self._stop_evt.wait(period):
            self._poll_state()
            if self._resync.is_set():
                self._resync.clear()
                try:
                    if self.robot.time_sync.endpoint.establish_timesync(max_samples=5):
                        self._clear_fault("clock")
                        log.info("spot backend: time re-synced")
                except SdkError as err:
                    log.warning("spot backend: re-sync failed: %s", type(err).__name__)
                    self._resync.set()

    def _camera_loop(self) -> None:
        from bosdyn.api import image_pb2

        SdkError = _sdk_errors()
        from bosdyn.client.image import ImageClient, build_image_request

        client = self.robot.ensure_client(ImageClient.default_service_name)
        request = build_image_request(self.config.camera_source, image_format=image_pb2.Image.FORMAT_RAW)
        period = 1.0 / self.config.camera_rate_hz
        while not self._stop_evt.wait(period):
            try:
                reply = client.get_image([request], timeout=max(0.5, self.config.rpc_timeout_s))
                frame = decode_spot_image(reply[0].shot.image)
            except (*SdkError, ValueError, IndexError) as err:
                log.debug("spot backend: no frame: %s", err)
                continue
            with self._lock:
                self._frame = frame

    # ------------------------------------------------------------ readouts
    def latest_frame(self) -> np.ndarray | None:
        if self._realsense is not None:
            return self._realsense.latest_frame()
        with self._lock:
            return self._frame

    def odometry(self) -> Odometry | None:
        with self._lock:
            return self._odom

    # ------------------------------------------------------------ close
    def _shutdown_keepalives(self) -> None:
        for ka in (self._lease_keepalive, self._estop_keepalive):
            if ka is not None:
                try:
                    ka.shutdown()
                except RuntimeError as err:
                    log.warning("spot backend: keep-alive shutdown: %s", err)
        self._lease_keepalive = self._estop_keepalive = None

    def close(self) -> None:
        """Stop, sit and power off (if configured), return the lease, end the E-Stop keep-alive."""
        SdkError = _sdk_errors()

        self._stop_evt.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self._threads.clear()
        if self._realsense is not None:
            self._realsense.close()
            self._realsense = None
        if self.robot is not None and self._connected:
            self.stop()
            with self._faults_lock:
                unreachable = "link" in self._faults
            if self.config.power_off_on_close and not unreachable:
                try:
                    self.robot.power_off(cut_immediately=False, timeout_sec=20, timeout=2.0)
                except SdkError as err:
                    log.warning("spot backend: power off failed: %s", type(err).__name__)
        self._shutdown_keepalives()
        if self.robot is not None:
            self.robot.stop_time_sync()
            self.robot.shutdown()  # closes its gRPC channels
        self._connected = False
