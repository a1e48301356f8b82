"""The runtime policy: load/reset/step, units and limits, mode switches, MC dropout, bad input, ONNX parity."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from controller import Command, Policy, build_model
from controller.checkpoint import save_checkpoint
from controller.config import CommandLimits
from controller.errors import ConfigError, PolicyInputError
from controller.export import export_checkpoint
from core.modes import Mode

TINY = {"image_size": 32, "width": 0.125}
ONNX_TOL = 1e-3  # m/s and rad/s: ONNX Runtime vs fp32 torch over 100 steps (seen: 4e-4)


def _frames(n: int, seed: int = 0, size: tuple[int, int] = (48, 64)) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (*size, 3), dtype=np.uint8) for _ in range(n)]


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    model = build_model("decision", "default", **TINY)
    with torch.no_grad():  # make outputs non-trivial
        for p in model.head.parameters():
            p.mul_(3.0)
    d = tmp_path_factory.mktemp("ck") / "decision"
    save_checkpoint(d, model, "decision", CommandLimits(velocity_scale=1.2), {"step_hz": 7.5})
    return d


def test_policy_steps_in_physical_units_within_limits(checkpoint):
    pol = Policy.load(checkpoint, runtime="torch", bf16="off")
    assert pol.step_hz == 7.5 and pol.runtime == "torch"
    pol.reset()
    cmds = [pol.step(f, m) for f, m in zip(_frames(12), ["go-forward", 1, Mode.TURN_RIGHT] * 4)]
    assert all(isinstance(c, Command) and c.velocity_std == 0 for c in cmds)
    assert all(-0.5 <= c.velocity <= 1.2 and -1 <= c.yaw_rate <= 1 for c in cmds)
    tight = Policy.load(
        checkpoint,
        runtime="torch",
        bf16="off",
        limits=CommandLimits(velocity_min=0.0, velocity_max=0.01, yaw_rate_min=-0.01, yaw_rate_max=0.01),
    )
    c = tight.step(_frames(1)[0], 0)
    assert 0.0 <= c.velocity <= 0.01 and abs(c.yaw_rate) <= 0.01


def test_reset_restarts_the_memory_and_mode_switch_option(checkpoint):
    frames = _frames(8, seed=1)
    pol = Policy.load(checkpoint, runtime="torch", bf16="off")
    first = [pol.step(f, 0) for f in frames]
    pol.reset()
    again = [pol.step(f, 0) for f in frames]
    assert first == again
    reset = Policy.load(checkpoint, runtime="torch", bf16="off", on_mode_switch="reset")
    keep = Policy.load(checkpoint, runtime="torch", bf16="off", on_mode_switch="keep")
    fresh = Policy.load(checkpoint, runtime="torch", bf16="off")
    for f in frames[:5]:
        reset.step(f, 0)
        keep.step(f, 0)
    a, b, c = reset.step(frames[5], 1), keep.step(frames[5], 1), fresh.step(frames[5], 1)
    assert a == c  # reset: as if the run started at the switch
    assert a != b  # keep: the go-forward history flows into the turn-left cells


def test_mc_dropout_returns_mean_and_spread(checkpoint):
    pol = Policy.load(checkpoint, runtime="torch", bf16="off", mc_samples=8)
    cmds = [pol.step(f, 0) for f in _frames(4, seed=2)]
    assert all(c.velocity_std > 0 or c.yaw_rate_std > 0 for c in cmds)
    with pytest.raises(ConfigError, match="torch"):
        Policy.load(checkpoint, runtime="onnx", mc_samples=8)
    with pytest.raises(ConfigError, match="mc_samples"):
        Policy.load(checkpoint, mc_samples=1)


@pytest.mark.parametrize(
    ("frame", "mode", "match"),
    [
        (np.zeros((32, 32), np.uint8), 0, "shape"),
        (np.zeros((32, 32, 4), np.uint8), 0, "shape"),
        (np.zeros((32, 32, 3), np.int32), 0, "dtype"),
        (np.full((32, 32, 3), np.nan, np.float32), 0, "NaN"),
        (np.full((32, 32, 3), 2.0, np.float32), 0, r"\[0, 1\]"),
        ([[0]], 0, "numpy array"),
        (np.zeros((32, 32, 3), np.uint8), "fly", "unknown mode"),
        (np.zeros((32, 32, 3), np.uint8), 7, "unknown mode"),
    ],
)
def test_bad_step_input_raises_a_clear_error(checkpoint, frame, mode, match):
    pol = Policy.load(checkpoint, runtime="torch", bf16="off")
    with pytest.raises(PolicyInputError, match=match):
        pol.step(frame, mode)


def test_onnx_policy_matches_torch_over_100_steps(checkpoint):
    rec = export_checkpoint(checkpoint, steps=5)
    assert rec["fastest"] in ("torch", "onnx")
    assert json.loads((checkpoint / "onnx" / "runtime.json").read_text())["fastest"] == rec["fastest"]
    assert len(list((checkpoint / "onnx").glob("mode_*.onnx"))) == len(Mode)
    pt = Policy.load(checkpoint, runtime="torch", bf16="off")
    ox = Policy.load(checkpoint, runtime="onnx")
    assert Policy.load(checkpoint).runtime == rec["fastest"]
    modes = [0] * 30 + [1] * 20 + [2] * 20 + [3] * 15 + [0] * 15
    worst = 0.0
    for f, m in zip(_frames(100, seed=3, size=(40, 40)), modes):
        a, b = pt.step(f, m), ox.step(f, m)
        worst = max(worst, abs(a.velocity - b.velocity), abs(a.yaw_rate - b.yaw_rate))
    assert worst < ONNX_TOL, worst
