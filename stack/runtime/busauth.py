"""Authenticated bus: zenoh user/password logins, the hub's access control, and signed requests.

Two layers, both keyed on the users of the credentials file (`stack.runtime.credentials`):

1. **zenoh**: every session logs in with a user and password (`transport/auth/usrpwd`); the one
   session that listens (the hub: `decision-nav run`) holds the whole file as its dictionary and the
   access-control block of `bus_acl`, so a process without a login cannot connect at all and a
   logged-in one may only put the keys of its role (only `robot` data, camera, pose, intention...,
   and queryables). Every other session is a zenoh client of the hub: the hub sees every connection's
   login, and no process of the stack accepts connections it could not check.
2. **the stack**: commands (`cmd/*`) and requests (`goal`, `supervisor/control`) carry an HMAC-SHA256
   tag by their sender's password (`Signer`), in the zenoh attachment after the 32 bytes of seq,
   stamp and publisher id; the receiver (`Verifier`) names the sender (`Sender`) or says why it
   cannot (unsigned, forged, unknown user, replayed, out of date). Who may do what is
   `stack.runtime.access.AccessPolicy`: the supervisor and the planner refuse the rest and count it in
   their state. Command keys and requests are open to every login at the zenoh level so that a
   refused one reaches the node that refuses it and shows up in `status`; stopping stays open to all.

Signing keys are derived from the passwords (never the passwords themselves). A signed request
holds its wall-clock stamp and a random nonce: it is refused outside `window_s` of the receiver's
clock and when its nonce was seen before.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from stack.runtime.credentials import ROLES, Credentials, CredentialsError, role_of

BASE_ATTACHMENT = 32  # stack.runtime.messages: int64 seq, int64 stamp ns, 16-byte publisher id
_PUT = b"DNA\x01"
_QUERY = b"DNQ\x01"
_TAG = 32
_QHEAD = struct.Struct("<d16s")
NODE_ROLES = {"controller": "controller"}
"""Nodes that sign as a role of their own when the process holds its login (the single-process stack)."""


def _signing_key(user: str, password: str) -> bytes:
    return hashlib.sha256(b"decision-nav bus signing key\0" + user.encode() + b"\0" + password.encode()).digest()


def _tag(key: bytes, *parts: bytes) -> bytes:
    h = hmac.new(key, digestmod=hashlib.sha256)
    for p in parts:
        h.update(p)
    return h.digest()


def _user_field(user: str) -> bytes:
    raw = user.encode()
    return bytes([len(raw)]) + raw


def _read_user(buf: bytes, at: int) -> tuple[str, int]:
    n = buf[at]
    raw = buf[at + 1:at + 1 + n]
    if len(raw) != n:
        raise ValueError("truncated user")
    return raw.decode("utf-8", "replace"), at + 1 + n


@dataclass(frozen=True)
class Sender:
    """Who sent a command or request: a verified `user`, or None with the `problem` (why not)."""

    user: str | None
    problem: str = ""
    claimed: str = ""

    @property
    def role(self) -> str | None:
        return role_of(self.user) if self.user else None

    @property
    def label(self) -> str:
        """A short name for counters and messages: the user, `unsigned`, `forged:<claimed>`, ..."""
        if self.user:
            return self.user
        return f"{self.problem}:{self.claimed}" if self.claimed else self.problem

    def describe(self) -> str:
        if self.user:
            return f"from {self.user}"
        return f"from {self.claimed or 'an unknown sender'} ({self.problem})"


UNSIGNED = Sender(None, "unsigned")


def split_attachment(attachment: bytes | None) -> tuple[bytes | None, bytes | None]:
    """(the 32-byte message attachment, the signature trailer or None)."""
    if attachment and len(attachment) > BASE_ATTACHMENT and attachment[BASE_ATTACHMENT:BASE_ATTACHMENT + 4] == _PUT:
        return attachment[:BASE_ATTACHMENT], attachment[BASE_ATTACHMENT:]
    return attachment, None


class Signer:
    """Signs this session's commands and requests as `user`."""

    def __init__(self, user: str, password: str, clock: Callable[[], float] = time.time) -> None:
        self.user, self._key, self._clock = user, _signing_key(user, password), clock

    def __repr__(self) -> str:
        return f"Signer({self.user!r})"

    def put_trailer(self, key: str, base: bytes, payload: bytes) -> bytes:
        """What follows the message attachment of a put on `key`."""
        tag = _tag(self._key, b"put\0", key.encode(), b"\0", self.user.encode(), b"\0", base, payload)
        return _PUT + _user_field(self.user) + tag

    def query_attachment(self, key: str, payload: bytes) -> bytes:
        """The attachment of a request on `key`: stamp, nonce, user, tag."""
        head = _QHEAD.pack(self._clock(), os.urandom(16))
        tag = _tag(self._key, b"query\0", key.encode(), b"\0", self.user.encode(), b"\0", head, payload)
        return _QUERY + head + _user_field(self.user) + tag


