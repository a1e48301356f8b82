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


def test_sdk_flow_completes(emulator, fake_world):
    robot = _sdk_robot(emulator)
    robot.authenticate("op", "secret-pw")
    assert robot.get_id().serial_number == emulator.config.serial_number
    # time sync: the first reply asks for more samples, then the estimate is OK
    ts = robot.ensure_client(TimeSyncClient.default_service_name)
    first = ts.get_time_sync_update(None, "")
    assert first.state.status == time_sync_pb2.TimeSyncState.STATUS_MORE_SAMPLES_NEEDED
    assert first.header.request_header.client_name  # the request header is copied back
    assert first.header.error.code == first.header.error.CODE_OK
    robot.time_sync.wait_for_sync(timeout_sec=5)
    assert abs(robot.time_sync.endpoint.clock_skew.ToNanoseconds()) < 50e6
    endpoint = EstopEndpoint(robot.ensure_client(EstopClient.default_service_name), "test", 5.0)
    endpoint.force_simple_setup()
    with (
        EstopKeepAlive(endpoint),
        LeaseKeepAlive(robot.ensure_client(LeaseClient.default_service_name), must_acquire=True, return_at_exit=True),
    ):
        assert not robot.is_estopped()
        robot.power_on(timeout_sec=5)
        assert robot.is_powered_on()
        cmd = robot.ensure_client(RobotCommandClient.default_service_name)
        blocking_stand(cmd, timeout_sec=5, update_frequency=20)
        t0 = time.time()
        while time.time() - t0 < 0.6:
            cmd.robot_command(
                RobotCommandBuilder.synchro_velocity_command(1.0, 0.0, 0.0), end_time_secs=time.time() + 0.3
            )
            time.sleep(0.05)
        state = robot.ensure_client(RobotStateClient.default_service_name).get_robot_state()
        from bosdyn.client.frame_helpers import get_odom_tform_body

        pose = get_odom_tform_body(state.kinematic_state.transforms_snapshot)
        assert pose.x == pytest.approx(fake_world.x, abs=0.1)
        assert 0.2 < fake_world.x < 1.0
        # end time honoured: with no new command the robot stops within the 0.3 s end time
        time.sleep(0.6)
        x_stopped = fake_world.x
        time.sleep(0.2)
        assert fake_world.x == x_stopped and fake_world.cmd == (0.0, 0.0)
        image = robot.ensure_client(ImageClient.default_service_name).get_image_from_sources(
            ["frontleft_fisheye_image"]
        )[0]
        arr = np.frombuffer(image.shot.image.data, np.uint8).reshape(image.shot.image.rows, image.shot.image.cols, 3)
        np.testing.assert_array_equal(arr, fake_world.render())
        robot.power_off(cut_immediately=False, timeout_sec=5)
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


def test_expired_and_too_distant_commands_never_move(emulator, fake_world, creds):
    from bosdyn.client.robot_command import ExpiredError, TooDistantError

    backend = create_backend("spot", config=SpotConfig("127.0.0.1", emulator.port, str(emulator.ca_path)))
    with backend:
        cmd = backend._cmd
        with pytest.raises(ExpiredError):
            cmd.robot_command(RobotCommandBuilder.synchro_velocity_command(1.0, 0, 0), end_time_secs=time.time() - 0.1)
        with pytest.raises(TooDistantError):
            cmd.robot_command(RobotCommandBuilder.synchro_velocity_command(1.0, 0, 0), end_time_secs=time.time() + 30)
        time.sleep(0.2)
        assert fake_world.commands == [] and fake_world.x == 0.0


def _drive(backend, seconds: float, v: float = 1.0) -> list[bool]:
    sent = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        sent.append(backend.send_velocity(v, 0.0, 0.3))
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
def test_fault_ends_in_stopped_robot_and_clear_state(emulator, fake_world, creds, fault, value, words):
    cfg = SpotConfig("127.0.0.1", emulator.port, str(emulator.ca_path), estop_timeout_s=1.5, rpc_timeout_s=0.2)
    backend = create_backend("spot", config=cfg)
    with backend:
        assert all(_drive(backend, 0.4))
        assert fake_world.cmd[0] == 1.0  # moving
        emulator.inject(fault, value)
        t_fault, t_inject = fake_world.t, time.monotonic()
        assert not backend.send_velocity(1.0, 0.0, 0.3), "the first command after the fault must be refused"
        status = backend.status()
        assert not status.ok and words in status.reason, status
        time.sleep(0.5)  # no new command: the robot must stop by the last command's end time (0.3 s)
        assert fake_world.cmd == (0.0, 0.0)
        assert [t for t, _, _ in fake_world.commands if t > t_fault + 0.35] == []
        sent = _drive(backend, 0.6)
        if fault == "clock_skew":  # the backend re-synced its clock: driving resumes
            assert any(sent) and backend.status().ok, backend.status()
            return
        assert not any(sent)
        assert [t for t, _, _ in fake_world.commands if t > t_fault + 0.35] == []
        assert not backend.status().ok and words in backend.status().reason, backend.status()
        if fault == "dropped_link":
            # keep the link down past the E-Stop timeout: the robot cuts power, and the state says so
            time.sleep(max(0.0, cfg.estop_timeout_s + 0.4 - (time.monotonic() - t_inject)))
            emulator.clear("dropped_link")
            time.sleep(0.6)
            status = backend.status()
            assert not status.ok and "e-stop" in status.reason, status
            assert not emulator.robot.motors_on


def test_backend_frames_odometry_and_close(emulator, fake_world, creds):
    backend = create_backend("spot", config=SpotConfig("127.0.0.1", emulator.port, str(emulator.ca_path)))
    with backend:
        _drive(backend, 0.5)
        time.sleep(0.3)
        frame, odom = backend.latest_frame(), backend.odometry()
        assert frame is not None and frame.shape == (fake_world.h, fake_world.w, 3) and frame.dtype == np.uint8
        assert odom is not None and odom.x == pytest.approx(fake_world.x, abs=0.15) and odom.x > 0.2
        assert backend.sent >= 5 and backend.gaps <= 1  # 15 Hz with 0.3 s end times: no stutter (a VM stall aside)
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
        _drive(backend, 0.2)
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
        reply = getattr(stub_cls(robot.ensure_channel(service)), method)(request, timeout=5)
        assert reply.header.request_header == request.header, method
        assert reply.header.error.code == header_pb2.CommonError.CODE_OK, method
        assert (
            reply.header.response_timestamp.ToNanoseconds() >= reply.header.request_received_timestamp.ToNanoseconds()
        )
