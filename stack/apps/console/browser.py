"""A headless Chromium driven through the DevTools protocol: the console's browser test, benchmark and screenshot.

`Chromium()` starts Debian's `chromium` (or `$CHROMIUM`) headless in a fresh profile with the DevTools
protocol on a free loopback port and gives its first page (`Page`): `navigate`, `evaluate` (JavaScript,
awaited, by value), `wait_for` (polls a JavaScript condition), `click(x, y)` (real mouse events at
client coordinates, as a person's click), `screenshot(path)`. Only the stdlib and `websockets`; no
WebDriver needed. `find_chromium()` is None when no browser is installed (`apt-get install chromium`).
"""

from __future__ import annotations

import base64
import contextlib
import itertools
import json
import logging
import os
import re
import shutil
import subprocess
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

from core.errors import UserError

log = logging.getLogger(__name__)
CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class BrowserError(UserError):
    """No browser, or the browser did not start or answer (the message says which)."""


def find_chromium() -> str | None:
    """The Chromium binary: `$CHROMIUM`, else the first of `CANDIDATES` on the PATH; None without one."""
    env = os.environ.get("CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    return next((p for p in map(shutil.which, CANDIDATES) if p), None)


class Page:
    """One page target over its DevTools websocket (commands in order, events dropped)."""

    def __init__(self, ws_url: str, timeout_s: float) -> None:
        from websockets.sync.client import connect

        self.timeout_s = timeout_s
        self._exit = contextlib.ExitStack()
        self._ws = self._exit.enter_context(connect(ws_url, max_size=64 * 1024 * 1024, open_timeout=timeout_s))
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self.send("Page.enable")
        self.send("Runtime.enable")

    def send(self, method: str, **params: Any) -> dict:
        """Send one DevTools command and return its result (BrowserError on an error reply)."""
        with self._lock:
            msg_id = next(self._ids)
            self._ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
            deadline = time.monotonic() + self.timeout_s
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BrowserError(f"the browser did not answer {method} within {self.timeout_s:g} s")
                reply = json.loads(self._ws.recv(timeout=left))
                if reply.get("id") == msg_id:
                    if "error" in reply:
                        raise BrowserError(f"{method}: {reply['error'].get('message')}")
                    return reply.get("result", {})

    def navigate(self, url: str) -> None:
        self.send("Page.navigate", url=url)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression (promises awaited); BrowserError when it throws."""
        r = self.send("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            detail = r["exceptionDetails"]
            text = detail.get("exception", {}).get("description") or detail.get("text")
            raise BrowserError(f"JavaScript error in {expression[:80]!r}: {text}")
        return r.get("result", {}).get("value")

    def wait_for(self, expression: str, limit_s: float = 60.0, period_s: float = 0.1, what: str = "") -> Any:
        """Poll until `expression` is truthy and return its value; BrowserError after `limit_s` (a hang guard)."""
        deadline = time.monotonic() + limit_s
        while True:
            with contextlib.suppress(BrowserError):
                value = self.evaluate(expression)
                if value:
                    return value
            if time.monotonic() > deadline:
                raise BrowserError(f"still waiting after {limit_s:g} s for {what or expression}")
            time.sleep(period_s)

    def click(self, x: float, y: float) -> None:
        """A left click at client coordinates (press and release, as the mouse does)."""
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            extra = {} if kind == "mouseMoved" else {"button": "left", "clickCount": 1}
            self.send("Input.dispatchMouseEvent", type=kind, x=float(x), y=float(y), **extra)

    def center_of(self, selector: str) -> tuple[float, float]:
        """The client coordinates of the middle of the element `selector`."""
        r = self.evaluate(f"(() => {{ const r = document.querySelector({json.dumps(selector)}).getBoundingClientRect();"
                          " return [r.left + r.width / 2, r.top + r.height / 2]; })()")
        return float(r[0]), float(r[1])

    def screenshot(self, path: str | Path) -> Path:
        data = self.send("Page.captureScreenshot", format="png")["data"]
        path = Path(path)
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._exit.close()


class Chromium:
    """A headless Chromium in a temporary profile: `with Chromium() as page: page.navigate(url)`."""

    def __init__(self, width: int = 1400, height: int = 900, timeout_s: float = 60.0, binary: str | None = None) -> None:
        self.binary = binary or find_chromium()
        if self.binary is None:
            raise BrowserError("no Chromium found: apt-get install chromium (or set $CHROMIUM)")
        self.width, self.height, self.timeout_s = width, height, timeout_s
        self.proc: subprocess.Popen | None = None
        self.page: Page | None = None
        self._profile: tempfile.TemporaryDirectory | None = None

    def __enter__(self) -> Page:
        self._profile = tempfile.TemporaryDirectory(prefix="decision-console-chromium-")
        args = [self.binary, "--headless=new", "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1",
                f"--user-data-dir={self._profile.name}", f"--window-size={self.width},{self.height}",
                "--no-first-run", "--no-default-browser-check", "--disable-gpu", "--disable-extensions",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", "--hide-scrollbars", "--mute-audio", "--force-device-scale-factor=1"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            args.append("--no-sandbox")  # Chromium refuses to run as root with its sandbox (CI, containers)
        self.proc = subprocess.Popen([*args, "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True)
        try:
            port = self._devtools_port()
            self.page = Page(self._page_url(port), self.timeout_s)
        except BaseException:
            self.__exit__()
            raise
        return self.page

    def _devtools_port(self) -> int:
        deadline = time.monotonic() + self.timeout_s
        lines: list[str] = []
        while time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            if not line:
                if self.proc.poll() is not None:
                    raise BrowserError(f"Chromium exited with {self.proc.returncode}: {' | '.join(lines[-3:])}")
                continue
            lines.append(line.strip())
            found = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
            if found:
                threading.Thread(target=self._drain, daemon=True).start()
                return int(found.group(1))
        raise BrowserError(f"Chromium did not open its DevTools port within {self.timeout_s:g} s")

    def _drain(self) -> None:
        with contextlib.suppress(Exception):
            for line in self.proc.stderr:
                log.debug("chromium: %s", line.rstrip())

    def _page_url(self, port: int) -> str:
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            with contextlib.suppress(OSError, ValueError):
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                    pages = [t for t in json.load(r) if t.get("type") == "page"]
                if pages:
                    return pages[0]["webSocketDebuggerUrl"]
            time.sleep(0.2)
        raise BrowserError("Chromium has no page target")

    def __exit__(self, *exc: Any) -> None:
        if self.page is not None:
            self.page.close()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._profile is not None:
            with contextlib.suppress(OSError):
                self._profile.cleanup()
