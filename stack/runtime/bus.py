"""The zenoh transport: sessions, publishers that encode stack messages, subscribers that filter them.

Default session: peer mode, multicast scouting off, on loopback only. The
process that runs the stack listens on `DEFAULT_ENDPOINT` (or `--listen`);
node processes and the CLI tools (`goto`, `status`, `teleop`) connect to it,
and peers then find each other by gossip through it, so the nodes of a
`--split` run talk directly to each other. `--connect tcp/HOST:7447` or a zenoh
config file (JSON5) points a session at a router instead.

Subscribers never raise into zenoh: every sample is decoded, checked and
either handed to the callback or dropped, and each drop is counted by reason
(`DropCounter`) and logged: the first of each reason at once, the rest summarized
every 10 s. A sample is dropped when it is oversized, fails to decode (truncated,
foreign, NaN where a value must be finite), is stale (its stamp older than
`max_age_s` on the wall clock, or more than `max_future_s` ahead of it), or its
sequence number does not increase for its publisher (a restarted publisher has a
new publisher id, so it is accepted).

With `BusConfig.auth` (`stack.runtime.busauth.BusAuth`) the session logs in with a user and password;
the hub (`serve`) checks every login and enforces the access control, every other authenticated
session is its client. Commands and requests are then signed by the sender's login, and
subscribers / queryables opened `with_sender=True` get the verified `Sender` beside the message.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import math
import os
import socket
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from core.errors import UserError
from stack.runtime import messages as m
from stack.runtime.busauth import BusAuth, Sender, Signer, Verifier, split_attachment
from stack.runtime.keys import Keys
from stack.runtime.warncount import WarningCounter

log = logging.getLogger(__name__)

DEFAULT_PORT = 7447
DEFAULT_ENDPOINT = f"tcp/127.0.0.1:{DEFAULT_PORT}"
MAX_SMALL_PAYLOAD = 64 * 1024
MAX_FRAME_PAYLOAD = m.MAX_IMAGE_BYTES + 4096
MAX_QUERY_PAYLOAD = 16 * 1024
_MAX_PUBLISHERS_TRACKED = 64


class BusError(UserError):
    """The bus cannot be opened, or no running stack answered a query."""


@dataclass(frozen=True)
class BusConfig:
    """How a zenoh session is opened.

    `mode` is `peer` or `client`; `listen` / `connect` are zenoh endpoints
    (`tcp/127.0.0.1:7447`); `config_file` is a zenoh JSON5 config that is loaded
    first (the other fields then override it); `multicast_scouting` stays off
    by default so that nothing leaves the machine unless asked. `auth`: log in
    (and sign) as a user of the bus credentials; None is an unauthenticated bus.
    An authenticated session either serves (`auth.serve`: listens, checks logins)
    or is a `client` of one.
    """

    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    multicast_scouting: bool = False
    auth: BusAuth | None = None

    def __post_init__(self) -> None:
        if self.mode not in ("peer", "client"):
            raise BusError(f"BusConfig.mode must be 'peer' or 'client', got {self.mode!r}")
        for name in ("listen", "connect"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(e, str) and "/" in e for e in value):
                raise BusError(f"BusConfig.{name} must be a list of zenoh endpoints like "
                               f"'{DEFAULT_ENDPOINT}', got {value!r}")
        if self.mode == "client" and not self.connect and self.config_file is None:
            raise BusError("BusConfig.mode 'client' needs BusConfig.connect (a router or peer endpoint)")
        if self.config_file is not None and not os.path.isfile(self.config_file):
            raise BusError(f"BusConfig.config_file {self.config_file!r} does not exist")
        if self.auth is not None:
            if not isinstance(self.auth, BusAuth):
                raise BusError(f"BusConfig.auth must be a BusAuth, got {type(self.auth).__name__}")
            if self.auth.serve and not self.listen and self.config_file is None:
                raise BusError("BusConfig.auth.serve needs BusConfig.listen (the endpoints whose logins it checks)")
            if not self.auth.serve and self.mode != "client":
                raise BusError("an authenticated session that does not serve must be a 'client' of the one that "
                               "does (only the listening session checks logins)")

    def zenoh_config(self):
        """The `zenoh.Config` of this configuration."""
        import zenoh

        try:
            cfg = zenoh.Config.from_file(self.config_file) if self.config_file else zenoh.Config()
            cfg.insert_json5("mode", json.dumps(self.mode))
            cfg.insert_json5("scouting/multicast/enabled", json.dumps(bool(self.multicast_scouting)))
            if self.listen or self.config_file is None:
                cfg.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
            if self.connect or self.config_file is None:
                cfg.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
            if self.auth is not None:
                for path, value in self.auth.zenoh_entries().items():
                    cfg.insert_json5(path, json.dumps(value))
        except zenoh.ZError as err:
            raise BusError(f"invalid zenoh configuration ({self.config_file or 'built-in'}): {err}") from None
        return cfg


def free_endpoint(host: str = "127.0.0.1") -> str:
    """A TCP endpoint on a currently free port of `host` (for tests and node processes)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"