class Verifier:
    """Checks signatures against the users of a credentials file (the receiver must hold their lines)."""

    def __init__(self, credentials: Credentials, window_s: float = 10.0, clock: Callable[[], float] = time.time,
                 max_nonces: int = 4096) -> None:
        self._keys = {u: _signing_key(u, pw) for u, pw in credentials.users}
        self.window_s, self._clock, self._max = float(window_s), clock, int(max_nonces)
        self._nonces: OrderedDict[bytes, float] = OrderedDict()
        self._lock = threading.Lock()

    def _check(self, user: str, tag: bytes, *parts: bytes) -> Sender | None:
        key = self._keys.get(user)
        if key is None:
            return Sender(None, "unknown user", user)
        if not hmac.compare_digest(tag, _tag(key, *parts)):
            return Sender(None, "forged", user)
        return None

    def verify_put(self, key: str, base: bytes | None, trailer: bytes | None, payload: bytes) -> Sender:
        if not trailer:
            return UNSIGNED
        try:
            user, at = _read_user(trailer, len(_PUT))
            tag = trailer[at:]
            if len(tag) != _TAG:
                raise ValueError("bad tag length")
        except (IndexError, ValueError):
            return Sender(None, "malformed signature")
        bad = self._check(user, tag, b"put\0", key.encode(), b"\0", user.encode(), b"\0", base or b"", payload)
        return bad or Sender(user)

    def verify_query(self, key: str, attachment: bytes | None, payload: bytes) -> Sender:
        if not attachment or attachment[:4] != _QUERY:
            return UNSIGNED
        try:
            head = attachment[4:4 + _QHEAD.size]
            stamp, nonce = _QHEAD.unpack(head)
            user, at = _read_user(attachment, 4 + _QHEAD.size)
            tag = attachment[at:]
            if len(tag) != _TAG:
                raise ValueError("bad tag length")
        except (IndexError, ValueError, struct.error):
            return Sender(None, "malformed signature")
        bad = self._check(user, tag, b"query\0", key.encode(), b"\0", user.encode(), b"\0", head, payload)
        if bad is not None:
            return bad
        now = self._clock()
        if not abs(now - stamp) <= self.window_s:  # NaN fails too
            return Sender(None, "out of date", user)
        with self._lock:
            while self._nonces and (len(self._nonces) >= self._max
                                    or next(iter(self._nonces.values())) < now - 2 * self.window_s):
                self._nonces.popitem(last=False)
            if nonce in self._nonces:
                return Sender(None, "replayed", user)
            self._nonces[nonce] = now
        return Sender(user)


