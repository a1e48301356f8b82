"""The training budget: updates counted, stops by updates / signal, exact resume inside an epoch,
the learning-rate rules, the learning curve and the run summary."""

from __future__ import annotations

import itertools
import json
import math
import os
import signal

import pytest
import torch

import controller.train_state as train_state
from controller.dataset import DatasetConfig
from controller.errors import ConfigError
from controller.schedule import cosine_lr, paper_lr
from controller.train import TrainConfig, train

TINY = {"image_size": 32, "width": 0.125}
DS = DatasetConfig(seq_len=10, k1=10, k2=10, min_seq_len=5, val_fraction=0.34, sequences_per_epoch=24)


def _weights(path):
    return torch.load(path / "last" / "model.pt", weights_only=True)


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_cosine_rule_warms_up_then_decays_to_its_floor():
    assert cosine_lr(1.0, 0, 100, warmup=10) == pytest.approx(0.1)
    assert cosine_lr(1.0, 9, 100, warmup=10) == pytest.approx(1.0)
    assert cosine_lr(1.0, 10, 100, warmup=10) == pytest.approx(1.0)
    assert cosine_lr(1.0, 55, 100, warmup=10, min_ratio=0.0) == pytest.approx(0.5)
    assert cosine_lr(1.0, 100, 100, warmup=10, min_ratio=0.1) == pytest.approx(0.1)
    assert cosine_lr(1.0, 500, 100, min_ratio=0.1) == pytest.approx(0.1)  # past the end: the floor
    lrs = [cosine_lr(1.0, u, 100, warmup=10) for u in range(10, 101)]
    assert all(a >= b for a, b in itertools.pairwise(lrs))
    assert paper_lr(1.0, 0, [70, 140], 0.1) == 1.0
    assert paper_lr(1.0, 70, [70, 140], 0.1) == pytest.approx(0.1)
    assert paper_lr(1.0, 199, [70, 140], 0.1) == pytest.approx(0.01)


def test_a_minutes_horizon_decays_the_cosine_by_time_or_by_updates_whichever_comes_first():
    cfg = TrainConfig(lr_rule="cosine", peak_lr=1.0, max_updates=1000, warmup_updates=10, min_lr_ratio=0.1,
                      lr_horizon_minutes=60.0)
    assert cfg.lr_at(0, 5, minutes=59.0) == pytest.approx(0.6)  # warmup follows updates alone
    assert cfg.lr_at(0, 100, minutes=0.0) == pytest.approx(cosine_lr(1.0, 100, 1000, 10, 0.1))
    assert cfg.lr_at(0, 100, minutes=30.0) == pytest.approx(cosine_lr(1.0, 505, 1000, 10, 0.1))  # half the time
    assert cfg.lr_at(0, 100, minutes=60.0) == pytest.approx(0.1)  # the time is spent: the floor
    assert cfg.lr_at(0, 900, minutes=1.0) == pytest.approx(cosine_lr(1.0, 900, 1000, 10, 0.1))  # updates lead
    with pytest.raises(ConfigError, match="lr_horizon_minutes"):
        TrainConfig(lr_horizon_minutes=60.0)  # the paper rule has no horizon
    with pytest.raises(ConfigError, match="lr_horizon_minutes"):
        TrainConfig(lr_rule="cosine", peak_lr=1.0, max_updates=10, lr_horizon_minutes=0)


def test_a_run_with_a_minutes_horizon_reaches_the_floor_after_the_time_not_the_updates(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=50, batch_size=4, threads=1, dataset=DS, lr_rule="cosine", peak_lr=1e-3,
                      max_updates=1000, stop_at_updates=4, min_lr_ratio=0.05, lr_horizon_minutes=1e-6)
    lrs = []
    train("decision", data, tmp_path / "run", cfg, model_overrides=TINY, progress=False,
          on_batch=lambda u, lr, loss: lrs.append(lr))
    # the first update comes before any time is counted; every later one after more than 60 us
    assert lrs[0] == pytest.approx(1e-3) and lrs[1:] == pytest.approx([5e-5] * 3)


def test_lr_rule_errors_name_the_field():
    with pytest.raises(ConfigError, match="peak_lr"):
        TrainConfig(lr_rule="cosine", max_updates=10)
    with pytest.raises(ConfigError, match="max_updates"):
        TrainConfig(lr_rule="cosine", peak_lr=1e-3)
    with pytest.raises(ConfigError, match="lr_rule"):
        TrainConfig(lr_rule="linear")
    with pytest.raises(ConfigError, match="budget_minutes"):
        TrainConfig(budget_minutes=0)
    with pytest.raises(ConfigError, match="eval_every"):
        train("decision", "nowhere", "nowhere", TrainConfig(eval_every=5))
    cfg = TrainConfig(lr_rule="cosine", peak_lr=1e-3, max_updates=100, warmup_updates=10)
    assert cfg.lr == 1e-3 and cfg.lr_at(0, 0) == pytest.approx(1e-4)
    assert TrainConfig().lr == pytest.approx(1e-7 * 36 * 10)


