"""Serving the console: `serve(cfg)` for `decision-nav console` (until SIGINT), `ConsoleServer` in a thread
(`launcher_console`: the one `decision-nav run --console` serves from the launcher).

The server is uvicorn on a socket bound here first (so a port in use is one clear line, and port 0 gets a
free one whose URL is printed). The console's zenoh session is opened in a `with` block and closed after
the server stopped; SIGINT and SIGTERM end it cleanly (exit code 0).
"""

from __future__ import annotations

import contextlib
import errno
import logging
import signal
import socket
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from stack.apps.console.config import ConsoleConfig, ConsoleConfigError
from stack.runtime.bus import Bus, BusConfig

if TYPE_CHECKING:
    from stack.runtime.runconfig import RunConfig

log = logging.getLogger(__name__)


def bind(cfg: ConsoleConfig) -> socket.socket:
    """A listening TCP socket on (host, port); ConsoleConfigError when the port is taken or the host unknown."""
    family = socket.AF_INET6 if ":" in cfg.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((cfg.host.strip("[]"), cfg.port))
    except OSError as err:
        sock.close()
        if err.errno == errno.EADDRINUSE:
            raise ConsoleConfigError(f"console port {cfg.port} on {cfg.host} is in use: pass --port "
                                     "(0: any free port)") from None
        raise ConsoleConfigError(f"cannot serve the console on {cfg.host}:{cfg.port}: {err.strerror or err}") from None
    sock.listen(64)
    sock.set_inheritable(True)
    return sock


def _uvicorn_server(app, cfg: ConsoleConfig):
    import uvicorn

    class Server(uvicorn.Server):
        def install_signal_handlers(self) -> None:  # older uvicorn: the caller handles signals
            pass

        @contextlib.contextmanager
        def capture_signals(self):  # newer uvicorn: idem (and no re-raised SIGINT after the shutdown)
            yield

    config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off", ws="websockets-sansio",
                            ws_ping_interval=10.0, ws_ping_timeout=10.0, timeout_graceful_shutdown=2)
    return Server(config)


def build(cfg: ConsoleConfig, bus: Bus, campus_map=None):
    """(app, link) of a console on `bus`: the map loaded (or `campus_map`), the link subscribed."""
    from stack.apps.console.app import create_app
    from stack.apps.console.geo import map_geojson, node_locator, search_places
    from stack.apps.console.live import ConsoleLink
    from stack.apps.console.model import ConsoleModel

    if campus_map is None:
        from maps import load_map

        campus_map = load_map(cfg.map_path)
    model = ConsoleModel(cfg.robot, node_locator(campus_map))
    link = ConsoleLink(bus, model, cfg.request_timeout_s).start()
    app = create_app(cfg, link, map_geojson(campus_map), lambda q: search_places(campus_map, q))
    return app, link


class ConsoleServer:
    """The console served from a thread of this process (tests, `run --console`): `with ConsoleServer(...) as s:`
    `s.url` is its address; leaving the block stops the server and the link (not the bus, the caller's)."""

    def __init__(self, cfg: ConsoleConfig, bus: Bus, campus_map=None) -> None:
        self.cfg = cfg
        self.sock = bind(cfg)
        self.port = self.sock.getsockname()[1]
        self.url = cfg.url(self.port)
        self.app, self.link = build(cfg, bus, campus_map)
        self.server = _uvicorn_server(self.app, cfg)
        self._thread = threading.Thread(target=self._run, name="console-http", daemon=True)

    def _run(self) -> None:
        self.server.run(sockets=[self.sock])

    def start(self) -> ConsoleServer:
        self._thread.start()
        return self

    def close(self) -> None:
        self.server.should_exit = True
        self._thread.join(10.0)
        self.link.close()
        with contextlib.suppress(OSError):
            self.sock.close()

    def __enter__(self) -> ConsoleServer:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()


def launcher_console(run: RunConfig, bus_config: BusConfig, bus: Bus, campus_map) -> ConsoleServer:
    """`run --console`: the console the launcher serves beside the nodes (`stack.runtime.launch.ConsoleStarter`), on
    the launcher's session for it (`bus`, made from `bus_config`) at `run.console_port`, for robot `run.name`."""
    cfg = ConsoleConfig(port=run.console_port, robot=run.name, map_path=run.map_path, bus=bus_config)
    return ConsoleServer(cfg, bus, campus_map)


@contextlib.contextmanager
def _stop_on_signals(server) -> Iterator[None]:
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(_sig, _frame) -> None:
        server.should_exit = True
    for s in old:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def serve(cfg: ConsoleConfig, announce=print) -> int:
    """`decision-nav console`: serve until SIGINT / SIGTERM; 0 on a clean shutdown."""
    sock = bind(cfg)  # before the bus and the map: a taken port is the first thing said
    try:
        with Bus.open(cfg.bus, cfg.robot, "console") as bus:
            app, link = build(cfg, bus)
            server = _uvicorn_server(app, cfg)
            try:
                announce(f"console of robot {cfg.robot}: {cfg.url(sock.getsockname()[1])}  (Ctrl-C to stop)")
                with _stop_on_signals(server):
                    server.run(sockets=[sock])
            finally:
                link.close()
    finally:
        with contextlib.suppress(OSError):
            sock.close()
    return 0
