"""The console's pure core: the state built from bus messages, the map as GeoJSON, PNG frames, the config."""

from __future__ import annotations

import json
import math
import struct
import zlib

import numpy as np
import pytest

from core.modes import Mode
from stack.apps.console.config import ConsoleConfig, ConsoleConfigError, is_loopback
from stack.apps.console.model import ConsoleModel, covariance_ellipse, json_safe
from stack.apps.console.png import encode_png
from stack.runtime import messages as m

NOW = 1_000_000.0


def _model() -> ConsoleModel:
    return ConsoleModel("testbot", {7: (1.0, 2.0, 1.0), 9: (5.0, 6.0, 2.0)}.get)


def _status(goal_id: int, replans: int = 0, destination: str = "Vision Lab") -> dict:
    return {"ok": True, "route": {
        "destination": destination, "planned": True, "length_m": 50.0, "eta_s": 70.0, "goal_id": goal_id,
        "maneuvers": [{"mode": "turn-left", "at_m": 3.0, "node": 7}, {"mode": "take-elevator", "at_m": 20.0, "node": 9},
                      {"mode": "turn-right", "at_m": 30.0, "node": 12345}],
        "path": [[0.0, 0.0, 1.0], [1.0, 2.0, 1.0], [5.0, 6.0, 2.0], ["bad"]],
        "intention": {"mode": "go-forward", "replans": replans}}}


def test_snapshot_before_any_message_is_empty_and_json():
    snap = _model().snapshot(NOW)
    assert snap["pose"] is None and snap["supervisor"] is None and snap["route"]["path"] == []
    json.dumps(snap, allow_nan=False)


def test_pose_with_its_uncertainty_truth_and_ages():
    model = _model()
    cov = (4.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.01)  # sigma x 2 m, y 1 m, yaw 0.1 rad
    model.on_pose(m.PoseEstimate(NOW - 0.5, 0, 3.0, 4.0, 0.5, 2.0, cov, confidence=0.8))
    model.on_truth(m.PoseEstimate(NOW - 0.1, 0, 3.5, 4.0, 0.4, 2.0, frame_id="truth"))
    snap = model.snapshot(NOW)
    p = snap["pose"]
    assert (p["x"], p["y"], p["level"], p["confidence"]) == (3.0, 4.0, 2.0, 0.8)
    assert p["ellipse"]["a"] == pytest.approx(4.0) and p["ellipse"]["b"] == pytest.approx(2.0)  # 2 sigma
    assert p["ellipse"]["angle"] == pytest.approx(0.0) and p["sigma_yaw"] == pytest.approx(0.1)
    assert p["age_s"] == pytest.approx(0.5)
    assert snap["truth"]["x"] == 3.5 and snap["truth"]["age_s"] == pytest.approx(0.1)


def test_covariance_ellipse_rotated_and_degenerate():
    e = covariance_ellipse((2.0, 1.0, 0, 1.0, 2.0, 0, 0, 0, 0), k=1.0)  # eigenvalues 3 and 1, major axis at 45 deg
    assert e["a"] == pytest.approx(math.sqrt(3)) and e["b"] == pytest.approx(1.0)
    assert e["angle"] == pytest.approx(math.pi / 4)
    assert covariance_ellipse((math.nan,) * 9) is None and covariance_ellipse((1.0, 0.0)) is None


def test_intention_next_maneuver_remaining_and_no_nan_on_the_wire():
    model = _model()
    model.on_intention(m.Intention(NOW, 0, Mode.GO_FORWARD, dist_to_maneuver_m=math.inf,
                                   next_maneuver_mode=Mode.TAKE_ELEVATOR, dist_remaining_m=42.0, eta_s=60.0,
                                   route_yaw=math.nan, goal_id=1))
    it = model.snapshot(NOW)["intention"]
    assert it["mode"] == "go-forward" and it["next_maneuver"] == "take-elevator"
    assert it["dist_to_maneuver_m"] is None and it["dist_remaining_m"] == 42.0 and it["eta_s"] == 60.0
    json.dumps(model.snapshot(NOW), allow_nan=False)
    assert json_safe({"a": (math.inf, 1.0)}) == {"a": [None, 1.0]}


def test_route_is_fetched_once_per_goal_and_replan_and_maneuvers_are_placed():
    model = _model()
    assert model.wants_route()  # nothing fetched yet
    model.on_intention(m.Intention(NOW, 0, Mode.GO_FORWARD, goal_id=1))
    assert model.wants_route()
    model.on_status(_status(goal_id=1), NOW)
    assert not model.wants_route()
    route = model.snapshot(NOW)["route"]
    assert route["destination"] == "Vision Lab" and route["length_m"] == 50.0
    assert route["path"] == [[0.0, 0.0, 1.0], [1.0, 2.0, 1.0], [5.0, 6.0, 2.0]]  # the malformed point dropped
    assert [(mv["mode"], mv["x"], mv["level"]) for mv in route["maneuvers"]] == [
        ("turn-left", 1.0, 1.0), ("take-elevator", 5.0, 2.0), ("turn-right", None, None)]  # a node not on the map
    version = model.route_version
    model.on_intention(m.Intention(NOW, 0, Mode.GO_FORWARD, replans=1, goal_id=1))
    assert model.wants_route()  # a replan
    model.on_status(_status(goal_id=1, replans=1), NOW)
    assert not model.wants_route() and model.route_version == version  # the same route: no resend
    model.on_intention(m.Intention(NOW, 0, Mode.GO_FORWARD, replans=1, goal_id=2))
    assert model.wants_route()  # a new goal
    assert "route" not in model.snapshot(NOW, with_route=False)