def test_a_run_stopped_by_updates_inside_an_epoch_resumes_to_the_same_weights(make_dataset, tmp_path, monkeypatch):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    base = dict(epochs=50, batch_size=4, threads=1, dataset=DS, base_lr=1e-5)  # paper rule: no decay here
    full = train("decision", data, tmp_path / "full", TrainConfig(**base, max_updates=9), model_overrides=TINY,
                 progress=False)
    assert full.updates == 9 and full.stopped_by == "max_updates"
    assert full.epochs_done == 1  # 6 batches of one update an epoch: stopped inside the second
    monkeypatch.setattr(train_state, "SHARD_BYTES", 20_000)  # the optimizer state in several files
    part = train("decision", data, tmp_path / "part", TrainConfig(**base, max_updates=4), model_overrides=TINY,
                 progress=False)
    assert part.updates == 4 and part.stopped_by == "max_updates"
    assert len(list((tmp_path / "part" / "last").glob("optimizer_*.pt"))) > 1
    r = train("decision", data, tmp_path / "part", TrainConfig(**base, max_updates=9), model_overrides=TINY,
              resume=True, progress=False)
    assert r.updates == 9
    _same(_weights(tmp_path / "full"), _weights(tmp_path / "part"))
    summary = json.loads((tmp_path / "part" / "summary.json").read_text())
    assert summary["updates"] == 9 and summary["stopped_by"] == "max_updates"
    assert summary["frames"] == r.frames > 0 and summary["cpu_minutes"] > 0 and "cpu" in summary


def test_the_minute_budget_counts_over_resumes(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=50, batch_size=4, threads=1, dataset=DS, budget_minutes=1e-9)
    r = train("decision", data, tmp_path / "run", cfg, model_overrides=TINY, progress=False)
    assert r.stopped_by == "budget_minutes" and r.updates == 1
    r = train("decision", data, tmp_path / "run", cfg, model_overrides=TINY, progress=False, resume=True)
    assert r.stopped_by == "budget_minutes" and r.updates == 1  # spent: a resume trains no more
    more = TrainConfig(**{**cfg.__dict__, "budget_minutes": None, "max_updates": 3})
    assert train("decision", data, tmp_path / "run", more, model_overrides=TINY, progress=False,
                 resume=True).updates == 3


def test_a_signal_saves_the_resume_point_and_the_curve_records_every_evaluation(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=3, batch_size=4, threads=1, dataset=DS, eval_every=4)
    seen = []

    def evaluator(ckpt, updates):
        assert (ckpt / "model.pt").is_file()
        seen.append(updates)
        if updates == 8 and len(seen) == 2:
            os.kill(os.getpid(), signal.SIGINT)  # an operator's Ctrl-C in the middle of the run
        return [{"task": "toy", "trials": 2, "sr": updates / 100, "cr": 0.5}]

    straight = train("decision", data, tmp_path / "straight", cfg, model_overrides=TINY, progress=False,
                     evaluator=lambda c, u: [])
    total = straight.updates
    assert total > 12 and straight.stopped_by == "epochs"
    r = train("decision", data, tmp_path / "run", cfg, model_overrides=TINY, progress=False, evaluator=evaluator)
    assert r.stopped_by == "signal" and r.updates == 8 and seen == [4, 8]
    r = train("decision", data, tmp_path / "run", cfg, model_overrides=TINY, progress=False, evaluator=evaluator,
              resume=True)
    want = [*range(4, total + 1, 4)] + ([total] if total % 4 else [])
    assert r.stopped_by == "epochs" and r.updates == total and seen == want
    rows = (tmp_path / "run" / "curve.csv").read_text().splitlines()
    assert rows[0] == "updates,frames,train_minutes,task,trials,sr,cr"
    assert [int(x.split(",")[0]) for x in rows[1:]] == want
    assert (tmp_path / "run" / "curve.png").stat().st_size > 1000
    _same(_weights(tmp_path / "run"), _weights(straight.out))
    losses = (tmp_path / "run" / "losses.csv").read_text().splitlines()
    assert len(losses) == 4 and losses[0].split(",")[-4:] == ["updates", "total_frames", "train_minutes",
                                                              "cpu_minutes"]
    assert int(losses[-1].split(",")[8]) == total
    assert not math.isnan(r.train_loss)


def test_lr_range_test_grows_the_rate_and_suggests_one_below_the_minimum(make_dataset, tmp_path, capsys):
    from controller.lr_range import smooth, suggest
    from stack.cli import main

    lrs = [1e-5 * 1.1**i for i in range(60)]
    losses = [1.0 / (1 + 50 * lr) if lr < 3e-3 else 1.0 + 100 * lr for lr in lrs]  # falls, then blows up
    s = suggest(lrs, smooth(losses, beta=0.0))
    assert 1e-3 < s["lr_at_min"] < 4e-3 and s["suggested_lr"] == pytest.approx(s["lr_at_min"] / 10)
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("train: {batch_size: 4, threads: 1, dataset: {seq_len: 10, k1: 10, k2: 10, min_seq_len: 5, "
                   "val_fraction: 0.34}}\nmodel: {image_size: 32, width: 0.125}\n")
    args = ["lr-range", "--model", "decision", "--data", str(data), "--out", str(tmp_path / "lr"), "--config",
            str(cfg), "--updates", "30", "--no-progress"]
    assert main(args) == 0
    assert "suggested peak LR" in capsys.readouterr().out
    rec = json.loads((tmp_path / "lr" / "lr_range.json").read_text())
    assert rec["lr"][0] == pytest.approx(1e-6) and all(b > a for a, b in itertools.pairwise(rec["lr"]))
    assert 1e-6 <= rec["suggested_lr"] <= 1e-2 and (tmp_path / "lr" / "lr_range.png").stat().st_size > 1000
    assert not (tmp_path / "lr" / "run").exists()
    assert main([*args[:-3], "--updates", "5"]) == 2
    assert "--updates 5" in capsys.readouterr().err

