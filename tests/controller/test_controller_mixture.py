"""The mixture steering head (ModelConfig.steer_components): layout, loss, warm start, what it learns, export."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from controller import Policy, build_model
from controller.checkpoint import save_checkpoint
from controller.errors import ConfigError
from controller.tbptt import aux_sse, masked_mse, mixture_sse, tbptt_batch
from controller.train_state import mixture_from_regression

TINY = {"image_size": 32, "width": 0.125}


def test_the_config_is_validated_and_only_decision_models_take_it():
    with pytest.raises(ConfigError, match="steer_components=0"):
        build_model("decision", "default", steer_components=0)
    with pytest.raises(ConfigError, match="steer_sigma=0"):
        build_model("decision", "default", steer_sigma=0.0)
    with pytest.raises(ConfigError, match="steer_components=2: CnnLstm has no mixture steering head"):
        build_model("cnn-lstm", "default", steer_components=2, **TINY)


@pytest.mark.parametrize("branched", [False, True])
def test_training_outputs_hold_the_components_and_the_command_takes_the_likeliest(branched):
    torch.manual_seed(0)
    model = build_model("decision", "default", steer_components=3, aux_outputs=2, head_branched=branched,
                        **TINY).eval()
    frames, modes = torch.randn(2, 4, 1, 3, 32, 32), torch.tensor([[0, 0, 1, 1], [3, 2, 2, 0]])
    with torch.no_grad():
        out, _, _ = model(frames, modes, model.init_state(2))
        assert out.shape == (2, 4, 2 + 6 + 2)
        mu, logits = out[..., 2:5], out[..., 5:8]
        pick = logits.argmax(-1, keepdim=True)
        torch.testing.assert_close(out[..., 1:2], mu.gather(-1, pick))
        state = model.init_state(2)
        for t in range(4):  # the run-time step gives the same command
            y, state = model.step(frames[:, t], modes[:, t], state)
            assert y.shape == (2, 2)
            torch.testing.assert_close(y, out[:, t, :2], rtol=1e-4, atol=1e-5)
    labels = torch.full((2, 4, 2), float("nan"))
    s, n = aux_sse(out, labels, torch.ones(2, 4), start=8)
    assert float(n) == 0 and float(s) == 0


def test_one_component_is_the_squared_error_and_the_loss_scores_the_nearer_component():
    torch.manual_seed(1)
    pred, target, w = torch.randn(3, 5, 4), torch.randn(3, 5, 2), torch.rand(3, 5)
    pred[..., 2] = pred[..., 1]  # k = 1: command, yaw rate, logit
    s1, n1 = mixture_sse(pred, target, w, 1, 0.15)
    s0, n0 = masked_mse(pred, target, w)
    torch.testing.assert_close(s1, s0)
    assert float(n1) == float(n0)
    # two components at -0.8 and +0.8: a label at +0.8 costs little when the logits favour either,
    # and nothing more than the squared error to the far one
    two = torch.tensor([[[0.5, 0.0, -0.8, 0.8, 0.0, 0.0]]])
    label = torch.tensor([[[0.5, 0.8]]])
    s, _ = mixture_sse(two, label, torch.ones(1, 1), 2, 0.15)
    assert float(s) < 0.03 and float(s) < float(masked_mse(two[..., :2], label, torch.ones(1, 1))[0])


def test_warm_start_from_a_regressing_head_keeps_its_velocity_and_yaw_rate():
    torch.manual_seed(2)
    reg = build_model("decision", "default", **TINY).eval()
    mix = build_model("decision", "default", steer_components=2, **TINY).eval()
    mix.load_state_dict(mixture_from_regression(reg.state_dict(), 2, 0.15))
    frames = torch.randn(1, 1, 3, 32, 32)
    with torch.no_grad():
        a, _ = reg.step(frames, 0, reg.init_state(1))
        raw = mix.head.raw(mix.backbone.suffix(*mix.backbone.prefix(frames.flatten(0, 1)), 0,
                                               mix.init_state(1))[0], 0)
    torch.testing.assert_close(raw[:, 0], a[:, 0])
    torch.testing.assert_close(raw[:, 1:3], a[:, 1:2] + torch.tensor([[-0.075, 0.075]]))
    assert torch.all(raw[:, 3:] == 0)


def _train_on_two_swerves(components: int, updates: int = 150) -> float:
    """Train a tiny decision model on frames that never tell left from right, labelled +-0.8 at random;
    the mean |yaw rate| of its commands on new frames."""
    torch.manual_seed(3)
    rng = np.random.default_rng(3)
    model = build_model("decision", "default", steer_components=components, image_size=16, width=0.125,
                        dropout=0.0, head_dropout=0.0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)

    def step():
        opt.step()
        opt.zero_grad()

    model.train()
    for _ in range(updates):
        frames = torch.rand(8, 4, 1, 3, 16, 16)
        sign = torch.tensor(rng.choice([-1.0, 1.0], size=(8, 1)), dtype=torch.float32).expand(8, 4)
        targets = torch.stack([torch.full((8, 4), 0.5), 0.8 * sign], dim=-1)
        tbptt_batch(model, frames, torch.zeros(8, 4, dtype=torch.long), targets, torch.ones(8, 4), 4, 4, step)
    model.eval()
    with torch.no_grad():
        out, _, _ = model(torch.rand(16, 4, 1, 3, 16, 16), torch.zeros(16, 4, dtype=torch.long),
                          model.init_state(16))
    return float(out[..., 1].abs().mean())


def test_a_mixture_commits_to_a_swerve_where_a_regressor_averages_two():
    """The blindspot learner's failure in small (lab notebook, section 24): where the camera cannot tell
    which way the expert swerved, regression predicts the mean of both swerves, no swerve."""
    assert _train_on_two_swerves(1) < 0.3
    assert _train_on_two_swerves(2) > 0.6


def test_a_mixture_policy_exports_to_onnx_and_matches_torch(tmp_path):
    from controller.export import export_checkpoint

    torch.manual_seed(4)
    model = build_model("decision", "default", steer_components=2, **TINY)
    with torch.no_grad():
        for p in model.head.parameters():
            p.mul_(3.0)
    save_checkpoint(tmp_path / "ck", model, "decision")
    export_checkpoint(tmp_path / "ck", steps=2)
    pt, ox = Policy.load(tmp_path / "ck", runtime="torch", bf16="off"), Policy.load(tmp_path / "ck", runtime="onnx")
    rng = np.random.default_rng(4)
    worst = 0.0
    for t in range(20):
        f = rng.integers(0, 256, (40, 40, 3), dtype=np.uint8)
        a, b = pt.step(f, t % 4), ox.step(f, t % 4)
        worst = max(worst, abs(a.velocity - b.velocity), abs(a.yaw_rate - b.yaw_rate))
    assert worst < 1e-3, worst


def test_a_training_run_warm_starts_a_mixture_from_a_regressing_checkpoint(make_dataset, tmp_path):
    import csv

    from controller.checkpoint import load_checkpoint
    from controller.dataset import DatasetConfig
    from controller.train import TrainConfig, train

    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    ds = DatasetConfig(seq_len=10, k1=5, k2=10, min_seq_len=5, val_fraction=0.34)
    plain = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=ds)
    train("decision", data, tmp_path / "plain", plain, model_overrides=TINY, progress=False)
    cfg = TrainConfig(epochs=2, batch_size=8, threads=1, dataset=ds, init_from=str(tmp_path / "plain" / "best"))
    res = train("decision", data, tmp_path / "mix", cfg, model_overrides={**TINY, "steer_components": 2},
                progress=False)
    assert np.isfinite(res.train_loss) and res.val_loss is not None and np.isfinite(res.val_loss)
    rows = list(csv.DictReader((tmp_path / "mix" / "losses.csv").open()))
    assert len(rows) == 2
    model, _ = load_checkpoint(tmp_path / "mix" / "best")
    assert model.config.steer_components == 2 and model.head.fc2[0].out_features == 5
    out, _ = model.eval().step(torch.zeros(2, 1, 3, 32, 32), 0, model.init_state(2))
    assert out.shape == (2, 2)
    # back from a mixture to one yaw rate is refused, naming what may differ
    from controller.errors import CheckpointError

    back = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=ds, init_from=str(tmp_path / "mix" / "best"))
    with pytest.raises(CheckpointError, match="steer_components from 1 to more"):
        train("decision", data, tmp_path / "back", back, model_overrides=TINY, progress=False)
