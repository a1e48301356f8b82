"""Evaluation harness, tables and the reproduction recipe: SR/CR cells, results files, errors."""

import json
from pathlib import Path

import pytest

from stack.experiments.evaluate import EvalConfig, EvalError, Trial, aggregate, make_agent, run_trial, write_results
from stack.experiments.report import table1, table2, write_tables
from stack.experiments.reproduce import Recipe, ReproduceError, _merge, recipe_path


def _trial(model, task, done, n=5, cond="default", seed=0):
    return Trial(model, task, cond, seed, n, done, 0, 1.0)


def test_aggregate_computes_sr_and_cr_per_cell():
    trials = [_trial("decision", "blindspot", 5), _trial("decision", "blindspot", 4),
              _trial("decision", "blindspot", 0), _trial("expert", "blindspot", 5)]
    cells = {(c.model, c.task): c for c in aggregate(trials)}
    d = cells[("decision", "blindspot")]
    assert d.trials == 3 and d.sr == pytest.approx(1 / 3) and d.cr == pytest.approx(9 / 15)
    lo, hi = d.sr_ci95
    assert 0.0 < lo < d.sr < hi < 1.0 and cells[("expert", "blindspot")].sr_ci95[1] == pytest.approx(1.0)
    assert cells[("expert", "blindspot")].sr == 1.0


def test_results_json_schema_and_tables(tmp_path):
    trials = [_trial("decision", "pedestrian", 10, 10), _trial("decision", "loop", 2, 4),
              _trial("decision-shared-memory", "loop", 0, 4), _trial("decision", "loop", 4, 4, cond="night")]
    cells = aggregate(trials)
    write_results(tmp_path, cells, trials, {"commit": "abc"})
    doc = json.loads((tmp_path / "results.json").read_text())
    assert {"model", "task", "condition", "trials", "sr", "cr", "sr_ci95"} <= set(doc["cells"][0])
    assert len((tmp_path / "trials.jsonl").read_text().splitlines()) == 4
    t1 = table1(cells)
    assert "| decision | 100 (90) | 100 (98.8) |" in t1
    t2 = table2(cells)
    assert "| decision | 0 (90) | 50 (97.5) | 1 |" in t2 and "decision-shared-memory | 0 (0) | 0 (30)" in t2


def test_tables_show_only_the_tables_with_cells_and_other_tasks_apart(tmp_path):
    cells = aggregate([_trial("decision", "campus", 1, 2), _trial("expert", "campus", 2, 2)])
    md = write_tables(tmp_path, cells).read_text()
    assert "Table I" not in md and "Table II" not in md
    assert "| decision | campus | 0 | 50 | 1 |" in md and "| expert | campus | 100 | 100 | 1 |" in md


def test_eval_config_errors_name_what_is_wrong(tmp_path):
    with pytest.raises(EvalError, match="trials = 0"):
        EvalConfig(models=("expert",), tasks=("loop",), trials=0)
    with pytest.raises(EvalError, match=r"unknown.*valid: default, night, unseen-textures"):
        EvalConfig(models=("expert",), tasks=("loop",), conditions=("fog",))
    with pytest.raises(EvalError, match="no checkpoint for model 'decision'"):
        make_agent("decision", "loop", tmp_path, "auto")


def test_expert_trial_succeeds_and_records_its_path():
    t = run_trial(make_agent("expert", "blindspot", Path("."), "auto"), "blindspot", seed=10_000)
    assert t.steps_done == t.n_steps == 5 and t.collisions == 0
    assert len(t.path) > 100 and t.path[-1][0] > 20.0  # drove the corridor


