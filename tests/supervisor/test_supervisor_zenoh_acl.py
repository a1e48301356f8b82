"""The documented zenoh access control really restricts who may publish commands (zenoh sessions on loopback)."""

from __future__ import annotations

import json
import socket

import pytest

zenoh = pytest.importorskip("zenoh")

from supervisor.acl import command_acl  # noqa: E402

pytestmark = pytest.mark.timeout(60)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _config(entries: dict):
    c = zenoh.Config()
    for k, v in entries.items():
        c.insert_json5(k, json.dumps(v))
    return c


def test_only_configured_identities_reach_the_command_keys(wait_until):
    port = _free_port()
    acl = command_acl("spot", controller_zids=["aa01"], teleop_zids=["bb02"])
    base = {"scouting/multicast/enabled": False}
    hub = zenoh.open(
        _config({**base, "mode": "peer", "listen/endpoints": [f"tcp/127.0.0.1:{port}"], "access_control": acl})
    )
    got: list[tuple[str, str]] = []
    keys = ("decision/spot/cmd/controller", "decision/spot/cmd/teleop")
    subs = [
        hub.declare_subscriber(k, lambda s: got.append((str(s.key_expr), s.payload.to_bytes().decode()))) for k in keys
    ]
    probe_key, probes = "decision/spot/probe", set()  # a key nobody is denied
    subs.append(hub.declare_subscriber(probe_key, lambda s: probes.add(s.payload.to_bytes().decode())))
    queried: list[str] = []

    def on_query(q):
        queried.append(q.payload.to_bytes().decode() if q.payload is not None else "")
        q.reply(q.key_expr, b"ok")

    queryable = hub.declare_queryable("decision/spot/supervisor/control", on_query)
    clients = {
        name: zenoh.open(_config({**base, "mode": "client", "id": zid, "connect/endpoints": [f"tcp/127.0.0.1:{port}"]}))
        for name, zid in (("robot", "aa01"), ("operator", "bb02"), ("intruder", "cc03"))
    }
    def probe(mark: str) -> None:
        """Until the hub has a probe from every client: what a client sent before its probe, on the same link
        in order, has then been let through or denied."""
        def arrived() -> bool:
            for name, session in clients.items():
                if f"{name}-{mark}" not in probes:
                    session.put(probe_key, f"{name}-{mark}")
            return {f"{name}-{mark}" for name in clients} <= probes

        wait_until(arrived, what=lambda: f"the clients' {mark} probes (got {sorted(probes)})", period_s=0.1)

    try:
        probe("linked")  # every client's link to the hub is up
        for name, session in clients.items():
            for key in keys:
                for _ in range(3):
                    session.put(key, name)
            list(session.get("decision/spot/supervisor/control", payload=name, timeout=1.0))
        probe("done")
        assert sorted(set(got)) == [("decision/spot/cmd/controller", "robot"), ("decision/spot/cmd/teleop", "operator")]
        assert "intruder" not in queried and "operator" in queried
    finally:
        for session in clients.values():
            session.close()
        del subs, queryable
        hub.close()


def test_command_acl_needs_both_roles():
    with pytest.raises(ValueError, match="teleop"):
        command_acl(controller_cert_cns=["spot-onboard"])
