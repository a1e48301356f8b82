"""`decision-nav bench supervisor`: the gate's cost per control cycle, and Spot SDK command latency
through the emulator (the real bosdyn-client, gRPC + TLS on loopback, the simulator behind it).
"""

from __future__ import annotations

import os
import time

import numpy as np


def _pct(samples_s: list[float]) -> dict:
    a = np.asarray(samples_s) * 1e3
    return {
        "p50_ms": float(np.percentile(a, 50)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
        "n": len(samples_s),
    }


def bench_gate(cycles: int = 20000) -> dict:
    """One cycle = on_frame + on_pose + on_command + tick, at a simulated 20 Hz."""
    from supervisor.core import Supervisor

    sup = Supervisor()
    samples = []
    t = 0.0
    for i in range(cycles):
        t0 = time.perf_counter()
        sup.on_frame(t)
        sup.on_pose(0.9, t)
        sup.on_command("controller", 0.8 + 0.1 * np.sin(i / 50), 0.2, t, t, velocity_std=0.05)
        sup.tick(t)
        samples.append(time.perf_counter() - t0)
        t += 0.05
    return {"cycle": _pct(samples), "cycles_per_s": cycles / sum(samples)}


def bench_spot(commands: int = 300, task: str = "corridor") -> dict:
    """Latency of `SpotBackend.send_velocity` (one RobotCommand RPC) against the emulator; stutter at the
    control rate (commands at 15 Hz with 0.3 s end times: how many came after the previous one had
    ended, `SpotBackend.gaps`); and the time the emulated robot takes to stop after its last command's
    end time."""
    from supervisor.backends.spot import SpotBackend, SpotConfig
    from supervisor.emulator import EmulatorConfig, SpotEmulator

    def make_world():
        from sim.env import make_env

        env = make_env(task, seed=0)
        env.reset(seed=0)
        return env.session

    user, password = "bench", "bench-password"
    saved = {k: os.environ.get(k) for k in ("BOSDYN_CLIENT_USERNAME", "BOSDYN_CLIENT_PASSWORD")}
    os.environ["BOSDYN_CLIENT_USERNAME"], os.environ["BOSDYN_CLIENT_PASSWORD"] = user, password
    try:
        with SpotEmulator(make_world, EmulatorConfig(username=user, password=password)) as emu:
            t0 = time.perf_counter()
            backend = SpotBackend(SpotConfig("127.0.0.1", emu.port, str(emu.ca_path), camera="none"))
            backend.connect()
            connect_s = time.perf_counter() - t0
            try:
                lat = []
                for _ in range(commands):
                    t1 = time.perf_counter()
                    ok = backend.send_velocity(0.5, 0.0, 0.3)
                    lat.append(time.perf_counter() - t1)
                    if not ok:
                        raise RuntimeError(f"command refused: {backend.status().reason}")
                gaps0, sent0, period = backend.gaps, backend.sent, 1.0 / 15.0
                t_next = time.monotonic()
                for _ in range(commands):  # as the supervisor drives: 15 Hz, 0.3 s end times
                    backend.send_velocity(0.5, 0.0, 0.3)
                    t_next += period
                    time.sleep(max(0.0, t_next - time.monotonic()))
                stream = {"rate_hz": 15.0, "commands": commands, "accepted": backend.sent - sent0,
                          "gaps": backend.gaps - gaps0}
                t_last = time.time()
                backend.send_velocity(0.5, 0.0, 0.3)
                while emu.robot.applied != (0.0, 0.0) and time.time() - t_last < 2.0:
                    time.sleep(0.002)
                stop_after_s = time.time() - t_last
            finally:
                backend.close()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return {
        "connect_s": connect_s,
        "send_velocity": _pct(lat),
        "stream_15hz": stream,
        "stop_after_end_time_s": stop_after_s,
        "end_time_s": 0.3,
    }


def run(quick: bool = False) -> dict:
    """Both benchmarks; `quick` shrinks them (for tests)."""
    gate = bench_gate(2000 if quick else 20000)
    spot = bench_spot(30 if quick else 300)
    return {
        "gate": gate,
        "spot_emulator": spot,
        "note": "measured on a shared 2-core machine; the emulator's server runs in the same process",
    }
