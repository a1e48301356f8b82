"""The access-control example of docs/stack.md: only the controller host may publish cmd/controller,
only the operator station cmd/teleop; everyone may publish data; unknown peers no commands."""

from __future__ import annotations

import json
import time
from pathlib import Path

import zenoh

from stack.runtime.bus import BusConfig, free_endpoint, open_session

ACL = Path(__file__).resolve().parents[3] / "docs" / "stack-acl.json5"
CONTROLLER, OPERATOR, STRANGER = ("c0ffee00000000000000000000000001", "ab7a7000000000000000000000000003",
                                  "badbad00000000000000000000000002")


def _peer(endpoint: str, zid: str):
    cfg = BusConfig(connect=(endpoint,)).zenoh_config()
    cfg.insert_json5("id", json.dumps(zid))
    return zenoh.open(cfg)


def test_acl_restricts_command_publishers(wait_until):
    endpoint = free_endpoint()
    got = set()
    with open_session(BusConfig(listen=(endpoint,), config_file=str(ACL))) as robot:
        sub = robot.declare_subscriber("decision/spot/**", lambda s: got.add((str(s.key_expr), s.payload.to_bytes())))
        peers = {name: _peer(endpoint, zid) for name, zid in
                 (("ctl", CONTROLLER), ("op", OPERATOR), ("stranger", STRANGER))}

        def probe(mark: str) -> None:
            """Until the robot has a probe on a data key from every peer: what a peer sent before its probe,
            on the same link in order, has then been let through or denied."""
            def arrived() -> bool:
                missing = [n for n in peers if ("decision/spot/fix", f"{n}-{mark}".encode()) not in got]
                for name in missing:
                    peers[name].put("decision/spot/fix", f"{name}-{mark}".encode())
                return not missing

            wait_until(arrived, what=f"every peer's {mark} probe", period_s=0.1)

        try:
            probe("linked")
            for name, s in peers.items():
                for key in ("decision/spot/cmd/controller", "decision/spot/cmd/teleop", "decision/spot/odom"):
                    for _ in range(3):
                        s.put(key, name.encode())
                        time.sleep(0.01)
            probe("done")
        finally:
            for s in peers.values():
                s.close()
            sub.undeclare()
    assert {(k, v) for k, v in got if "/cmd/" in k} == {
        ("decision/spot/cmd/controller", b"ctl"), ("decision/spot/cmd/teleop", b"op")}
    assert {v for k, v in got if k.endswith("/odom")} == {b"ctl", b"op", b"stranger"}
