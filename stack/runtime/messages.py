"""Message types of the whole stack and their wire encoding.

Payloads are ROS 2 CDR (serialized with `rosbags`), so a `zenoh-bridge-ros2dds`
or rmw_zenoh peer sees ordinary ROS 2 topics and recordings open in ROS tools:

| message          | ROS 2 type                           |
|------------------|--------------------------------------|
| `Frame`          | sensor_msgs/msg/Image (rgb8)         |
| `Odometry`       | nav_msgs/msg/Odometry                |
| `Fix`            | sensor_msgs/msg/NavSatFix            |
| `SafeCommand`    | geometry_msgs/msg/TwistStamped       |
| `PoseEstimate`   | decision_msgs/msg/PoseEstimate       |
| `Intention`      | decision_msgs/msg/Intention          |
| `Command`        | decision_msgs/msg/Command            |
| `SupervisorState`| decision_msgs/msg/SupervisorState    |
| `BehaviorState`  | decision_msgs/msg/BehaviorState      |

The `decision_msgs` definitions are in `MSG_DEFINITIONS` (ROS .msg syntax).
Every message carries `stamp` (seconds, float) in its header and a sequence
number `seq`; ROS 2 headers have no sequence field, so `seq` travels in the
zenoh attachment, laid out like rmw_zenoh's: little-endian int64 sequence
number, int64 source timestamp (ns), 16-byte publisher id.

A leaf module: imports nothing of ours but `core.modes`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from functools import cache
from typing import Any, ClassVar, TypeVar

import numpy as np

from core.modes import Mode

_ATTACHMENT = struct.Struct("<qq16s")
MAX_IMAGE_BYTES = 4096 * 4096 * 3

MSG_DEFINITIONS: dict[str, str] = {
    "decision_msgs/msg/PoseEstimate": """
std_msgs/Header header
float64 x
float64 y
float64 yaw
float64 level
float64[9] covariance
int64 edge_u
int64 edge_v
int32 edge_key
float64 along_m
float64 confidence
bool lost
""",
    "decision_msgs/msg/Intention": """
std_msgs/Header header
uint8 mode
string mode_label
int64 last_node
int64 next_node
int64 edge_u
int64 edge_v
float64 dist_to_maneuver_m
uint8 next_maneuver_mode
float64 dist_remaining_m
float64 eta_s
bool arrived
bool replanned
uint32 replans
float64 off_route_m
string reason
float64 route_yaw
uint32 goal_id
""",
    "decision_msgs/msg/Command": """
std_msgs/Header header
string source
float64 velocity
float64 yaw_rate
float64 velocity_std
float64 yaw_rate_std
""",
    "decision_msgs/msg/SupervisorState": """
std_msgs/Header header
string state
string reason
string active_source
float64 velocity
float64 yaw_rate
string[] counter_names
uint32[] counter_values
""",
    "decision_msgs/msg/BehaviorState": """
