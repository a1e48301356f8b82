"""The bus's security model without a running stack: the credentials file (created 0600, refused when
others may read it), signatures (forged, unsigned, replayed, out of date), the access policy, the
supervisor core's refusals in its state, the hub's access-control block, and the CLI around them."""

from __future__ import annotations

import os
import stat
import time

import pytest

from stack.cli import main
from stack.runtime import messages as m
from stack.runtime.access import AccessPolicy, AccessRefusedError, refused_counters
from stack.runtime.bus import BusConfig, BusError
from stack.runtime.busauth import UNSIGNED, BusAuth, Sender, Signer, Verifier, bus_acl, split_attachment
from stack.runtime.credentials import (
    CredentialsError,
    add_user,
    create_credentials,
    export_user,
    guest_credentials,
    load_credentials,
    parse,
)
from stack.runtime.nodes.supervisor import SupervisorCore
from supervisor.config import SupervisorConfig
from supervisor.core import Supervisor


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_credentials_are_created_for_the_owner_only_and_never_overwritten(tmp_path):
    path = tmp_path / "conf" / "bus-credentials"
    creds = create_credentials(path)
    assert _mode(path) == 0o600 and _mode(path.parent) == 0o700
    assert creds.names == ("robot", "controller", "operator", "guest") and creds.password("guest") == "guest"
    secrets_ = [creds.password(u) for u in ("robot", "controller", "operator")]
    assert len(set(secrets_)) == 3 and all(len(s) >= 24 for s in secrets_)
    assert "password" not in repr(creds) and secrets_[0] not in repr(BusAuth(creds, "robot"))
    with pytest.raises(CredentialsError, match="exist already"):
        create_credentials(path)
    os.chmod(path, 0o644)
    again = create_credentials(path, guest=False, force=True)
    assert _mode(path) == 0o600 and "guest" not in again.names and again.password("robot") != secrets_[0]


def test_a_file_others_can_read_or_a_missing_one_is_a_one_line_error(tmp_path):
    path = tmp_path / "bus-credentials"
    with pytest.raises(CredentialsError, match="decision-nav bus credentials"):
        load_credentials(path)
    create_credentials(path)
    for mode in (0o640, 0o604, 0o622):
        os.chmod(path, mode)
        with pytest.raises(CredentialsError, match=f"chmod 600 {path}"):
            load_credentials(path)
    os.chmod(path, 0o400)
    assert load_credentials(path).user_for("operator") == "operator"


@pytest.mark.parametrize(("text", "match"), [("robot\n", "line 1: expected user:password"),
                                             ("pilot:x\n", "no known role"), ("robot:\n", "needs a password"),
                                             ("robot:a\nrobot:b\n", "twice"), ("ro bot:a\n", "ROLE or ROLE@NAME")])
def test_malformed_credentials_name_the_problem(text, match):
    with pytest.raises(CredentialsError, match=match):
        parse(text, "f")


def test_a_machine_gets_its_own_login_alone(tmp_path):
    path = tmp_path / "bus-credentials"
    create_credentials(path)
    creds = add_user(path, "operator@station-2")
    assert creds.choose("operator@station-2", "robot") == "operator@station-2"
    with pytest.raises(CredentialsError, match="already"):
        add_user(path, "operator@station-2")
    out = export_user(creds, "operator@station-2", tmp_path / "station-2")
    assert _mode(out) == 0o600
    mine = load_credentials(out)
    assert mine.names == ("operator@station-2",) and mine.choose(None, "operator") == "operator@station-2"
    acl = bus_acl(creds)
    subjects = {s["id"]: s["usernames"] for s in acl["subjects"]}
    assert subjects["operator"] == ["operator", "operator@station-2"] and acl["default_permission"] == "deny"
    assert {p["id"] for p in acl["policies"]} == {"robot", "controller", "operator", "guest"}
    assert {s["id"] for s in bus_acl(parse("robot:x\n", "f"))["subjects"]} == {"robot"}  # no empty subject


def test_signatures_name_the_sender_or_say_why_not():
    creds = parse("controller:c\noperator:o\n", "f")
    verifier, key = Verifier(creds), "decision/spot/cmd/controller"
    enc = m.encode(m.Command(time.time(), 3, "controller", 0.5, 0.0), b"pub")
    att = enc.attachment + Signer("controller", "c").put_trailer(key, enc.attachment, enc.payload)
    base, trailer = split_attachment(att)
    assert base == enc.attachment
    assert verifier.verify_put(key, base, trailer, enc.payload) == Sender("controller")
    assert verifier.verify_put(key, base, trailer, enc.payload + b"x").problem == "forged"
    assert verifier.verify_put("decision/spot/cmd/teleop", base, trailer, enc.payload).problem == "forged"
    assert verifier.verify_put(key, base, None, enc.payload) is UNSIGNED
    assert verifier.verify_put(key, base, trailer[:-3], enc.payload).problem == "malformed signature"
    stranger = Signer("controller", "guessed").put_trailer(key, base, enc.payload)
    assert verifier.verify_put(key, base, stranger, enc.payload).label == "forged:controller"
    ghost = Signer("controller@x", "c").put_trailer(key, base, enc.payload)
    assert verifier.verify_put(key, base, ghost, enc.payload).problem == "unknown user"


