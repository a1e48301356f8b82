"""The moving average of the weights (`ema_decay`): its update, the policy a run saves, exact resume."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from controller.dataset import DatasetConfig
from controller.ema import Ema
from controller.errors import CheckpointError, ConfigError
from controller.train import TrainConfig, train

TINY = {"image_size": 32, "width": 0.125}
SMALL_DS = DatasetConfig(seq_len=10, k1=5, k2=10, min_seq_len=5, val_fraction=0.34)


def test_the_average_ramps_its_decay_up_and_copies_buffers():
    net = nn.BatchNorm1d(1)
    ema = Ema(net, 0.9)
    with torch.no_grad():
        net.weight.fill_(2.0)  # the average starts at 1.0
        net.running_mean.fill_(5.0)
    rates = []
    for _ in range(100):
        rates.append(ema.rate())
        ema.update(net)
    assert rates[0] == pytest.approx(2 / 11) and rates[-1] == 0.9 and rates == sorted(rates)
    expect = 1.0
    for d in rates:
        expect = d * expect + (1 - d) * 2.0
    assert ema.model.weight.item() == pytest.approx(expect) and 1.9 < expect < 2.0
    assert ema.model.running_mean.item() == 5.0 and not ema.model.weight.requires_grad


def test_ema_decay_is_checked():
    for bad in (1.0, -0.1):
        with pytest.raises(ConfigError, match="ema_decay"):
            TrainConfig(ema_decay=bad)


def test_a_run_with_ema_saves_the_average_and_resumes_exactly(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=2, batch_size=8, threads=1, dataset=SMALL_DS, ema_decay=0.9, base_lr=1e-4)
    train("decision", data, tmp_path / "full", cfg, model_overrides=TINY, progress=False)
    last = tmp_path / "full" / "last"
    avg, trained = (torch.load(last / f, weights_only=True) for f in ("model.pt", "train_model.pt"))
    assert any(not torch.equal(avg[k], trained[k]) for k in avg)  # the policy is the average, not the weights
    one = TrainConfig(**{**cfg.__dict__, "epochs": 1})
    train("decision", data, tmp_path / "part", one, model_overrides=TINY, progress=False)
    train("decision", data, tmp_path / "part", cfg, model_overrides=TINY, resume=True, progress=False)
    for f in ("model.pt", "train_model.pt"):
        a = torch.load(last / f, weights_only=True)
        b = torch.load(tmp_path / "part" / "last" / f, weights_only=True)
        for k in a:
            assert torch.equal(a[k], b[k]), (f, k)
    plain = TrainConfig(**{**cfg.__dict__, "ema_decay": 0.0})
    with pytest.raises(CheckpointError, match="ema_decay"):
        train("decision", data, tmp_path / "part", plain, model_overrides=TINY, resume=True, progress=False)
