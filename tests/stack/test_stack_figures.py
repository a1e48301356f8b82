"""Figures across runs: trajectories per eval run, chained training curves, and their CLI."""

from __future__ import annotations

import csv
import gzip
import json

import pytest

from stack.cli import main
from stack.figures import compare_trajectories, load_trials, training_curves


def _trial(model, task, ok, cond="default"):
    return {"model": model, "task": task, "condition": cond, "seed": 1, "steps_done": 4 if ok else 1,
            "n_steps": 4, "path": [[0, 0], [1, 0], [1, 1]]}


def _write(path, rows, gz=False):
    text = "".join(json.dumps(r) + "\n" for r in rows)
    if gz:
        with gzip.open(path, "wt") as f:
            f.write(text)
    else:
        path.write_text(text)


def test_load_trials_reads_a_directory_plain_or_gzipped(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    _write(tmp_path / "a" / "trials.jsonl", [_trial("decision", "loop", True)])
    _write(tmp_path / "b" / "trials.jsonl.gz", [_trial("decision", "loop", False)] * 2, gz=True)
    assert len(load_trials(tmp_path / "a")) == 1
    assert len(load_trials(tmp_path / "b")) == 2


def test_compare_trajectories_draws_one_panel_per_run_and_names_what_is_missing(tmp_path):
    runs = {"small": [_trial("decision", "loop", False)], "long": [_trial("decision", "loop", True)]}
    out = compare_trajectories(runs, "decision", "loop", tmp_path / "f.png")
    assert out.stat().st_size > 1000
    with pytest.raises(ValueError, match="'long' has no trial of model 'decision' on task 'blindspot'"):
        compare_trajectories({"long": runs["long"]}, "decision", "blindspot", tmp_path / "g.png")


def _losses(path, vals):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "train_loss", "val_loss", "lr", "frames", "frames_per_s", "seconds"])
        for i, v in enumerate(vals):
            w.writerow([i + 1, v, v * 1.1, 1e-4, 1000, 100, 10])


def test_chained_training_curves_and_the_cli(tmp_path, capsys):
    _losses(tmp_path / "a.csv", [0.05, 0.04])
    _losses(tmp_path / "b.csv", [0.03, 0.02, 0.018])
    out = training_curves({"small": tmp_path / "a.csv", "long": tmp_path / "b.csv"}, tmp_path / "c.png", chain=True)
    assert out.stat().st_size > 1000
    assert main(["figures", "curves", "--run", f"small={tmp_path / 'a.csv'}", "--run", f"long={tmp_path / 'b.csv'}",
                 "--chain", "--out", str(tmp_path / "d.png")]) == 0
    assert (tmp_path / "d.png").is_file()
    assert main(["figures", "curves", "--run", f"x={tmp_path / 'nope.csv'}", "--out", str(tmp_path / "e.png")]) == 2
    assert "no such losses.csv: x=" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: LABEL=PATH expected
        main(["figures", "trajectories", "--run", "nolabel", "--task", "loop", "--out", str(tmp_path / "e.png")])
    assert "expected LABEL=PATH" in capsys.readouterr().err
