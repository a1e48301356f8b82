"""ONNX export (torch.onnx.export with dynamo=True) and the ONNX Runtime step runner.

One graph per mode (`onnx/mode_<k>.onnx`; one `onnx/mode_all.onnx` when the model ignores
the mode): the mode picks the cell inside the graph at export time, so the graph has no
control flow and no weight gathering. Each graph is batch 1 with the recurrent state as
explicit inputs `state_<i>` and outputs `state_<i>_out`; input `frames` is (1, V, 3, S, S)
normalized float32, output `out` is (1, 2) (scaled velocity, yaw rate).
"""

from __future__ import annotations

import json
import logging
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from controller.base import ControllerNet
from controller.policy import Policy

log = logging.getLogger(__name__)


def mode_dependent(model: ControllerNet) -> bool:
    """Whether the model's output depends on the mode (multimodal cells or branched head)."""
    cfg = model.config
    cells = cfg.multimodal and bool(cfg.memory_layers) and cfg.backbone == "decision" and cfg.lstm_layers == 0
    return cfg.num_modes > 1 and (cells or cfg.head_branched)


class _StepGraph(nn.Module):
    def __init__(self, model: ControllerNet, mode: int) -> None:
        super().__init__()
        self.model = model
        self.mode = mode

    def forward(self, frames: Tensor, *state: Tensor) -> tuple[Tensor, ...]:
        out, new = self.model.step(frames, self.mode, list(state))
        return (out, *new)


def graph_names(model: ControllerNet) -> list[str]:
    """The file names of the exported graphs, indexed by mode (one shared name when mode-independent)."""
    if mode_dependent(model):
        return [f"mode_{k}.onnx" for k in range(model.config.num_modes)]
    return ["mode_all.onnx"]


def export_onnx(model: ControllerNet, directory: str | Path) -> list[Path]:
    """Export the batch-1 step graphs of `model` (eval mode, fp32) into `directory`; returns the files."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    model = model.eval().float()
    s = model.config.image_size
    x = torch.zeros(1, model.config.views, 3, s, s)
    state = model.init_state(1)
    n = len(state)
    paths = []
    for mode, fname in enumerate(graph_names(model)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            logging.getLogger("torch.onnx").setLevel(logging.ERROR)
            prog = torch.onnx.export(
                _StepGraph(model, mode),
                (x, *state),
                dynamo=True,
                verbose=False,
                input_names=["frames"] + [f"state_{i}" for i in range(n)],
                output_names=["out"] + [f"state_{i}_out" for i in range(n)],
            )
        prog.save(str(d / fname))
        strip_debug_metadata(d / fname)
        paths.append(d / fname)
    (d / "graphs.json").write_text(
        json.dumps(
            {
                "graphs": [p.name for p in paths],
                "state": [list(sh) for sh in model.state_shapes(1)],
                "image_size": s,
                "views": model.config.views,
            },
            indent=2,
        )
    )
    log.info("exported %d ONNX graph(s) to %s", len(paths), d)
    return paths


def strip_debug_metadata(path: str | Path) -> None:
    """Drop the exporter's per-node debug metadata (Python stack traces with this machine's paths,
    FX node dumps) from an ONNX file; the graph and weights are unchanged."""
    import onnx

    m = onnx.load(str(path))
    for node in m.graph.node:
        keep = [(p.key, p.value) for p in node.metadata_props if not p.key.startswith("pkg.torch.onnx.")]
        del node.metadata_props[:]
        for key, value in keep:
            node.metadata_props.add(key=key, value=value)
    onnx.save(m, str(path))


def time_runner(step, frames: np.ndarray, mode: int, steps: int) -> list[float]:
    """Per-step latencies (s) of `step(frames, mode)` after 5 warm-up steps (monotonic clock)."""
    import time

    for _ in range(5):
        step(frames, mode)
    lat = []
    for _ in range(steps):
        t0 = time.perf_counter()
        step(frames, mode)
        lat.append(time.perf_counter() - t0)
    return lat


def export_checkpoint(directory: str | Path, steps: int = 100, threads: int = 1) -> dict:
    """Export a checkpoint's graphs into `<dir>/onnx/`, time both runtimes at batch 1 and record the
    faster in `onnx/runtime.json` (what `Policy.load(runtime="auto")` uses)."""
    from controller.checkpoint import load_checkpoint

    d = Path(directory)
    model, _ = load_checkpoint(d)
    export_onnx(model, d / "onnx")
    s = model.config.image_size
    frames = np.zeros((1, model.config.views, 3, s, s), np.float32)
    rec: dict = {}
    for rt in ("torch", "onnx"):
        pol = Policy.load(d, runtime=rt, threads=threads)
        lat = time_runner(pol._runner.step, frames, 0, steps)
        rec[f"{rt}_hz"] = round(1.0 / float(np.median(lat)), 1)
    rec["fastest"] = "onnx" if rec["onnx_hz"] > rec["torch_hz"] else "torch"
    rec["threads"] = threads
    (d / "onnx" / "runtime.json").write_text(json.dumps(rec, indent=2))
    return rec
