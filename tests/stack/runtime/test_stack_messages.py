"""Encode/decode round trip of every message type, and rejection of malformed payloads."""

import math

import numpy as np
import pytest

from core.modes import Mode
from stack.runtime import messages as m


def _examples():
    rng = np.random.default_rng(0)
    return [
        m.Frame(12.25, 7, rng.integers(0, 255, (6, 8, 3), dtype=np.uint8)),
        m.Odometry(1.5, 8, 3.0, -2.0, 0.7, 0.9, -0.3),
        m.Fix(2.0, 9, 1.2949, 103.7737, 3.0),
        m.PoseEstimate(3.0, 10, 1.0, 2.0, -1.2, 2.0, tuple(float(i) for i in range(9)), (5, 6, 0), 4.5, 0.8, False),
        m.Intention(
            4.0,
            11,
            Mode.TURN_LEFT,
            1,
            2,
            (1, 2),
            3.5,
            Mode.TAKE_ELEVATOR,
            120.0,
            100.0,
            False,
            True,
            2,
            0.4,
            "missed turn",
            route_yaw=-2.5,
            goal_id=3,
        ),
        m.Command(5.0, 12, "controller", 0.8, -0.2, 0.05, 0.01),
        m.SafeCommand(6.0, 13, 0.5, 0.1),
        m.SupervisorState(7.0, 14, "STOPPED", "stale frame", "controller", 0.0, 0.0, {"dropped": 3, "rejected": 1}),
        m.BehaviorState(8.0, 15, "stuck", "no progress for 6.0 s after 3 recoveries", 3,
                        ((1.5, "turn", "the route starts behind the robot"), (6.25, "recovery", "attempt 1/3"))),
    ]


def _equal(a, b):
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        elif isinstance(x, float) and math.isnan(x):
            assert math.isnan(y), name
        elif isinstance(x, float):
            assert math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-9), name
        else:
            assert x == y, name


@pytest.mark.parametrize("msg", _examples(), ids=lambda x: type(x).__name__)
def test_round_trip(msg):
    enc = m.encode(msg, b"pub")
    out = m.decode(type(msg), enc.payload, enc.attachment)
    _equal(msg, out)
    assert m.decode_attachment(enc.attachment)[2] == b"pub"


def test_every_type_has_an_example():
    assert {type(x) for x in _examples()} == set(m.MESSAGE_TYPES)


@pytest.mark.parametrize("msg", _examples(), ids=lambda x: type(x).__name__)
def test_truncated_payload_is_rejected(msg):
    enc = m.encode(msg)
    with pytest.raises(m.MessageError):
        m.decode(type(msg), enc.payload[: len(enc.payload) // 2], enc.attachment)


def test_wrong_type_and_bad_values_are_rejected():
    enc = m.encode(m.Command(1.0, 1, "controller", 0.1, 0.0))
    with pytest.raises(m.MessageError):
        m.decode(m.Frame, enc.payload, enc.attachment)
    bad = m.encode(m.Odometry(1.0, 1, math.nan, 0.0, 0.0))
    with pytest.raises(m.MessageError, match="x must be finite"):
        m.decode(m.Odometry, bad.payload, bad.attachment)
    with pytest.raises(m.MessageError, match="attachment"):
        m.decode_attachment(b"123")
    with pytest.raises(m.MessageError, match=r"\(H, W, 3\) uint8"):
        m.Frame(0.0, 0, np.zeros((4, 4), dtype=np.uint8))


def test_odometry_height_travels_and_unknown_stays_unknown():
    """z rides in position.z; an unknown z (NaN) travels as variance -1 and comes back NaN, not 0."""
    known = m.decode(m.Odometry, *_wire(m.Odometry(1.0, 1, 2.0, 3.0, 0.1, z=3.5)))
    assert known.z == 3.5
    ros = m.Odometry(1.0, 1, 2.0, 3.0, 0.1).to_ros()
    assert ros.pose.pose.position.z == 0.0 and ros.pose.covariance[14] == -1.0
    assert math.isnan(m.decode(m.Odometry, *_wire(m.Odometry(1.0, 1, 2.0, 3.0, 0.1))).z)


def _wire(msg):
    enc = m.encode(msg)
    return enc.payload, enc.attachment


def test_missing_attachment_gives_unknown_seq():
    enc = m.encode(m.SafeCommand(1.0, 5, 0.0, 0.0))
    assert m.decode(m.SafeCommand, enc.payload, None).seq == -1
