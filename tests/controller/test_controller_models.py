"""Smoke test over every registered model, and the properties of the memory cell and layer."""

from __future__ import annotations

import pytest
import torch

from controller import build_model
from controller.checkpoint import load_checkpoint, save_checkpoint
from controller.errors import ConfigError, UnknownModelError
from controller.registry import MODELS
from core.modes import Mode

TINY = {"image_size": 32, "width": 0.125}


@pytest.mark.parametrize("name", list(MODELS))
def test_every_model_steps_saves_and_reloads(name, tmp_path):
    torch.manual_seed(0)
    model = build_model(name, "default", **TINY).eval()
    frames = torch.randn(6 * len(Mode), 1, 3, 32, 32)
    state = model.init_state(1)
    outs = []
    with torch.no_grad():
        for mode in Mode:  # a short sequence in every mode
            for t in range(6):
                y, state = model.step(frames[6 * mode + t : 6 * mode + t + 1], int(mode), state)
                assert y.shape == (1, 2)
                assert torch.isfinite(y).all()
                outs.append(y)
    save_checkpoint(tmp_path / "ck", model, name)
    again, meta = load_checkpoint(tmp_path / "ck")
    assert meta["model"] == name
    state = again.init_state(1)
    with torch.no_grad():
        for mode in Mode:
            for t in range(6):
                y, state = again.step(frames[6 * mode + t : 6 * mode + t + 1], int(mode), state)
                torch.testing.assert_close(y, outs[6 * mode + t])


@pytest.mark.parametrize("name", list(MODELS))
def test_sequence_forward_matches_steps_with_mixed_modes(name):
    torch.manual_seed(1)
    model = build_model(name, "default", **TINY).eval()
    frames = torch.randn(3, 5, 1, 3, 32, 32)
    modes = torch.tensor([[0, 0, 1, 1, 1], [2, 2, 2, 3, 3], [1, 0, 3, 2, 0]])
    with torch.no_grad():
        out, _final, mid = model(frames, modes, model.init_state(3), capture=2)
        state = model.init_state(3)
        for t in range(5):
            y, state = model.step(frames[:, t], modes[:, t], state)
            torch.testing.assert_close(out[:, t], y, rtol=1e-4, atol=1e-5)
            if t == 1:
                for a, b in zip(mid, state):
                    torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)
        # Mixed-mode batch = each sample alone with its own mode.
        for b in range(3):
            s = model.init_state(1)
            for t in range(5):
                y, s = model.step(frames[b : b + 1, t], int(modes[b, t]), s)
            torch.testing.assert_close(y, out[b : b + 1, 4], rtol=1e-4, atol=1e-5)


def test_multimodal_cells_differ_by_mode_and_shared_do_not():
    torch.manual_seed(2)
    x = torch.randn(1, 1, 3, 32, 32)
    multi = build_model("decision", "default", **TINY).eval()
    shared = build_model("decision-shared-memory", "default", head_branched=False, **TINY).eval()
    with torch.no_grad():
        a = multi.step(x, 0, multi.init_state(1))[0]
        b = multi.step(x, 1, multi.init_state(1))[0]
        c = shared.step(x, 0, shared.init_state(1))[0]
        d = shared.step(x, 1, shared.init_state(1))[0]
    assert not torch.allclose(a, b)
    torch.testing.assert_close(c, d)
    assert len(multi.backbone.memory["1"].cells) == len(Mode)
    assert len(shared.backbone.memory["1"].cells) == 1


def test_paper_config_shapes():
    model = build_model("decision", "paper")
    assert model.config.image_size == 112
    assert model.backbone.map_shapes == [(128, 28, 28), (192, 14, 14), (256, 7, 7)]
    assert model.backbone.features == 1024
    assert model.backbone.memory["1"].cells[0].groups == 32


def test_variational_dropout_masks_are_per_sequence():
    torch.manual_seed(3)
    model = build_model("decision", "default", **TINY).train()
    layer = model.backbone.memory["2"]
    x = torch.randn(2, 1, 3, 32, 32)
    model.begin_sequence()
    state = model.init_state(2)
    _, state = model.step(x, 0, state)
    m1 = layer._mask_x.clone()
    _, state = model.step(x, 0, state)
    assert torch.equal(m1, layer._mask_x)  # same mask within the sequence
    vals = m1.unique()
    assert vals.numel() == 2 and vals[0] == 0 and abs(float(vals[1]) - 1 / 0.7) < 1e-6
    assert m1.shape == (2, layer.channels, 1, 1)  # channel-wise
    model.begin_sequence()
    model.step(x, 0, model.init_state(2))
    assert not torch.equal(m1, layer._mask_x)  # a new sequence draws a new mask


def test_registry_errors_list_names():
    with pytest.raises(UnknownModelError, match="decision-l3"):
        build_model("decison")
    with pytest.raises(UnknownModelError, match="paper"):
        build_model("decision", "huge")
    with pytest.raises(ConfigError, match="width"):
        build_model("decision", width=0)
    with pytest.raises(ConfigError, match="valid fields"):
        build_model("decision", widht=1)


def test_the_smallest_input_the_config_accepts_builds_and_steps():
    import torch

    from controller import build_model

    model = build_model("decision", "default", image_size=16).eval()  # 1 x 1 maps at stage 3
    assert model.backbone.map_shapes[-1][1:] == (1, 1)
    out, _ = model.step(torch.zeros(1, 1, 3, 16, 16), 0, model.init_state(1))
    assert out.shape == (1, 2) and torch.isfinite(out).all()
