"""The emulated Spot's state machine: clock, e-stop, lease, power, mobility, driven by a `SimWorld`.

No gRPC here: `services.py` turns requests into calls on `EmulatedRobot` and its answers into
replies. All methods are thread-safe (one lock); a physics thread calls `step(dt)`, which
applies a velocity command only while it is valid: motors on, standing, e-stop released, lease
held, and the robot clock before the command's end time. Otherwise the world gets (0, 0).
"""

from __future__ import annotations

import logging
import math
import threading
import time
import uuid
from dataclasses import dataclass

from bosdyn.api import estop_pb2, lease_pb2
from bosdyn.client.lease import Lease

from supervisor.emulator.config import EmulatorConfig
from supervisor.emulator.estop import REQUIRED_ROLE, EndpointState, EstopMixin
from supervisor.world import Pose2D, SimWorld, read_pose

log = logging.getLogger(__name__)

BODY = "body"


@dataclass
class _Velocity:
    vx: float
    vrot: float
    end_time: float  # robot clock, seconds
    command_id: int


class EmulatedRobot(EstopMixin):
    """The robot behind the emulator's services (see the module docstring)."""

    def __init__(self, world: SimWorld | None = None, config: EmulatorConfig | None = None) -> None:
        self.world: SimWorld | None = None
        self.config = config or EmulatorConfig()
        self.lock = threading.RLock()
        self._frame_cond = threading.Condition(self.lock)
        self._frame = None
        self._frame_time = -math.inf  # monotonic
        self._want_frame_until = -math.inf
        self.clock_skew = 0.0  # robot clock = time.time() + clock_skew
        self.clock_identifier = uuid.uuid4().hex
        self.link_dropped = False
        self._tokens: set[str] = set()
        self._estop_config = estop_pb2.EstopConfig(unique_id=uuid.uuid4().hex[:8])
        self._estop_config.endpoints.add(role=REQUIRED_ROLE, unique_id=uuid.uuid4().hex[:8])
        self._endpoints: dict[str, EndpointState] = {}
        self._estop_tripped = ""  # external trip reason (fault injection)
        self._estop_reason = "no e-stop endpoint registered"
        self._lease_epoch = uuid.uuid4().hex[:12]
        self._lease_root = 0
        self._lease: lease_pb2.Lease | None = None  # newest lease seen for "body"
        self._lease_owner = lease_pb2.LeaseOwner()
        self._lease_revoked = False
        self.motors_on = False
        self.standing = False
        self._velocity: _Velocity | None = None
        self._next_command_id = 1
        self._commands: dict[int, str] = {}  # id -> kind ("stand", "sit", "velocity", "stop")
        self._last_command_id = 0
        self._power_id = 0
        self.pose = Pose2D()
        self.velocity = (0.0, 0.0, 0.0)  # vx, vy, vyaw in the odom frame
        self.applied = (0.0, 0.0)  # last (velocity, yaw rate) handed to the world
        self.events: list[str] = []  # what happened, for `status` and tests
        if world is not None:
            self.attach(world)

    def attach(self, world: SimWorld) -> None:
        """Put the robot in `world` (call from the thread that will step and render it)."""
        with self.lock:
            self.world = world
            self.pose = read_pose(world.odometry())

    # ------------------------------------------------------------------ time
    def robot_time(self) -> float:
        """The robot's clock (wall clock plus the injected skew), seconds."""
        return time.time() + self.clock_skew

    def _event(self, text: str) -> None:
        log.info("emulator: %s", text)
        self.events.append(text)
        del self.events[:-50]

    # ------------------------------------------------------------------ auth
    def authenticate(self, username: str, password: str) -> str | None:
        """A new token for valid credentials, else None (credentials are never logged)."""
        if username == self.config.username and password == self.config.password:
            token = uuid.uuid4().hex
            with self.lock:
                self._tokens.add(token)
            return token
        return None

    def refresh_token(self, token: str) -> str | None:
        with self.lock:
            return token if token in self._tokens else None

    def token_valid(self, token: str) -> bool:
        with self.lock:
            return token in self._tokens

    # ----------------------------------------------------------------- lease
    def acquire_lease(self, resource: str, client_name: str, take: bool = False):
        """(status name "OK"/"CLAIMED"/"INVALID_RESOURCE", lease, owner)."""
        with self.lock:
            if resource != BODY:
                return "INVALID_RESOURCE", None, None
            held = self._lease is not None and not self._lease_revoked
            if held and not take and self._lease_owner.client_name != client_name:
                return "CLAIMED", None, self._lease_owner
            self._lease_root += 1
            self._lease = lease_pb2.Lease(resource=BODY, epoch=self._lease_epoch, sequence=[self._lease_root, 0])
            self._lease.client_names.append("root")
            self._lease_owner = lease_pb2.LeaseOwner(client_name=client_name)
            self._lease_revoked = False
            self._event(f"lease {'taken' if take else 'acquired'} by {client_name}")
            return "OK", self._lease, self._lease_owner

    def use_lease(self, incoming: lease_pb2.Lease) -> lease_pb2.LeaseUseResult:
        """Check (and record) a lease attached to a request."""
        R = lease_pb2.LeaseUseResult
        with self.lock:
            res = R(attempted_lease=incoming)
            res.owner.CopyFrom(self._lease_owner)
            if self._lease is None or not incoming.resource or not incoming.sequence:
                res.status = R.STATUS_INVALID_LEASE if self._lease is not None else R.STATUS_UNMANAGED
                return res
            res.latest_known_lease.CopyFrom(self._lease)
            if incoming.epoch != self._lease.epoch:
                res.status = R.STATUS_WRONG_EPOCH
                return res
            cmp = Lease(incoming).compare(Lease(self._lease))
            if cmp in (Lease.CompareResult.OLDER, Lease.CompareResult.SUPER_LEASE):
                res.status = R.STATUS_OLDER
            elif self._lease_revoked and incoming.sequence[0] == self._lease.sequence[0]:
                res.status = R.STATUS_REVOKED
            else:
                if cmp == Lease.CompareResult.NEWER:
                    self._lease.CopyFrom(incoming)
                res.status = R.STATUS_OK
            return res

    def return_lease(self, incoming: lease_pb2.Lease) -> bool:
        with self.lock:
            if self.use_lease(incoming).status != lease_pb2.LeaseUseResult.STATUS_OK:
                return False
            self._lease_revoked = True  # nobody holds it now
            self._lease_owner = lease_pb2.LeaseOwner()
            self._velocity = None
            return True

    def revoke_lease(self, reason: str = "lease revoked") -> None:
        """Fault injection: the lease is revoked (as on a comms loss); motion stops."""
        with self.lock:
            self._lease_revoked = True
            self._velocity = None
            self._event(reason)

    # ----------------------------------------------------------------- power
    def power(self, on: bool) -> tuple[str, int]:
        """("OK" or "ESTOPPED", power command id)."""
        with self.lock:
            self._power_id += 1
            if on:
                self._update_estop()
                if self._estop_reason:
                    return "ESTOPPED", self._power_id
                if not self.motors_on:
                    self._event("motors on")
                self.motors_on = True
            else:
                if self.motors_on:
                    self._event("motors off")
                self.motors_on = False
                self.standing = False
                self._velocity = None
            return "OK", self._power_id

    # -------------------------------------------------------------- mobility
    def _new_command(self, kind: str) -> int:
        cid = self._next_command_id
        self._next_command_id += 1
        self._commands[cid] = kind
        del_ids = [k for k in self._commands if k < cid - 200]
        for k in del_ids:
            del self._commands[k]
        self._last_command_id = cid
        return cid

    def command(self, kind: str, vx: float = 0.0, vrot: float = 0.0, end_time: float | None = None):
        """Execute a mobility command; (status name, message, command id)."""
        with self.lock:
            self._update_estop()
            if kind == "safe_power_off":
                self.power(False)
                return "OK", "", self._new_command(kind)
            if not self.motors_on:
                return (
                    "NOT_POWERED_ON",
                    "motors are off" + (f" ({self._estop_reason})" if self._estop_reason else ""),
                    0,
                )
            if kind == "velocity":
                now = self.robot_time()
                if end_time is None:
                    return "INVALID_REQUEST", "a velocity command needs an end time", 0
                if end_time <= now:
                    return "EXPIRED", f"end time {now - end_time:.3f} s in the past", 0
                if end_time > now + self.config.max_command_horizon_s:
                    return "TOO_DISTANT", f"end time {end_time - now:.3f} s ahead", 0
                if not all(math.isfinite(v) for v in (vx, vrot)):
                    return "INVALID_REQUEST", "non-finite velocity", 0
                cid = self._new_command(kind)
                self.standing = True
                self._velocity = _Velocity(vx, vrot, end_time, cid)
                return "OK", "", cid
            cid = self._new_command(kind)
            self._velocity = None
            if kind == "stand":
                self.standing = True
            elif kind == "sit":
                self.standing = False
            return "OK", "", cid

    def command_status(self, cid: int) -> tuple[str, str]:
        """(kind, "PROCESSING" / "OVERRIDDEN" / "TIMED_OUT" / "UNKNOWN") of a command id."""
        with self.lock:
            kind = self._commands.get(cid, "")
            if not kind:
                return "", "UNKNOWN"
            if kind == "velocity":
                v = self._velocity
                if v is None or v.command_id != cid:
                    return kind, "OVERRIDDEN" if cid != self._last_command_id else "TIMED_OUT"
                return kind, "PROCESSING" if self.robot_time() < v.end_time else "TIMED_OUT"
            if cid != self._last_command_id:
                return kind, "OVERRIDDEN"
            return kind, "PROCESSING"

    # ---------------------------------------------------------------- faults
    def skew_clock(self, seconds: float) -> None:
        """Jump the robot clock by `seconds` (the client's time-sync estimate becomes wrong)."""
        with self.lock:
            self.clock_skew += float(seconds)
            if self._velocity is not None:  # a running command keeps its remaining duration
                self._velocity.end_time += float(seconds)
            self._event(f"robot clock jumped {seconds:+.3f} s")

    # --------------------------------------------------------------- physics
    def motion_allowed(self) -> tuple[float, float]:
        """The (velocity, yaw rate) the robot executes now: zero unless a valid command is running."""
        v = self._velocity
        if v is None or not self.motors_on or not self.standing or self._estop_reason or self._lease_revoked:
            return 0.0, 0.0
        if self.robot_time() >= v.end_time:
            return 0.0, 0.0
        return v.vx, v.vrot

    def step(self, dt: float) -> Pose2D:
        """Advance the world by `dt` under the current command (and render if a frame is wanted)."""
        with self.lock:
            self._update_estop()
            vx, vrot = self.motion_allowed()
            self.applied = (vx, vrot)
            self.world.apply_command(vx, vrot)
            self.world.advance(dt)
            pose = read_pose(self.world.odometry())
            if dt > 0:
                dyaw = math.atan2(math.sin(pose.yaw - self.pose.yaw), math.cos(pose.yaw - self.pose.yaw))
                self.velocity = ((pose.x - self.pose.x) / dt, (pose.y - self.pose.y) / dt, dyaw / dt)
            self.pose = pose
            now = time.monotonic()
            if now < self._want_frame_until and now - self._frame_time >= 1.0 / self.config.camera_rate_hz:
                try:
                    self._frame = self.world.render()
                except (RuntimeError, ValueError) as err:
                    log.warning("emulator: render failed: %s", err)
                    self._frame = None
                self._frame_time = now
                self._frame_cond.notify_all()
            return pose

    def latest_frame(self, timeout: float = 0.5):
        """The camera frame, at most one camera period old; None if the physics thread gave none in time.

        Rendering happens in the physics thread (GL contexts are bound to one thread).
        """
        with self.lock:
            now = time.monotonic()
            self._want_frame_until = now + 2.0
            period = 1.0 / self.config.camera_rate_hz
            if now - self._frame_time < period:
                return self._frame
            self._frame_cond.wait_for(lambda: self._frame_time >= now, timeout=timeout)
            return self._frame if self._frame_time >= now - period else None
