"""The ONNX Runtime step runner of exported graphs (`onnx/graphs.json` + one graph per mode).

Its own module so that both `controller.export` (which writes the graphs) and `controller.policy`
(which steps them) import it, and neither imports the other back. onnxruntime is imported when a
runner is made.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from controller.errors import CheckpointError

ORT_LOAD_ERRORS = ("Fail", "InvalidArgument", "InvalidGraph", "InvalidProtobuf", "NoSuchFile", "NotImplemented",
                   "RuntimeException")
"""onnxruntime's exception types (in `onnxruntime.capi.onnxruntime_pybind11_state`) of a graph that cannot load."""


def _read_graphs_json(path: Path) -> dict:
    """`onnx/graphs.json` checked for structure: {"graphs": [file names in the folder], "state": [shapes]}."""
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CheckpointError(f"{path}: invalid JSON ({err}); re-run `decision-nav controller export`") from None
    ok = (
        isinstance(meta, dict)
        and isinstance(meta.get("graphs"), list) and meta["graphs"]
        and all(isinstance(g, str) and g and Path(g).name == g for g in meta["graphs"])
        and isinstance(meta.get("state"), list)
        and all(isinstance(s, list) and all(isinstance(n, int) and n >= 1 for n in s) for s in meta["state"])
    )
    if not ok:
        raise CheckpointError(f"{path}: expected {{'graphs': [file names], 'state': [shapes]}}; "
                              "re-run `decision-nav controller export`")
    return meta


class OnnxRunner:
    """Steps the exported graphs with ONNX Runtime, holding the recurrent state (batch 1)."""

    def __init__(self, directory: str | Path, threads: int = 1) -> None:
        import onnxruntime as ort

        d = Path(directory)
        meta_path = d / "graphs.json"
        if not meta_path.is_file():
            raise CheckpointError(f"{d}: no exported ONNX graphs (run `decision-nav controller export`)")
        meta = _read_graphs_json(meta_path)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        from onnxruntime.capi import onnxruntime_pybind11_state as ort_state

        load_errors = tuple(getattr(ort_state, n) for n in ORT_LOAD_ERRORS if hasattr(ort_state, n))
        self.sessions = []
        for g in meta["graphs"]:
            path = d / g
            if not path.is_file():
                raise CheckpointError(f"{meta_path}: lists {g!r}, which is missing; re-run `decision-nav controller export`")
            try:
                self.sessions.append(ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"]))
            except (*load_errors, RuntimeError, ValueError, OSError) as err:
                why = " ".join(str(err).split())[:160]
                raise CheckpointError(f"{path}: not a valid ONNX graph ({why}); re-run `decision-nav controller export`") from None
        self.shapes = [tuple(s) for s in meta["state"]]
        self.state: list[np.ndarray] = []
        self.reset()

    def reset(self) -> None:
        """Zero the recurrent state."""
        self.state = [np.zeros(s, np.float32) for s in self.shapes]

    def step(self, frames: np.ndarray, mode: int) -> np.ndarray:
        """frames (1, V, 3, S, S) float32 normalized -> (1, 2) scaled outputs."""
        sess = self.sessions[mode if len(self.sessions) > 1 else 0]
        feeds = {"frames": frames, **{f"state_{i}": s for i, s in enumerate(self.state)}}
        out = sess.run(None, feeds)
        self.state = out[1:]
        return out[0]
