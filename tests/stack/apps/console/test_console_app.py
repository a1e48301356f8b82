"""The console's ASGI app through starlette's TestClient (no browser, no bus: a fake link)."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest
from starlette.websockets import WebSocketDisconnect

from stack.apps.console.config import ConsoleConfig
from stack.apps.console.model import ConsoleModel
from stack.apps.console.png import encode_png
from stack.runtime import messages as m

GEO = {"type": "FeatureCollection", "levels": [1.0, 2.0], "bbox": [0, 0, 10, 10], "features": [
    {"type": "Feature", "geometry": {"type": "Point", "coordinates": [1.0, 2.0]},
     "properties": {"layer": "place", "name": "Vision Lab", "label": "Vision Lab", "goto": "Vision Lab", "level": 2.0}}]}
TOKEN = "k" * 24
HOST = "127.0.0.1:8765"


class FakeLink:
    """What the app needs of `ConsoleLink`, recording the requests."""

    def __init__(self) -> None:
        self.model = ConsoleModel("testbot")
        self.requests: list[tuple] = []
        self.listeners: list = []
        self.lock = threading.Lock()

    def snapshot(self, with_route=True):
        return self.model.snapshot(1000.0, with_route)

    def frame_png(self):
        f = self.model.frame
        return None if f is None else (self.model.frame_version, encode_png(f.image))

    def add_listener(self, fn):
        self.listeners.append(fn)

    def remove_listener(self, fn):
        self.listeners.remove(fn)

    def changed(self):
        for fn in list(self.listeners):
            fn()

    def goto(self, place):
        self.requests.append(("goto", place))
        return {"ok": place == "Vision Lab", "destination": place, "error": None if place == "Vision Lab" else "unknown"}

    def cancel(self):
        self.requests.append(("cancel",))
        return {"ok": True, "cancelled": "Vision Lab"}

    def control(self, action):
        self.requests.append(("control", action))
        return {"ok": action != "resume", "state": "paused", "error": "refused resume from guest"}

    def stop(self):
        self.requests.append(("stop",))
        return {"ok": True, "state": "estop", "reason": "e-stop: requested from operator"}


def _client(cfg: ConsoleConfig | None = None, base: str = f"http://{HOST}"):
    from starlette.testclient import TestClient

    from stack.apps.console.app import create_app

    link = FakeLink()
    app = create_app(cfg or ConsoleConfig(), link, GEO, lambda q: [{"goto": "Vision Lab"}] if "vis" in q.lower() else [])
    return TestClient(app, base_url=base), link


JSON = {"Content-Type": "application/json"}


def test_page_static_files_and_map_are_served_with_a_strict_policy():
    client, _ = _client()
    r = client.get("/")
    assert r.status_code == 200 and 'action="/stop"' in r.text and "/static/console.js" in r.text
    assert "default-src 'self'" in r.headers["content-security-policy"]
    assert "http" not in r.text.replace("http-equiv", "")  # nothing from elsewhere
    for name in ("console.js", "console.css"):
        s = client.get(f"/static/{name}")
        assert s.status_code == 200 and "http://" not in s.text and "https://" not in s.text
    assert client.get("/api/map").json()["features"][0]["properties"]["name"] == "Vision Lab"
    assert client.get("/api/places", params={"q": "Vis"}).json() == [{"goto": "Vision Lab"}]
    assert client.get("/frame.png").status_code == 204  # no frame yet


def test_goto_cancel_control_and_stop_reach_the_link():
    client, link = _client()
    r = client.post("/api/goto", json={"place": "Vision Lab"})
    assert r.status_code == 200 and r.json()["destination"] == "Vision Lab"
    r = client.post("/api/goto", json={"place": "Atlantis"})
    assert r.status_code == 409 and r.json()["error"] == "unknown"
    assert client.post("/api/cancel", json={}).json()["ok"]
    assert client.post("/api/control", json={"action": "pause"}).json()["ok"]
    assert client.post("/api/control", json={"action": "resume"}).status_code == 409
    r = client.post("/stop")
    assert r.status_code == 200 and r.json()["state"] == "estop"
    assert link.requests == [("goto", "Vision Lab"), ("goto", "Atlantis"), ("cancel",), ("control", "pause"),
                             ("control", "resume"), ("stop",)]


def test_stop_is_a_plain_form_that_works_without_javascript():
    client, link = _client()
    r = client.post("/stop", data={}, headers={"Accept": "text/html", "Origin": "http://127.0.0.1:8765"})
    assert r.status_code == 200 and "STOP sent: supervisor estop" in r.text and 'href="/"' in r.text
    assert link.requests == [("stop",)]
    opaque = {"Accept": "text/html", "Origin": "null"}  # a form posted under a strict referrer policy: STOP only
    assert client.post("/stop", data={}, headers=opaque).status_code == 200 and link.requests[-1] == ("stop",)
    assert client.post("/api/control", json={"action": "release"}, headers={"Origin": "null"}).status_code == 403


def test_websocket_sends_the_state_then_frames_and_the_route_only_when_it_changed():
    client, link = _client()
    link.model.on_supervisor(m.SupervisorState(1000.0, 0, "active", "", "controller"))
    with client.websocket_connect("/ws", headers={"Host": HOST, "Origin": f"http://{HOST}"}) as ws:
        first = json.loads(ws.receive_text())
        assert first["type"] == "state" and first["supervisor"]["state"] == "active" and "route" in first
        img = np.full((8, 8, 3), 77, np.uint8)
        link.model.on_frame(m.Frame(1000.0, 0, img))
        link.model.on_pose(m.PoseEstimate(1000.0, 0, 1.0, 2.0, 0.0, 1.0))
        link.changed()
        second = json.loads(ws.receive_text())
        assert second["pose"]["x"] == 1.0 and "route" not in second  # the route did not change
        assert ws.receive_bytes() == encode_png(img)


@pytest.mark.parametrize("host", ["evil.example:8765", "10.0.0.9:8765"])
def test_a_loopback_console_refuses_other_host_names(host):
    client, link = _client()
    r = client.get("/api/state", headers={"Host": host})
    assert r.status_code == 403 and "serves" in r.json()["error"]
    assert client.post("/stop", headers={"Host": host}).status_code == 403 and link.requests == []


def test_cross_origin_requests_are_refused():
    client, link = _client()
    evil = {"Origin": "http://evil.example", **JSON}
    assert client.post("/api/goto", json={"place": "Vision Lab"}, headers=evil).status_code == 403
    assert client.post("/api/goto", content=b'{"place": "Vision Lab"}',
                       headers={"Content-Type": "text/plain"}).status_code == 415  # a form-like post: no
    evil_ws = {"Host": HOST, "Origin": "http://evil.example"}
    with pytest.raises(WebSocketDisconnect), client.websocket_connect("/ws", headers=evil_ws) as ws:
        ws.receive_text()
    assert link.requests == []


def test_a_remote_console_needs_its_token():
    cfg = ConsoleConfig(host="0.0.0.0", remote=True, token=TOKEN)
    client, link = _client(cfg, base="http://robot.local:8765")
    assert client.get("/").status_code == 401
    assert client.get("/api/map").status_code == 401
    assert client.post("/stop").status_code == 401 and link.requests == []
    assert client.get("/", params={"token": "wrong" * 5}).status_code == 401
    r = client.get("/", params={"token": TOKEN}, follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"
    assert "httponly" in r.headers["set-cookie"].lower() and "samesite=strict" in r.headers["set-cookie"].lower()
    client.cookies.set("decision_console_token", TOKEN)
    assert client.get("/").status_code == 200 and client.get("/api/map").status_code == 200
    assert client.post("/stop").json()["ok"] and link.requests == [("stop",)]
    client.cookies.clear()
    bearer = client.post("/api/goto", json={"place": "Vision Lab"}, headers={"Authorization": f"Bearer {TOKEN}"})
    assert bearer.status_code == 200


def test_console_command_errors_are_one_line(capsys):
    import socket

    from stack.cli import main

    assert main(["console", "--host", "0.0.0.0", "--no-bus-auth"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--remote" in err, err
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        assert main(["console", "--port", str(taken.getsockname()[1]), "--no-bus-auth"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "in use" in err, err
