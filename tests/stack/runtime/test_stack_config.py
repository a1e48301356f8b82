"""stack.runtime.config.StackConfig: the shipped default file, YAML values reaching the components, one-line errors,
and `decision-nav run --config/--set` (options win over the file)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from core.config import ConfigError
from stack.runtime.config import DEFAULT_FILE, ComponentConfigs, StackConfig


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "stack.yaml"
    path.write_text(text)
    return path


def test_the_shipped_default_file_is_the_defaults():
    assert StackConfig.load(DEFAULT_FILE) == StackConfig()
    assert StackConfig().supervisor.command_timeout_s == 0.3  # the stack's tight watchdogs


def test_a_yaml_value_reaches_the_planner_and_the_supervisor(tmp_path):
    from stack.runtime.compose import make_gate
    from stack.runtime.launch import build

    path = _file(tmp_path, "planner: {walk_speed_mps: 1.3}\nsupervisor:\n  max_velocity: 0.8\nbus: {auth: false}\n")
    cfg = StackConfig.load(path, ["tracker.arrive_m=2.5", "camera.fix_hz=0"]).run_config()
    assert make_gate(cfg).config.max_velocity == 0.8 and make_gate(cfg).config.command_timeout_s == 0.3
    assert cfg.components.tracker.arrive_m == 2.5 and cfg.components.camera.fix_hz == 0
    comps = build(cfg, ("planner",))
    try:
        assert comps.planner._planner.config.walk_speed_mps == 1.3
        assert comps.make_tracker.__code__ is not None
    finally:
        comps.close()


def test_each_section_and_run_setting_is_declared_once_in_the_file_order():
    """StackConfig is StackSections' sections then ComponentConfigs' (reverse MRO), the order of the shipped
    file; RunConfig is RunSection's settings then the launcher's own."""
    from dataclasses import fields

    import yaml

    from stack.runtime.config import StackSections
    from stack.runtime.runconfig import RunConfig, RunSection

    names = [f.name for f in fields(StackConfig)]
    assert names == [f.name for f in fields(StackSections)] + [f.name for f in fields(ComponentConfigs)]
    assert names == list(yaml.safe_load(DEFAULT_FILE.read_text()))
    run = [f.name for f in fields(RunSection)]
    assert issubclass(RunConfig, RunSection) and [f.name for f in fields(RunConfig)][:len(run)] == run
    assert list(yaml.safe_load(DEFAULT_FILE.read_text())["run"]) == run
    assert StackConfig().components() == ComponentConfigs() and type(StackConfig().components()) is ComponentConfigs


def test_an_unknown_key_names_the_valid_ones(tmp_path):
    path = _file(tmp_path, "planner:\n  walk_sped_mps: 1.3\n")
    with pytest.raises(ConfigError, match=r"stack.yaml: unknown key planner.walk_sped_mps; valid keys of planner: "
                                          r"walk_speed_mps, stairs_speed_mps"):
        StackConfig.load(path)
    with pytest.raises(ConfigError, match=r"unknown key plannr; valid keys: run, bus, behaviors, map, planner"):
        StackConfig.load(_file(tmp_path, "plannr: {}\n"))
    with pytest.raises(ConfigError, match=r"--set 'planner.nope=1': unknown key planner.nope; valid keys of planner"):
        StackConfig.load(None, ["planner.nope=1"])


@pytest.mark.parametrize("text, pattern", [
    ("planner: {walk_speed_mps: -1}", r"planner.walk_speed_mps = -1: PlannerConfig.walk_speed_mps"),
    ("supervisor: {max_velocity: fast}", r"supervisor.max_velocity = 'fast': expected float"),
    ("behaviors: {turn: {trigger_deg: 500}}", r"behaviors.turn.trigger_deg = 500: TurnConfig.trigger_deg"),
    ("localizer: {num_particles: 0}", r"localizer.num_particles = 0: "),
    ("run: {rate_hz: 99}", r"run.rate_hz = 99: expected a number in \[1, 50\]$"),
    ("map: {walk: flying}", r"map.walk = 'flying': "),
    ("camera: {fix_hz: -1}", r"camera.fix_hz = -1: "),
])
def test_a_bad_value_is_one_line_naming_the_field_and_the_value(tmp_path, text, pattern):
    with pytest.raises(ConfigError, match=pattern) as err:
        StackConfig.load(_file(tmp_path, text + "\n"))
    assert "\n" not in str(err.value) and str(err.value).startswith(str(tmp_path / "stack.yaml"))


def _args(*argv):
    from stack.cli import build_parser

    return build_parser().parse_args(["run", *argv])


def test_run_options_win_over_the_file(tmp_path):
    from stack.runtime.launch import config_from_args

    path = _file(tmp_path, "run: {seed: 5, start: COM1 Lobby, rate_hz: 10}\nbus: {auth: false}\n"
                           "behaviors: {turn: {trigger_deg: 120}}\n")
    cfg = config_from_args(_args("--config", str(path), "--seed", "7", "--set", "planner.walk_speed_mps=1.1",
                                 "--no-turn-in-place"))
    assert (cfg.seed, cfg.start, cfg.rate_hz, cfg.robot, cfg.name) == (7, "COM1 Lobby", 10.0, "sim", "spot")
    assert cfg.components.planner.walk_speed_mps == 1.1 and cfg.bus.auth is None
    assert not cfg.behaviors.turn.enabled and cfg.behaviors.turn.trigger_deg == 120
    plain = config_from_args(_args("--no-bus-auth"))
    assert plain.components == ComponentConfigs() and plain.seed == 0 and plain.robot == "sim"


def test_the_split_children_get_the_component_configs(tmp_path):
    from stack.runtime.groups import child_argv
    from stack.runtime.split import _components

    cfg = StackConfig.load(None, ["bus.auth=false", "planner.walk_speed_mps=1.1"]).run_config()
    argv = child_argv(cfg, "planner", "tcp/127.0.0.1:1")
    (arg,) = [a for a in argv if a.startswith("--components=")]
    assert _components(arg.removeprefix("--components=")) == cfg.components
    assert not any(a.startswith("--components") for a in child_argv(StackConfig.load(None, ["bus.auth=false"])
                                                                   .run_config(), "planner", "tcp/127.0.0.1:1"))
    with pytest.raises(ConfigError, match=r"--components: unknown key x"):
        _components(json.dumps({"x": 1}))


def test_the_split_children_get_the_control_rate():
    """`run.rate_hz` reaches each group's process (its camera frames and controller steps), as in one process."""
    from stack.runtime.groups import child_argv
    from stack.runtime.runconfig import RunConfig
    from stack.runtime.split import parser

    cfg = StackConfig.load(None, ["bus.auth=false", "run.rate_hz=10"]).run_config()
    assert parser().parse_args(child_argv(cfg, "controller", "tcp/127.0.0.1:1")[3:]).rate_hz == 10.0
    plain = child_argv(RunConfig(), "controller", "tcp/127.0.0.1:1")
    assert not any(a.startswith("--rate-hz") for a in plain) and parser().parse_args(plain[3:]).rate_hz == 15.0


@pytest.mark.parametrize("argv, pattern", [
    (["--set", "planner.walk_speed_mps=-2"], r"planner.walk_speed_mps = -2"),
    (["--set", "planer.x=1"], r"unknown key planer; valid keys: run, bus"),
    (["--config", "missing.yaml"], r"missing.yaml: cannot read the config file"),
])
def test_cli_config_errors_are_one_line_exit_2_no_traceback(argv, pattern, capsys):
    from stack.cli import main

    assert main(["run", "--no-bus-auth", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and err.startswith("decision-nav: error: ")
    import re

    assert re.search(pattern, err), err