def test_supervisor_commands_behaviours_and_the_event_log():
    model = _model()
    model.on_supervisor(m.SupervisorState(NOW - 0.2, 0, "active", "", "controller", 0.4, 0.1,
                                          {"ticks": 5, "refused:cmd/teleop from guest": 3}))
    model.on_command(m.Command(NOW, 0, "controller", 0.5, -0.2, 0.05, 0.01))
    model.on_safe(m.SafeCommand(NOW, 0, 0.4, -0.2))
    model.on_behavior(m.BehaviorState(NOW, 0, "recovering", "no progress for 6 s", 1,
                                      ((NOW - 3, "turn", "route behind"), (NOW - 1, "recovery", "no progress"))))
    model.on_behavior(m.BehaviorState(NOW, 1, "recovering", "no progress for 6 s", 1,
                                      ((NOW - 3, "turn", "route behind"), (NOW - 1, "recovery", "no progress"))))
    model.on_supervisor(m.SupervisorState(NOW, 1, "estop", "e-stop: requested from operator"))
    snap = model.snapshot(NOW)
    assert snap["supervisor"]["state"] == "estop" and "operator" in snap["supervisor"]["reason"]
    assert snap["command"]["velocity"] == 0.5 and snap["safe"]["velocity"] == 0.4
    assert snap["behavior"]["recoveries"] == 1 and len(snap["behavior"]["events"]) == 2
    texts = [e["text"] for e in snap["events"]]  # newest first; each behaviour event once
    assert texts[0] == "supervisor estop: e-stop: requested from operator"
    assert texts.count("recovery: no progress") == 1 and "supervisor active" in texts


def test_frames_count_versions_and_encode_as_png():
    model = _model()
    img = np.zeros((4, 3, 3), np.uint8)
    img[1, 2] = (255, 10, 20)
    model.on_frame(m.Frame(NOW, 0, img))
    assert model.snapshot(NOW)["frame"] == {"width": 3, "height": 4, "age_s": 0.0, "version": 1}
    png = encode_png(img)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    w, h, depth, colour = struct.unpack(">IIBB", png[16:26])
    assert (w, h, depth, colour) == (3, 4, 8, 2)
    length = struct.unpack(">I", png[33:37])[0]
    raw = np.frombuffer(zlib.decompress(png[41:41 + length]), np.uint8).reshape(4, 1 + 9)
    assert (raw[:, 0] == 0).all() and np.array_equal(raw[:, 1:].reshape(4, 3, 3), img)
    with pytest.raises(ValueError):
        encode_png(np.zeros((2, 2), np.uint8))


def test_map_geojson_has_levels_corridors_places_and_elevators(campus):
    from stack.apps.console.geo import map_geojson, node_locator, search_places

    geo = map_geojson(campus)
    json.dumps(geo, allow_nan=False)
    assert geo["type"] == "FeatureCollection" and geo["levels"] == [1.0, 2.0] and geo["crs"]["properties"]["units"] == "m"
    layers = {f["properties"]["layer"] for f in geo["features"]}
    assert {"corridor", "edge", "place", "elevator"} <= layers
    assert {f["properties"]["level"] for f in geo["features"] if f["properties"]["layer"] == "corridor"} == {1.0, 2.0}
    vision = [f for f in geo["features"] if f["properties"].get("name") == "Vision Lab"]
    assert len(vision) == 1 and vision[0]["properties"]["level"] == 2.0 and vision[0]["geometry"]["type"] == "Point"
    assert {f["properties"]["kind"] for f in geo["features"] if f["properties"]["layer"] == "edge"} >= {"walk", "elevator"}
    hits = search_places(campus, "vision")
    assert hits and hits[0]["goto"] == "Vision Lab"
    assert search_places(campus, "zzz-nowhere") == []
    place = next(p for p in campus.places if p.name == "Vision Lab")
    x, y, level = node_locator(campus)(place.node)
    assert level == 2.0 and math.hypot(x - place.x, y - place.y) < 30
    assert node_locator(campus)(-12345) is None


@pytest.mark.parametrize("host,loopback", [("127.0.0.1", True), ("localhost", True), ("::1", True),
                                           ("127.0.0.5", True), ("0.0.0.0", False), ("10.0.0.2", False),
                                           ("robot.local", False)])
def test_loopback_hosts(host, loopback):
    assert is_loopback(host) is loopback


def test_config_serves_beyond_localhost_only_with_the_flag_and_a_token():
    assert ConsoleConfig().loopback and ConsoleConfig().url() == "http://127.0.0.1:8765/"
    with pytest.raises(ConsoleConfigError, match="--remote"):
        ConsoleConfig(host="0.0.0.0")
    with pytest.raises(ConsoleConfigError, match="token"):
        ConsoleConfig(host="0.0.0.0", remote=True)
    with pytest.raises(ConsoleConfigError, match="16 characters"):
        ConsoleConfig(host="0.0.0.0", remote=True, token="short")
    cfg = ConsoleConfig(host="10.0.0.2", remote=True, token="t" * 20, port=9000)
    assert cfg.url() == "http://10.0.0.2:9000/?token=" + "t" * 20
    for bad in ({"port": 70000}, {"port": -1}, {"host": "a b"}, {"robot": "a/b"}, {"state_hz": 0.0},
                {"frame_hz": math.nan}, {"request_timeout_s": 0}):
        with pytest.raises(Exception) as err:
            ConsoleConfig(**bad)
        assert "must" in str(err.value)
