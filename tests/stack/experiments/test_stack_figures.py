"""Figures across runs: trajectories per eval run, chained training curves, and their CLI."""

from __future__ import annotations

import csv
import gzip
import json

import pytest

from stack.cli import main
from stack.experiments.figures import compare_trajectories, load_trials, training_curves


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


def test_trajectories_zoom_and_draw_re_placements_apart(tmp_path, capsys):
    """--window zooms every panel; a jump (the task re-placing the robot) is not drawn as driving."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stack.experiments.figures import _paths

    jumped = dict(_trial("decision", "campus", False), path=[[0, 0], [0.1, 0], [0.2, 0], [5, 5], [5.1, 5]])
    fig, ax = plt.subplots()
    _paths(ax, [jumped], "t", 20, window=(-1.0, 6.0, -2.0, 7.0))
    solid = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
    dotted = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
    assert [len(ln.get_xdata()) for ln in solid] == [3, 2]  # driven before and after the jump
    assert len(dotted) == 1 and list(dotted[0].get_xdata()) == [0.2, 5.0]
    assert ax.get_xlim() == (-1.0, 6.0) and ax.get_ylim() == (-2.0, 7.0)
    plt.close(fig)
    d = tmp_path / "run"
    d.mkdir()
    _write(d / "trials.jsonl", [jumped])
    assert main(["figures", "trajectories", "--run", f"r={d}", "--task", "campus", "--window=-1,6,-2,7",
                 "--out", str(tmp_path / "z.png")]) == 0
    assert (tmp_path / "z.png").stat().st_size > 1000
    with pytest.raises(SystemExit):
        main(["figures", "trajectories", "--run", f"r={d}", "--task", "campus", "--window=6,-1,0,1",
              "--out", str(tmp_path / "y.png")])
    assert "expected X0 < X1 and Y0 < Y1" in capsys.readouterr().err
