"""`decision-nav demo` and `decision-nav replay` read the config tree as `decision-nav run` does (`--config FILE`,
`--set a.b=v`, the options winning), and the parts they drive are the composition root's, built from it.
Checked on the built parts (a fake world and backend: no MuJoCo world, no bus, no ride)."""

from __future__ import annotations

import argparse
import json
from types import SimpleNamespace

import pytest

pytest.importorskip("maps")
pytest.importorskip("mujoco")  # the demo's setup imports the simulator's map world (replaced here by a fake)

SETS = ("planner.walk_speed_mps=1.37", "tracker.arrive_m=2.5", "localizer.num_particles=123",
        "supervisor.max_velocity=0.8", "controller.intention_timeout_s=0.7", "camera.fix_hz=0.5")


def _demo_args(*argv):
    from stack.apps import demo_cli

    parser = argparse.ArgumentParser()
    demo_cli.register(parser.add_subparsers())
    return parser.parse_args(["demo", *argv])


def _sets(sets=SETS) -> list[str]:
    return [a for kv in sets for a in ("--set", kv)]


class FakeBackend:
    def __init__(self, **kw) -> None:
        self.kw = kw

    def latest_frame(self):
        return None

    def odometry(self):
        return None


@pytest.fixture
def fake_world(monkeypatch, campus):
    """The demo's map (the session's campus), simulator session and backend replaced: setup builds no world."""
    import maps

    monkeypatch.setattr(maps, "load_map", lambda path=None, config=None: campus)
    session = SimpleNamespace(pose=lambda: (0.0, 0.0, 0.0, 1.0), collision=lambda: False, poll_fix=lambda: None)
    monkeypatch.setattr("sim.mapworld.map_session", lambda *a, **k: session)
    monkeypatch.setattr("supervisor.backends.create_backend", lambda name, **kw: FakeBackend(**kw))
    return session


def test_demo_set_reaches_the_parts_both_drivers_run(fake_world, tmp_path):
    from stack.apps.demo import setup
    from stack.apps.demo_cli import demo_config
    from stack.runtime.compose import camera_config, controller_config
    from stack.runtime.lockstep import LockstepStack

    cfg = demo_config(_demo_args("--out", str(tmp_path), *_sets(), "--no-recovery"))
    su = setup(cfg, policy=object())
    assert su.parts.planner.config.walk_speed_mps == 1.37 and su.route.avoid_stairs  # stair-free, as before
    assert su.parts.make_tracker(su.route).config.arrive_m == 2.5
    assert su.parts.localizer.cfg.num_particles == 123
    assert su.parts.gate.config.max_velocity == 0.8 and su.parts.gate.config.command_timeout_s == 0.3
    stack = LockstepStack.of(su.parts, su.run)  # --fast (drive_lockstep)
    assert stack.planner.planner is su.parts.planner and stack.supervisor.gate is su.parts.gate
    assert stack.controller.config.intention_timeout_s == 0.7 and not stack.controller.config.behaviors.recovery.enabled
    assert stack.fix_every_s == 2.0
    # --realtime (drive_realtime): start_nodes(bus, su.parts, NODES, su.run) reads the node settings of su.run
    assert controller_config(su.run).intention_timeout_s == 0.7 and camera_config(su.run).fix_hz == 0.5


def test_demo_defaults_stay_without_a_config_and_its_options_win_over_one(fake_world, tmp_path):
    from stack.apps.demo import DemoConfig, setup
    from stack.apps.demo_cli import demo_config
    from stack.runtime.components import ComponentConfigs

    plain = demo_config(_demo_args())
    assert plain == DemoConfig(components=ComponentConfigs())
    su = setup(plain, policy=object())
    assert su.parts.planner.config.walk_speed_mps == 1.0 and su.parts.localizer.cfg.num_particles == 400
    assert su.parts.gate.config.command_timeout_s == 0.3 and su.parts.gate.config.max_velocity == 1.2
    path = tmp_path / "stack.yaml"  # a file written for `decision-nav run --robot spot`: its robot is run's
    path.write_text("run: {robot: spot, hostname: 10.0.0.3, seed: 3, start: COM1 Lobby, goal: Bicycle Rack, "
                    "rate_hz: 10}\nplanner: {walk_speed_mps: 1.2}\nbehaviors: {turn: {trigger_deg: 120}}\n")
    cfg = demo_config(_demo_args("--config", str(path), "--seed", "5", "--goal", "Vision Lab", "--no-turn-in-place"))
    assert (cfg.seed, cfg.start, cfg.goal, cfg.rate_hz) == (5, "COM1 Lobby", "Vision Lab", 10.0)
    assert cfg.components.planner.walk_speed_mps == 1.2 and cfg.run_config().robot == "sim"
    assert cfg.behaviors.turn.trigger_deg == 120 and not cfg.behaviors.turn.enabled


def test_demo_config_errors_are_one_line_and_leave_nothing(tmp_path, capsys):
    from stack.cli import main

    out = tmp_path / "out"
    assert main(["demo", "--out", str(out), "--set", "planer.x=1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown key planer; valid keys: run, bus" in err, err
    assert not out.exists()


def test_replay_through_rebuilds_the_gate_and_controller_from_the_config(monkeypatch, tmp_path, capsys):
    from stack.apps import commands, replay
    from stack.cli import build_parser
    from stack.runtime import compose
    from stack.runtime import messages as m

    seen = {}
    gate, ctl = compose.make_gate, compose.controller_config
    monkeypatch.setattr(compose, "make_gate", lambda cfg: seen.setdefault("gate", gate(cfg)))
    monkeypatch.setattr(compose, "controller_config", lambda cfg: seen.setdefault("controller", ctl(cfg)))
    monkeypatch.setattr(compose, "load_policy", lambda checkpoint: SimpleNamespace(reset=lambda: None))
    monkeypatch.setattr("stack.runtime.record.check_bag", lambda path: path)
    rec = SimpleNamespace(key="decision/spot/cmd/safe", t_ns=10**9, msg=m.SafeCommand(1.0, 0, 0.0, 0.0))
    monkeypatch.setattr(replay, "read_bag", lambda path, robot=None: iter([rec]))
    args = build_parser().parse_args(["replay", str(tmp_path / "bag"), "--through", "--checkpoint", "ck",
                                      *_sets(("supervisor.max_velocity=0.8", "controller.intention_timeout_s=0.7",
                                              "run.rate_hz=10"))])
    assert commands._replay(args) == 0
    assert json.loads(capsys.readouterr().out)["safe_commands"] == 1
    assert seen["gate"].config.max_velocity == 0.8 and seen["gate"].config.command_timeout_s == 0.3
    assert seen["controller"].intention_timeout_s == 0.7 and seen["controller"].frame_hz == 10.0


def test_replay_png_map_follows_the_config_and_map_wins():
    from stack.apps.commands import _replay_config
    from stack.cli import build_parser

    def cfg(*argv):
        return _replay_config(build_parser().parse_args(["replay", "bag", "--png", "out", *argv]))
    assert cfg().map_path is None and cfg().parts().map.place_snap_m == 30.0 and cfg().bus.auth is None
    given = cfg("--set", "map.place_snap_m=12", "--set", "run.map_path=a.osm")
    assert given.parts().map.place_snap_m == 12.0 and given.map_path == "a.osm"
    assert cfg("--set", "run.map_path=a.osm", "--map", "b.osm").map_path == "b.osm"