def test_a_signed_request_is_good_once_and_only_while_fresh():
    now = [1000.0]
    creds = parse("operator:o\n", "f")
    verifier, key, body = Verifier(creds, window_s=10.0, clock=lambda: now[0]), "decision/spot/supervisor/control", b"{}"
    att = Signer("operator", "o", clock=lambda: now[0]).query_attachment(key, body)
    assert verifier.verify_query(key, att, body) == Sender("operator")
    assert verifier.verify_query(key, att, body).problem == "replayed"
    late = Signer("operator", "o", clock=lambda: now[0] - 30.0).query_attachment(key, body)
    assert verifier.verify_query(key, late, body).problem == "out of date"
    assert verifier.verify_query(key, None, body) is UNSIGNED
    assert verifier.verify_query(key, att[:20], body).problem == "malformed signature"


def test_the_access_policy():
    p = AccessPolicy()
    ctl, op, guest, robot = (Sender(u) for u in ("controller", "operator@station-2", "guest", "robot"))
    assert p.command("controller", ctl) is None and p.command("teleop", op) is None
    assert "only the controller" in p.command("controller", op) and "only the operator" in p.command("teleop", ctl)
    assert p.command("controller", UNSIGNED).startswith("refused a command on cmd/controller from an unknown sender")
    assert p.command("rogue", robot) is not None
    assert p.goal_request(op) is None and p.goal_request(robot) is None and "from guest" in p.goal_request(guest)
    for action in ("estop", "pause"):
        assert p.supervisor_action(action, UNSIGNED) is None
    assert "releasing the e-stop" in p.supervisor_action("release", ctl) and p.supervisor_action("resume", op) is None
    assert p.command("controller", None) is None and p.supervisor_action("release", None) is None  # no auth
    with pytest.raises(ValueError, match="roles among"):
        AccessPolicy(goal=("pilot",))


def test_the_supervisor_core_refuses_and_its_state_says_so():
    core = SupervisorCore(Supervisor(SupervisorConfig(require_frames=False, require_pose=False)))
    now_m, now_w = time.monotonic(), time.time()
    cmd = m.Command(now_w, 0, "teleop", 0.3, 0.0)
    assert core.on_command("teleop", cmd, now_m, now_w, Sender("controller")) is False
    assert core.on_command("teleop", cmd, now_m, now_w, Sender("operator")) is True
    core.control("estop", UNSIGNED)
    with pytest.raises(AccessRefusedError, match="releasing the e-stop from guest: only the operator may"):
        core.control("release", Sender("guest"))
    _, state = core.tick(now_m, now_w)
    assert state.state == "estop" and "requested from an unknown sender (unsigned)" in state.reason
    assert refused_counters(state.counters) == {"cmd/teleop from controller": 1, "release from guest": 1}
    core.control("release", Sender("operator"))
    assert core.tick(now_m + 0.05, now_w)[1].state != "estop"


def test_bus_config_rules_for_authenticated_sessions(tmp_path):
    creds = create_credentials(tmp_path / "c")
    with pytest.raises(BusError, match="must be a 'client'"):
        BusConfig(connect=("tcp/127.0.0.1:1",), auth=BusAuth(creds, "operator"))
    with pytest.raises(BusError, match=r"needs BusConfig\.listen"):
        BusConfig(auth=BusAuth(creds, "robot", serve=True))
    with pytest.raises(CredentialsError, match="needs a credentials file"):
        BusAuth(guest_credentials(), "guest", serve=True)
    with pytest.raises(CredentialsError, match="not in"):
        BusAuth(creds, "operator@elsewhere")


def test_the_cli_creates_credentials_and_refuses_a_second_time(tmp_path, capsys):
    path = tmp_path / "bus-credentials"
    assert main(["bus", "credentials", "--file", str(path)]) == 0
    assert _mode(path) == 0o600 and "mode 0600" in capsys.readouterr().out
    assert main(["bus", "credentials", "--file", str(path)]) == 2
    err = capsys.readouterr().err
    assert "exist already" in err and err.count("\n") == 1
    assert main(["bus", "add-user", "operator@station-2", "--file", str(path)]) == 0
    out = tmp_path / "station-2"
    assert main(["bus", "export", "operator@station-2", "--out", str(out), "--file", str(path)]) == 0
    assert load_credentials(out).names == ("operator@station-2",)
    capsys.readouterr()
    assert main(["bus", "acl", "--file", str(path)]) == 0
    assert '"access_control"' in capsys.readouterr().out
    assert main(["status", "--credentials", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert "no bus credentials" in err and "decision-nav bus credentials" in err and err.count("\n") == 1


def test_run_needs_the_robot_and_controller_logins(tmp_path):
    from stack.runtime.groups import child_argv
    from stack.runtime.launch import LaunchError, RunConfig, check_logins
    from stack.runtime.split import child_bus, parser

    path = tmp_path / "c"
    create_credentials(path, users=("robot", "operator"))
    creds = load_credentials(path)
    cfg = RunConfig(bus=BusConfig(listen=("tcp/127.0.0.1:7447",), auth=BusAuth(creds, "robot", serve=True)))
    with pytest.raises(LaunchError, match=f"no controller login .* decision-nav bus add-user controller --file {path}"):
        check_logins(cfg)
    add_user(path, "controller")
    cfg = RunConfig(bus=BusConfig(listen=("tcp/127.0.0.1:7447",),
                                  auth=BusAuth(load_credentials(path), "robot", serve=True)))
    check_logins(cfg)
    a = parser().parse_args(child_argv(cfg, "controller", "tcp/127.0.0.1:7447")[3:])
    assert a.credentials == str(path) and not a.no_bus_auth
    child = child_bus(a)
    assert (child.mode, child.auth.user, child.auth.serve) == ("client", "controller", False)
    plain = parser().parse_args(child_argv(RunConfig(), "planner", "tcp/127.0.0.1:7447")[3:])
    assert plain.no_bus_auth and child_bus(plain).auth is None
