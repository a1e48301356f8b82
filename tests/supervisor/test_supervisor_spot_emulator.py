"""The real bosdyn-client against the Spot emulator: the SDK flow, and faults ending in a stopped robot."""

from __future__ import annotations

import time

import numpy as np
import pytest

sdk_module = pytest.importorskip("bosdyn.client")

from bosdyn.api import time_sync_pb2  # noqa: E402
from bosdyn.client.estop import EstopClient, EstopEndpoint, EstopKeepAlive  # noqa: E402
from bosdyn.client.image import ImageClient  # noqa: E402
from bosdyn.client.lease import LeaseClient, LeaseKeepAlive  # noqa: E402
from bosdyn.client.robot_command import RobotCommandBuilder, RobotCommandClient, blocking_stand  # noqa: E402
from bosdyn.client.robot_state import RobotStateClient  # noqa: E402
from bosdyn.client.time_sync import TimeSyncClient  # noqa: E402

from supervisor.backends import create_backend  # noqa: E402
from supervisor.backends.spot import SpotConfig  # noqa: E402
from supervisor.emulator import EmulatorConfig, SpotEmulator  # noqa: E402

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def emulator(fake_world):
    with SpotEmulator(fake_world, EmulatorConfig(username="op", password="secret-pw")) as emu:
        yield emu


@pytest.fixture
def creds(monkeypatch):
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "op")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "secret-pw")


def _sdk_robot(emu):
    sdk = sdk_module.create_standard_sdk("test-emulator")
    sdk.load_robot_cert(str(emu.ca_path))
    robot = sdk.create_robot("127.0.0.1")
    robot.update_secure_channel_port(emu.port)
    return robot


def _at_rest(fake_world, wait_until, what: str) -> float:
    """Wait until the emulator's physics has applied a stop, then for 0.2 s more of its steps; the
    robot's x, which must not have changed meanwhile."""
    wait_until(lambda: fake_world.cmd == (0.0, 0.0), what=what)
    x, t = fake_world.x, fake_world.t
    wait_until(lambda: fake_world.t > t + 0.2, what="0.2 s more of the emulator's physics")
    assert fake_world.x == x and fake_world.cmd == (0.0, 0.0), "the robot moved again with no new command"
    return x


def test_sdk_flow_completes(emulator, fake_world, wait_until):
    robot = _sdk_robot(emulator)
    robot.authenticate("op", "secret-pw")
    assert robot.get_id().serial_number == emulator.config.serial_number
    # time sync: the first reply asks for more samples, then the estimate is OK
    ts = robot.ensure_client(TimeSyncClient.default_service_name)
    first = ts.get_time_sync_update(None, "")
    assert first.state.status == time_sync_pb2.TimeSyncState.STATUS_MORE_SAMPLES_NEEDED
    assert first.header.request_header.client_name  # the request header is copied back
    assert first.header.error.code == first.header.error.CODE_OK
    robot.time_sync.wait_for_sync(timeout_sec=30)
    # the emulator's clock is this machine's: the estimate is off by at most half the round trip it came from
    best = robot.time_sync.endpoint.response.state.best_estimate
    skew_ns, rtt_ns = best.clock_skew.ToNanoseconds(), best.round_trip_time.ToNanoseconds()
    assert abs(skew_ns) <= rtt_ns / 2 + 1e6, (skew_ns, rtt_ns)
    endpoint = EstopEndpoint(robot.ensure_client(EstopClient.default_service_name), "test", 5.0)
    endpoint.force_simple_setup()
    with (
        EstopKeepAlive(endpoint),
        LeaseKeepAlive(robot.ensure_client(LeaseClient.default_service_name), must_acquire=True, return_at_exit=True),
    ):
        assert not robot.is_estopped()
        robot.power_on(timeout_sec=30)
        assert robot.is_powered_on()
        cmd = robot.ensure_client(RobotCommandClient.default_service_name)
        blocking_stand(cmd, timeout_sec=30, update_frequency=20)
        # end times 2 s ahead (the emulator's horizon is 3 s): a loaded machine cannot expire them in transit
        t_first = time.time()
        for _ in range(5):
            cmd.robot_command(RobotCommandBuilder.synchro_velocity_command(1.0, 0.0, 0.0),
                              end_time_secs=time.time() + 2.0)
            time.sleep(0.05)
        wait_until(lambda: fake_world.cmd == (1.0, 0.0) or fake_world.x > 0, what="the robot to drive")
        # end time honoured: with no new command the robot stops once its clock passes the last end time
        # (robot clock, through time sync), not before, and stays put; it drove at 1 m/s for at most the
        # commands' span, plus the one physics step (at most 5 periods) under way when the first arrived
        x_stopped = _at_rest(fake_world, wait_until, "the robot to stop at the last command's end time")
        end = emulator.robot._velocity.end_time
        assert emulator.robot.robot_time() >= end
        assert 0.0 < x_stopped <= (end - t_first) + 5 / emulator.config.physics_rate_hz + 1e-6, (x_stopped, end)
        from bosdyn.client.frame_helpers import get_odom_tform_body

        state = robot.ensure_client(RobotStateClient.default_service_name).get_robot_state()
        pose = get_odom_tform_body(state.kinematic_state.transforms_snapshot)
        assert pose.x == pytest.approx(x_stopped, abs=1e-6)  # the robot's odometry is the world's pose
        image = robot.ensure_client(ImageClient.default_service_name).get_image_from_sources(
            ["frontleft_fisheye_image"]
        )[0]
        arr = np.frombuffer(image.shot.image.data, np.uint8).reshape(image.shot.image.rows, image.shot.image.cols, 3)
        np.testing.assert_array_equal(arr, fake_world.render())
        robot.power_off(cut_immediately=False, timeout_sec=30)
    robot.stop_time_sync()


