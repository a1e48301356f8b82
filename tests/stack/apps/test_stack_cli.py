"""`decision-nav` as an owner meets it: light commands import no torch or MuJoCo; the Spot emulator's
printed `connect:` command parses to the same map and start place."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

import pytest

from stack.experiments.bench_cli import heavy_imports


@pytest.mark.parametrize("argv", [
    ["--help"],
    ["places"],
    ["route", "--from", "COM1 Lobby", "--to", "AdaComp Lab"],
    ["goto", "--help"],
    ["status", "--help"],
    ["bench", "--help"],
], ids=["help", "places", "route", "goto-help", "status-help", "bench-help"])
def test_light_commands_import_neither_torch_nor_mujoco(argv):
    """Each in a fresh interpreter (`python -c`): import stack.cli, build the parser, run the command."""
    assert heavy_imports(argv) == []


def _emulator_line(argv: list[str], port: int, ca: str, monkeypatch, capsys) -> str:
    """The `connect:` line `decision-nav sim spot-emulator ARGV` prints (a fake emulator, no simulator)."""
    from stack.cli import build_parser
    from supervisor import emulator

    class FakeEmulator:
        def __init__(self, make_world, config, cert_dir=None) -> None:
            self.port, self.ca_path = port, Path(ca)

        def __enter__(self):
            return self

        def __exit__(self, *exc) -> None:
            pass

    monkeypatch.setattr(emulator, "SpotEmulator", FakeEmulator)
    args = build_parser().parse_args(["sim", "spot-emulator", *argv, "--duration", "0"])
    assert args.func(args) == 0
    lines = [line.strip() for line in capsys.readouterr().out.splitlines()]
    return next(line for line in lines if line.startswith("connect: ")).removeprefix("connect: ")


def _parse_run(line: str) -> tuple[dict, argparse.Namespace]:
    """The environment and the parsed `decision-nav run` arguments of a printed shell command."""
    from stack.cli import build_parser

    words = shlex.split(line)
    i = words.index("decision-nav")
    env = dict(w.split("=", 1) for w in words[:i])
    return env, build_parser().parse_args(words[i + 1:])


def test_emulator_connect_line_runs_the_stack_on_the_same_map_and_start(tmp_path, monkeypatch, capsys):
    from maps import bundled_map_path

    bundled = bundled_map_path()
    monkeypatch.chdir(bundled.parent)  # a relative --map: the printed command works from any directory
    ca = str(tmp_path / "certs dir" / "ca.pem")
    line = _emulator_line(["--map", bundled.name, "--start", "COM1 Lobby"], 45123, ca, monkeypatch, capsys)
    env, run = _parse_run(line)
    assert env == {"BOSDYN_CLIENT_USERNAME": "user", "BOSDYN_CLIENT_PASSWORD": "password"}
    assert (run.command, run.robot, run.hostname, run.spot_port, run.spot_ca) == ("run", "spot", "127.0.0.1", 45123, ca)
    assert Path(run.map).is_absolute() and Path(run.map).resolve() == bundled.resolve()
    assert run.start == "COM1 Lobby"


def test_emulator_connect_line_on_the_bundled_map(monkeypatch, capsys):
    line = _emulator_line(["--map", "--start", "AdaComp Lab", "--password", "s3cret"], 45124, "/tmp/ca.pem",
                          monkeypatch, capsys)
    env, run = _parse_run(line)
    assert run.map is None and run.start == "AdaComp Lab"  # `run` without --map plans on the bundled map
    assert "s3cret" not in line and env["BOSDYN_CLIENT_PASSWORD"] == "..."  # a chosen password is not printed
