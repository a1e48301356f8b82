"""Only the operator commands the robot: the stack's E-Stop goes beside the operator's (never replacing
it), a held lease is taken only when asked, and a dead supervisor's last command expires on time.

The real bosdyn-client against the Spot emulator (gRPC on loopback, a kinematic fake world; no MuJoCo).
"""

from __future__ import annotations

import time

import pytest

sdk_module = pytest.importorskip("bosdyn.client")

from bosdyn.api import estop_pb2  # noqa: E402
from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive  # noqa: E402
from bosdyn.client.lease import LeaseClient  # noqa: E402

from supervisor.backends import create_backend  # noqa: E402
from supervisor.backends.spot import estop_plan  # noqa: E402
from supervisor.emulator import EmulatorConfig, SpotEmulator  # noqa: E402
from supervisor.errors import BackendError  # noqa: E402

pytestmark = pytest.mark.timeout(60)


# ------------------------------------------------------------------ the plan, on protos alone
def _config(*roles: str) -> estop_pb2.EstopConfig:
    c = estop_pb2.EstopConfig(unique_id="cfg")
    for i, role in enumerate(roles):
        c.endpoints.add(role=role, unique_id=f"u{i}")
    return c


def _status(**registered: str) -> estop_pb2.EstopSystemStatus:
    """`registered`: unique_id -> the name of the client registered there."""
    st = estop_pb2.EstopSystemStatus()
    for uid, name in registered.items():
        st.endpoints.add().endpoint.CopyFrom(estop_pb2.EstopEndpoint(unique_id=uid, name=name))
    return st


def test_plan_prefers_the_stacks_slot_beside_the_operator():
    action, slot, others = estop_plan(_config("PDB_rooted", "decision-nav"), _status(u0="tablet"), "dn", "decision-nav")
    assert (action, slot.unique_id, others) == ("register", "u1", ["'tablet'"])


def test_plan_never_takes_a_slot_someone_else_holds():
    assert estop_plan(_config("PDB_rooted"), _status(u0="tablet"), "dn", "decision-nav") == ("share", None,
                                                                                              ["'tablet'"])


def test_plan_takes_back_its_own_slot_after_a_crash():
    action, slot, others = estop_plan(_config("PDB_rooted"), _status(u0="dn"), "dn", "decision-nav")
    assert (action, slot.unique_id, others) == ("register", "u0", [])


def test_plan_configures_only_when_nobody_is_registered():
    action, slot, _ = estop_plan(_config("PDB_rooted"), _status(), "dn", "decision-nav")
    assert (action, slot.unique_id) == ("register", "u0")  # the robot's own free slot: no new configuration
    assert estop_plan(_config("ocu", "ocu"), _status(), "dn", "decision-nav") == ("configure", None, [])
    assert estop_plan(_config("ocu", "ocu"), _status(u0="tablet"), "dn", "decision-nav")[0] == "share"


# ------------------------------------------------------------------ against the emulator
@pytest.fixture
def emulator(fake_world):
    with SpotEmulator(fake_world, EmulatorConfig(username="op", password="secret-pw")) as emu:
        yield emu


@pytest.fixture
def creds(monkeypatch):
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "op")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "secret-pw")


def _operator(emu):
    sdk = sdk_module.create_standard_sdk("operator-station")
    sdk.load_robot_cert(str(emu.ca_path))
    robot = sdk.create_robot("127.0.0.1")
    robot.update_secure_channel_port(emu.port)
    robot.authenticate("op", "secret-pw")
    return robot


def _operator_estop(robot, roles: tuple[str, ...]) -> EstopKeepAlive:
    """The operator's E-Stop: a configuration with `roles` (the operator is PDB_rooted), registered, released."""
    client = robot.ensure_client(EstopClient.default_service_name)
    config = estop_pb2.EstopConfig()
    for role in roles:
        config.endpoints.add(role=role, name="", timeout={"seconds": 5})
    active = client.set_config(config, client.get_config().unique_id)
    endpoint = EstopEndpoint(client, "operator-tablet", 5.0)
    endpoint.register(active.unique_id)
    return EstopKeepAlive(endpoint)


def _names(robot) -> set[str]:
    status = robot.ensure_client(EstopClient.default_service_name).get_status()
    return {e.endpoint.name for e in status.endpoints}