@contextlib.contextmanager
def open_session(config: BusConfig) -> Iterator[Any]:
    """A zenoh session, closed on exit."""
    import zenoh

    try:
        session = zenoh.open(config.zenoh_config())
    except zenoh.ZError as err:
        login = ""
        if config.auth is not None and not config.auth.serve:
            login = (f"; logged in as {config.auth.user!r} from {config.auth.credentials.path}: is the stack running, "
                     "with these credentials?")
        raise BusError(f"cannot open the zenoh session ({config}): {str(err).splitlines()[0]}{login}") from None
    try:
        yield session
    finally:
        session.close()


class DropCounter(WarningCounter):
    """Counts dropped inputs by reason: the first of each reason is logged at once, the rest in one summary
    line per `log_every_s` (`stack.runtime.warncount.WarningCounter`); `flush()` logs what is left. `Bus.close()`
    flushes the counters of its subscriptions."""

    def __init__(self, name: str, log_every_s: float = 10.0, clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(log, f"{name}: dropped", "input", every_s=log_every_s, clock=clock)
        self.name = name

    def drop(self, reason: str, detail: str = "") -> None:
        """Count one drop of `reason` (a short slug: `decode`, `stale`, `seq`, ...)."""
        self.count(reason, detail)


class Freshness:
    """The out-of-date filter: stamp age on the wall clock and per-publisher increasing seq."""

    def __init__(self, max_age_s: float | None = 1.0, max_future_s: float = 0.5) -> None:
        self.max_age_s = max_age_s
        self.max_future_s = max_future_s
        self._last: OrderedDict[bytes, int] = OrderedDict()

    def check(self, stamp: float, seq: int, publisher: bytes, now_wall: float) -> str | None:
        """None when the message is fresh, else the drop reason (`stale`, `future`, `seq`)."""
        if not math.isfinite(stamp):
            return "stamp"
        if self.max_age_s is not None:
            age = now_wall - stamp
            if age > self.max_age_s:
                return "stale"
            if age < -self.max_future_s:
                return "future"
        if seq >= 0:
            last = self._last.get(publisher)
            if last is not None and seq <= last:
                return "seq"
            self._last[publisher] = seq
            self._last.move_to_end(publisher)
            while len(self._last) > _MAX_PUBLISHERS_TRACKED:
                self._last.popitem(last=False)
        return None


def max_payload(kind: type) -> int:
    """The largest payload accepted for a message class."""
    return MAX_FRAME_PAYLOAD if kind is m.Frame else MAX_SMALL_PAYLOAD


class Inbox:
    """Decode + filter, without zenoh: `accept(payload, attachment)` returns the message or None.

    This is what a subscriber runs on every sample; it is separate so that the
    fuzz tests can throw bytes at it directly.
    """

    def __init__(self, kind: type, drops: DropCounter, freshness: Freshness | None = None,
                 clock: Callable[[], float] = time.time) -> None:
        self.kind = kind
        self.drops = drops
        self.freshness = freshness if freshness is not None else Freshness()
        self.clock = clock
        self.accepted = 0
        self._lock = threading.Lock()

    def accept(self, payload: bytes, attachment: bytes | None, identity: bytes = b"") -> Any | None:
        """The message, or None (dropped and counted). A signature after the attachment is skipped here;
        `identity` (the verified sender) keeps a forged sender's sequence numbers apart from the real one's."""
        attachment = split_attachment(attachment)[0]
        if len(payload) > max_payload(self.kind):
            self.drops.drop("oversized", f"{self.kind.__name__} payload of {len(payload)} bytes")
            return None
        try:
            msg = m.decode(self.kind, payload, attachment)
            _, _, publisher = m.decode_attachment(attachment)
        except m.MessageError as err:
            self.drops.drop("decode", str(err))
            return None
        with self._lock:
            reason = self.freshness.check(msg.stamp, msg.seq, publisher + identity, self.clock())
            if reason is None:
                self.accepted += 1
        if reason is not None:
            self.drops.drop(reason, f"{self.kind.__name__} seq {msg.seq} stamp {msg.stamp:.3f}")
            return None
        return msg


class Publisher:
    """Publishes stack messages on one key; owns the sequence numbers (the message's `seq` is replaced)."""

    def __init__(self, zpub, publisher_id: bytes, key: str, signer: Signer | None = None) -> None:
        self._zpub = zpub
        self._id = publisher_id
        self.key = key
        self.signer = signer
        self._seq = 0
        self._lock = threading.Lock()

    def put(self, msg: Any) -> Any:
        """Encode and publish `msg` with the next sequence number; returns the message as sent."""
        with self._lock:
            msg = dataclasses.replace(msg, seq=self._seq)
            self._seq += 1
        enc = m.encode(msg, self._id)
        att = enc.attachment
        if self.signer is not None:
            att += self.signer.put_trailer(self.key, att, enc.payload)
        self._zpub.put(enc.payload, attachment=att)
        return msg

    def put_raw(self, payload: bytes, attachment: bytes | None = None) -> None:
        """Publish bytes as they are (tests, replay)."""
        self._zpub.put(payload, attachment=attachment)


@dataclass
class Bus:
    """A zenoh session plus the robot's keys; everything it declares is undeclared on `close()`.

    Use as `with Bus.open(config, robot) as bus: ...`. `auth` (from the config) makes it sign its
    commands and requests (`signer`) and verify those it receives (`verifier`).
    """

    session: Any
    keys: Keys
    name: str = "node"
    publisher_id: bytes = field(default_factory=lambda: uuid.uuid4().bytes)
    auth: BusAuth | None = None
    signer: Signer | None = None
    verifier: Verifier | None = None
    _declared: list = field(default_factory=list)
    _drops: list = field(default_factory=list)
    _closed: bool = False

    @classmethod
    @contextlib.contextmanager
    def open(cls, config: BusConfig, robot: str, name: str = "node") -> Iterator[Bus]:
        with open_session(config) as session:
            auth = config.auth
            bus = cls(session, Keys(robot), name, auth=auth, signer=auth.signer() if auth else None,
                      verifier=auth.verifier() if auth else None)
            try:
                yield bus
            finally:
                bus.close()

    def child(self, name: str) -> Bus:
        """A view of the same session with its own publisher id and declarations (one per node),
        so that closing one node undeclares only what it declared. It signs as the node's own role when
        this process holds that login (`stack.runtime.busauth.NODE_ROLES`), else as this bus."""
        signer = self.auth.signer_for_node(name) if self.auth is not None else None
        return Bus(self.session, self.keys, name, auth=self.auth, signer=signer, verifier=self.verifier)

    @property
    def authenticated(self) -> bool:
        """Whether this bus checks who sends commands and requests (False: `--no-bus-auth`)."""
        return self.verifier is not None

    def publisher(self, key: str, *, express: bool = True) -> Publisher:
        """A publisher of stack messages on `key` (express: no batching, lowest latency); commands are signed."""
        zpub = self.session.declare_publisher(key, express=express)
        self._declared.append(zpub)
        return Publisher(zpub, self.publisher_id, key, self.signer if self.keys.is_command(key) else None)

    def subscribe(self, key: str, kind: type, callback: Callable[..., None], *, drops: DropCounter | None = None,
                  max_age_s: float | None = 1.0, with_sender: bool = False) -> Inbox:
        """Call `callback(msg)` for every fresh, well-formed `kind` message on `key`; returns its Inbox.

        `with_sender`: `callback(msg, sender)`, the verified `Sender` (None on an unauthenticated bus).
        The callback runs on a zenoh thread; an exception in it is counted
        (`handler`) and logged, never propagated.
        """
        drops = drops if drops is not None else DropCounter(f"{self.name}:{key}")
        if all(d is not drops for d in self._drops):
            self._drops.append(drops)
        inbox = Inbox(kind, drops, Freshness(max_age_s))

        def on_sample(sample) -> None:
            try:
                if sample.kind != _sample_put():
                    drops.drop("delete", str(sample.key_expr))
                    return
                att = sample.attachment
                payload, raw = sample.payload.to_bytes(), att.to_bytes() if att is not None else None
                sender = self._sender(str(sample.key_expr), payload, raw) if with_sender else None
                msg = inbox.accept(payload, raw, sender.label.encode() if sender is not None else b"")
                if msg is not None:
                    callback(msg, sender) if with_sender else callback(msg)
            except Exception as err:  # never let input crash the node
                drops.drop("handler", f"{type(err).__name__}: {err}")
                log.debug("%s handler error", self.name, exc_info=True)

        self._declared.append(self.session.declare_subscriber(key, on_sample))
        return inbox

    def _sender(self, key: str, payload: bytes, attachment: bytes | None) -> Sender | None:
        if self.verifier is None:
            return None
        base, trailer = split_attachment(attachment)
        return self.verifier.verify_put(key, base, trailer, payload)

    def subscribe_raw(self, key: str, callback: Callable[[str, bytes, bytes | None], None]) -> None:
        """Call `callback(key, payload, attachment)` for every sample (recorder); errors are logged."""

        def on_sample(sample) -> None:
            try:
                att = sample.attachment
                callback(str(sample.key_expr), sample.payload.to_bytes(), att.to_bytes() if att is not None else None)
            except Exception:  # a recorder must not take the node down
                log.warning("%s: raw handler failed", self.name, exc_info=True)

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def queryable(self, key: str, handler: Callable[..., dict], *, with_sender: bool = False) -> None:
        """Serve `key`: the query's JSON payload (or `{}`) -> `handler` -> JSON reply; errors become
        `{"ok": false, "error": ...}` replies. `with_sender`: `handler(request, sender)`, the verified
        `Sender` of the request (None on an unauthenticated bus)."""

        def on_query(query) -> None:
            try:
                raw = query.payload.to_bytes() if query.payload is not None else b""
                if len(raw) > MAX_QUERY_PAYLOAD:
                    raise ValueError(f"query payload of {len(raw)} bytes is too large")
                request = json.loads(raw) if raw else {}
                if not isinstance(request, dict):
                    raise ValueError("query payload must be a JSON object")
                if with_sender:
                    sender = None
                    if self.verifier is not None:
                        att = query.attachment
                        sender = self.verifier.verify_query(str(query.key_expr), att.to_bytes() if att else None, raw)
                    reply = handler(request, sender)
                else:
                    reply = handler(request)
            except Exception as err:  # the reply says what went wrong; the node keeps running
                reply = {"ok": False, "error": f"{type(err).__name__}: {err}" if not isinstance(err, UserError)
                         else str(err)}
            try:
                query.reply(query.key_expr, json.dumps(reply, default=_json_default).encode())
            except Exception:  # the querier may have gone away
                log.debug("reply failed", exc_info=True)

        self._declared.append(self.session.declare_queryable(key, on_query))

    def query(self, key: str, request: dict | None = None, timeout_s: float = 2.0) -> dict:
        """Send a JSON request to the queryable `key` and return the first JSON reply."""
        payload = json.dumps(request or {}).encode()
        attachment = self.signer.query_attachment(key, payload) if self.signer is not None else None
        replies = self.session.get(key, payload=payload, attachment=attachment, timeout=timeout_s)
        for reply in replies:
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_bytes())
        raise BusError(f"no running stack answered on {key} within {timeout_s:.1f} s "
                       "(start one with `decision-nav run`, or pass --connect ENDPOINT / --name NAME)")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for entity in reversed(self._declared):
            with contextlib.suppress(Exception):
                entity.undeclare()
        self._declared.clear()
        for drops in self._drops:  # the drops not summarized yet
            drops.flush()


def _sample_put():
    import zenoh

    return zenoh.SampleKind.PUT


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "item"):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return str(obj)


def wait_for_peers(bus: Bus, key: str, timeout_s: float = 3.0) -> bool:
    """Block until some subscriber matches a publisher on `key` (routes settled), or the timeout passes."""
    deadline = time.monotonic() + timeout_s
    zpub = bus.session.declare_publisher(key)
    try:
        while time.monotonic() < deadline:
            if zpub.matching_status.matching:
                return True
            time.sleep(0.02)
        return False
    finally:
        zpub.undeclare()
