"""The auxiliary head on privileged labels: the loss, the labels' loading and flip, training, errors."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch

from controller import build_model
from controller.checkpoint import load_checkpoint
from controller.dataset import DatasetConfig, aux_label_path, load_split
from controller.errors import ConfigError
from controller.sampler import assemble
from controller.tbptt import aux_sse
from controller.train import TrainConfig, train
from core.errors import DatasetError
from core.modes import Mode

TINY = {"image_size": 32, "width": 0.125}
SMALL_DS = DatasetConfig(seq_len=10, k1=5, k2=10, min_seq_len=5, val_fraction=0.34)
NAMES = np.array(["lateral", "distance"])
SIGNS = np.array([-1.0, 1.0], np.float32)


def write_labels(data, every: int = 1):
    """Labels beside every `every`-th episode: `lateral` = the episode's yaw-rate label (the frames
    encode it), `distance` = the frame index; NaN on the first 5 frames."""
    for k, ep in enumerate(sorted((data / "episodes").glob("episode_*[0-9].npz"))):
        if k % every:
            continue
        with np.load(ep) as z:
            yaw = z["actions"][:, 1]
        values = np.stack([yaw, np.arange(len(yaw), dtype=np.float32)], 1).astype(np.float32)
        values[:5] = np.nan
        np.savez(aux_label_path(ep), values=values, names=NAMES, flip_sign=SIGNS)


def test_aux_sse_counts_labelled_frames_only():
    pred = torch.zeros(1, 3, 4)
    pred[..., 2] = 1.0  # aux column 0 predicts 1 everywhere, column 1 predicts 0
    labels = torch.tensor([[[0.0, 2.0], [np.nan, 0.0], [np.nan, np.nan]]])
    s, n = aux_sse(pred, labels, torch.ones(1, 3))
    # frame 0: ((1-0)^2 + (0-2)^2) / 2 = 2.5; frame 1: only column 1, (0-0)^2 = 0; frame 2 unlabelled
    assert float(s) == pytest.approx(2.5) and float(n) == 2.0
    s, n = aux_sse(pred, labels, torch.tensor([[0.0, 1.0, 1.0]]))  # padding is not counted
    assert float(s) == 0.0 and float(n) == 1.0


def test_labels_load_beside_the_episodes_and_flip_with_the_frames(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    write_labels(data, every=2)  # episodes 0 and 2 labelled, episode 1 not
    cfg = DatasetConfig(seq_len=10, min_seq_len=5, k1=5, k2=10, val_fraction=0)
    store, _, _ = load_split(data, build_model("decision", **TINY).config, cfg, ("distance", "lateral"))
    assert store.aux.shape == (3 * 40, 2) and store.aux_flip.tolist() == [1.0, -1.0]  # in the asked order
    assert np.isnan(store.aux[40:80]).all() and np.isnan(store.aux[:5]).all()
    d = np.r_[5:40, 85:120] % 40  # the labelled frames' indices: episodes 0 and 2
    assert store.aux_scale[0] == pytest.approx(np.std(d))  # each label divided by its std
    np.testing.assert_allclose(store.aux[5:40, 0] * store.aux_scale[0], np.arange(5, 40), rtol=1e-5)
    ids = np.arange(4)
    plain = assemble(store, ids, cfg, (1.0, 1.0), torch.Generator().manual_seed(0), augment=False)
    flip = DatasetConfig(**{**cfg.to_dict(), "flip_p": 1.0, "flip_modes": [m.label for m in Mode]})  # every mode
    flipped = assemble(store, ids, flip, (1.0, 1.0), torch.Generator().manual_seed(0), augment=True)
    torch.testing.assert_close(flipped.aux[..., 0], plain.aux[..., 0], equal_nan=True)  # distance: unchanged
    torch.testing.assert_close(flipped.aux[..., 1], -plain.aux[..., 1], equal_nan=True)  # lateral: mirrored
    store, _, _ = load_split(data, build_model("decision", **TINY).config, cfg)
    assert store.aux is None  # no aux_targets, no labels read
    with pytest.raises(DatasetError, match="sim label"):
        load_split(data, build_model("decision", **TINY).config, cfg, ("door_lateral",))


def test_training_with_labels_learns_them_and_warm_starts_without_a_head(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    write_labels(data)
    plain = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS)
    train("decision", data, tmp_path / "plain", plain, model_overrides=TINY, progress=False)
    cfg = TrainConfig(
        epochs=4, batch_size=8, threads=1, dataset=SMALL_DS, base_lr=2e-5, seed=1,
        aux_targets=("lateral",), aux_weight=1.0, init_from=str(tmp_path / "plain" / "best"),
    )
    res = train("decision", data, tmp_path / "aux", cfg, model_overrides=TINY, progress=False)
    assert np.isfinite(res.train_loss)
    mix = json.loads((tmp_path / "aux" / "data_mix.json").read_text())
    assert mix["aux"]["lateral"]["labelled_frames"] == 2 * 35  # 2 training episodes x 35 labelled frames
    rows = list(csv.DictReader((tmp_path / "aux" / "losses.csv").open()))
    aux = [float(r["aux_loss"]) for r in rows]
    assert len(aux) == 4 and aux[-1] < aux[0]  # the head learns the label the frames encode
    fast = TrainConfig(**{**cfg.__dict__, "aux_lr_factor": 30.0})
    train("decision", data, tmp_path / "fast", fast, model_overrides=TINY, progress=False)
    rows = list(csv.DictReader((tmp_path / "fast" / "losses.csv").open()))
    assert float(rows[-1]["aux_loss"]) < aux[-1]  # the head at 30x the rate fits the label faster
    model, _ = load_checkpoint(tmp_path / "aux" / "best")
    assert model.config.aux_outputs == 1
    # the run-time step gives the two commands only; the sequence forward appends the label
    model.eval()
    out, _ = model.step(torch.zeros(2, 1, 3, 32, 32), 0, model.init_state(2))
    assert out.shape == (2, 2)
    seq, _, _ = model(torch.zeros(2, 3, 1, 3, 32, 32), torch.zeros(2, 3, dtype=torch.long), model.init_state(2))
    assert seq.shape == (2, 3, 3)
    # the warm start took every weight but the (new) auxiliary head from the plain run
    a = torch.load(tmp_path / "plain" / "best" / "model.pt", weights_only=True)
    assert set(model.state_dict()) - set(a) == {"aux_head.weight", "aux_head.bias"}


def test_aux_config_errors_name_the_field(make_dataset, tmp_path):
    with pytest.raises(ConfigError, match="aux_weight"):
        TrainConfig(aux_targets=("door_lateral",))
    with pytest.raises(ConfigError, match="aux_weight"):
        TrainConfig(aux_weight=0.5)
    with pytest.raises(ConfigError, match="aux_targets"):
        TrainConfig(aux_targets=("a", "a"), aux_weight=1.0)
    with pytest.raises(ConfigError, match="aux_lr_factor"):
        TrainConfig(aux_targets=("a",), aux_weight=1.0, aux_lr_factor=0.0)
    with pytest.raises(ConfigError, match="aux_outputs"):
        build_model("cnn-lstm", **TINY, aux_outputs=2)
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    write_labels(data)
    cfg = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS, aux_targets=("lateral",), aux_weight=1.0)
    with pytest.raises(ConfigError, match="no auxiliary head"):
        train("cnn-lstm", data, tmp_path / "c", cfg, model_overrides=TINY, progress=False)
    with pytest.raises(ConfigError, match="aux_outputs=2"):
        train("decision", data, tmp_path / "d", cfg, model_overrides={**TINY, "aux_outputs": 2}, progress=False)