def test_wrong_password_and_missing_token_rejected(emulator):
    from bosdyn.client.auth import InvalidLoginError
    from bosdyn.client.exceptions import UnauthenticatedError

    robot = _sdk_robot(emulator)
    with pytest.raises(InvalidLoginError):
        robot.authenticate("op", "wrong")
    robot.user_token = "forged"
    with pytest.raises(UnauthenticatedError):
        robot.ensure_client(RobotStateClient.default_service_name).get_robot_state()


def test_expired_and_too_distant_commands_never_move(emulator, fake_world, creds, wait_until):
    from bosdyn.client.robot_command import ExpiredError, TooDistantError

    backend = create_backend("spot", config=SpotConfig("127.0.0.1", emulator.port, str(emulator.ca_path)))
    with backend:
        cmd = backend._cmd
        with pytest.raises(ExpiredError):
            cmd.robot_command(RobotCommandBuilder.synchro_velocity_command(1.0, 0, 0), end_time_secs=time.time() - 0.1)
        with pytest.raises(TooDistantError):
            cmd.robot_command(RobotCommandBuilder.synchro_velocity_command(1.0, 0, 0), end_time_secs=time.time() + 30)
        t = fake_world.t
        wait_until(lambda: fake_world.t > t + 0.2, what="0.2 s of the emulator's physics")
        assert fake_world.commands == [] and fake_world.x == 0.0


DRIVE_S = 2.0
"""End time of the commands the backend tests send (`spot_config` lets it past the robot's 0.6 s)."""


def _drive(backend, n: int, v: float = 1.0, duration_s: float = DRIVE_S) -> list[bool]:
    """`n` commands at about 15 Hz; whether the robot took each."""
    sent = []
    for _ in range(n):
        sent.append(backend.send_velocity(v, 0.0, duration_s))
        time.sleep(1 / 15)
    return sent


@pytest.mark.parametrize(
    ("fault", "value", "words"),
    [
        ("lease_revoked", 0.0, "lease"),
        ("estop_tripped", 0.0, "e-stop"),
        ("clock_skew", 5.0, "clock"),
        ("clock_skew", -5.0, "clock"),
        ("dropped_link", 0.0, "unreachable"),
    ],
)
def test_fault_ends_in_stopped_robot_and_clear_state(emulator, fake_world, creds, spot_config, wait_until,
                                                     fault, value, words):
    backend = create_backend("spot", config=spot_config(emulator, estop_timeout_s=1.5))
    with backend:
        assert all(_drive(backend, 6)), backend.status()
        wait_until(lambda: fake_world.cmd[0] == 1.0, what="the robot to drive")
        emulator.inject(fault, value)
        t_fault = fake_world.t
        assert not backend.send_velocity(1.0, 0.0, DRIVE_S), "the first command after the fault must be refused"
        status = backend.status()
        assert not status.ok and words in status.reason, status
        # no new command: the robot stops by the last command's end time (DRIVE_S after it was sent) at the
        # latest. The world's clock runs no faster than the wall clock (a stalled physics thread steps at
        # most 5 periods at once), so no motion may be recorded later than that after the fault
        wait_until(lambda: fake_world.cmd == (0.0, 0.0), what="the robot to stop")

        def late() -> list[float]:
            return [t for t, _, _ in fake_world.commands if t > t_fault + DRIVE_S + 0.05]

        assert late() == []
        if fault == "clock_skew":  # the backend re-synced its clock: driving resumes
            wait_until(lambda: backend.send_velocity(1.0, 0.0, DRIVE_S) and backend.status().ok,
                       what=lambda: f"driving to resume after the re-sync ({backend.status()})", period_s=1 / 15)
            return
        assert not any(_drive(backend, 9))
        assert late() == []
        assert not backend.status().ok and words in backend.status().reason, backend.status()
        if fault == "dropped_link":
            # the link stays down past the E-Stop timeout: the robot cuts power, and once the link is back
            # the state says so
            wait_until(lambda: not emulator.robot.motors_on, what="the E-Stop timeout to cut the motors")
            emulator.clear("dropped_link")
            wait_until(lambda: "e-stop" in backend.status().reason, what=lambda: f"an e-stop state ({backend.status()})")
            status = backend.status()
            assert not status.ok and "e-stop" in status.reason, status
            assert not emulator.robot.motors_on


