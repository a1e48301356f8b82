"""`decision-nav run` end to end in simulation on the campus map: it drives, answers status, records,
and Ctrl-C stops the robot first and exits cleanly."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

from stack.runtime import messages as m
from stack.runtime.bus import free_endpoint
from stack.runtime.record import read_bag


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch = pytest.importorskip("torch")
    from controller import build_model
    from controller.checkpoint import save_checkpoint

    torch.manual_seed(0)
    net = build_model("decision")
    net.eval()
    return str(save_checkpoint(tmp_path_factory.mktemp("ckpt"), net, "decision"))


CLI_LIMIT_S = 120
"""How long a CLI call may take before the test gives up on it (a hang guard for a loaded machine)."""


def _open_when_up(es: contextlib.ExitStack, config, robot: str, limit_s: float = 150.0):
    """A client session of a stack that is still starting (a client cannot connect before the hub listens)."""
    from stack.runtime.bus import Bus, BusError

    deadline = time.monotonic() + limit_s
    while True:
        try:
            return es.enter_context(Bus.open(config, robot, "watch"))
        except BusError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "stack.cli", *args], capture_output=True, text=True, **kw)


def test_run_sim_status_goto_console_and_sigint(checkpoint, tmp_path):
    ep = free_endpoint()
    bag = tmp_path / "bag"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen([sys.executable, "-m", "stack.cli", "run", "--robot", "sim", "--start", "COM1 Lobby",
                             "--goal", "AdaComp Lab", "--checkpoint", checkpoint, "--record", str(bag),
                             "--listen", ep, "--name", "runbot", "--console", "0"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        # limits are hang guards, far beyond what an idle machine needs (start-up about 15 s): a loaded one
        # takes longer to import, build the world and start the nodes
        deadline, status = time.monotonic() + 400, {}
        while time.monotonic() < deadline:
            r = _cli("status", "--json", "--connect", ep, "--name", "runbot", "--timeout", "60", timeout=CLI_LIMIT_S)
            if r.returncode == 0:
                status = json.loads(r.stdout)
                if status.get("supervisor", {}).get("state") == "active":
                    break
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            time.sleep(1.0)
        assert status.get("supervisor", {}).get("state") == "active", status
        assert status["route"]["destination"] == "AdaComp Lab" and status["route"]["planned"]
        assert status["route"]["path"] and status["route"]["goal_id"] == 1  # what the console draws
        console = proc.stdout.readline().strip()  # `--console 0`: printed once the nodes run
        assert console.startswith("console: http://127.0.0.1:"), console
        deadline, page = time.monotonic() + CLI_LIMIT_S, {}
        while time.monotonic() < deadline and not page.get("supervisor"):  # its first state on the bus
            with urllib.request.urlopen(console.removeprefix("console: ") + "api/state", timeout=CLI_LIMIT_S) as r:
                page = json.load(r)
            time.sleep(0.5)
        assert page["robot"] == "runbot" and page["supervisor"]["state"], page
        r = _cli("goto", "Atlantis", "--connect", ep, "--name", "runbot", "--timeout", "60", timeout=CLI_LIMIT_S)
        assert r.returncode == 2 and "Atlantis" in r.stderr
        r = _cli("goto", "--cancel", "--json", "--connect", ep, "--name", "runbot", "--timeout", "60", timeout=CLI_LIMIT_S)
        assert json.loads(r.stdout)["ok"] is True
        r = _cli("goto", "COM1-02-P1", "--connect", ep, "--name", "runbot", "--timeout", "60", timeout=CLI_LIMIT_S)
        assert r.returncode == 0 and "COM1-02-P1" in r.stdout
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=CLI_LIMIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-2000:]
    assert "recorded" in out
    msgs = list(read_bag(bag))
    safe = [r.msg for r in msgs if isinstance(r.msg, m.SafeCommand)]
    states = [r.msg for r in msgs if isinstance(r.msg, m.SupervisorState)]
    assert any(s.velocity != 0.0 or s.yaw_rate != 0.0 for s in safe), "the robot never moved"
    assert safe[-1].velocity == 0.0 and safe[-1].yaw_rate == 0.0
    assert "shutting down" in states[-1].reason
    assert {type(r.msg) for r in msgs} >= {m.Frame, m.Odometry, m.PoseEstimate, m.Intention, m.Command}


def _child_of(parent: int, *words: str) -> int:
    """The pid of the child of `parent` whose command line holds all `words`."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    args = f.read().decode(errors="replace").split("\0")
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            if ppid == parent and all(w in args for w in words):
                return int(entry)
    raise LookupError(f"no child of {parent} with {words}")


