"""The backend registry, the sim backend, the camera decoder and the SupervisedRobot loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from supervisor.backends import backend_names, create_backend, get_backend
from supervisor.backends.base import BackendStatus, Odometry, RobotBackend
from supervisor.backends.sim import SimBackend, SimBackendConfig
from supervisor.core import Status, Supervisor
from supervisor.errors import BackendError
from supervisor.loop import SupervisedRobot
from supervisor.world import as_rgb_frame, read_pose


def test_registry_lists_names_on_unknown():
    assert {"sim", "spot"} <= set(backend_names())
    with pytest.raises(BackendError, match=r"valid backends: .*sim.*spot"):
        get_backend("roomba")
    assert get_backend("sim") is SimBackend


def test_sim_backend_needs_a_world():
    with pytest.raises(BackendError, match="simulator session"):
        create_backend("sim")
    with pytest.raises(BackendError, match="apply_command"):
        create_backend("sim", world=object())


def test_sim_backend_moves_and_honours_duration(fake_world):
    with create_backend("sim", world=fake_world) as b:
        assert b.status().ok
        assert b.send_velocity(1.0, 0.0, duration_s=0.2)
        for _ in range(10):  # 0.5 s of simulated time
            b.step(0.05)
        # moved only for the 0.2 s the command lasted
        assert fake_world.x == pytest.approx(0.2, abs=1e-9)
        odo = b.odometry()
        assert isinstance(odo, Odometry) and odo.x == pytest.approx(0.2)
        frame = b.latest_frame()
        assert frame.shape == (fake_world.h, fake_world.w, 3) and frame.dtype == np.uint8
        assert not b.send_velocity(math.nan, 0.0, 0.2)
        assert b.send_velocity(1.0, 0.0, duration_s=5.0)  # capped at max_duration_s
        for _ in range(20):
            b.step(0.05)
        assert fake_world.x == pytest.approx(0.2 + SimBackendConfig().max_duration_s, abs=1e-9)
    assert not b.status().connected


def _sim_time(b: SimBackend) -> float:
    with b.lock:
        return b.time_s


def test_sim_backend_realtime_thread(fake_world, wait_until):
    cfg = SimBackendConfig(realtime=True, physics_rate_hz=100)
    with SimBackend(fake_world, cfg) as b:
        assert b.send_velocity(1.0, 0.0, 0.3)
        with b.lock:
            deadline = b._deadline  # 0.3 s of simulated time from the send
        # the thread steps by the wall time since its last step, at most 5 periods at once (a stalled
        # machine slows simulated time down instead of jumping it): once the simulated clock has passed
        # the end, the command moved the robot for its 0.3 s plus at most the one step that crossed the end
        wait_until(lambda: _sim_time(b) >= deadline, what="the simulated clock to pass the command's end")
        x_end, max_step = fake_world.x, 5 / cfg.physics_rate_hz
        assert 0.3 - 1e-9 <= x_end < 0.3 + max_step + 1e-9, x_end
        t_end = _sim_time(b)
        wait_until(lambda: _sim_time(b) >= t_end + 0.2, what="0.2 s more of simulated time")
        assert fake_world.x == x_end and b.status().ok  # stopped by the command's end


def test_sim_backend_realtime_with_factory_renders_in_its_thread(fake_world, wait_until):
    import threading

    threads = []

    class Tracking(type(fake_world)):
        def render(self):
            threads.append(threading.current_thread().name)
            return super().render()

    with SimBackend(lambda: Tracking(), SimBackendConfig(realtime=True, physics_rate_hz=100)) as b:
        wait_until(lambda: b.latest_frame() is not None, what="the first frame the thread renders")
        assert b.latest_frame().shape == (48, 64, 3)
        assert b.status().ok
    assert threads and set(threads) == {"sim-backend"}


def test_sim_backend_with_real_session_factory(wait_until):
    pytest.importorskip("mujoco")

    def make():
        from sim.env import make_env

        env = make_env("corridor", seed=0)
        env.reset(seed=0)
        return env.session

    with SimBackend(make, SimBackendConfig(realtime=True)) as b:
        x0 = b.odometry().x
        assert b.send_velocity(0.8, 0.0, 0.5)
        with b.lock:
            deadline = b._deadline
        wait_until(lambda: _sim_time(b) >= deadline, what="the simulated clock to pass the command's end")
        wait_until(lambda: b.latest_frame() is not None, what="a frame rendered in the backend's thread")
        frame, odo = b.latest_frame(), b.odometry()
        assert frame.ndim == 3 and frame.dtype == np.uint8
        assert odo.x - x0 > 0.02 and b.status().ok, b.status()


def test_read_pose_and_frames():
    assert read_pose((1, 2, 3, 4)).yaw == 3.0
    assert read_pose({"x": 1, "y": 2, "yaw": 0.5}).x == 1.0
    with pytest.raises(ValueError):
        read_pose((math.nan, 0, 0))
    with pytest.raises(ValueError):
        read_pose("pose")
    grey = np.zeros((4, 5), np.uint8)
    assert as_rgb_frame(grey).shape == (4, 5, 3)
    assert as_rgb_frame(np.ones((4, 5, 4), np.float32)).max() == 255
    with pytest.raises(ValueError):
        as_rgb_frame(np.zeros((4, 5, 2)))


def test_decode_spot_image_formats():
    from bosdyn.api import image_pb2

    from supervisor.backends.camera import decode_spot_image

    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    img = image_pb2.Image(
        rows=2,
        cols=3,
        data=rgb.tobytes(),
        format=image_pb2.Image.FORMAT_RAW,
        pixel_format=image_pb2.Image.PIXEL_FORMAT_RGB_U8,
    )
    np.testing.assert_array_equal(decode_spot_image(img), rgb)
    grey = image_pb2.Image(
        rows=2,
        cols=3,
        data=bytes(6),
        format=image_pb2.Image.FORMAT_RAW,
        pixel_format=image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U8,
    )
    assert decode_spot_image(grey).shape == (2, 3, 3)
    bad = image_pb2.Image(
        rows=2,
        cols=3,
        data=bytes(5),
        format=image_pb2.Image.FORMAT_RAW,
        pixel_format=image_pb2.Image.PIXEL_FORMAT_RGB_U8,
    )
    with pytest.raises(ValueError, match="does not match"):
        decode_spot_image(bad)
    depth = image_pb2.Image(rows=1, cols=1, data=bytes(2), pixel_format=image_pb2.Image.PIXEL_FORMAT_DEPTH_U16)
    with pytest.raises(ValueError, match="pixel format"):
        decode_spot_image(depth)
    import io

    from PIL import Image as PILImage

    buf = io.BytesIO()
    PILImage.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(buf, format="JPEG")
    jpg = image_pb2.Image(rows=8, cols=8, data=buf.getvalue(), format=image_pb2.Image.FORMAT_JPEG)
    assert abs(int(decode_spot_image(jpg).mean()) - 200) <= 3


def test_realsense_missing_is_a_clear_error(monkeypatch):
    import sys

    from supervisor.backends.camera import RealSenseCamera

    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import fails
    with pytest.raises(BackendError, match="pyrealsense2"):
        RealSenseCamera().open()


class _Recorder(RobotBackend):
    """A backend that records what it is told, with a switchable fault."""

    name = "recorder"

    def __init__(self):
        super().__init__()
        self.sent, self.stops, self.expires = [], 0, []

    def connect(self):
        self._connected = True

    def send_velocity(self, velocity, yaw_rate, duration_s, expires_at=None):
        self.sent.append((velocity, yaw_rate, duration_s))
        self.expires.append(expires_at)
        return not self._faults

    def stop(self):
        self.stops += 1

    def latest_frame(self):
        return None

    def odometry(self):
        return None

    def close(self):
        self._connected = False


def test_supervised_robot_turns_backend_faults_into_stops():
    sup = Supervisor()
    backend = _Recorder()
    backend.connect()
    loop = SupervisedRobot(sup, backend, duration_s=0.25)
    t = 0.0
    for _ in range(10):
        sup.on_frame(t)
        sup.on_pose(0.9, t)
        sup.on_command("controller", 1.0, 0.0, t, t)
        cmd, st = loop.step(t)
        t += 0.05
    assert st.state == Status.ACTIVE and backend.sent[-1][0] > 0 and backend.sent[-1][2] == 0.25
    backend._set_fault("lease", "lease lost")
    sup.on_frame(t)
    sup.on_pose(0.9, t)
    sup.on_command("controller", 1.0, 0.0, t, t)
    cmd, st = loop.step(t)
    assert cmd.is_stop and "lease lost" in st.reason and backend.stops == 1
    n = len(backend.sent)
    loop.step(t + 0.05)
    assert len(backend.sent) == n  # nothing sent to a faulted robot
    backend._clear_fault("lease")
    for i in range(1, 6):
        tt = t + 0.05 * i + 0.1
        sup.on_frame(tt)
        sup.on_pose(0.9, tt)
        sup.on_command("controller", 1.0, 0.0, tt, tt)
        cmd, st = loop.step(tt)
    assert st.state == Status.ACTIVE and cmd.velocity > 0
    loop.shutdown()
    assert not backend.status().connected


def test_supervised_robot_rejects_long_durations():
    with pytest.raises(ValueError, match=r"0\.6"):
        SupervisedRobot(Supervisor(), _Recorder(), duration_s=1.0)


def test_backend_status_dict():
    st = BackendStatus(True, False, "lease: lost", ("lease: lost",))
    assert st.to_dict() == {"connected": True, "ok": False, "reason": "lease: lost", "faults": ["lease: lost"]}


def test_sim_backend_in_real_time_honours_expires_at(fake_world):
    import time

    with SimBackend(fake_world, SimBackendConfig(max_duration_s=60.0, realtime=True, physics_rate_hz=100)) as b:
        with b.lock:  # the thread cannot step meanwhile: the deadline is measured from this simulated time
            t_sim, t0 = b.time_s, time.monotonic()
            assert b.send_velocity(1.0, 0.0, 30.0, expires_at=t0 + 10.0)
            waited = time.monotonic() - t0
            left = b._deadline - t_sim
        # cut from the 30 s asked to what was left of the 10 s before `expires_at` when the command was taken
        assert 10.0 - waited - 1e-6 <= left <= 10.0 + 1e-6, (left, waited)
        assert b.send_velocity(1.0, 0.0, 0.5, expires_at=time.monotonic() - 0.01)  # expired: a stop
        with b.lock:
            assert b._cmd == (0.0, 0.0) and b._deadline == -math.inf