def test_backend_frames_odometry_and_close(emulator, fake_world, creds, spot_config, wait_until):
    backend = create_backend("spot", config=spot_config(emulator))
    with backend:
        assert all(_drive(backend, 8)), backend.status()
        wait_until(lambda: time.monotonic() > backend._last_end, what="the last command's end time")
        x = _at_rest(fake_world, wait_until, "the robot to stop")
        assert x > 0.0
        # the state and camera threads (10 and 15 Hz) catch up with the robot at rest

        def at_rest(o) -> bool:
            return o is not None and o.x == pytest.approx(x, abs=1e-6) and o.velocity == pytest.approx(0.0, abs=1e-6)

        wait_until(lambda: at_rest(backend.odometry()), what=lambda: f"odometry at rest at x = {x}: {backend.odometry()}")

        def frame_at_rest() -> bool:
            f = backend.latest_frame()
            return f is not None and f.shape == (fake_world.h, fake_world.w, 3) and f.dtype == np.uint8 and (
                np.array_equal(f, fake_world.render()))

        wait_until(frame_at_rest, what="a camera frame of the robot at rest")
        # every command came before the previous one ended: no stutter counted; one sent after the last
        # end time is a gap (how often a loaded machine stutters at 15 Hz is `bench supervisor`'s question)
        assert (backend.sent, backend.gaps) == (8, 0)
        assert backend.send_velocity(0.5, 0.0, DRIVE_S), backend.status()
        assert (backend.sent, backend.gaps) == (9, 1)
    assert not emulator.robot.motors_on  # powered off on close
    assert backend.status().connected is False


def test_missing_credentials_is_a_clear_error(emulator, monkeypatch):
    from supervisor.errors import BackendError

    monkeypatch.delenv("BOSDYN_CLIENT_USERNAME", raising=False)
    monkeypatch.delenv("BOSDYN_CLIENT_PASSWORD", raising=False)
    with pytest.raises(BackendError, match="BOSDYN_CLIENT_USERNAME"):
        create_backend("spot", config=SpotConfig("127.0.0.1", emulator.port, str(emulator.ca_path))).connect()


def test_credentials_never_logged(emulator, creds, caplog):
    import logging

    caplog.set_level(logging.DEBUG)
    backend = create_backend("spot", config=SpotConfig("127.0.0.1", emulator.port, str(emulator.ca_path)))
    with backend:
        _drive(backend, 3, duration_s=0.3)
    assert "secret-pw" not in caplog.text
    assert "GetAuthToken" in caplog.text  # the SDK did log the auth exchange, redacted
    for token in emulator.robot._tokens:
        assert token not in caplog.text


