"""The runtime policy the stack calls: load a checkpoint, reset, step(frame, mode) -> Command.

The policy holds the recurrent state (batch 1), resizes frames of any size to the model
input, and returns commands in physical units clamped to the checkpoint's limits.

Runtimes: "torch" (eager; bf16 weights + channels-last for models of >= 10M parameters where
the CPU has AMX, unless bf16="off"), "onnx" (ONNX Runtime over graphs exported into `<checkpoint>/onnx/`), "auto"
(the runtime `export` measured faster, recorded in `onnx/runtime.json`; torch without it,
and always torch for MC dropout).
Memory at a mode switch (`on_mode_switch`): "reset" (default) zeroes the state when the mode
changes, as in training where sequences are split at mode changes; "keep" carries the state
into the new mode's cells (the paper's c_t = g_{m_t}(o_t, c_{t-1}) across a switch).
MC dropout (`mc_samples=K > 1`): K streams with their own dropout masks run as one batch;
the command is their mean and velocity_std / yaw_rate_std their spread.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from controller.config import CommandLimits, cpu_has_amx
from controller.errors import CheckpointError, ConfigError, PolicyInputError
from controller.onnx_runner import OnnxRunner
from controller.preprocess import normalize, resize_uint8, to_unit
from core.modes import Mode

log = logging.getLogger(__name__)

RUNTIMES = ("auto", "torch", "onnx")
MODE_SWITCH = ("reset", "keep")
BF16_MIN_PARAMS = 10_000_000
"""bf16="auto" casts weights to bf16 only for models this large: measured here, bf16 + channels-last made
the paper-size decision 2.7x faster but the default (3M parameters) 0.7x as fast (per-op overhead)."""


@dataclass(frozen=True)
class Command:
    """A controller command: velocity m/s, yaw rate rad/s, and their MC-dropout spread (0 without)."""

    velocity: float
    yaw_rate: float
    velocity_std: float = 0.0
    yaw_rate_std: float = 0.0


class _TorchRunner:
    """Eager torch stepping with the state held here; K parallel streams for MC dropout."""

    def __init__(self, model: torch.nn.Module, streams: int, bf16: bool) -> None:
        self.model = model.eval()
        self.streams = streams
        self.dtype = torch.bfloat16 if bf16 else torch.float32
        if bf16:
            self.model = self.model.to(torch.bfloat16).to(memory_format=torch.channels_last)
        if streams > 1:
            self.model.set_mc_dropout(True)
        self.state: list[torch.Tensor] = []
        self.reset()

    def reset(self) -> None:
        self.model.begin_sequence()
        self.state = self.model.init_state(self.streams, dtype=self.dtype)

    @torch.inference_mode()
    def step(self, frames: np.ndarray, mode: int) -> np.ndarray:
        x = torch.from_numpy(frames).to(self.dtype)
        if self.streams > 1:
            x = x.expand(self.streams, *x.shape[1:])
        out, self.state = self.model.step(x, mode, self.state)
        return out.float().numpy()


class Policy:
    """Batch-1 streaming controller. Use `Policy.load(path)`; then `reset()` and `step(frame, mode)`."""

    def __init__(
        self,
        runner: Any,
        *,
        name: str,
        model_config: Any,
        limits: CommandLimits,
        step_hz: float,
        runtime: str,
        on_mode_switch: str,
        mc_samples: int,
    ) -> None:
        self._runner = runner
        self.name = name
        self.model_config = model_config
        self.limits = limits
        self.step_hz = step_hz
        """The rate training stepped the model at (fps / stride): step the policy at this rate."""
        self.runtime = runtime
        self.on_mode_switch = on_mode_switch
        self.mc_samples = mc_samples
        self._last_mode: int | None = None

    @classmethod
    def load(
        cls,
        path: str | Path,
        runtime: str = "auto",
        *,
        mc_samples: int = 0,
        on_mode_switch: str = "reset",
        bf16: str = "auto",
        threads: int | None = 1,
        limits: CommandLimits | None = None,
    ) -> Policy:
        """Load a checkpoint directory (`model.pt` + `config.json`, optionally `onnx/`).

        runtime: auto | torch | onnx; mc_samples: K > 1 enables MC dropout (torch only);
        bf16: auto | on | off (torch weights in bf16 + channels-last); threads: torch / ONNX
        Runtime threads (None leaves torch's setting alone); limits: override the checkpoint's.
        """
        from controller.checkpoint import load_checkpoint

        if runtime not in RUNTIMES:
            raise ConfigError(f"runtime={runtime!r}: expected one of {RUNTIMES}")
        if on_mode_switch not in MODE_SWITCH:
            raise ConfigError(f"on_mode_switch={on_mode_switch!r}: expected one of {MODE_SWITCH}")
        if bf16 not in ("auto", "on", "off"):
            raise ConfigError(f"bf16={bf16!r}: expected auto, on or off")
        if mc_samples < 0 or mc_samples == 1:
            raise ConfigError(f"mc_samples={mc_samples}: expected 0 (off) or K >= 2")
        d = Path(path)
        d = d.parent if d.is_file() else d
        model, meta = load_checkpoint(d)
        onnx_dir = d / "onnx"
        if runtime == "auto":
            runtime = "torch"
            rec = onnx_dir / "runtime.json"
            if mc_samples == 0 and rec.is_file():
                try:
                    runtime = json.loads(rec.read_text()).get("fastest", "torch")
                except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
                    raise CheckpointError(f"{rec}: not a runtime record; re-run `decision-nav controller export {d}`") from None
                if runtime not in ("torch", "onnx"):
                    raise CheckpointError(f"{rec}: fastest={runtime!r}: expected torch or onnx; re-run the export")
            elif mc_samples == 0:
                log.info(
                    "%s has no ONNX export; using torch (run `decision-nav controller export %s` to let "
                    "runtime 'auto' pick the faster of torch and ONNX Runtime)",
                    d,
                    d,
                )
        if runtime == "onnx" and mc_samples:
            raise ConfigError("MC dropout (mc_samples > 1) needs runtime='torch'")
        lim = limits or CommandLimits.from_dict(meta.get("limits", {}))
        if runtime == "onnx":
            runner: Any = OnnxRunner(onnx_dir, threads or 1)
        else:
            if threads is not None:
                torch.set_num_threads(threads)
            big = sum(p.numel() for p in model.parameters()) >= BF16_MIN_PARAMS
            use_bf16 = bf16 == "on" or (bf16 == "auto" and big and cpu_has_amx())
            runner = _TorchRunner(model, max(1, mc_samples), use_bf16)
        step_hz = float(meta.get("data", {}).get("step_hz", 7.5))
        return cls(
            runner,
            name=meta["model"],
            model_config=model.config,
            limits=lim,
            step_hz=step_hz,
            runtime=runtime,
            on_mode_switch=on_mode_switch,
            mc_samples=mc_samples,
        )

    def reset(self) -> None:
        """Start a new run: zero the memory (and draw new MC-dropout masks)."""
        self._runner.reset()
        self._last_mode = None

    def _frames(self, frame: Any) -> np.ndarray:
        views = self.model_config.views
        if not isinstance(frame, np.ndarray):
            raise PolicyInputError(f"frame must be a numpy array, got {type(frame).__name__}")
        want = "(H, W, 3)" if views == 1 else f"({views}, H, W, 3)"
        nd = 3 if views == 1 else 4
        if (
            frame.ndim != nd
            or frame.shape[-1] != 3
            or (views > 1 and frame.shape[0] != views)
            or min(frame.shape[-3:-1]) < 1
        ):
            raise PolicyInputError(f"frame must be {want} RGB, got shape {frame.shape}")
        if frame.dtype == np.uint8:
            img = frame
        elif np.issubdtype(frame.dtype, np.floating):
            if not np.isfinite(frame).all():
                raise PolicyInputError("frame holds NaN or inf values")
            if frame.min() < 0 or frame.max() > 1:
                raise PolicyInputError(f"float frames must be in [0, 1], got [{frame.min():.3g}, {frame.max():.3g}]")
            img = np.rint(frame * 255).astype(np.uint8)
        else:
            raise PolicyInputError(f"frame dtype must be uint8 (or float in [0, 1]), got {frame.dtype}")
        img = img.reshape(-1, *img.shape[-3:])
        x = normalize(to_unit(torch.from_numpy(resize_uint8(img, self.model_config.image_size))))
        return x.unsqueeze(0).numpy()  # (1, V, 3, S, S)

    def _mode(self, mode: Any) -> int:
        try:
            m = Mode.parse(mode.item() if isinstance(mode, np.integer) else mode)
        except ValueError as err:
            raise PolicyInputError(str(err)) from None
        if int(m) >= self.model_config.num_modes:
            raise PolicyInputError(
                f"mode {m.label} ({int(m)}) is beyond this model's num_modes={self.model_config.num_modes}"
            )
        return int(m)

    def step(self, frame: np.ndarray, mode: Mode | int | str) -> Command:
        """One control step: frame (H, W, 3) uint8 of any size (or float in [0, 1]) and the current mode."""
        x = self._frames(frame)
        m = self._mode(mode)
        if self._last_mode is not None and m != self._last_mode and self.on_mode_switch == "reset":
            self._runner.reset()
        self._last_mode = m
        out = self._runner.step(x, m).astype(np.float64)
        out[:, 0] *= self.limits.velocity_scale
        out[:, 1] *= self.limits.yaw_rate_scale
        mean = out.mean(0)
        std = out.std(0) if out.shape[0] > 1 else np.zeros(2)
        lim = self.limits
        return Command(
            float(np.clip(mean[0], lim.velocity_min, lim.velocity_max)),
            float(np.clip(mean[1], lim.yaw_rate_min, lim.yaw_rate_max)),
            float(std[0]),
            float(std[1]),
        )