@dataclass(frozen=True)
class BusAuth:
    """How one session authenticates: it logs in (and signs) as `user` of `credentials`; `serve`: it is the
    hub, which accepts connections, checks every login against the whole file and enforces `bus_acl`."""

    credentials: Credentials
    user: str
    serve: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.credentials, Credentials):
            raise CredentialsError(f"BusAuth.credentials must be Credentials, got {type(self.credentials).__name__}")
        if self.credentials.password(self.user) is None:
            raise CredentialsError(f"bus user {self.user!r} is not in {self.credentials.path} "
                                   f"(it has {', '.join(self.credentials.names) or 'no user'})")
        if self.serve and not os.path.isfile(self.credentials.path):
            raise CredentialsError("the listening session needs a credentials file (its zenoh dictionary), "
                                   f"got {self.credentials.path!r}")

    def signer(self, user: str | None = None) -> Signer:
        u = user or self.user
        return Signer(u, self.credentials.password(u) or "")

    def signer_for_node(self, node: str) -> Signer:
        """The node's own role's login when this process holds one (the controller), else this session's."""
        role = NODE_ROLES.get(node)
        user = self.credentials.user_for(role) if role else None
        return self.signer(user)

    def verifier(self) -> Verifier:
        return Verifier(self.credentials)

    def zenoh_entries(self) -> dict[str, Any]:
        """The zenoh config entries (path -> value) of this login, plus dictionary and ACL for the hub."""
        out: dict[str, Any] = {"transport/auth/usrpwd/user": self.user,
                               "transport/auth/usrpwd/password": self.credentials.password(self.user)}
        if self.serve:
            out["transport/auth/usrpwd/dictionary_file"] = self.credentials.path
            out["access_control"] = bus_acl(self.credentials)
            out["scouting/gossip/enabled"] = False  # nobody is connected to but through a checked login
        return out


def bus_acl(credentials: Credentials) -> dict:
    """The hub's zenoh `access_control` block for the users of `credentials` (every robot namespace).

    Default deny. Every login may subscribe and query as its role allows and may *send* commands and
    requests (the stack checks their signatures and refuses the rest, visibly); only `robot` logins
    put data (camera, odometry, pose, intention, cmd/safe, states), reply and serve queryables; the
    controller also puts `controller/state`; a guest sees only the supervisor's state and its replies.
    A connection without a login never gets this far (zenoh refuses it).
    """
    p, everything = "decision/*", ["decision/**"]
    requests = [f"{p}/goal", f"{p}/status", f"{p}/supervisor/control"]
    rules = [
        {"id": "subscribe", "permission": "allow", "flows": ["ingress"], "key_exprs": everything,
         "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_token", "liveliness_query"]},
        {"id": "declarations-out", "permission": "allow", "flows": ["egress"], "key_exprs": everything,
         "messages": ["declare_subscriber", "declare_queryable", "declare_liveliness_subscriber",
                      "liveliness_token", "liveliness_query"]},
        {"id": "robot-data", "permission": "allow", "flows": ["ingress"], "key_exprs": everything,
         "messages": ["put", "reply", "declare_queryable"]},
        {"id": "data-out", "permission": "allow", "flows": ["egress"], "key_exprs": everything,
         "messages": ["put", "query", "reply"]},
        {"id": "commands", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
         "key_exprs": [f"{p}/cmd/controller", f"{p}/cmd/teleop"]},
        {"id": "requests", "permission": "allow", "flows": ["ingress"], "messages": ["query"], "key_exprs": requests},
        {"id": "controller-state", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
         "key_exprs": [f"{p}/controller/state"]},
        {"id": "guest-subscribe", "permission": "allow", "flows": ["ingress"], "messages": ["declare_subscriber"],
         "key_exprs": [f"{p}/supervisor/state"]},
        {"id": "guest-out", "permission": "allow", "flows": ["egress"], "messages": ["put", "reply"],
         "key_exprs": [f"{p}/supervisor/state", *requests]},
    ]
    grants = {
        "robot": ["subscribe", "declarations-out", "robot-data", "data-out", "commands", "requests"],
        "controller": ["subscribe", "declarations-out", "data-out", "commands", "requests", "controller-state"],
        "operator": ["subscribe", "declarations-out", "data-out", "commands", "requests"],
        "guest": ["guest-subscribe", "declarations-out", "guest-out", "commands", "requests"],
    }
    subjects, policies = [], []
    for role in ROLES:
        users = [u for u in credentials.names if role_of(u) == role]
        if users:  # zenoh rejects a subject with an empty list
            subjects.append({"id": role, "usernames": users})
            policies.append({"id": role, "rules": grants[role], "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


__all__ = ["UNSIGNED", "BusAuth", "Sender", "Signer", "Verifier", "bus_acl", "split_attachment"]