def test_every_reply_copies_the_request_header(emulator):
    from bosdyn.api import (
        directory_pb2,
        directory_service_pb2_grpc,
        estop_pb2,
        estop_service_pb2_grpc,
        header_pb2,
        image_pb2,
        image_service_pb2_grpc,
        lease_pb2,
        lease_service_pb2_grpc,
        power_pb2,
        power_service_pb2_grpc,
        robot_command_pb2,
        robot_command_service_pb2_grpc,
        robot_id_pb2,
        robot_id_service_pb2_grpc,
        robot_state_pb2,
        robot_state_service_pb2_grpc,
    )

    robot = _sdk_robot(emulator)
    robot.authenticate("op", "secret-pw")
    calls = [
        (
            "directory",
            directory_service_pb2_grpc.DirectoryServiceStub,
            "ListServiceEntries",
            directory_pb2.ListServiceEntriesRequest(),
        ),
        ("robot-id", robot_id_service_pb2_grpc.RobotIdServiceStub, "GetRobotId", robot_id_pb2.RobotIdRequest()),
        ("estop", estop_service_pb2_grpc.EstopServiceStub, "GetEstopConfig", estop_pb2.GetEstopConfigRequest()),
        (
            "estop",
            estop_service_pb2_grpc.EstopServiceStub,
            "GetEstopSystemStatus",
            estop_pb2.GetEstopSystemStatusRequest(),
        ),
        (
            "lease",
            lease_service_pb2_grpc.LeaseServiceStub,
            "AcquireLease",
            lease_pb2.AcquireLeaseRequest(resource="body"),
        ),
        ("power", power_service_pb2_grpc.PowerServiceStub, "PowerCommand", power_pb2.PowerCommandRequest()),
        (
            "robot-state",
            robot_state_service_pb2_grpc.RobotStateServiceStub,
            "GetRobotState",
            robot_state_pb2.RobotStateRequest(),
        ),
        (
            "robot-command",
            robot_command_service_pb2_grpc.RobotCommandServiceStub,
            "RobotCommandFeedback",
            robot_command_pb2.RobotCommandFeedbackRequest(robot_command_id=1),
        ),
        ("image", image_service_pb2_grpc.ImageServiceStub, "ListImageSources", image_pb2.ListImageSourcesRequest()),
    ]
    robot.sync_with_directory()
    for i, (service, stub_cls, method, request) in enumerate(calls):
        request.header.client_name = f"header-test-{i}"
        request.header.request_timestamp.FromNanoseconds(1_000_000_000 + i)
        reply = getattr(stub_cls(robot.ensure_channel(service)), method)(request, timeout=30)
        assert reply.header.request_header == request.header, method
        assert reply.header.error.code == header_pb2.CommonError.CODE_OK, method
        assert (
            reply.header.response_timestamp.ToNanoseconds() >= reply.header.request_received_timestamp.ToNanoseconds()
        )


@pytest.mark.timeout(180)  # three connects on a loaded machine
def test_a_restarted_backend_takes_back_its_crashed_predecessors_lease_only(emulator, fake_world, creds, spot_config,
                                                                           wait_until, monkeypatch):
    """A backend "crashes" (its keep-alives end, the lease is not returned, its E-Stop endpoint stops checking in
    and trips the motors off). The same program in a new process (a restarted `--split` robot group: the SDK's
    client name differs only in the process id) is refused the held lease unless `reclaim_lease`, with which it
    takes it back, powers on and drives; a lease the tablet took it leaves alone (the one-line error)."""
    from bosdyn.client import sdk

    from supervisor.errors import BackendError

    pid = {"now": 111}
    monkeypatch.setattr(sdk, "generate_client_name", lambda prefix="": f"{prefix}host:split.py-{pid['now']}")
    first = create_backend("spot", config=spot_config(emulator, estop_timeout_s=1.5))
    first.connect()
    assert all(_drive(first, 3))
    first._stop_evt.set()  # the crash: nothing returned, nothing checks in any more
    first._lease_keepalive._return_at_exit = False
    first._shutdown_keepalives()
    wait_until(lambda: not emulator.robot.motors_on, what="the dead endpoint's E-Stop timeout to cut the motors")
    pid["now"] = 222
    with pytest.raises(BackendError, match=r"held by another client \(decision-navhost:split.py-111\)"):
        create_backend("spot", config=spot_config(emulator, estop_timeout_s=1.5)).connect()
    backend = create_backend("spot", config=spot_config(emulator, estop_timeout_s=1.5, reclaim_lease=True))
    with backend:
        assert all(_drive(backend, 6)), backend.status()
        wait_until(lambda: fake_world.cmd[0] == 1.0, what="the robot to drive for the restarted backend")
    assert emulator.robot.acquire_lease("body", "tablet:app-7", take=True)[0] == "OK"
    pid["now"] = 333
    with pytest.raises(BackendError, match=r"held by another client \(tablet:app-7\)"):
        create_backend("spot", config=spot_config(emulator, estop_timeout_s=1.5, reclaim_lease=True)).connect()
    first.robot.stop_time_sync()
    first.robot.shutdown()


def test_a_predecessor_is_the_same_program_on_the_same_machine_in_another_process():
    from supervisor.backends.spot import _predecessor

    mine = "decision-navlab-pc:split.py-222"
    assert _predecessor("decision-navlab-pc:split.py-111", mine)
    for other in ("decision-navlab-pc:split.py-222", "decision-navother-pc:split.py-111",
                  "decision-navlab-pc:decision-nav-111", "tablet:app-111", "", "decision-navlab-pc:split.py-"):
        assert not _predecessor(other, mine), other
