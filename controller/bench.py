"""`decision-nav bench controller`: batch-1 streaming speed of every registered model and training speed.

For every (model, config in paper/default, runtime in torch/torch-bf16/onnx): steps/s, median
and p99 latency over `steps` steps in one mode, at `threads` torch / ONNX Runtime threads.
"torch" is fp32 eager, "torch-bf16" bf16 weights + channels-last (the policy's torch runtime on
a CPU with AMX), "onnx" ONNX Runtime over the exported mode-0 graph. Then the training throughput
of the default `decision` (L=35 unless asked otherwise, one mode per batch) under each set-up asked
for (controller.bench_train: TBPTT(k1, k2), batch, threads, processes), with its ratio to the first:
exact TBPTT(k1, k2) re-runs each step about k2 / k1 times. Every record names the CPU and its flags.
"""

from __future__ import annotations

import logging
import os
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from controller.bench_train import Setup, bench_setup
from controller.config import cpu_facts
from controller.registry import CONFIG_NAMES, MODELS, build_model

log = logging.getLogger(__name__)

RUNTIMES = ("torch", "torch-bf16", "onnx")


def _latencies(step, steps: int) -> list[float]:
    for _ in range(min(5, steps)):
        step()
    lat = []
    for _ in range(steps):
        t0 = time.perf_counter()
        step()
        lat.append(time.perf_counter() - t0)
    return lat


def _record(model: str, config: str, runtime: str, lat: list[float], **extra: Any) -> dict[str, Any]:
    a = np.asarray(lat)
    p50 = float(np.median(a))
    return {
        "model": model,
        "config": config,
        "runtime": runtime,
        "hz": round(1.0 / p50, 1),
        "p50_ms": round(p50 * 1e3, 3),
        "p99_ms": round(float(np.percentile(a, 99)) * 1e3, 3),
        **extra,
    }


