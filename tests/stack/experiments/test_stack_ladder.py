"""The learnability ladder: its config's errors, and one tiny rung end to end (collect, train in two
DAgger rounds with a learning curve, evaluate, results), resumed without redoing a stage."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import yaml

from stack.cli import main
from stack.experiments.ladder import (
    DEFAULT_CONFIG,
    LadderConfig,
    LadderError,
    check_expert_style,
    evaluation_is_of,
    weights_digest,
)

SHORT = Path(__file__).resolve().parents[2] / "sim" / "short_blindspot.yaml"
ROOT = Path(__file__).resolve().parents[3]


def test_the_shipped_ladder_config_loads_and_names_every_task():
    cfg = LadderConfig.load(DEFAULT_CONFIG)
    assert set(cfg.rungs) == {"pedestrian", "blindspot", "elevator", "loop"}
    assert cfg.trials == 20 and cfg.seed == 10000
    seeds = [range(it.seed, it.seed + it.episodes) for r in cfg.rungs.values() for it in r.collect]
    assert not any(set(s) & set(range(cfg.seed, cfg.seed + cfg.trials)) for s in seeds)


def test_ladder_config_errors_name_the_problem(tmp_path):
    p = tmp_path / "l.yaml"
    p.write_text(yaml.safe_dump({"start": "x", "train_config": "y", "rungs": {}, "trails": 3}))
    with pytest.raises(LadderError, match="trails"):
        LadderConfig.load(p)
    p.write_text(yaml.safe_dump({"start": "x", "train_config": "y", "rungs": {
        "loop": {"collect": [{"episodes": 0, "seed": 1}], "budget_minutes": 1, "max_updates": 2}}}))
    with pytest.raises(LadderError, match="episodes=0"):
        LadderConfig.load(p)
    p.write_text(yaml.safe_dump({"start": "x", "train_config": "y", "rungs": {
        "loop": {"collect": [{"episodes": 1, "seed": 1}], "budget_minutes": 1, "max_updates": 2, "rounds": 1}}}))
    with pytest.raises(LadderError, match="rounds"):
        LadderConfig.load(p)
    p.write_text(yaml.safe_dump({"start": "x", "train_config": "y", "rungs": {
        "loop": {"collect": [{"episodes": 1, "seed": 1}], "budget_minutes": 1, "max_updates": 2, "stop_updates": 3}}}))
    with pytest.raises(LadderError, match=r"stop_updates=3: .*max_updates \(2\)"):
        LadderConfig.load(p)
    for expert, match in (({"cabin_creep": 0.2}, "cabin_creep.*valid: .*cabin_creep_to_m"),
                          ({"cabin_creep_to_m": 2.0}, "cabin_creep_to_m = 2.0")):
        p.write_text(yaml.safe_dump({"start": "x", "train_config": "y", "rungs": {"elevator": {
            "collect": [{"episodes": 1, "seed": 1}], "budget_minutes": 1, "max_updates": 2, "expert": expert}}}))
        with pytest.raises(LadderError, match=match):
            LadderConfig.load(p)
    assert main(["ladder", "--config", str(tmp_path / "none.yaml")]) == 2


@pytest.mark.timeout(600)
def test_a_tiny_rung_trains_in_two_processes_end_to_end_and_resumes(tmp_path, capsys):
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text(yaml.safe_dump({"train": {
        "epochs": 1000, "batch_size": 2, "lr_rule": "cosine", "peak_lr": 1e-4, "max_updates": 4, "threads": 1,
        "dataset": {"seq_len": 10, "k1": 10, "k2": 10, "min_seq_len": 5, "sequences_per_epoch": 4,
                    "val_fraction": 0.34}}}))
    cfg = tmp_path / "ladder.yaml"
    cfg.write_text(yaml.safe_dump({
        "start": str(ROOT / "controller" / "checkpoints" / "decision"), "train_config": str(recipe),
        "trials": 1, "seed": 10000, "curve_every": 2, "curve_trials": 1, "curve_seed": 20000, "workers": 1, "processes": 2,
        # a wall-clock budget no machine reaches (however loaded): stop_updates ends the training
        "rungs": {"blindspot": {"collect": [{"episodes": 2, "seed": 1}], "budget_minutes": 600, "max_updates": 6,
                                "stop_updates": 4,
                                "dagger_rounds": 1, "dagger_episodes": 1, "dagger_seed": 50,
                                "scenario": str(SHORT)}}}))
    out, work = tmp_path / "out", tmp_path / "work"
    args = ["ladder", "--config", str(cfg), "--out", str(out), "--work", str(work)]
    assert main(args) == 0
    assert "blindspot: SR" in capsys.readouterr().out
    cell = json.loads((out / "results.json").read_text())["cells"][0]
    assert cell["task"] == "blindspot" and cell["trials"] == 1 and cell["updates"] == 4
    assert {"sr", "cr", "train_minutes", "updates", "frames", "collect_minutes"} <= set(cell)
    curve = (out / "blindspot" / "curve.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in curve[1:]] == [2, 4]  # both DAgger rounds on one curve
    assert (work / "blindspot" / "data" / "dagger-0" / "manifest.jsonl").is_file()
    manifest = [json.loads(x) for x in (work / "blindspot" / "data" / "dagger-0" / "manifest.jsonl").read_text().splitlines()]
    assert manifest[0]["on_policy"] and manifest[0]["expert_frames"] == 0  # the learner drove every step
    recorded = json.loads((out / "blindspot" / "train_config.json").read_text())
    assert recorded["world_size"] == 2
    assert (recorded["train"]["max_updates"], recorded["train"]["stop_at_updates"]) == (6, 4)  # the schedule's horizon
    assert (out / "blindspot" / "checkpoint" / "model.pt").is_file()
    assert (out / "blindspot" / "trajectories.png").stat().st_size > 0
    assert not list((out / "blindspot" / "checkpoint").glob("optimizer_*"))
    assert "| blindspot |" in (out / "table.md").read_text()
    stamp = (out / "blindspot" / "eval" / "results.json").stat().st_mtime
    assert main(args) == 0  # every stage done: nothing is redone
    assert (out / "blindspot" / "eval" / "results.json").stat().st_mtime == stamp
    # an evaluation of other weights in --out (another run's, or of weights trained since) is redone
    doc = json.loads((out / "blindspot" / "eval" / "results.json").read_text())
    assert doc["weights_sha256"] == weights_digest(work / "blindspot" / "train" / "last")
    doc["weights_sha256"] = "0" * 64
    (out / "blindspot" / "eval" / "results.json").write_text(json.dumps(doc))
    (out / "blindspot" / "trajectories.png").write_bytes(b"stale")
    assert main(args) == 0
    doc = json.loads((out / "blindspot" / "eval" / "results.json").read_text())
    assert doc["weights_sha256"] == weights_digest(work / "blindspot" / "train" / "last")
    assert (out / "blindspot" / "trajectories.png").read_bytes() != b"stale"


def test_an_evaluation_counts_only_for_the_weights_it_drove(tmp_path):
    from stack.experiments.evaluate import write_results

    ev = tmp_path / "eval"
    assert not evaluation_is_of(ev, "a" * 64)  # none yet
    write_results(ev, [], [], {"weights_sha256": "a" * 64})
    assert evaluation_is_of(ev, "a" * 64)
    assert not evaluation_is_of(ev, "b" * 64)
    (ev / "trials.jsonl").unlink()
    assert not evaluation_is_of(ev, "a" * 64)
    (ev / "results.json").write_text("{not json")
    assert not evaluation_is_of(ev, "a" * 64)
    assert not list(ev.glob("*.tmp"))


def test_the_curve_evaluator_loads_the_weights_anew_at_every_point(monkeypatch, tmp_path):
    import shutil

    import stack.experiments.evaluate as ev
    from stack.experiments.train_eval import CurveEvaluator

    loads = []
    real = ev.make_agent

    def counting(model, task, checkpoints, runtime):
        loads.append(str(checkpoints))
        return real(model, task, checkpoints, runtime)

    monkeypatch.setattr(ev, "make_agent", counting)
    last = tmp_path / "run" / "last"  # a training run's last/: rewritten in place between the points
    shutil.copytree(ROOT / "controller" / "checkpoints" / "decision", last, ignore=shutil.ignore_patterns("onnx"))
    curve = CurveEvaluator("decision", ("blindspot",), trials=1, workers=1, scenario=SHORT)
    for updates in (2, 4):
        rows = curve(last, updates)
        assert rows[0]["task"] == "blindspot" and rows[0]["trials"] == 1
    assert len(loads) == 2  # a stale agent from the first point would have judged the old weights again


def test_a_resumed_collection_continues_the_seeds(tmp_path):
    """A rung's collection stopped after some episodes goes on with the next seeds (episode i has seed
    + i), neither repeating nor skipping any."""
    from sim.collect import collect
    from sim.recorder import read_manifest
    from stack.experiments.ladder import DataItem, Rung, _collect

    rung = Rung(task="corridor", collect=(DataItem(episodes=3, seed=50),), budget_minutes=1, max_updates=1)
    out = tmp_path / "data" / rung.collect[0].name
    collect("corridor", 1, out, seed=50, progress=False)
    _collect(rung, tmp_path, workers=1)
    assert [e.seed for e in read_manifest(out)] == [50, 51, 52]


def test_episodes_of_another_expert_are_not_taken_for_the_rungs(tmp_path):
    from sim.expert import driving_style, expert_config
    from sim.recorder import EpisodeInfo

    rung = dataclasses.replace(LadderConfig.load(DEFAULT_CONFIG).rungs["elevator"], expert={})  # the defaults
    style = driving_style(expert_config(rung.expert))

    def episode(**extra):
        return EpisodeInfo("episodes/e.npz", 3, "elevator", 4003, 10, True, 4, 4, [], extra)

    check_expert_style(tmp_path, [episode(expert_style=style)], rung)
    check_expert_style(tmp_path, [episode()], rung)  # recorded before the style: today's defaults
    other = {**style, "door_wait": "doorway" if style["door_wait"] == "point" else "point"}
    with pytest.raises(LadderError, match=r"episode 3 was recorded by another expert: door_wait"):
        check_expert_style(tmp_path, [episode(expert_style=style), episode(expert_style=other)], rung)
    with pytest.raises(LadderError, match="cabin_turn_at_m None"):
        check_expert_style(tmp_path, [episode(expert={"cabin_turn_at_m": None})], rung)
    doorway = dataclasses.replace(rung, expert={"door_wait": "doorway"})
    check_expert_style(tmp_path, [episode(expert={"door_wait": "doorway"})], doorway)
    with pytest.raises(LadderError, match="door_wait 'point' \\(the rung: 'doorway'\\)"):
        check_expert_style(tmp_path, [episode(expert_style=style)], doorway)
    # a style recorded before a field existed (basket_side, 2026-12-21): that field at its default
    older = {k: v for k, v in style.items() if k != "basket_side"}
    check_expert_style(tmp_path, [episode(expert_style=older)], rung)
    robot = dataclasses.replace(rung, expert={"basket_side": "robot"})
    with pytest.raises(LadderError, match="basket_side 'away' \\(the rung: 'robot'\\)"):
        check_expert_style(tmp_path, [episode(expert_style=older)], robot)


def test_a_data_folder_with_more_episodes_than_the_rung_asks_is_refused(tmp_path):
    from stack.experiments.ladder import _collect

    rung = dataclasses.replace(LadderConfig.load(DEFAULT_CONFIG).rungs["elevator"], expert={})
    folder = tmp_path / "data" / rung.collect[0].name
    (folder / "episodes").mkdir(parents=True)
    lines = []
    for i in range(rung.collect[0].episodes + 1):
        (folder / "episodes" / f"episode_{i:06d}.npz").write_bytes(b"")
        lines.append(json.dumps({"file": f"episodes/episode_{i:06d}.npz", "episode": i, "n_frames": 1}))
    (folder / "manifest.jsonl").write_text("\n".join(lines) + "\n")
    with pytest.raises(LadderError, match=rf"holds {len(lines)} episodes, the rung asks {len(lines) - 1}"):
        _collect(rung, tmp_path, workers=1)
