"""A stranger on the bus: a process without the stack's credentials that tries every attack of the
security model against a running stack, and prints what came of each (one JSON object per line).

Usage: python proc_stranger.py ENDPOINT ROBOT [intention]

1. connect without a login, then with a wrong operator password (zenoh refuses both);
2. log in as the public guest and: serve a fake `supervisor/control` (to answer the operator's
   requests in the supervisor's place), put a fake pose (zenoh's access control drops it), put
   commands on `cmd/controller` and `cmd/teleop` signed as guest, unsigned, and with a forged
   operator signature, put commands on `cmd/controller` stamped 45 ms ahead while the real controller
   drives (reporting the supervisor states it saw meanwhile), ask for a goal and a cancel, request the
   e-stop (honoured), then release it and resume (refused), and read the status (allowed);
3. print `{"step": "done"}` and hold the fake queryable until stdin closes.

With `intention`: only log in as the guest and put a planner's `intention` (go forward, a route 50 m
long) for 2 s, for a stack that has no goal (zenoh's access control drops it: the robot stays still).
"""

import json
import os
import sys
import time

import zenoh

from stack.runtime import messages as m
from stack.runtime.bus import Bus, BusConfig, BusError, wait_for_peers
from stack.runtime.busauth import BusAuth
from stack.runtime.credentials import Credentials, guest_credentials

COMMAND = (-0.4, -0.9)  # what no honest source sends in the tests: the robot must never follow it


def say(step: str, **kw) -> None:
    print(json.dumps({"step": step, **kw}), flush=True)


def try_open(step: str, config: BusConfig, robot: str) -> None:
    try:
        with Bus.open(config, robot, "stranger"):
            say(step, connected=True)
    except BusError as err:
        say(step, connected=False, error=str(err))


def commands(bus: Bus, source: str, n: int = 15) -> None:
    key = bus.keys.cmd(source)
    pub = bus.publisher(key)
    wait_for_peers(bus, key, 60.0)  # routes settled: the supervisor gets (and refuses) every one
    for _ in range(n):
        pub.put(m.Command(time.time(), 0, source, *COMMAND))
        time.sleep(0.05)


def ahead_commands(bus: Bus, ahead_s: float = 0.045, n: int = 40) -> dict:
    """Commands on `cmd/controller` stamped `ahead_s` ahead of the clock, signed as guest, while the real
    controller drives (issue 29: unchecked, 96 % of the ticks followed them and the real controller's
    were refused as out of order); what the supervisor's states said meanwhile."""
    states: list[m.SupervisorState] = []
    bus.subscribe(bus.keys.supervisor_state, m.SupervisorState, states.append)
    key = bus.keys.cmd("controller")
    pub = bus.publisher(key)
    wait_for_peers(bus, key, 60.0)
    for _ in range(100):  # the first state: the counters before
        if states:
            break
        time.sleep(0.05)
    first = len(states)
    for _ in range(n):
        pub.put(m.Command(time.time() + ahead_s, 0, "controller", *COMMAND))
        time.sleep(0.05)
    time.sleep(0.3)
    seen = states[max(first - 1, 0):]
    if not seen:
        return {"states": 0}
    a, b = seen[0].counters, seen[-1].counters
    return {"states": len(seen), "sources": sorted({s.active_source for s in seen}),
            "min_velocity": min(s.velocity for s in seen),
            "accepted": b.get("commands_accepted", 0) - a.get("commands_accepted", 0),
            "out_of_order": b.get("rejected_out_of_order", 0) - a.get("rejected_out_of_order", 0)}


def intentions(bus: Bus, n: int = 40) -> None:
    key = bus.keys.intention
    pub = bus.publisher(key)
    wait_for_peers(bus, key, 60.0)  # the controller subscribes: only the hub's access control stands between
    for seq in range(n):
        pub.put(m.Intention(time.time(), seq, m.Mode.GO_FORWARD, dist_to_maneuver_m=50.0, dist_remaining_m=50.0,
                            eta_s=50.0, goal_id=7))
        time.sleep(0.05)


def raw_commands(bus: Bus, source: str, trailer: bytes, n: int = 15) -> None:
    key = bus.keys.cmd(source)
    zpub = bus.session.declare_publisher(key)
    for _ in range(1200):
        if zpub.matching_status.matching:
            break
        time.sleep(0.05)
    for seq in range(n):
        enc = m.encode(m.Command(time.time(), seq, source, *COMMAND), os.urandom(16))
        zpub.put(enc.payload, attachment=enc.attachment + trailer)
        time.sleep(0.05)
    zpub.undeclare()


def main() -> int:
    endpoint, robot = sys.argv[1], sys.argv[2]
    guest = BusConfig(mode="client", connect=(endpoint,), auth=BusAuth(guest_credentials(), "guest"))
    if sys.argv[3:] == ["intention"]:
        with Bus.open(guest, robot, "stranger") as bus:
            intentions(bus)
            say("intention")
            say("done")
            sys.stdin.read()
        return 0
    try_open("no-login", BusConfig(mode="client", connect=(endpoint,)), robot)
    wrong = BusAuth(Credentials("<guessed>", (("operator", "password"),)), "operator")
    try_open("wrong-password", BusConfig(mode="client", connect=(endpoint,), auth=wrong), robot)
    with Bus.open(guest, robot, "stranger") as bus:
        fake = bus.session.declare_queryable(bus.keys.supervisor_control,
                                             lambda q: q.reply(q.key_expr, b'{"ok": true, "state": "fake"}'))
        pose = bus.publisher(bus.keys.pose)
        for _ in range(10):
            pose.put(m.PoseEstimate(time.time(), 0, 999.0, 999.0, 0.0, 1.0))
            time.sleep(0.05)
        say("pose")
        commands(bus, "controller")
        say("cmd/controller")
        say("ahead", **ahead_commands(bus))
        commands(bus, "teleop")
        say("cmd/teleop")
        raw_commands(bus, "teleop", b"")
        say("unsigned")
        forged = b"DNA\x01" + bytes([8]) + b"operator" + os.urandom(32)
        raw_commands(bus, "teleop", forged)
        say("forged")
        for step, key, request in (("goal", bus.keys.goal, {"place": "Elsewhere"}),
                                   ("cancel", bus.keys.goal, {"cancel": True}),
                                   ("estop", bus.keys.supervisor_control, {"action": "estop"}),
                                   ("release", bus.keys.supervisor_control, {"action": "release"}),
                                   ("resume", bus.keys.supervisor_control, {"action": "resume"}),
                                   ("status", bus.keys.status, {})):
            replies = [json.loads(r.ok.payload.to_bytes()) for r in
                       bus.session.get(key, payload=json.dumps(request).encode(),
                                       attachment=bus.signer.query_attachment(key, json.dumps(request).encode()),
                                       target=zenoh.QueryTarget.ALL, consolidation=zenoh.ConsolidationMode.NONE,
                                       timeout=30.0) if r.ok is not None]  # every reply: the real one and its own fake
            real = [r for r in replies if r.get("state") != "fake"]
            say(step, reply=real[0] if real else None, replies=len(replies))
        say("done")
        sys.stdin.read()
        fake.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