@pytest.mark.slow
def test_run_split_kill_the_controller_process_and_the_launcher_restarts_it(checkpoint, tmp_path):
    """`run --split`: SIGKILL the controller group: the robot stops within 0.5 s, the launcher restarts
    the group and driving resumes."""
    from stack.runtime.bus import BusConfig
    from stack.runtime.busauth import BusAuth
    from stack.runtime.credentials import load_credentials

    ep = free_endpoint()
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen([sys.executable, "-m", "stack.cli", "run", "--robot", "sim", "--split", "--start",
                             "COM1 Lobby", "--goal", "AdaComp Lab", "--checkpoint", checkpoint, "--record",
                             str(tmp_path / "bag"), "--listen", ep, "--name", "splitbot"], env=env)
    states = []
    try:
        watch = BusConfig(mode="client", connect=(ep,), auth=BusAuth(load_credentials(), "operator"))  # a login
        with contextlib.ExitStack() as es:
            bus = _open_when_up(es, watch, "splitbot")
            bus.subscribe(bus.keys.supervisor_state, m.SupervisorState,
                          lambda s: states.append((time.monotonic(), s.state, s.reason)), max_age_s=None)
            deadline = time.monotonic() + 150
            while time.monotonic() < deadline and not (states and states[-1][1] == "active"):
                time.sleep(0.5)
            assert states and states[-1][1] == "active", states[-1:] if states else "no supervisor state"
            pid = _child_of(proc.pid, "--node=controller")
            t_kill = time.monotonic()
            os.kill(pid, signal.SIGKILL)
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline and not any(t > t_kill and s == "active" and i > 0 for i, (t, s, _)
                                                          in enumerate(states) if states[i - 1][1] != "active"):
                time.sleep(0.5)
        stops = [(t - t_kill, why) for t, s, why in states if t > t_kill and s == "stopped"]
        after = [(round(t - t_kill, 2), s, why) for t, s, why in states if t > t_kill - 1]
        assert stops and stops[0][0] < 0.5 and "stale" in stops[0][1], (stops[:1], after[:5], len(states))
        assert any(t > t_kill + stops[0][0] and s == "active" for t, s, _ in states), "driving never resumed"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_run_spot_through_the_sdk_against_the_emulator(checkpoint, tmp_path):
    """`run --robot spot` drives the emulated Spot through bosdyn-client; a dropped link (the emulator
    killed) ends in a stopped robot whose state says why; SIGINT still exits cleanly."""
    info = tmp_path / "emu.json"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "BOSDYN_CLIENT_USERNAME": "user",
           "BOSDYN_CLIENT_PASSWORD": "password"}
    emu = subprocess.Popen([sys.executable, "-m", "stack.cli", "sim", "spot-emulator", "--map", "bundled", "--start",
                            "COM1 Lobby", "--cert-dir", str(tmp_path / "certs"), "--info", str(info)], env=env,
                           stdout=subprocess.DEVNULL)
    run = None
    try:
        deadline = time.monotonic() + 120
        while not info.exists() and time.monotonic() < deadline:
            assert emu.poll() is None
            time.sleep(0.5)
        emu_info = json.loads(info.read_text())
        ep = free_endpoint()
        run = subprocess.Popen([sys.executable, "-m", "stack.cli", "run", "--robot", "spot", "--hostname", "127.0.0.1",
                                "--port", str(emu_info["port"]), "--ca-cert", emu_info["ca_cert"], "--start",
                                "COM1 Lobby", "--goal", "AdaComp Lab", "--checkpoint", checkpoint, "--record",
                                str(tmp_path / "bag"), "--listen", ep, "--name", "sdkbot"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        state = {}
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and state.get("state") != "active":
            r = _cli("status", "--json", "--connect", ep, "--name", "sdkbot", timeout=30)
            state = json.loads(r.stdout).get("supervisor", {}) if r.returncode == 0 else {}
            assert run.poll() is None, run.communicate()[1][-2000:]
            time.sleep(1.0)
        assert state.get("state") == "active", state
        emu.kill()  # the link drops
        emu.wait(10)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            r = _cli("status", "--json", "--connect", ep, "--name", "sdkbot", timeout=30)
            state = json.loads(r.stdout).get("supervisor", {}) if r.returncode == 0 else {}
            if state.get("state") == "stopped":
                break
            time.sleep(0.5)
        assert state.get("state") == "stopped" and "robot" in state.get("reason", ""), state
        assert state.get("velocity") == 0.0 and state.get("yaw_rate") == 0.0
        run.send_signal(signal.SIGINT)
        _, err = run.communicate(timeout=60)
        assert run.returncode == 0, err[-2000:]
    finally:
        for p in (run, emu):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
