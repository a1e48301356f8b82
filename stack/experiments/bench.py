"""`decision-nav bench stack`: frame-to-command latency through the bus, and whether the loop holds 15 Hz.

Set-up: this process is the camera and the supervisor side; a child process
(`python -m stack.experiments.bench --child ...`) runs the real controller node (the
`controller.Policy` runtime on an untrained model of the default config unless
`--checkpoint`). This process publishes 112x112 frames at 15 Hz and a
`go-forward` intention at 10 Hz over loopback TCP, and receives the commands
through the same decode-and-filter path the supervisor uses. Per frame:

- latency = command receipt - frame stamp (one wall clock: both processes are on this machine);
- model time = the policy's `step` time in the child (reported at exit, paired by frame stamp);
- bus overhead = latency - model time (two hops: frame out, command back, plus decode and queueing),
  also split into the frame hop (publish -> decoded at the controller) and the command hop
  (published -> decoded at the supervisor side);
- a deadline is missed when no command for a frame arrives within one frame period (66.7 ms),
  including frames the controller skipped because it was still busy;
- baseline, in the same run and processes: a raw zenoh round trip (37 KB out, 76 B echoed back,
  no encoding, no filtering), half a frame period after each frame; the machine's load shows in
  both, so the stack's own cost is the overhead minus this baseline.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from core.modes import Mode
from core.outputs import write_json
from stack.runtime import messages as m
from stack.runtime.bus import Bus, BusConfig, free_endpoint, wait_for_peers

log = logging.getLogger(__name__)
ROBOT = "bench"
PING, PONG = "decision/bench/raw/ping", "decision/bench/raw/pong"
PERIOD_S = 1.0 / 15.0


def _pct(values, q) -> float | None:
    return float(np.percentile(values, q) * 1e3) if len(values) else None


def _make_checkpoint(model: str, config: str, directory: str) -> str:
    import torch

    from controller import build_model
    from controller.checkpoint import save_checkpoint

    torch.manual_seed(0)
    net = build_model(model, config)
    net.eval()
    return str(save_checkpoint(directory, net, model))


def _child(args) -> int:
    """The controller node, until stdin closes; writes {stamp_us: [t_in, model_s, t_out]} to args.report."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from controller import Policy
    from stack.runtime.nodes.controller import ControllerCore, ControllerNode

    policy = Policy.load(args.checkpoint, runtime="auto", threads=1)
    times: dict[int, list[float]] = {}

    class Timed:
        def reset(self):
            policy.reset()

        def step(self, frame, mode):
            t0 = time.perf_counter()
            out = policy.step(frame, mode)
            times[current["stamp"]][1] = time.perf_counter() - t0
            return out

    current = {"stamp": 0}

    class TimedCore(ControllerCore):
        def on_frame(self, msg, now_wall=None):
            key = round(msg.stamp * 1e6)
            current["stamp"] = key
            times[key] = [time.time(), 0.0, 0.0]
            out = super().on_frame(msg, now_wall)
            times[key][2] = time.time()
            return out

    cfg = BusConfig(listen=(free_endpoint(),), connect=(args.connect,))
    with Bus.open(cfg, ROBOT, "bench-controller") as bus, ControllerNode(bus, TimedCore(Timed())):
        pong = bus.session.declare_publisher(PONG, express=True)
        # the baseline: raw zenoh, no encoding, no filtering: echo 76 bytes for every ping
        bus.session.declare_subscriber(PING, lambda sample: pong.put(sample.payload.to_bytes()[:76]))
        print("ready", flush=True)
        sys.stdin.read()  # the parent closes stdin when done
    Path(args.report).write_text(json.dumps({str(k): v for k, v in times.items()}))
    return 0


