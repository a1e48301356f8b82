"""The controller's CLI: train (single process and torchrun DDP), models, export, bench on tiny settings."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from controller.bench_train import Setup
from stack.cli import main

ROOT = Path(__file__).resolve().parents[2]
CONFIG = """
train:
  epochs: 2
  batch_size: 8
  threads: 1
  dataset: {seq_len: 10, k1: 5, k2: 10, val_fraction: 0.34}
model: {image_size: 32, width: 0.125}
"""


def test_train_command_and_clear_errors(make_dataset, tmp_path, capsys):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    assert (
        main(
            [
                "train",
                "--model",
                "cnn-lstm",
                "--data",
                str(data),
                "--out",
                str(out),
                "--config",
                str(cfg),
                "--epochs",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "trained cnn-lstm:" in printed and "(1 epochs, stopped by epochs)" in printed
    assert (out / "best" / "config.json").is_file() and (out / "losses.csv").is_file()
    assert (
        main(
            [
                "train",
                "--model",
                "cnn-lstm",
                "--data",
                str(data),
                "--out",
                str(out),
                "--config",
                str(cfg),
                "--epochs",
                "1",
            ]
        )
        == 2
    )
    assert "--resume" in capsys.readouterr().err
    assert main(["train", "--model", "nope", "--data", str(data), "--out", str(tmp_path / "o2")]) == 2
    assert "registered models: decision" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["train", "--model", "decision", "--data", str(tmp_path / "empty"), "--out", str(tmp_path / "o3")]) == 2
    assert "dataset.json" in capsys.readouterr().err
    assert main(["controller", "info", str(out / "best")]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "cnn-lstm"


def test_train_under_torchrun_with_two_processes(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=4, frames=40, size=32)
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    torchrun = Path(sys.executable).with_name("torchrun")
    cache = tmp_path / "cache"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "DECISION_NAV_CACHE": str(cache)}
    before = sorted(p.relative_to(data) for p in data.rglob("*"))
    proc = subprocess.run(
        [
            str(torchrun),
            "--nproc-per-node",
            "2",
            "-m",
            "stack.cli",
            "-vv",
            "train",
            "--model",
            "decision",
            "--data",
            str(data),
            "--out",
            str(out),
            "--config",
            str(cfg),
            "--no-progress",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=500,  # a hang guard (a loaded machine is slow), not a claim
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    meta = json.loads((out / "train_config.json").read_text())
    assert meta["world_size"] == 2
    rows = (out / "losses.csv").read_text().splitlines()
    assert len(rows) == 3
    assert proc.stdout.count("trained decision") == 1  # only rank 0 reports
    # rank 0 wrote the resize caches before the other rank mapped them: each written once (two ranks
    # writing side by side kept a copy each), one per episode, no leftovers
    assert proc.stderr.count("wrote frame cache") == 4
    assert len(list(cache.rglob("*.s32.npy"))) == 4
    assert not list(cache.rglob("*.tmp"))
    assert sorted(p.relative_to(data) for p in data.rglob("*")) == before  # nothing written into the dataset


def test_models_and_export_commands(tmp_path, capsys):
    import torch

    from controller import build_model
    from controller.checkpoint import save_checkpoint

    assert main(["controller", "models"]) == 0
    assert "decision-shared-memory" in capsys.readouterr().out
    torch.manual_seed(0)
    save_checkpoint(tmp_path / "ck", build_model("cnn-lstm", image_size=32, width=0.125), "cnn-lstm")
    assert main(["controller", "export", str(tmp_path / "ck"), "--steps", "3"]) == 0
    assert "runtime 'auto' will use" in capsys.readouterr().out
    assert len(list((tmp_path / "ck" / "onnx").glob("mode_*.onnx"))) == 4


@pytest.mark.timeout(300)
def test_bench_quick_json(tmp_path, capsys, monkeypatch):
    import controller.bench as bench

    recs = bench.run_bench(
        ["decision", "cnn-lstm", "cnn"],
        ["default"],
        steps={"default": 3},
        overrides={"image_size": 32, "width": 0.125},
        train_kwargs={"seq_len": 10, "batches": 1},
        progress=False,
        setups=[Setup(2, 4, 2), Setup(4, 4, 2), Setup(4, 4, 2, 1, 2)],
    )
    keys = {"model", "config", "runtime", "hz", "p50_ms", "p99_ms"}
    stream = [r for r in recs if "hz" in r]
    assert len(stream) == 3 * 3 and all(keys <= set(r) and r["hz"] > 0 for r in stream)
    assert {r["runtime"] for r in stream} == {"torch", "torch-bf16", "onnx"}
    train = [r for r in recs if "train_frames_per_s" in r]
    assert [(r["k1"], r["k2"], r["processes"]) for r in train] == [(2, 4, 1), (4, 4, 1), (4, 4, 2)]
    assert all(r["train_frames_per_s"] > 0 and r["updates_per_s"] > 0 and r["cpu"] for r in train)
    assert [r["updates"] for r in train] == [5, 3, 3]  # 10 steps: TBPTT(2, 4) 5 updates a batch, (4, 4) 3
    assert any("x cnn-lstm" in x for x in bench.ratios(recs))
    assert any(x.startswith("training TBPTT(4, 4), batch 2, 1 thread(s) x 2 process(es)") for x in bench.ratios(recs))
    md = bench.render_markdown(recs, "cmd")
    assert "| decision | default | onnx |" in md
    monkeypatch.setattr(bench, "run_bench", lambda *a, **k: recs)
    assert main(["bench", "controller", "--quick", "--json", "--out", str(tmp_path / "b")]) == 0
    assert json.loads(capsys.readouterr().out) == recs
    assert json.loads((tmp_path / "b" / "controller.json").read_text()) == recs
    with pytest.raises(SystemExit):
        main(["bench", "controller", "--tbptt", "5"])
    assert "expected K1,K2" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["bench", "controller", "--train-setups", "5,10,1,1,2"])
    assert "BATCH >= PROCESSES" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: a length below 1 (core.argtypes)
        main(["bench", "controller", "--train-seq-len", "0"])
    assert "--train-seq-len" in capsys.readouterr().err


def test_runs_command_reports_cut_runs_and_rejects_unknown_fields(make_dataset, tmp_path, capsys):
    data = make_dataset(tmp_path / "data", episodes=2, frames=80, size=32)  # runs of 10 steps at stride 2
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(CONFIG)  # seq_len 10: nothing cut
    assert main(["controller", "runs", str(data), "--config", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert json.loads(out)["turn-left"]["cut_share"] == 0.0 and "warning" not in out
    assert main(["controller", "runs", str(data), "--config", str(cfg), "--set", "seq_len=6"]) == 0
    out = capsys.readouterr().out
    report = json.loads(out[: out.index("warning:")])
    assert report["turn-left"]["cut_share"] == 1.0 and "seq_len >= 10" in out
    assert main(["controller", "runs", str(data), "--set", "seqlen=6"]) != 0
    assert "not a dataset field; valid:" in capsys.readouterr().err
