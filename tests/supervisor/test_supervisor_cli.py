"""The supervisor CLI: fault parsing, spot-check against the emulator, the emulator command itself."""

from __future__ import annotations

import argparse
import json

import pytest

from supervisor import cli
from supervisor.emulator import SpotEmulator
from supervisor.errors import SupervisorError


def _parser():
    p = argparse.ArgumentParser(prog="decision-nav")
    sub = p.add_subparsers()
    cli.register(sub)
    sim = sub.add_parser("sim").add_subparsers()
    cli.register_sim(sim)
    return p


def test_parse_fault():
    assert cli._parse_fault("lease_revoked@3") == ("lease_revoked", 5.0, 3.0)
    assert cli._parse_fault("clock_skew=-2.5@10") == ("clock_skew", -2.5, 10.0)
    with pytest.raises(SupervisorError, match="valid faults"):
        cli._parse_fault("meteor@1")
    with pytest.raises(SupervisorError, match="NAME"):
        cli._parse_fault("dropped_link@soon")


def test_spot_check_against_emulator(fake_world, monkeypatch, capsys):
    monkeypatch.setenv("BOSDYN_CLIENT_USERNAME", "user")
    monkeypatch.setenv("BOSDYN_CLIENT_PASSWORD", "password")
    with SpotEmulator(fake_world) as emu:
        args = _parser().parse_args(
            [
                "supervisor",
                "spot-check",
                "--hostname",
                "127.0.0.1",
                "--port",
                str(emu.port),
                "--ca-cert",
                str(emu.ca_path),
                "--json",
            ]
        )
        assert args.func(args) == 0
        assert not emu.robot.motors_on  # powered off again
    out = json.loads(capsys.readouterr().out)
    assert out["status"]["ok"] and out["frame_shape"] == [fake_world.h, fake_world.w, 3]


class _Console:
    """A terminal for `sim spot-emulator` to read commands from: the lines put in `lines` (None: end of input)."""

    def __init__(self) -> None:
        import queue

        self.lines: queue.Queue = queue.Queue()

    def isatty(self) -> bool:
        return True

    def __iter__(self):
        while (line := self.lines.get()) is not None:
            yield line


def test_spot_emulator_command_serves_the_simulator(tmp_path, monkeypatch, wait_until):
    pytest.importorskip("mujoco")
    import sys
    import threading

    from bosdyn.client import create_standard_sdk

    console = _Console()
    monkeypatch.setattr(sys, "stdin", console)
    info = tmp_path / "info.json"
    args = _parser().parse_args(
        [
            "sim",
            "spot-emulator",
            "--duration",
            "300",  # at the latest; the test ends it from the console
            "--info",
            str(info),
            "--cert-dir",
            str(tmp_path),
            "--fault",
            "estop_tripped@0.5",
        ]
    )
    result = {}
    th = threading.Thread(target=lambda: result.setdefault("rc", args.func(args)))
    th.start()
    try:
        wait_until(lambda: info.exists() and info.stat().st_size, 120.0, what="the emulator's --info file")
        data = json.loads(info.read_text())
        sdk = create_standard_sdk("cli-test")
        sdk.load_robot_cert(data["ca_cert"])
        robot = sdk.create_robot("127.0.0.1")
        robot.update_secure_channel_port(data["port"])
        robot.authenticate("user", "password")
        assert robot.get_id().nickname == "spot-emulator"
        wait_until(robot.is_estopped, what="the fault scheduled 0.5 s after the start to fire")
    finally:
        console.lines.put("quit\n")
        th.join(timeout=60)
    assert not th.is_alive() and result.get("rc") == 0


@pytest.mark.slow
def test_bench_quick_runs():
    pytest.importorskip("mujoco")
    from supervisor.bench import run

    result = run(quick=True)
    assert result["gate"]["cycle"]["p50_ms"] < 1.0
    assert result["spot_emulator"]["send_velocity"]["n"] == 30
    assert 0.25 < result["spot_emulator"]["stop_after_end_time_s"] < 0.6
    stream = result["spot_emulator"]["stream_15hz"]
    assert stream["accepted"] == stream["commands"] == 30
    assert stream["gaps"] <= 1  # 15 Hz with 0.3 s end times: no stutter (a VM stall aside)
