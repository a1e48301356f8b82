"""The console's settings (`ConsoleConfig`), checked when made; stdlib and `stack.runtime.bus` /
`stack.runtime.keys` only."""

from __future__ import annotations

import ipaddress
import math
import secrets
from dataclasses import dataclass, field

from core.errors import UserError
from stack.runtime.bus import DEFAULT_ENDPOINT, BusConfig
from stack.runtime.keys import DEFAULT_ROBOT, check_name

DEFAULT_PORT = 8765
TOKEN_ENV = "DECISION_NAV_CONSOLE_TOKEN"
MIN_TOKEN_CHARS = 16
LOOPBACK_NAMES = ("localhost",)


class ConsoleConfigError(UserError):
    """A console option that cannot be used (the message names it and says what to do)."""


def is_loopback(host: str) -> bool:
    """Whether `host` (a name or an address) is this machine only: `localhost`, 127.0.0.0/8, ::1."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    """A random access token for a console served beyond this machine (URL-safe, 32 characters)."""
    return secrets.token_urlsafe(24)


@dataclass(frozen=True)
class ConsoleConfig:
    """How the console serves and what it listens to.

    `host`, `port`: where the page is served (port 0: a free one). A host other than this machine's
    loopback needs `remote=True` (the explicit `--remote` flag) and a `token` of at least 16 characters,
    which every request then carries (the printed URL gives it once, as a cookie afterwards); on loopback
    no token is needed, but requests must name a loopback host (no DNS rebinding) and come from the page's
    own origin (no cross-site requests). `robot`: the stack's namespace; `map_path`: the map the stack
    runs on (None: the bundled one); `bus`: the console's zenoh session (an operator's login on an
    authenticated bus); `state_hz` / `frame_hz`: the most state updates / camera frames a browser gets a
    second; `request_timeout_s`: how long a goal or stop request waits for the stack's answer.
    """

    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    remote: bool = False
    token: str | None = None
    robot: str = DEFAULT_ROBOT
    map_path: str | None = None
    bus: BusConfig = field(default_factory=lambda: BusConfig(connect=(DEFAULT_ENDPOINT,)))
    state_hz: float = 10.0
    frame_hz: float = 5.0
    request_timeout_s: float = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.host, str) or not self.host or any(c.isspace() or c in "/?#" for c in self.host):
            raise ConsoleConfigError(f"console host must be a host name or an address, got {self.host!r}")
        if not isinstance(self.port, int) or isinstance(self.port, bool) or not 0 <= self.port <= 65535:
            raise ConsoleConfigError(f"console port must be in 0-65535 (0: a free port), got {self.port!r}")
        check_name("robot name", self.robot)
        if not isinstance(self.bus, BusConfig):
            raise ConsoleConfigError(f"ConsoleConfig.bus must be a BusConfig, got {type(self.bus).__name__}")
        if self.token is not None and (not isinstance(self.token, str) or len(self.token) < MIN_TOKEN_CHARS
                                       or any(c.isspace() for c in self.token)):
            raise ConsoleConfigError(f"console token must be at least {MIN_TOKEN_CHARS} characters without spaces "
                                     f"(${TOKEN_ENV}; leave it unset and --remote makes one)")
        if not self.loopback:
            if not self.remote:
                raise ConsoleConfigError(f"console host {self.host} is reachable from other machines: pass --remote "
                                         "to serve beyond this one (it then needs a token)")
            if self.token is None:
                raise ConsoleConfigError("a console served beyond this machine (--remote) needs a token "
                                         f"(${TOKEN_ENV}, or let --remote make one)")
        for name, lo, hi in (("state_hz", 0.5, 60.0), ("frame_hz", 0.0, 30.0), ("request_timeout_s", 0.1, 60.0)):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
                raise ConsoleConfigError(f"ConsoleConfig.{name} must be in [{lo:g}, {hi:g}], got {v!r}")

    @property
    def loopback(self) -> bool:
        """Whether the page is served to this machine only."""
        return is_loopback(self.host)

    def url(self, port: int | None = None) -> str:
        """The address to open (with the token, when there is one): `http://127.0.0.1:8765/`."""
        host = self.host
        if host in ("0.0.0.0", "::"):
            import socket

            host = socket.gethostname()
        elif ":" in host and not host.startswith("["):
            host = f"[{host}]"
        query = f"?token={self.token}" if self.token else ""
        return f"http://{host}:{port if port is not None else self.port}/{query}"
