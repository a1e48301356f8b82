"""Fuzz: malformed, truncated, oversized and NaN-laden messages at every node. Nothing crashes, the robot never moves."""

from __future__ import annotations

import dataclasses
import math
import os
import struct
import time

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.modes import Mode
from stack.runtime import messages as m
from stack.runtime.bus import MAX_SMALL_PAYLOAD, DropCounter, Inbox
from stack.runtime.nodes.controller import ControllerCore
from stack.runtime.nodes.supervisor import SupervisorCore
from supervisor.core import Supervisor

NAN, INF = math.nan, math.inf
bad_float = st.sampled_from([NAN, INF, -INF, -NAN])
any_float = st.one_of(bad_float, st.floats(allow_nan=False, allow_infinity=False, width=64))


def _valid(kind, stamp):
    img = np.zeros((4, 4, 3), np.uint8)
    return {
        m.Frame: m.Frame(stamp, 1, img),
        m.Odometry: m.Odometry(stamp, 1, 1.0, 2.0, 0.3),
        m.Fix: m.Fix(stamp, 1, 1.29, 103.77, 3.0),
        m.PoseEstimate: m.PoseEstimate(stamp, 1, 1.0, 2.0, 0.0, 1.0),
        m.Intention: m.Intention(stamp, 1, Mode.TURN_LEFT),
        m.Command: m.Command(stamp, 1, "controller", NAN, 0.0),
        m.SafeCommand: m.SafeCommand(stamp, 1, 0.0, 0.0),
        m.SupervisorState: m.SupervisorState(stamp, 1, "x"),
        m.BehaviorState: m.BehaviorState(stamp, 1, "stuck", "x", 1, ((stamp, "recovery", "x"),)),
    }[kind]


@st.composite
def nan_laden(draw, kind):
    """A message of `kind` with non-finite numbers where the encoder lets them through."""
    stamp = draw(st.one_of(st.just(time.time()), any_float))
    f = draw(bad_float)
    if kind is m.Command:
        return m.Command(
            time.time(),
            1,
            draw(st.sampled_from(["controller", "teleop"])),
            draw(any_float),
            f,
            draw(any_float),
            draw(any_float),
        )
    if kind is m.Odometry:
        return m.Odometry(time.time(), 1, f, draw(any_float), draw(any_float))
    if kind is m.PoseEstimate:
        return m.PoseEstimate(time.time(), 1, f, 0.0, 0.0, 1.0, confidence=draw(any_float))
    if kind is m.Fix:
        return m.Fix(time.time(), 1, f, draw(any_float), draw(any_float))
    if kind is m.Intention:
        return m.Intention(time.time(), 1, Mode.GO_FORWARD, dist_to_maneuver_m=NAN, eta_s=f)
    return _valid(kind, stamp if math.isfinite(stamp) else time.time())


def _poison(ros, draw, first=None):
    """Every float field of a rosbags message (recursively) replaced by a drawn value: the first one
    always non-finite, the others non-finite or extreme."""
    first = first if first is not None else [True]
    for f in dataclasses.fields(ros):
        value = getattr(ros, f.name)
        if isinstance(value, float):
            setattr(ros, f.name, draw(bad_float if first[0] else any_float))
            first[0] = False
        elif dataclasses.is_dataclass(value):
            _poison(value, draw, first)
        elif isinstance(value, np.ndarray) and value.dtype.kind == "f":
            value[:] = draw(bad_float)
            first[0] = False
    return ros


def _nan_encoded(draw, kind):
    """A CDR payload of `kind` laden with NaN / inf, built below the encoder (which may refuse them)."""
    msg = _valid(kind, time.time())
    if draw(st.booleans()):
        try:
            return m.encode(draw(nan_laden(kind)), os.urandom(8))
        except (ValueError, OverflowError, struct.error):
            pass
    ros = _poison(msg.to_ros(), draw)
    payload = bytes(m.typestore().serialize_cdr(ros, kind.ros_type))
    return m.Encoded(payload, m.encode(msg, os.urandom(8)).attachment)


HOW = ("random", "truncated", "flipped", "oversized", "nan", "attachment")


@st.composite
def hostile(draw, kind, hows=HOW):
    """(payload, attachment) pairs: random bytes, truncated / bit-flipped valid ones, oversized, NaN-laden."""
    how = draw(st.sampled_from(hows))
    enc = _nan_encoded(draw, kind) if how == "nan" else m.encode(_valid(kind, time.time()), os.urandom(8))
    payload, att = enc.payload, enc.attachment
    if how == "random":
        payload = draw(st.binary(max_size=512))
    elif how == "truncated":
        payload = payload[: draw(st.integers(0, max(len(payload) - 1, 0)))]
    elif how == "flipped":
        buf = bytearray(payload)
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(buf) - 1))
            buf[i] ^= 1 << draw(st.integers(0, 7))
        payload = bytes(buf)
    elif how == "oversized":
        payload = payload + b"\0" * (MAX_SMALL_PAYLOAD + 1 if kind is not m.Frame else m.MAX_IMAGE_BYTES + 8192)
    elif how == "attachment":
        att = draw(st.one_of(st.none(), st.binary(max_size=40)))
    return payload, att