def run_bench(frames: int = 300, model: str = "decision", config: str = "default",
              checkpoint: str | None = None) -> dict:
    """Run the benchmark; returns the result dict (times in ms)."""
    endpoint = free_endpoint()
    with tempfile.TemporaryDirectory() as tmp:
        ckpt = checkpoint or _make_checkpoint(model, config, os.path.join(tmp, "ckpt"))
        report = os.path.join(tmp, "report.json")
        received: dict[int, float] = {}
        lock = threading.Lock()

        def on_cmd(msg: m.Command) -> None:
            t = time.time()
            with lock:
                received.setdefault(round(msg.stamp * 1e6), t)

        pongs: dict[bytes, float] = {}

        def on_pong(sample) -> None:
            pongs.setdefault(sample.payload.to_bytes()[:8], time.perf_counter())

        with Bus.open(BusConfig(listen=(endpoint,)), ROBOT, "bench") as bus:
            bus.subscribe(bus.keys.cmd("controller"), m.Command, on_cmd, max_age_s=None)
            bus.session.declare_subscriber(PONG, on_pong)
            ping = bus.session.declare_publisher(PING, express=True)
            pings: dict[bytes, float] = {}
            child = subprocess.Popen(
                [sys.executable, "-m", "stack.experiments.bench", "--child", "--connect", endpoint, "--checkpoint", ckpt,
                 "--report", report], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                env={**os.environ, "OMP_NUM_THREADS": "1"})
            try:
                if child.stdout.readline().strip() != "ready":
                    raise RuntimeError("the controller process did not start")
                pub_f = bus.publisher(bus.keys.camera_rgb)
                pub_i = bus.publisher(bus.keys.intention)
                wait_for_peers(bus, bus.keys.camera_rgb, 5.0)
                rng = np.random.default_rng(0)
                images = [rng.integers(0, 255, (112, 112, 3), dtype=np.uint8) for _ in range(8)]
                sent: list[int] = []
                warmup = 15
                next_t = time.monotonic()
                for i in range(frames + warmup):
                    if i % 2 == 0:
                        pub_i.put(m.Intention(time.time(), 0, Mode.GO_FORWARD))
                    msg = pub_f.put(m.Frame(time.time(), 0, images[i % len(images)]))
                    if i >= warmup:
                        sent.append(round(msg.stamp * 1e6))
                    next_t += PERIOD_S
                    time.sleep(max(0.0, next_t - PERIOD_S / 2 - time.monotonic()))
                    if i >= warmup:  # half a period later: the raw zenoh baseline, same payload size
                        tag = i.to_bytes(8, "little")
                        pings[tag] = time.perf_counter()
                        ping.put(tag + images[0].tobytes())
                    time.sleep(max(0.0, next_t - time.monotonic()))
                time.sleep(0.5)
            finally:
                if child.stdin:
                    child.stdin.close()
                child.wait(30)
        model_s = {int(k): v for k, v in json.loads(Path(report).read_text()).items()} if os.path.exists(report) else {}
    raw = [pongs[k] - t for k, t in pings.items() if k in pongs]
    lat, model_t, overhead, hop_in, hop_out, missed = [], [], [], [], [], 0
    for s in sent:
        t = received.get(s)
        if t is None:
            missed += 1
            continue
        latency = t - s * 1e-6
        lat.append(latency)
        if latency > PERIOD_S:
            missed += 1
        if s in model_s:
            t_in, step_s, t_out = model_s[s]
            model_t.append(step_s)
            overhead.append(latency - step_s)
            hop_in.append(t_in - s * 1e-6)
            hop_out.append(t - t_out)
    return {
        "benchmark": "stack", "frames": len(sent), "commands": len(lat), "rate_hz": 15.0,
        "model": model, "config": config, "checkpoint": checkpoint or "untrained (same architecture)",
        "latency_ms": {"p50": _pct(lat, 50), "p99": _pct(lat, 99), "max": _pct(lat, 100)},
        "model_ms": {"p50": _pct(model_t, 50), "p99": _pct(model_t, 99)},
        "bus_overhead_ms": {"p50": _pct(overhead, 50), "p99": _pct(overhead, 99), "max": _pct(overhead, 100)},
        "frame_hop_ms": {"p50": _pct(hop_in, 50), "p99": _pct(hop_in, 99)},
        "raw_zenoh_round_trip_ms": {"p50": _pct(raw, 50), "p99": _pct(raw, 99), "n": len(raw),
                                    "what": "same processes, 37 KB out / 76 B back, no encoding or filtering"},
        "command_hop_ms": {"p50": _pct(hop_out, 50), "p99": _pct(hop_out, 99)},
        "missed_deadline_fraction": missed / max(len(sent), 1),
        "targets": {"bus_overhead_p99_ms": 5.0, "missed_deadline_fraction": 0.05},
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                    "load_average_1min": round(os.getloadavg()[0], 2),
                    "note": "shared 2-core machine; other engineers' jobs ran at the same time"},
        "command": f"decision-nav bench stack --json --frames {frames} --out results/bench/stack.json",
    }


def format_result(r: dict) -> str:
    def f(x):
        return "-" if x is None else f"{x:.2f}"
    o, lat, mt = r["bus_overhead_ms"], r["latency_ms"], r["model_ms"]
    ok_o = o["p99"] is not None and o["p99"] <= r["targets"]["bus_overhead_p99_ms"]
    ok_m = r["missed_deadline_fraction"] < r["targets"]["missed_deadline_fraction"]
    return "\n".join([
        f"stack bench: {r['frames']} frames at 15 Hz, {r['commands']} commands ({r['model']}/{r['config']})",
        f"  frame -> command at supervisor: p50 {f(lat['p50'])} ms, p99 {f(lat['p99'])} ms",
        f"  model time (apart):             p50 {f(mt['p50'])} ms, p99 {f(mt['p99'])} ms",
        f"  bus overhead:                   p50 {f(o['p50'])} ms, p99 {f(o['p99'])} ms "
        f"(target <= 5 ms: {'met' if ok_o else 'NOT met'})",
        f"    frame hop p50 {f(r['frame_hop_ms']['p50'])} / p99 {f(r['frame_hop_ms']['p99'])} ms, "
        f"command hop p50 {f(r['command_hop_ms']['p50'])} / p99 {f(r['command_hop_ms']['p99'])} ms",
        f"  baseline, raw zenoh round trip (same run): p50 {f(r['raw_zenoh_round_trip_ms']['p50'])} ms, "
        f"p99 {f(r['raw_zenoh_round_trip_ms']['p99'])} ms",
        f"  missed 15 Hz deadlines: {100 * r['missed_deadline_fraction']:.1f} % "
        f"(target < 5 %: {'met' if ok_m else 'NOT met'})",
    ])


def write_result(r: dict, out: str) -> Path:
    """Write the JSON to `out` (a file, or a directory: `stack.json` in it)."""
    return write_json(r, out, "stack.json")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m stack.experiments.bench")
    p.add_argument("--child", action="store_true")
    p.add_argument("--connect")
    p.add_argument("--checkpoint")
    p.add_argument("--report")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if a.child:
        return _child(a)
    print(format_result(run_bench()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
