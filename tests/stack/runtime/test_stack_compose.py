"""stack.runtime.compose, the composition root: every way of starting the stack builds its parts from the
config tree. A `--set` of each component section reaches the parts the launcher (`decision-nav run`,
`launch.build`) and a lockstep run (`lockstep.from_map`) build; without a config each keeps its defaults.
Checked on the built parts (fake robot and world, no bus, no ride)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

pytest.importorskip("maps")

SETS = ("planner.walk_speed_mps=1.37", "tracker.arrive_m=2.5", "localizer.num_particles=123",
        "supervisor.max_velocity=0.8", "controller.intention_timeout_s=0.7", "camera.fix_hz=0.5",
        "map.place_snap_m=12.0")
"""One cheap, observable field of every component section."""


class FakeBackend:
    closed = False

    def latest_frame(self):
        return None

    def odometry(self):
        return None

    def close(self) -> None:
        self.closed = True


def _fake_session():
    return SimpleNamespace(pose=lambda: (0.0, 0.0, 0.0, 1.0), collision=lambda: False, poll_fix=lambda: None)


def _assert_set(planner, make_tracker, localizer, gate) -> None:
    """The parts carry the values of SETS (and the stack's own gate watchdogs)."""
    assert planner.config.walk_speed_mps == 1.37
    assert make_tracker(planner.plan("COM1 Lobby", "Bicycle Rack")).config.arrive_m == 2.5
    assert localizer.cfg.num_particles == 123
    assert gate.config.max_velocity == 0.8 and gate.config.command_timeout_s == 0.3


def _assert_defaults(planner, make_tracker, localizer, gate) -> None:
    assert planner.config.walk_speed_mps == 1.0
    assert make_tracker(planner.plan("COM1 Lobby", "Bicycle Rack")).config.arrive_m == 1.0
    assert localizer.cfg.num_particles == 400
    assert gate.config.max_velocity == 1.2 and gate.config.command_timeout_s == 0.3  # stack_supervisor_config


@pytest.fixture
def cached_map(monkeypatch, campus):
    """`maps.load_map` returns the session's campus and records the MapConfig it was given."""
    import maps

    seen = []

    def load(path=None, config=None):
        seen.append(config)
        return campus
    monkeypatch.setattr(maps, "load_map", load)
    return seen


@pytest.fixture
def resets(monkeypatch):
    """The (sigma_xy, sigma_yaw, stamp) of every `Localizer.reset`: how each runner starts its localizer."""
    from localization import Localizer

    seen, real = [], Localizer.reset

    def reset(self, x, y, yaw, level, sigma_xy=1.0, sigma_yaw=0.2, stamp=0.0):
        seen.append((sigma_xy, sigma_yaw, stamp))
        return real(self, x, y, yaw, level, sigma_xy, sigma_yaw, stamp)
    monkeypatch.setattr(Localizer, "reset", reset)
    return seen


@pytest.fixture
def fake_robot(monkeypatch):
    """`decision-nav run`'s robot and policy stand-ins: no simulator world, no checkpoint."""
    from stack.runtime import compose, launch

    built = []

    def backend(cfg, c):
        built.append(FakeBackend())
        return built[-1]
    monkeypatch.setattr(launch, "make_backend", backend)
    monkeypatch.setattr(compose, "load_policy", lambda checkpoint: ("policy", checkpoint))
    return built


def _run_args(*argv):
    from stack.cli import build_parser

    return build_parser().parse_args(["run", "--no-bus-auth", *argv])


def test_run_set_reaches_every_part_the_launcher_builds(cached_map, fake_robot):
    from stack.runtime.compose import NODES, camera_config, controller_config
    from stack.runtime.launch import build, config_from_args

    cfg = config_from_args(_run_args(*(a for kv in SETS for a in ("--set", kv)), "--checkpoint", "ck"))
    comps = build(cfg, NODES)
    try:
        _assert_set(comps.planner, comps.make_tracker, comps.localizer, comps.gate)
        assert cached_map[-1].place_snap_m == 12.0
        assert comps.planner.plan("Robotics Lab", "Vision Lab").avoid_stairs  # robot sim: stair-free
        assert comps.policy == ("policy", "ck") and comps.backend is fake_robot[-1]
        assert controller_config(cfg).intention_timeout_s == 0.7 and camera_config(cfg).fix_hz == 0.5
    finally:
        comps.close()
    assert fake_robot[-1].closed


def test_the_launcher_keeps_its_defaults_without_a_config(cached_map, fake_robot, resets):
    import time

    from stack.runtime.compose import NODES, camera_config, controller_config
    from stack.runtime.launch import build, config_from_args

    cfg = config_from_args(_run_args())
    comps = build(cfg, NODES)
    try:
        _assert_defaults(comps.planner, comps.make_tracker, comps.localizer, comps.gate)
        assert cached_map[-1].place_snap_m == 30.0
        assert controller_config(cfg).intention_timeout_s == 1.0 and camera_config(cfg).fix_hz == 1.0
        (sigma_xy, sigma_yaw, stamp), = resets  # LAUNCHER_START, on the wall clock
        assert (sigma_xy, sigma_yaw) == (1.0, 0.2) and abs(stamp - time.time()) < 600
    finally:
        comps.close()


@pytest.fixture
def fake_world(monkeypatch):
    """A lockstep run's world stand-in (`lockstep.lockstep_world`): no MuJoCo."""
    from stack.runtime import lockstep

    def world(**session_kw):
        def make(cfg, c):
            c.session = _fake_session()
            return FakeBackend()
        return make
    monkeypatch.setattr(lockstep, "lockstep_world", world)


def test_the_components_reach_every_part_of_a_lockstep_run(campus, fake_world):
    from stack.runtime.config import StackConfig
    from stack.runtime.lockstep import from_map

    components = StackConfig.load(None, list(SETS)).components()
    stack = from_map(campus, "COM1 Lobby", object(), components=components, seed=0)
    _assert_set(stack.planner.planner, stack.planner.make_tracker, stack.localization.localizer, stack.supervisor.gate)
    assert stack.controller.config.intention_timeout_s == 0.7
    assert stack.fix_every_s == 2.0 and stack.fix is not None  # camera.fix_hz 0.5
    off = from_map(campus, "COM1 Lobby", object(), components=StackConfig.load(None, ["camera.fix_hz=0"]).components())
    assert off.fix is None


def test_a_lockstep_run_keeps_its_defaults(campus, fake_world, resets):
    from stack.runtime.lockstep import from_map

    stack = from_map(campus, "COM1 Lobby", object(), seed=0, gate_overrides={"max_velocity": 0.9})
    planner, localizer = stack.planner.planner, stack.localization.localizer
    assert planner.config.walk_speed_mps == 1.0 and localizer.cfg.num_particles == 400
    assert stack.supervisor.gate.config.max_velocity == 0.9 and stack.supervisor.gate.config.command_timeout_s == 0.3
    assert stack.controller.config.intention_timeout_s == 1.0 and stack.fix_every_s == 1.0
    assert planner.plan("Robotics Lab", "Vision Lab").avoid_stairs
    assert resets == [(0.5, 0.1, 0.0)]  # SIMULATED_START, on the simulated clock


@pytest.mark.parametrize("rate_hz", [7.5, 30.0])
def test_the_sim_robot_renders_at_the_runs_control_rate(rate_hz):
    from stack.runtime.robots import sim_backend_config
    from stack.runtime.runconfig import RunConfig

    sim = sim_backend_config(RunConfig(rate_hz=rate_hz))
    assert sim.realtime and sim.camera_rate_hz == rate_hz


def test_make_backend_hands_the_sim_backend_the_runs_control_rate(monkeypatch):
    """`make_backend`, the launcher's robot, passes `sim_backend_config(cfg)` on (the session and the backend
    replaced by recorders: no world is built, no thread started)."""
    import sim.mapworld
    import supervisor.backends
    from stack.runtime import robots
    from stack.runtime.runconfig import RunConfig

    made = {}

    class Recorder:
        lock = None

        def __init__(self, **kwargs):
            made.update(kwargs)

        def connect(self):
            made["connected"] = True

    monkeypatch.setattr(sim.mapworld, "map_session", lambda *a, **k: SimpleNamespace(args=a, kwargs=k))
    monkeypatch.setattr(supervisor.backends, "create_backend", lambda name, **kw: Recorder(name=name, **kw))
    comps = SimpleNamespace(start_pose=(0.0, 0.0, 0.3), campus_map="map", start_node="n0")
    backend = robots.make_backend(RunConfig(rate_hz=7.5), comps)
    assert isinstance(backend, Recorder) and made["connected"] and made["name"] == "sim"
    assert made["config"].camera_rate_hz == 7.5 and made["config"].realtime
    assert made["world"].session is comps.session and comps.session.kwargs["heading"] == 0.3