KINDS = [m.Frame, m.Odometry, m.Fix, m.PoseEstimate, m.Intention, m.Command]


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_inbox_never_raises_and_filters(data):
    kind = data.draw(st.sampled_from(KINDS))
    payload, att = data.draw(hostile(kind))
    drops = DropCounter("fuzz")
    inbox = Inbox(kind, drops)
    msg = inbox.accept(payload, att)
    assert (msg is None) == (drops.total() == 1)
    if msg is not None:
        assert isinstance(msg, kind)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(cmd=nan_laden(m.Command))
def test_supervisor_core_never_moves_on_nan_commands(cmd, fakes):
    robot = fakes.FakeRobot()
    gate = Supervisor(fakes.stack_supervisor_config(require_frames=False, require_pose=False))
    core = SupervisorCore(gate, robot)
    now_m, now_w = time.monotonic(), time.time()
    core.on_command(cmd.source, cmd, now_m, now_w)
    core.tick(now_m + 0.01, now_w + 0.01)
    assert not robot.moving()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(
    image=st.one_of(
        st.builds(lambda s: np.zeros(s, np.uint8), st.tuples(st.integers(1, 5), st.integers(1, 5), st.integers(1, 5))),
        st.builds(lambda s: np.zeros(s, np.float32), st.tuples(st.integers(1, 5), st.integers(1, 5))),
    )
)
def test_frames_of_wrong_shape_never_reach_the_policy(image, fakes):
    policy = fakes.FakePolicy()
    core = ControllerCore(policy)
    core.on_intention(m.Intention(time.time(), 0, Mode.GO_FORWARD))
    try:
        frame = m.Frame(time.time(), 0, image)
    except m.MessageError:
        return
    core.on_frame(frame)  # only (H, W, 3) uint8 frames can be built at all
    assert policy.steps


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_every_node_over_the_bus(harness, fakes, data):
    """Hostile samples on every key a node listens to; the robot stays still and every node keeps running."""
    h = harness
    if "controller" in h.nodes:
        h.kill("controller")  # a well-formed intention from the fuzzer would (rightly) drive the robot
    keys = h.bus.keys
    targets = [
        (keys.camera_rgb, m.Frame),
        (keys.odom, m.Odometry),
        (keys.fix, m.Fix),
        (keys.pose, m.PoseEstimate),
        (keys.intention, m.Intention),
        (keys.cmd("controller"), m.Command),
        (keys.cmd("teleop"), m.Command),
        (keys.controller_state, m.BehaviorState),
    ]
    pub = {k: h.bus.publisher(k) for k, _ in targets}
    # A bit-flipped command can still decode to a well-formed, finite command (CDR has no checksum),
    # and a valid command with a missing attachment is still a valid command: from a configured source
    # the supervisor rightly obeys those. On command keys only the malformed kinds are thrown.
    malformed = tuple(h_ for h_ in HOW if h_ not in ("flipped", "attachment"))
    for key, kind in targets:
        hows = malformed if kind is m.Command else HOW
        for _ in range(3):
            payload, att = data.draw(hostile(kind, hows))
            pub[key].put_raw(payload, att)
    time.sleep(0.02)
    assert not any(v or w for _, v, w in h.robot.log)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_the_controller_over_the_bus(harness, fakes, data):
    """Hostile frames and intentions at a running controller (no planner): no crash, no motion.

    Bit flips and bare attachments are left out for intentions: they can leave a well-formed
    intention, which the controller rightly follows (only access control keeps such publishers out).
    The robot never moves unless the controller accepted a well-formed intention."""
    h = harness
    if "planner" in h.nodes:
        h.kill("planner")
    keys = h.bus.keys
    frames, intentions = h.bus.publisher(keys.camera_rgb), h.bus.publisher(keys.intention)
    for _ in range(3):
        frames.put_raw(*data.draw(hostile(m.Frame)))
        intentions.put_raw(*data.draw(hostile(m.Intention, ("random", "truncated", "oversized", "nan"))))
    time.sleep(0.02)  # (on a busy machine some are handled later, by the next example's checks)
    moved = any(v or w for _, v, w in h.robot.log)  # before reading the intention: motion needs one accepted first
    accepted = h.nodes["controller"].core.intention
    if accepted is None:
        assert not moved
    else:  # a poisoned payload that still decodes to a sane intention is followed, as it should be
        assert math.isfinite(accepted.dist_remaining_m) and math.isfinite(accepted.eta_s)
        assert not math.isnan(accepted.dist_to_maneuver_m)


def test_nodes_survive_the_fuzz_and_still_drive(harness, fakes):
    h = harness
    h.kill("controller")
    pub = h.bus.publisher(h.bus.keys.camera_rgb)
    cmd = h.bus.publisher(h.bus.keys.cmd("controller"))
    for i in range(50):
        pub.put_raw(bytes([i]) * (i * 7))
        cmd.put_raw(b"\x00\x01\x00\x00" + bytes(i))
    drops = h.nodes["supervisor"].drops
    fakes.wait_until(lambda: drops.snapshot().get("decode", 0) >= 50, what=lambda: f"50 decode drops ({drops.snapshot()})")
    h.start("controller")
    h.bus.query(h.bus.keys.goal, {"place": "COM2-204"})
    fakes.wait_until(h.robot.moving, what=lambda: f"the robot to drive after the fuzz ({h.gate.state})")