def bench_streaming(
    name: str, config: str, runtime: str, steps: int, threads: int, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One streaming record: batch-1 `step` of a freshly initialized model in mode 0."""
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = build_model(name, config, **(overrides or {})).eval()
    cfg = model.config
    params = round(sum(p.numel() for p in model.parameters()) / 1e6, 3)
    x = torch.randn(1, cfg.views, 3, cfg.image_size, cfg.image_size)
    extra = {"threads": threads, "steps": steps, "params_m": params, "image_size": cfg.image_size, "width": cfg.width}
    if runtime == "onnx":
        from controller.onnx_runner import OnnxRunner

        with tempfile.TemporaryDirectory() as d:
            _export_one(model, Path(d))
            runner = OnnxRunner(d, threads)
            xn = x.numpy()
            lat = _latencies(lambda: runner.step(xn, 0), steps)
        return _record(name, config, runtime, lat, **extra)
    dtype = torch.float32
    if runtime == "torch-bf16":
        dtype = torch.bfloat16
        model = model.to(dtype).to(memory_format=torch.channels_last)
        x = x.to(dtype)
    box = {"s": model.init_state(1, dtype=dtype)}

    def step() -> None:
        with torch.inference_mode():
            _, box["s"] = model.step(x, 0, box["s"])

    return _record(name, config, runtime, _latencies(step, steps), **extra)


def _export_one(model: torch.nn.Module, d: Path) -> None:
    """Export only the mode-0 graph (all mode graphs cost the same) in the layout OnnxRunner reads."""
    import json
    import warnings

    from controller.export import _StepGraph

    s = model.config.image_size
    x = torch.zeros(1, model.config.views, 3, s, s)
    state = model.init_state(1)
    n = len(state)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        logging.getLogger("torch.onnx").setLevel(logging.ERROR)
        prog = torch.onnx.export(
            _StepGraph(model, 0),
            (x, *state),
            dynamo=True,
            verbose=False,
            input_names=["frames"] + [f"state_{i}" for i in range(n)],
            output_names=["out"] + [f"state_{i}_out" for i in range(n)],
        )
    prog.save(str(d / "mode_0.onnx"))
    (d / "graphs.json").write_text(
        json.dumps({"graphs": ["mode_0.onnx"], "state": [list(sh) for sh in model.state_shapes(1)]})
    )


def run_bench(
    models: Iterable[str] | None = None,
    configs: Iterable[str] = CONFIG_NAMES,
    runtimes: Iterable[str] = RUNTIMES,
    steps: dict[str, int] | None = None,
    threads: int = 1,
    train: bool = True,
    train_kwargs: dict[str, Any] | None = None,
    overrides: dict[str, Any] | None = None,
    progress: bool = True,
    setups: Iterable[Setup] = (Setup(5, 10),),
) -> list[dict[str, Any]]:
    """All records: streaming for every (model, config, runtime), then one training record per
    set-up (controller.bench_train; `train_kwargs`: seq_len, batches)."""
    steps = steps or {"paper": 50, "default": 200}
    load0 = os.getloadavg()[0]
    jobs = [(m, c, r) for m in (models or MODELS) for c in configs for r in runtimes]
    records = []
    for m, c, r in tqdm(jobs, desc="bench controller", unit="run", disable=not progress):
        rec = bench_streaming(m, c, r, steps.get(c, 50), threads, overrides)
        rec["load_avg_1min"] = round(os.getloadavg()[0], 2)
        records.append(rec)
    if train:
        for setup in setups:
            rec = bench_setup(setup, overrides=overrides, **(train_kwargs or {}))
            rec["load_avg_1min"] = round(os.getloadavg()[0], 2)
            facts = cpu_facts()
            rec["cpu"], rec["cpu_flags"] = facts["cpu"], facts["cpu_flags"]
            records.append(rec)
    log.info("load average %.2f at start, %.2f at end", load0, os.getloadavg()[0])
    torch.set_num_threads(threads)
    return records


def ratios(records: list[dict[str, Any]]) -> list[str]:
    """DECISION's throughput against CNN-LSTM and CNN (ResNet-50), per config and runtime (same run)."""
    hz = {(r["model"], r["config"], r["runtime"]): r["hz"] for r in records if "hz" in r}
    lines = []
    for (m, c, rt), v in sorted(hz.items()):
        if m != "decision":
            continue
        for other in ("cnn-lstm", "cnn"):
            if (other, c, rt) in hz:
                lines.append(
                    f"{c}/{rt}: decision {v:.1f} Hz = {v / hz[(other, c, rt)]:.2f} x {other} "
                    f"({hz[(other, c, rt)]:.1f} Hz)"
                )
    train = [r for r in records if "train_frames_per_s" in r]
    for r in train[1:]:
        b = train[0]
        lines.append(
            f"training {r['setup']}: {r['train_frames_per_s']} frames/s = "
            f"{r['train_frames_per_s'] / b['train_frames_per_s']:.2f} x {b['setup']} "
            f"({b['train_frames_per_s']} frames/s); updates/s {r['updates_per_s']} = "
            f"{r['updates_per_s'] / max(b['updates_per_s'], 1e-9):.2f} x"
        )
    return lines


def render_markdown(records: list[dict[str, Any]], command: str) -> str:
    """A table of the records, the ratios and the conditions."""
    facts = cpu_facts()
    out = [
        "# Controller benchmark",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {facts['cpu']} ({', '.join(facts['cpu_flags']) or 'no AVX/AMX flags'}), {facts['cores']} cores, shared with other jobs (numbers are noisy; "
        "compare ratios from the same run; `load avg` is the 1-minute load average after each run). "
        "torch threads / ONNX Runtime intra-op threads as listed.",
        "",
    ]
    if any("hz" in r for r in records):
        out += [
            "| model | config | runtime | Hz | p50 ms | p99 ms | params M | threads | load avg |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
    for r in records:
        if "hz" in r:
            out.append(
                f"| {r['model']} | {r['config']} | {r['runtime']} | {r['hz']} | {r['p50_ms']} | "
                f"{r['p99_ms']} | {r['params_m']} | {r['threads']} | {r.get('load_avg_1min', '')} |"
            )
    out += ["", "Ratios (same run):", ""] + [f"- {x}" for x in ratios(records)]
    train = [r for r in records if "train_frames_per_s" in r]
    if train:
        out += [
            "",
            f"Training of the default decision (L = {train[0]['seq_len']}, synthetic one-mode batches; frames/s "
            "and updates/s of the whole job):",
            "",
            "| TBPTT (k1, k2) | batch | threads x processes | bf16 | frames/s | updates/s | CPU s | load avg |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in train:
            out.append(
                f"| ({r['k1']}, {r['k2']}) | {r['batch_size']} | {r['threads']} x {r['processes']} | "
                f"{r['bf16_autocast']} | {r['train_frames_per_s']} | {r['updates_per_s']} | {r['cpu_s']} | "
                f"{r.get('load_avg_1min', '?')} |"
            )
    return "\n".join(out) + "\n"