@pytest.mark.parametrize("roles", [("PDB_rooted", "decision-nav"), ("PDB_rooted",)], ids=["slot", "no-slot"])
def test_the_operators_estop_stays_registered_and_stops_the_running_stack(emulator, fake_world, creds, spot_config,
                                                                          wait_until, roles):
    op = _operator(emulator)
    op_estop = _operator_estop(op, roles)
    backend = create_backend("spot", config=spot_config(emulator))
    try:
        with backend:
            assert backend.estop_mode == ("register" if len(roles) == 2 else "share")
            assert backend.estop_others == ["'operator-tablet'"]
            assert "operator-tablet" in _names(op)
            if len(roles) == 2:
                assert backend.config.client_name in _names(op)  # the stack's own, beside the operator's
            for _ in range(5):  # end times 2 s ahead: none expires on its way through a loaded machine
                assert backend.send_velocity(0.5, 0.0, 2.0), backend.status()
                time.sleep(0.05)
            wait_until(lambda: fake_world.cmd[0] == 0.5, what="the robot to drive")
            assert backend.status().ok, backend.status()
            op_estop.stop()  # the operator presses E-Stop: their endpoint is still known to the robot
            assert op.is_estopped()
            wait_until(lambda: "e-stop" in backend.status().reason, what=lambda: f"an e-stop state ({backend.status()})")
            assert not backend.send_velocity(0.5, 0.0, 2.0)
            assert not emulator.robot.motors_on
            wait_until(lambda: fake_world.cmd == (0.0, 0.0), what="the robot to stop")  # at the next physics step
    finally:
        op_estop.shutdown()
        op.shutdown()


def test_a_held_lease_is_one_clear_error_and_take_lease_takes_it(emulator, creds, spot_config):
    op = _operator(emulator)
    op_estop = _operator_estop(op, ("PDB_rooted", "decision-nav"))
    lease = op.ensure_client(LeaseClient.default_service_name).acquire()  # a crashed run, or the tablet
    cfg = spot_config(emulator)
    try:
        with pytest.raises(BackendError) as err:
            create_backend("spot", config=cfg).connect()
        msg = str(err.value)
        assert "lease is held" in msg and "--take-lease" in msg and "\n" not in msg
        backend = create_backend("spot", config=spot_config(emulator, take_lease=True))
        with backend:
            assert backend.send_velocity(0.5, 0.0, 2.0) and backend.status().ok, backend.status()
            assert emulator.robot._lease.sequence[0] > lease.lease_proto.sequence[0]  # a newer lease than theirs
    finally:
        op_estop.shutdown()
        op.shutdown()


def test_a_dead_supervisors_last_command_expires_within_the_limit_of_its_stamp(emulator, fake_world, creds,
                                                                              spot_config, wait_until):
    """The robot's own record of the end time (robot clock, through the SDK's time sync): the stamp + the limit.

    The limit (1.5 s) and the commands' duration (2.5 s) are long enough that no command expires on its
    way through a loaded machine; the check is exact whatever the load: the end time the robot holds
    is the stamp plus the limit, on the robot's clock as the SDK's time sync estimates it."""
    backend = create_backend("spot", config=spot_config(emulator))
    limit, duration = 1.5, 2.5
    with backend:
        for _ in range(5):  # a live supervisor at 20 Hz on fresh commands
            assert backend.send_velocity(0.5, 0.0, duration, expires_at=time.monotonic() + limit), backend.status()
            time.sleep(0.05)
        stamp = time.monotonic() - 1.0  # the last command, 1 s old when the supervisor sends it
        assert backend.send_velocity(0.5, 0.0, duration, expires_at=stamp + limit), backend.status()
        end = emulator.robot._velocity.end_time  # then the supervisor dies: nothing more is sent
        skew = backend.robot.time_sync.endpoint.clock_skew.ToNanoseconds() * 1e-9  # the SDK's robot-clock estimate
        m0 = time.monotonic()
        robot_minus_mono = emulator.robot.robot_time() - m0
        stamp_robot = stamp + robot_minus_mono + skew
        assert end - stamp_robot == pytest.approx(limit, abs=0.005)  # not 1 + 2.5 s (the end time before)
        wait_until(lambda: fake_world.cmd == (0.0, 0.0), what="the robot to stop at the end time")
        assert emulator.robot.robot_time() >= end - 0.001