def test_recipes_load_and_bad_recipes_are_clear(tmp_path):
    for budget in ("small", "full"):
        r = Recipe.load(recipe_path(budget, None))
        assert r.collect and "decision" in r.train["models"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("collect: {items: []}\ntrain: {models: [decision]}\n")
    with pytest.raises(ReproduceError, match=r"collect\.items is empty"):
        Recipe.load(bad)
    bad.write_text("colect: {}\n")
    with pytest.raises(ReproduceError, match="unknown sections"):
        Recipe.load(bad)
    with pytest.raises(ReproduceError, match="budget"):
        recipe_path("huge", None)


def test_merge_points_into_the_item_datasets(tmp_path):
    for name in ("a", "b"):
        d = tmp_path / name
        (d / "episodes").mkdir(parents=True)
        (d / "dataset.json").write_text(json.dumps({"fps": 15.0, "image_size": [112, 112]}))
        (d / "manifest.jsonl").write_text(json.dumps({"file": "episodes/episode_000000.npz"}) + "\n{partial")
    merged = _merge(tmp_path / "all", [tmp_path / "a", tmp_path / "b", tmp_path / "missing"])
    lines = [json.loads(x) for x in (merged / "manifest.jsonl").read_text().splitlines()]
    assert [e["file"] for e in lines] == ["../a/episodes/episode_000000.npz", "../b/episodes/episode_000000.npz"]


def test_hg_dagger_collection_records_learner_states_with_expert_labels(tmp_path):
    """The HG-DAgger stage: the shipped checkpoint drives, the expert takes over, labels are the expert's."""
    import numpy as np

    from controller.checkpoint import read_meta
    from stack.experiments.reproduce import collect_dagger

    shipped = Path(__file__).resolve().parents[3] / "controller" / "checkpoints" / "decision"
    read_meta(shipped)  # a controller checkpoint
    out = tmp_path / "dagger"
    assert collect_dagger(shipped, out, "blindspot", 1, 7000) == 1
    meta = json.loads((out / "dataset.json").read_text())
    assert meta["fps"] == 15.0
    entry = json.loads((out / "manifest.jsonl").read_text().splitlines()[0])
    assert entry["takeover"] and entry["task"] == "blindspot"
    a = np.load(out / entry["file"])
    drove = a["expert_driving"]
    assert entry["expert_frames"] == int(drove.sum()) and (~drove).any()  # the learner drives first
    assert np.allclose(a["executed"][drove], a["actions"][drove])
    assert tuple(a["frames"].shape[1:3]) == tuple(meta["image_size"])
    assert collect_dagger(shipped, out, "blindspot", 1, 7000) == 1  # resumes: nothing left to collect
    assert len((out / "manifest.jsonl").read_text().splitlines()) == 1


def test_dagger_cli_collects_and_names_bad_input(tmp_path, capsys):
    """`decision-nav dagger`: a thin wrapper over collect_dagger; bad input is a message, not a traceback."""
    from stack.cli import main

    shipped = Path(__file__).resolve().parents[3] / "controller" / "checkpoints" / "decision"
    out = tmp_path / "d"
    assert main(["dagger", "--checkpoint", str(tmp_path), "--episodes", "1", "--out", str(out)]) == 2
    assert "not a checkpoint directory" in capsys.readouterr().err
    assert main(["dagger", "--checkpoint", str(shipped), "--task", "nope", "--episodes", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "elevator" in err  # the valid task names are listed
    assert main(["dagger", "--checkpoint", str(shipped), "--task", "campus", "--scenario", "no_such_scenario",
                 "--episodes", "1", "--out", str(out)]) == 2
    assert "no_such_scenario" in capsys.readouterr().err
    assert not out.exists()
    assert main(["dagger", "--checkpoint", str(shipped), "--scenario", "no_such_scenario",
                 "--episodes", "1", "--out", str(out)]) == 2
    assert "no_such_scenario" in capsys.readouterr().err
    assert not out.exists()
    # a scenario alone names its task (campus_elevator is a campus scenario)
    assert main(["dagger", "--checkpoint", str(shipped), "--scenario", "campus_elevator", "--episodes", "1",
                 "--seed", "7000", "--out", str(out)]) == 0
    assert "1 HG-DAgger episodes of campus" in capsys.readouterr().out
    rows = [json.loads(line) for line in (out / "manifest.jsonl").read_text().splitlines()]
    assert [(r["task"], r["scenario"]) for r in rows] == [("campus", "campus_elevator")]
