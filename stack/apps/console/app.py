"""The console's ASGI app (starlette): the page, its files, the map, the live state and the operator's requests.

| route               | what                                                                 |
|---------------------|----------------------------------------------------------------------|
| `GET /`             | the page (`static/index.html`); `?token=T` sets the token's cookie   |
| `GET /static/...`   | the page's JavaScript and CSS (in the package: nothing from the internet) |
| `GET /api/map`      | the map as GeoJSON (`stack.apps.console.geo.map_geojson`)                 |
| `GET /api/places?q=`| places whose name or ref contains q                                  |
| `GET /api/state`    | one snapshot of the state (`ConsoleModel.snapshot`)                  |
| `GET /frame.png`    | the latest camera frame                                              |
| `WS /ws`            | live: a JSON `state` message on every change (at most `state_hz`), camera frames as binary PNG (at most `frame_hz`) |
| `POST /api/goto`    | `{"place": NAME}`: the planner's `goal`                              |
| `POST /api/cancel`  | cancel the destination                                               |
| `POST /api/control` | `{"action": "pause" | "resume" | "release"}`: the supervisor          |
| `POST /stop`        | the supervisor's e-stop; a plain HTML form posts here, so it works without JavaScript |

`Guard`, an ASGI middleware in front of everything: a request must name a host the console serves
(on loopback: `127.0.0.1`, `localhost`, `[::1]`, so a DNS-rebinding page cannot reach it), requests
that change something (POST, the websocket) must come from the page's own origin (no cross-site
requests), JSON requests must say `application/json` (a cross-site one then needs a CORS preflight,
which is never granted), and with a token every request must carry it (`Authorization: Bearer T`, or
the cookie that `/?token=T` sets). Every response forbids loading anything from elsewhere
(Content-Security-Policy `default-src 'self'`).

`link` is anything with `snapshot(with_route)`, `frame_png()`, `add_listener` / `remove_listener`,
`goto`, `cancel`, `control`, `stop` (`stack.apps.console.live.ConsoleLink`, or a fake in tests).
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from stack.apps.console.config import ConsoleConfig

log = logging.getLogger(__name__)
STATIC = Path(__file__).parent / "static"
COOKIE = "decision_console_token"
CSP = ("default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; "
       "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'self'")
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")


def _header(scope: dict, name: bytes) -> str | None:
    for k, v in scope.get("headers") or ():
        if k.lower() == name:
            return v.decode("latin-1")
    return None


def _host_only(netloc: str) -> str:
    """`127.0.0.1` of `127.0.0.1:8765`, `[::1]` of `[::1]:8765`."""
    if netloc.startswith("["):
        return netloc.split("]", 1)[0] + "]"
    return netloc.rsplit(":", 1)[0] if netloc.count(":") == 1 else netloc


class Guard:
    """Host, origin, content-type and token checks in front of the app (see the module docstring)."""

    def __init__(self, app, config: ConsoleConfig) -> None:
        self.app, self.config = app, config
        self.token = config.token

    def refusal(self, scope: dict) -> tuple[int, str] | None:
        """None when the request may pass, else (HTTP status, why)."""
        host = _header(scope, b"host")
        if host is None:
            return 400, "no Host header"
        if self.config.loopback and _host_only(host.lower()) not in LOOPBACK_HOSTS:
            return 403, f"this console serves {', '.join(LOOPBACK_HOSTS)} only, not {host!r}"
        method = scope.get("method", "GET") if scope["type"] == "http" else "WEBSOCKET"
        if method not in ("GET", "HEAD"):
            origin = _header(scope, b"origin")
            # an opaque origin ("null": a form posted under a strict referrer policy, a sandboxed page) may only stop
            opaque_stop = origin == "null" and scope.get("path") == "/stop"
            if origin is not None and not opaque_stop and (origin == "null"
                                                           or urlsplit(origin).netloc.lower() != host.lower()):
                return 403, f"cross-origin request from {origin!r} refused"
            ctype = (_header(scope, b"content-type") or "").split(";")[0].strip().lower()
            if scope["type"] == "http" and scope.get("path") != "/stop" and ctype != "application/json":
                return 415, "requests must be application/json"
        if self.token is not None and not self._has_token(scope):
            return 401, "this console needs its token: open the URL it printed (…/?token=…)"
        return None

    def _has_token(self, scope: dict) -> bool:
        given = []
        auth = _header(scope, b"authorization")
        if auth and auth.lower().startswith("bearer "):
            given.append(auth[7:].strip())
        cookie = _header(scope, b"cookie")
        if cookie:
            jar = SimpleCookie()
            try:
                jar.load(cookie)
            except Exception:  # a malformed cookie header carries no token
                jar = SimpleCookie()
            if COOKIE in jar:
                given.append(jar[COOKIE].value)
        if scope.get("path") == "/":
            given += parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [])
        return any(hmac.compare_digest(g.encode(), self.token.encode()) for g in given)

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        why = self.refusal(scope)
        if why is not None:
            status, text = why
            log.warning("console: refused %s %s: %s", scope.get("method", "WS"), scope.get("path"), text)
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": text[:120]})
                return
            body = json.dumps({"ok": False, "error": text}).encode()
            await send({"type": "http.response.start", "status": status, "headers": [
                (b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
            await send({"type": "http.response.body", "body": body})
            return

        async def send_with_policy(message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers") or [])
                headers += [(b"content-security-policy", CSP.encode()), (b"x-content-type-options", b"nosniff"),
                            (b"referrer-policy", b"same-origin"), (b"cache-control", b"no-store")]
                message = {**message, "headers": headers}
            await send(message)
        await self.app(scope, receive, send_with_policy)


def create_app(config: ConsoleConfig, link: Any, geojson: dict, places: Any = None):
    """The console's ASGI app (`Guard` around a starlette app); `places(query) -> list` searches places."""
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.requests import Request
    from starlette.responses import FileResponse, HTMLResponse, JSONResponse, RedirectResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocket, WebSocketDisconnect

    map_bytes = json.dumps(geojson, separators=(",", ":")).encode()

    async def index(request: Request):
        if config.token is not None and request.query_params.get("token"):
            response = RedirectResponse("/", status_code=303)  # the token leaves the address bar for a cookie
            response.set_cookie(COOKIE, config.token, httponly=True, samesite="strict", path="/")
            return response
        return FileResponse(STATIC / "index.html", media_type="text/html")

    async def map_json(_request: Request):
        return Response(map_bytes, media_type="application/geo+json")

    async def places_json(request: Request):
        q = request.query_params.get("q", "")[:100]
        return JSONResponse(places(q) if places is not None else [])

    async def state(_request: Request):
        return JSONResponse(await run_in_threadpool(link.snapshot, True))

    async def frame(_request: Request):
        png = await run_in_threadpool(link.frame_png)
        return Response(png[1], media_type="image/png") if png else Response(status_code=204)

    async def body_json(request: Request) -> dict:
        try:
            data = json.loads(await request.body() or b"{}")
        except ValueError:
            return {}
        return data if isinstance(data, dict) else {}

    async def answer(fn, *args) -> JSONResponse:
        """The stack's reply to a request: 200 when it was done, 409 when the stack refused it."""
        reply = await run_in_threadpool(fn, *args)
        return JSONResponse(reply, status_code=200 if reply.get("ok") else 409)

    async def goto(request: Request):
        return await answer(link.goto, str((await body_json(request)).get("place", "")))

    async def cancel(_request: Request):
        return await answer(link.cancel)

    async def control(request: Request):
        return await answer(link.control, str((await body_json(request)).get("action", "")))

    async def stop(request: Request):
        reply = await run_in_threadpool(link.stop)
        if "text/html" in request.headers.get("accept", ""):  # the form, posted without JavaScript
            ok = reply.get("ok")
            text = (f"STOP sent: supervisor {reply.get('state')} ({reply.get('reason')})" if ok
                    else f"STOP FAILED: {reply.get('error')} - use `decision-nav estop` or the robot's own E-Stop")
            return HTMLResponse(f"<!doctype html><meta charset=utf-8><title>stop</title><h1>{_html(text)}</h1>"
                                '<p><a href="/">back to the console</a>', status_code=200 if ok else 502)
        return JSONResponse(reply, status_code=200 if reply.get("ok") else 502)

    async def live(ws: WebSocket):
        await ws.accept()
        loop = asyncio.get_running_loop()
        changed = asyncio.Event()

        def wake() -> None:
            loop.call_soon_threadsafe(changed.set)
        link.add_listener(wake)
        period, frame_period = 1.0 / config.state_hz, (1.0 / config.frame_hz if config.frame_hz > 0 else None)
        sent_route, sent_frame, last_frame_t, sent_version, last_state_t = -1, -1, -1e9, -1, -1e9
        try:
            changed.set()
            while True:
                with contextlib.suppress(asyncio.TimeoutError):  # a state at least every second: the ages count on
                    await asyncio.wait_for(changed.wait(), timeout=1.0)
                changed.clear()
                snap = await run_in_threadpool(link.snapshot, True)
                now = loop.time()
                if snap.get("version") != sent_version or now - last_state_t >= 1.0:
                    if snap.get("route_version") == sent_route:
                        snap.pop("route", None)
                    else:
                        sent_route = snap.get("route_version")
                    sent_version, last_state_t = snap.get("version"), now
                    await ws.send_text(json.dumps({"type": "state", **snap}, allow_nan=False))
                frame_info = snap.get("frame") or {}
                if frame_period is not None and frame_info.get("version", -1) != sent_frame \
                        and now - last_frame_t >= frame_period:
                    png = await run_in_threadpool(link.frame_png)
                    if png is not None:
                        sent_frame, last_frame_t = png[0], now
                        await ws.send_bytes(png[1])
                await asyncio.sleep(period)
        except (WebSocketDisconnect, RuntimeError, ConnectionError):
            pass
        finally:
            link.remove_listener(wake)

    routes = [
        Route("/", index), Route("/api/map", map_json), Route("/api/places", places_json), Route("/api/state", state),
        Route("/frame.png", frame), Route("/api/goto", goto, methods=["POST"]),
        Route("/api/cancel", cancel, methods=["POST"]), Route("/api/control", control, methods=["POST"]),
        Route("/stop", stop, methods=["POST"]), WebSocketRoute("/ws", live),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    return Guard(Starlette(routes=routes), config)


def _html(text: str) -> str:
    import html

    return html.escape(str(text))
