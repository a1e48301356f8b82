"""Key expressions and the subscriber's out-of-date filter."""

from __future__ import annotations

import pytest

from stack.runtime.bus import BusConfig, BusError, Freshness
from stack.runtime.keys import KeyNameError, Keys


def test_keys_live_under_the_robot_namespace():
    k = Keys("spot1")
    assert k.camera_rgb == "decision/spot1/camera/rgb"
    assert k.cmd("teleop") == "decision/spot1/cmd/teleop"
    assert k.cmd_safe == "decision/spot1/cmd/safe"
    assert k.topic_of(k.odom) == "/spot1/odom" and k.topic_of("other/x") is None
    with pytest.raises(KeyNameError, match="reserved"):
        k.cmd("safe")
    for bad in ("a/b", "*", "", "x$y"):
        with pytest.raises(KeyNameError):
            Keys(bad)


def test_freshness_drops_stale_future_and_backwards_seq_but_accepts_a_restarted_publisher():
    f = Freshness(max_age_s=1.0, max_future_s=0.5)
    assert f.check(100.0, 0, b"a", 100.2) is None
    assert f.check(100.1, 1, b"a", 100.2) is None
    assert f.check(100.1, 1, b"a", 100.2) == "seq"
    assert f.check(100.1, 0, b"a", 100.2) == "seq"
    assert f.check(98.0, 2, b"a", 100.2) == "stale"
    assert f.check(101.0, 3, b"a", 100.2) == "future"
    assert f.check(100.2, 0, b"b", 100.2) is None  # a new process: new publisher id, seq restarts
    assert f.check(float("nan"), 5, b"a", 100.2) == "stamp"


def test_bus_config_is_validated():
    with pytest.raises(BusError, match="listen"):
        BusConfig(listen="tcp/127.0.0.1:7447")
    with pytest.raises(BusError, match="client"):
        BusConfig(mode="client")
    with pytest.raises(BusError, match="mode"):
        BusConfig(mode="router")
    cfg = BusConfig(connect=("tcp/127.0.0.1:7447",)).zenoh_config()
    assert '"peer"' in cfg.get_json("mode") and cfg.get_json("scouting/multicast/enabled") == "false"