std_msgs/Header header
string state
string reason
uint32 attempts
float64[] event_stamps
string[] event_kinds
string[] event_reasons
""",
}


class MessageError(ValueError):
    """A payload that cannot be decoded into the expected message (truncated, wrong type, bad values)."""


@cache
def typestore():
    """The rosbags typestore (ROS 2 Humble types plus `decision_msgs`), built once."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in MSG_DEFINITIONS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def _header(stamp: float, frame_id: str):
    store = typestore()
    sec = math.floor(stamp)
    nanosec = min(round((stamp - sec) * 1e9), 999_999_999)
    time = store.types["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=nanosec)
    return store.types["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)


def _stamp(header) -> float:
    return float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise MessageError(f"{name} must be finite, got {value!r}")
    return value


def _yaw_to_quat(yaw: float):
    store = typestore()
    return store.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _quat_to_yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _vec3(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    return typestore().types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


@dataclass(frozen=True)
class Frame:
    """A camera frame: `image` is (H, W, 3) uint8 RGB."""

    stamp: float
    seq: int
    image: np.ndarray
    frame_id: str = "camera"
    ros_type: ClassVar[str] = "sensor_msgs/msg/Image"

    def __post_init__(self) -> None:
        img = self.image
        if not isinstance(img, np.ndarray) or img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
            got = getattr(img, "shape", type(img).__name__), getattr(img, "dtype", None)
            raise MessageError(f"Frame.image must be an (H, W, 3) uint8 array, got {got}")
        if img.nbytes > MAX_IMAGE_BYTES or img.shape[0] == 0 or img.shape[1] == 0:
            raise MessageError(f"Frame.image has an unsupported size {img.shape}")

    def to_ros(self):
        h, w, _ = self.image.shape
        return typestore().types[self.ros_type](
            header=_header(self.stamp, self.frame_id), height=h, width=w, encoding="rgb8",
            is_bigendian=0, step=w * 3, data=np.ascontiguousarray(self.image).reshape(-1),
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> Frame:
        if msg.encoding != "rgb8":
            raise MessageError(f"Frame encoding must be rgb8, got {msg.encoding!r}")
        h, w = int(msg.height), int(msg.width)
        if msg.step != w * 3 or msg.data.size != h * w * 3:
            raise MessageError(f"Frame data size {msg.data.size} does not match {h}x{w}x3 (step {msg.step})")
        return cls(_stamp(msg.header), seq, msg.data.reshape(h, w, 3).copy(), msg.header.frame_id)


@dataclass(frozen=True)
class Odometry:
    """Odometry of the robot in its odom frame: pose (x, y, yaw), body velocities and, where the robot
    has an altimeter, the height z (m; NaN: unknown). On the wire an unknown z is position.z = 0 with
    the z variance (pose covariance [2, 2]) set to -1, the ROS convention for "not measured"."""

    stamp: float
    seq: int
    x: float
    y: float
    yaw: float
    velocity: float = 0.0
    yaw_rate: float = 0.0
    frame_id: str = "odom"
    z: float = math.nan
    ros_type: ClassVar[str] = "nav_msgs/msg/Odometry"

    def to_ros(self):
        t = typestore().types
        known = math.isfinite(self.z)
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(self.x), y=float(self.y), z=float(self.z) if known else 0.0),
            orientation=_yaw_to_quat(self.yaw),
        )
        twist = t["geometry_msgs/msg/Twist"](linear=_vec3(self.velocity), angular=_vec3(z=self.yaw_rate))
        cov = np.zeros(36)
        cov[14] = 0.0 if known else -1.0
        return t[self.ros_type](
            header=_header(self.stamp, self.frame_id), child_frame_id="body",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> Odometry:
        p = msg.pose.pose
        z_var = float(msg.pose.covariance[14])  # -1 (or NaN): not measured
        z = _finite("z", p.position.z) if z_var >= 0 else math.nan
        return cls(
            _stamp(msg.header), seq, _finite("x", p.position.x), _finite("y", p.position.y),
            _finite("yaw", _quat_to_yaw(p.orientation)), _finite("velocity", msg.twist.twist.linear.x),
            _finite("yaw_rate", msg.twist.twist.angular.z), msg.header.frame_id, z,
        )


@dataclass(frozen=True)
class Fix:
    """A coarse, GPS-like position fix (WGS84) with its 1-sigma horizontal error in metres."""

    stamp: float
    seq: int
    latitude: float
    longitude: float
    sigma_m: float
    frame_id: str = "gps"
    ros_type: ClassVar[str] = "sensor_msgs/msg/NavSatFix"

    def to_ros(self):
        t = typestore().types
        var = float(self.sigma_m) ** 2
        cov = np.array([var, 0, 0, 0, var, 0, 0, 0, 1e6], dtype=np.float64)
        return t[self.ros_type](
            header=_header(self.stamp, self.frame_id),
            status=t["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
            latitude=float(self.latitude), longitude=float(self.longitude), altitude=0.0,
            position_covariance=cov, position_covariance_type=2,
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> Fix:
        lat, lon = _finite("latitude", msg.latitude), _finite("longitude", msg.longitude)
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise MessageError(f"Fix out of range: latitude {lat}, longitude {lon}")
        sigma = math.sqrt(max(float(msg.position_covariance[0]), 0.0))
        return cls(_stamp(msg.header), seq, lat, lon, _finite("sigma_m", sigma), msg.header.frame_id)


@dataclass(frozen=True)
class PoseEstimate:
    """Localization output on the map: pose, 3x3 covariance of (x, y, yaw), matched edge, confidence."""

    stamp: float
    seq: int
    x: float
    y: float
    yaw: float
    level: float
    covariance: tuple[float, ...] = (0.0,) * 9
    edge: tuple[int, int, int] = (-1, -1, 0)
    along_m: float = 0.0
    confidence: float = 1.0
    lost: bool = False
    frame_id: str = "map"
    ros_type: ClassVar[str] = "decision_msgs/msg/PoseEstimate"

    def to_ros(self):
        u, v, k = self.edge
        return typestore().types[self.ros_type](
            header=_header(self.stamp, self.frame_id), x=float(self.x), y=float(self.y), yaw=float(self.yaw),
            level=float(self.level), covariance=np.asarray(self.covariance, dtype=np.float64).reshape(9),
            edge_u=int(u), edge_v=int(v), edge_key=int(k), along_m=float(self.along_m),
            confidence=float(self.confidence), lost=bool(self.lost),
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> PoseEstimate:
        conf = _finite("confidence", msg.confidence)
        if not 0.0 <= conf <= 1.0:
            raise MessageError(f"PoseEstimate.confidence must be in [0, 1], got {conf}")
        return cls(
            _stamp(msg.header), seq, _finite("x", msg.x), _finite("y", msg.y), _finite("yaw", msg.yaw),
            _finite("level", msg.level), tuple(float(c) for c in msg.covariance),
            (int(msg.edge_u), int(msg.edge_v), int(msg.edge_key)), _finite("along_m", msg.along_m),
            conf, bool(msg.lost), msg.header.frame_id,
        )


@dataclass(frozen=True)
class Intention:
    """The planner's output: the mode for the controller plus the route status.

    `route_yaw`: the route's bearing ahead of the robot (rad, map frame, as `PoseEstimate.yaw`; NaN:
    unknown), from its progress along the route a couple of metres on; `goal_id`: which goal of the
    planner this route serves (it changes with every goal set, so a new route is told apart).
    """

    stamp: float
    seq: int
    mode: Mode
    last_node: int = -1
    next_node: int = -1
    edge: tuple[int, int] = (-1, -1)
    dist_to_maneuver_m: float = math.inf
    next_maneuver_mode: Mode = Mode.GO_FORWARD
    dist_remaining_m: float = 0.0
    eta_s: float = 0.0
    arrived: bool = False
    replanned: bool = False
    replans: int = 0
    off_route_m: float = 0.0
    reason: str = ""
    route_yaw: float = math.nan
    goal_id: int = 0
    frame_id: str = "map"
    ros_type: ClassVar[str] = "decision_msgs/msg/Intention"

    def to_ros(self):
        mode, nxt = Mode.parse(self.mode), Mode.parse(self.next_maneuver_mode)
        return typestore().types[self.ros_type](
            header=_header(self.stamp, self.frame_id), mode=int(mode), mode_label=mode.label,
            last_node=int(self.last_node), next_node=int(self.next_node), edge_u=int(self.edge[0]),
            edge_v=int(self.edge[1]), dist_to_maneuver_m=float(self.dist_to_maneuver_m),
            next_maneuver_mode=int(nxt), dist_remaining_m=float(self.dist_remaining_m),
            eta_s=float(self.eta_s), arrived=bool(self.arrived), replanned=bool(self.replanned),
            replans=int(self.replans), off_route_m=float(self.off_route_m), reason=self.reason,
            route_yaw=float(self.route_yaw), goal_id=int(self.goal_id),
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> Intention:
        try:
            mode, nxt = Mode(int(msg.mode)), Mode(int(msg.next_maneuver_mode))
        except ValueError as err:
            raise MessageError(f"Intention has an unknown mode: {err}") from None
        return cls(
            _stamp(msg.header), seq, mode, int(msg.last_node), int(msg.next_node),
            (int(msg.edge_u), int(msg.edge_v)), float(msg.dist_to_maneuver_m), nxt,
            float(msg.dist_remaining_m), float(msg.eta_s), bool(msg.arrived), bool(msg.replanned),
            int(msg.replans), float(msg.off_route_m), msg.reason, float(msg.route_yaw), int(msg.goal_id),
            msg.header.frame_id,
        )


@dataclass(frozen=True)
class Command:
    """A velocity command from a source (`controller`, `teleop`), with the controller's uncertainty."""

    stamp: float
    seq: int
    source: str
    velocity: float
    yaw_rate: float
    velocity_std: float = 0.0
    yaw_rate_std: float = 0.0
    frame_id: str = "body"
    ros_type: ClassVar[str] = "decision_msgs/msg/Command"

    def to_ros(self):
        return typestore().types[self.ros_type](
            header=_header(self.stamp, self.frame_id), source=self.source, velocity=float(self.velocity),
            yaw_rate=float(self.yaw_rate), velocity_std=float(self.velocity_std),
            yaw_rate_std=float(self.yaw_rate_std),
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> Command:
        # Non-finite values are kept on purpose: the supervisor must see and reject them.
        return cls(
            _stamp(msg.header), seq, msg.source, float(msg.velocity), float(msg.yaw_rate),
            float(msg.velocity_std), float(msg.yaw_rate_std), msg.header.frame_id,
        )


@dataclass(frozen=True)
class SafeCommand:
    """The supervisor's gated command, as sent to the robot."""

    stamp: float
    seq: int
    velocity: float
    yaw_rate: float
    frame_id: str = "body"
    ros_type: ClassVar[str] = "geometry_msgs/msg/TwistStamped"

    def to_ros(self):
        t = typestore().types
        twist = t["geometry_msgs/msg/Twist"](linear=_vec3(self.velocity), angular=_vec3(z=self.yaw_rate))
        return t[self.ros_type](header=_header(self.stamp, self.frame_id), twist=twist)

    @classmethod
    def from_ros(cls, msg, seq: int) -> SafeCommand:
        return cls(
            _stamp(msg.header), seq, _finite("velocity", msg.twist.linear.x),
            _finite("yaw_rate", msg.twist.angular.z), msg.header.frame_id,
        )


@dataclass(frozen=True)
class SupervisorState:
    """What the supervisor is doing and why (`state` e.g. RUNNING, STOPPED, ESTOP, PAUSED, TELEOP)."""

    stamp: float
    seq: int
    state: str
    reason: str = ""
    active_source: str = ""
    velocity: float = 0.0
    yaw_rate: float = 0.0
    counters: dict[str, int] = field(default_factory=dict)
    frame_id: str = "supervisor"
    ros_type: ClassVar[str] = "decision_msgs/msg/SupervisorState"

    def to_ros(self):
        names = list(self.counters)
        return typestore().types[self.ros_type](
            header=_header(self.stamp, self.frame_id), state=self.state, reason=self.reason,
            active_source=self.active_source, velocity=float(self.velocity), yaw_rate=float(self.yaw_rate),
            counter_names=names, counter_values=np.array([self.counters[n] for n in names], dtype=np.uint32),
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> SupervisorState:
        if len(msg.counter_names) != len(msg.counter_values):
            raise MessageError("SupervisorState counter names and values differ in length")
        counters = {n: int(v) for n, v in zip(msg.counter_names, msg.counter_values)}
        return cls(
            _stamp(msg.header), seq, msg.state, msg.reason, msg.active_source, float(msg.velocity),
            float(msg.yaw_rate), counters, msg.header.frame_id,
        )


@dataclass(frozen=True)
class BehaviorState:
    """What the controller node's behaviours do (`stack.runtime.arbiter`): `state` (idle, driving, turning,
    recovering, stuck), `reason`, `attempts` (recoveries since the robot was last free) and `events`,
    every behaviour that took over on the current route as (stamp, kind, reason), kind one of
    `turn`, `recovery`, `stuck`."""

    stamp: float
    seq: int
    state: str
    reason: str = ""
    attempts: int = 0
    events: tuple[tuple[float, str, str], ...] = ()
    frame_id: str = "controller"
    ros_type: ClassVar[str] = "decision_msgs/msg/BehaviorState"

    def to_ros(self):
        return typestore().types[self.ros_type](
            header=_header(self.stamp, self.frame_id), state=self.state, reason=self.reason,
            attempts=int(self.attempts), event_stamps=np.array([e[0] for e in self.events], dtype=np.float64),
            event_kinds=[e[1] for e in self.events], event_reasons=[e[2] for e in self.events],
        )

    @classmethod
    def from_ros(cls, msg, seq: int) -> BehaviorState:
        n = len(msg.event_stamps)
        if len(msg.event_kinds) != n or len(msg.event_reasons) != n:
            raise MessageError("BehaviorState event stamps, kinds and reasons differ in length")
        events = tuple((_finite("event stamp", t), k, r)
                       for t, k, r in zip(msg.event_stamps, msg.event_kinds, msg.event_reasons))
        return cls(_stamp(msg.header), seq, msg.state, msg.reason, int(msg.attempts), events, msg.header.frame_id)


MESSAGE_TYPES: tuple[type, ...] = (
    Frame, Odometry, Fix, PoseEstimate, Intention, Command, SafeCommand, SupervisorState, BehaviorState,
)
M = TypeVar("M")


@dataclass(frozen=True)
class Encoded:
    """A message on the wire: CDR `payload` and the zenoh `attachment` carrying seq and source time."""

    payload: bytes
    attachment: bytes


def encode(msg: Any, publisher_id: bytes = b"") -> Encoded:
    """Serialize a message to CDR plus its attachment."""
    if not isinstance(msg, MESSAGE_TYPES):
        raise MessageError(f"cannot encode {type(msg).__name__}; known types: "
                           + ", ".join(t.__name__ for t in MESSAGE_TYPES))
    payload = bytes(typestore().serialize_cdr(msg.to_ros(), msg.ros_type))
    stamp_ns = int(msg.stamp * 1e9) if math.isfinite(msg.stamp) else 0
    attachment = _ATTACHMENT.pack(int(msg.seq), stamp_ns, publisher_id[:16].ljust(16, b"\0"))
    return Encoded(payload, attachment)


def decode_attachment(attachment: bytes | None) -> tuple[int, int, bytes]:
    """(seq, source stamp ns, publisher id) from an attachment; (-1, 0, b'') when it is absent."""
    if not attachment:
        return -1, 0, b""
    if len(attachment) != _ATTACHMENT.size:
        raise MessageError(f"attachment must be {_ATTACHMENT.size} bytes, got {len(attachment)}")
    seq, stamp_ns, gid = _ATTACHMENT.unpack(attachment)
    return seq, stamp_ns, gid.rstrip(b"\0")


def decode(kind: type[M], payload: bytes, attachment: bytes | None = None) -> M:
    """Deserialize `payload` as message class `kind`; raises MessageError on any malformed input."""
    if kind not in MESSAGE_TYPES:
        raise MessageError(f"unknown message type {kind!r}")
    seq, _, _ = decode_attachment(attachment)
    try:
        ros = typestore().deserialize_cdr(bytes(payload), kind.ros_type)
    except MessageError:
        raise
    except Exception as err:  # rosbags raises assorted errors on truncated or foreign payloads
        raise MessageError(f"cannot decode {kind.__name__} ({kind.ros_type}): {type(err).__name__}: {err}") from None
    try:
        return kind.from_ros(ros, seq)
    except MessageError:
        raise
    except (TypeError, ValueError, AttributeError, IndexError, OverflowError) as err:
        raise MessageError(f"invalid {kind.__name__}: {err}") from None
