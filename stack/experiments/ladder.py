"""`decision-nav ladder`: can the controller learn each task alone within a fixed budget on this machine?

One rung per task (configs/ladder.yaml): from one documented start (the shipped checkpoint), collect
the task's expert and noise-injected data, train with the budget recipe (configs/train/recipe.yaml:
whole-window BPTT, batch 8, cosine LR) for the rung's minutes, optionally in DAgger rounds (the
learner drives, the privileged expert labels every frame it sees, the rounds aggregated), then
drive N trials at the reported seeds. Every stage resumes: re-running the command continues with
the first unfinished stage of every rung, and the training itself resumes exactly.

Layout: the data and the training runs under `--work` (default runs/ladder/<task>/), the small
outputs a reader needs under `--out` (default results/ladder/<task>/: curve, losses, summary,
trials and their driven paths (trajectories.png), the final weights), and `--out`/results.json + table.md over every finished rung.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from core.errors import UserError

log = logging.getLogger(__name__)
DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "ladder.yaml"


class LadderError(UserError):
    """A bad ladder config or work directory."""


@dataclass(frozen=True)
class DataItem:
    """Expert episodes of the rung's task: `episodes` from seed `seed`, noise bursts per second."""

    episodes: int
    seed: int
    noise: float = 0.0
    noise_phases: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.episodes, int) or self.episodes < 1:
            raise LadderError(f"collect episodes={self.episodes!r}: expected an int >= 1")
        if self.noise < 0:
            raise LadderError(f"collect noise={self.noise!r}: expected >= 0")
        object.__setattr__(self, "noise_phases", tuple(self.noise_phases))

    @property
    def name(self) -> str:
        return f"s{self.seed}-n{self.noise:g}"


@dataclass(frozen=True)
class Rung:
    """One task's rung: its data, DAgger rounds, budget and training overrides (TrainConfig fields,
    `dataset` a dict of DatasetConfig fields);
    `scenario` (a YAML file of the task) replaces the task's default world in every stage;
    `mode_weights` (default: the recipe's, restricted to the modes the rung's data holds);
    `expert` (sim.expert.ExpertConfig fields) the expert of its collections and DAgger labels;
    `stop_updates` ends the training at that many updates while the learning rate still follows
    `max_updates` (a rung's run on a faster machine, repeated at equal updates and schedule)."""

    task: str
    collect: tuple[DataItem, ...]
    budget_minutes: float
    max_updates: int
    dagger_rounds: int = 0
    dagger_episodes: int = 30
    dagger_seed: int = 7000
    scenario: str | None = None
    mode_weights: dict[str, float] | None = None
    train: dict[str, Any] = field(default_factory=dict)
    expert: dict[str, Any] = field(default_factory=dict)
    stop_updates: int | None = None

    def __post_init__(self) -> None:
        from sim.errors import SimError
        from sim.expert import expert_config

        try:
            expert_config(self.expert)
        except (SimError, TypeError) as err:
            raise LadderError(f"rung {self.task}: {err}") from None
        if not self.collect:
            raise LadderError(f"rung {self.task}: collect is empty")
        if not self.budget_minutes > 0:
            raise LadderError(f"rung {self.task}: budget_minutes={self.budget_minutes!r}: expected > 0")
        if not isinstance(self.max_updates, int) or self.max_updates < 1:
            raise LadderError(f"rung {self.task}: max_updates={self.max_updates!r}: expected an int >= 1")
        if self.stop_updates is not None and not (
                isinstance(self.stop_updates, int) and 1 <= self.stop_updates <= self.max_updates):
            raise LadderError(f"rung {self.task}: stop_updates={self.stop_updates!r}: expected an int in "
                              f"1..max_updates ({self.max_updates}) or null")
        if not isinstance(self.dagger_rounds, int) or self.dagger_rounds < 0:
            raise LadderError(f"rung {self.task}: dagger_rounds={self.dagger_rounds!r}: expected an int >= 0")


@dataclass(frozen=True)
class LadderConfig:
    """The whole ladder (configs/ladder.yaml documents every field)."""

    start: str
    train_config: str
    rungs: dict[str, Rung]
    trials: int = 20
    seed: int = 10_000
    curve_every: int = 500
    curve_trials: int = 5
    curve_seed: int = 20_000
    workers: int = 1
    processes: int = 1
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("trials", "curve_trials", "workers", "processes"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise LadderError(f"ladder {name}={v!r}: expected an int >= 1")

    @classmethod
    def load(cls, path: Path) -> LadderConfig:
        p = Path(path)
        if not p.is_file():
            raise LadderError(f"ladder config {p}: no such file")
        raw = yaml.safe_load(p.read_text()) or {}
        known = {f.name for f in dataclasses.fields(cls)} - {"source"}
        bad = sorted(set(raw) - known)
        if bad:
            raise LadderError(f"{p}: unknown key(s) {bad}; valid: {sorted(known)}")
        rungs = {}
        for task, spec in (raw.pop("rungs", None) or {}).items():
            spec = dict(spec)
            try:
                items = tuple(DataItem(**it) for it in spec.pop("collect", []))
                rungs[task] = Rung(task=task, collect=items, **spec)
            except TypeError as err:
                raise LadderError(f"{p}: rung {task}: {err}") from None
        if not rungs:
            raise LadderError(f"{p}: no rungs")
        return cls(rungs=rungs, source=str(p), **raw)


def _done(d: Path, step: str) -> bool:
    return (d / "done" / step).is_file()


def _mark(d: Path, step: str, info: dict[str, Any]) -> None:
    (d / "done").mkdir(parents=True, exist_ok=True)
    (d / "done" / step).write_text(json.dumps(info, indent=2))


def _collect(rung: Rung, work: Path, workers: int) -> list[Path]:
    from sim.collect import check_world_version, collect
    from sim.recorder import read_manifest

    parts = []
    for item in rung.collect:
        out = work / "data" / item.name
        parts.append(out)
        step = f"collect-{item.name}"
        episodes = read_manifest(out) if (out / "manifest.jsonl").is_file() else []
        check_expert_style(out, episodes, rung)
        check_world_version(out, episodes)
        if len(episodes) > item.episodes:  # all of a folder is trained on: more would change the rung
            raise LadderError(f"{out}: holds {len(episodes)} episodes, the rung asks {item.episodes}; "
                              "remove the folder or give another --work")
        if _done(work, step):
            continue
        have = len(episodes)
        t0 = time.monotonic()
        if have < item.episodes:
            collect(rung.task, item.episodes - have, out, workers=workers, seed=item.seed,  # episode i: seed + i
                    scenario=rung.scenario, noise_rate=item.noise, noise_phases=item.noise_phases,
                    resume=have > 0, progress=False, expert=rung.expert)
        _mark(work, step, {"wall_s": round(time.monotonic() - t0, 1), "episodes": item.episodes})
    return parts


def check_expert_style(folder: Path, episodes: list, rung: Rung) -> None:
    """A LadderError when `folder`'s episodes were recorded by an expert that drives otherwise than the
    rung's (a work folder of another config, or of a commit whose expert defaults differ). Episodes
    recorded before the manifest carried the full style are judged by their overrides on today's
    defaults; a field a recorded style lacks (added since, its default the behaviour of before) by its
    default."""
    from sim.expert import ExpertConfig, driving_style, expert_config

    want, defaults = driving_style(expert_config(rung.expert)), driving_style(ExpertConfig())
    for e in episodes:
        have = e.extra.get("expert_style") or driving_style(expert_config(e.extra.get("expert")))
        have = {**defaults, **have}
        diff = sorted(k for k in want.keys() | have.keys() if want.get(k) != have.get(k))
        if diff:
            shown = ", ".join(f"{k} {have.get(k)!r} (the rung: {want.get(k)!r})" for k in diff)
            raise LadderError(f"{folder}: episode {e.episode} was recorded by another expert: {shown}; "
                              "remove the folder or give another --work")


def _merge(root: Path, parts: list[Path]) -> Path:
    from sim.recorder import merge_datasets

    shutil.rmtree(root, ignore_errors=True)
    return merge_datasets(root, parts, skip_missing=True)


def _train_round(rung: Rung, cfg: LadderConfig, data: Path, run: Path, share: float, evaluator) -> Any:
    """Train until `share` of the rung's updates and minutes (DAgger rounds split both evenly)."""
    from controller.dataset import scan_sequences
    from controller.launch import train_processes
    from controller.train import load_config_file
    from core.modes import Mode

    tcfg, model_overrides = load_config_file(cfg.train_config)
    weights = rung.mode_weights
    if weights is None:  # the recipe's mix over the modes this task has (a blindspot rung: go-forward)
        present = {int(m) for m in scan_sequences(data, tcfg.dataset).mode}
        weights = {m.label: w for m in Mode if int(m) in present
                   for w in [tcfg.dataset.mode_weights.get(m.label, 0.0)]}
    overrides = dict(rung.train)
    dataset = {"mode_weights": weights, **(overrides.pop("dataset", None) or {})}
    try:
        tcfg = dataclasses.replace(
            tcfg, init_from=cfg.start, max_updates=rung.max_updates, budget_minutes=rung.budget_minutes * share,
            stop_at_updates=max(1, round((rung.stop_updates or rung.max_updates) * share)),
            eval_every=cfg.curve_every, dataset=dataclasses.replace(tcfg.dataset, **dataset), **overrides,
        )
    except TypeError as err:
        raise LadderError(f"rung {rung.task}: train: {err}") from None
    resume = (run / "last" / "train_state.pt").is_file()
    return train_processes(cfg.processes, "decision", data, run, tcfg, "default", model_overrides, resume=resume,
                           evaluator=evaluator)


def weights_digest(checkpoint: Path) -> str:
    """sha256 of a checkpoint directory's model.pt: which weights an evaluation drove."""
    h = hashlib.sha256()
    with open(checkpoint / "model.pt", "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def evaluation_is_of(ev: Path, digest: str) -> bool:
    """Whether `ev` holds a finished evaluation of the weights with that digest (a rerun after new training,
    or into an --out that holds another run's evaluation, must evaluate again)."""
    try:
        doc = json.loads((ev / "results.json").read_text())
    except (OSError, ValueError):
        return False
    if doc.get("weights_sha256") != digest:
        if (ev / "results.json").is_file():
            log.warning("%s: evaluated other weights than %s's; evaluating again", ev, digest[:12])
        return False
    return (ev / "trials.jsonl").is_file()


def run_rung(rung: Rung, cfg: LadderConfig, work: Path, out: Path) -> dict[str, Any]:
    """Every stage of one rung (resuming); returns its results.json cell."""
    from stack.experiments.evaluate import evaluate_checkpoint, write_results
    from stack.experiments.reproduce import collect_dagger
    from stack.experiments.train_eval import CurveEvaluator

    work.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    parts = _collect(rung, work, cfg.workers)
    collect_s = time.monotonic() - t0
    run = work / "train"
    scenario = Path(rung.scenario) if rung.scenario else None
    curve = CurveEvaluator("decision", (rung.task,), cfg.curve_trials, cfg.curve_seed, cfg.workers, scenario)
    rounds = rung.dagger_rounds + 1
    res = None
    for r in range(rounds):
        step = f"train-{r}"
        dagger = [work / "data" / f"dagger-{k}" for k in range(r)]
        if not _done(work, step):
            data = _merge(work / "data" / f"all-{r}", parts + dagger)
            res = _train_round(rung, cfg, data, run, (r + 1) / rounds, curve)
            if res.stopped_by == "signal":  # interrupted: the round is not done; a rerun resumes it
                raise LadderError(f"rung {rung.task}: interrupted after {res.updates} updates; "
                                  "run the same command again to resume")
            _mark(work, step, {"updates": res.updates, "train_minutes": round(res.train_s / 60, 2),
                               "stopped_by": res.stopped_by})
        if r + 1 < rounds and not _done(work, f"dagger-{r}"):
            t1 = time.monotonic()
            collect_dagger(run / "last", work / "data" / f"dagger-{r}", rung.task, rung.dagger_episodes,
                           rung.dagger_seed + 1000 * r, scenario=rung.scenario, takeover=False, expert=rung.expert)
            collect_s += time.monotonic() - t1
            _mark(work, f"dagger-{r}", {"wall_s": round(time.monotonic() - t1, 1)})
    summary = json.loads((run / "summary.json").read_text())
    ev = out / "eval"
    weights = weights_digest(run / "last")
    evaluated = not evaluation_is_of(ev, weights)
    if evaluated:
        cells, trials = evaluate_checkpoint(run / "last", "decision", (rung.task,), cfg.trials, cfg.seed,
                                            scenario=scenario, workers=cfg.workers)
        write_results(ev, cells, trials, {"seeds": [cfg.seed, cfg.seed + cfg.trials - 1], "weights_sha256": weights})
    cell = json.loads((ev / "results.json").read_text())["cells"][0]
    trials = [json.loads(x) for x in (ev / "trials.jsonl").read_text().splitlines() if x]
    out.mkdir(parents=True, exist_ok=True)
    for name in ("curve.csv", "curve.png", "losses.csv", "losses.png", "summary.json", "data_mix.json",
                 "train_config.json"):
        if (run / name).is_file():
            shutil.copy2(run / name, out / name)
    if evaluated or not (out / "trajectories.png").is_file():
        from stack.experiments.figures import trajectories

        trajectories(trials, ("decision",), rung.task, out / "trajectories.png")
    weights = out / "checkpoint"
    shutil.rmtree(weights, ignore_errors=True)
    shutil.copytree(run / "last", weights, ignore=shutil.ignore_patterns("optimizer_*.pt", "train_state.pt", "train_model.pt"))
    return {
        "task": rung.task,
        "sr": cell["sr"],
        "cr": cell["cr"],
        "trials": cell["trials"],
        "sr_ci95": cell.get("sr_ci95"),
        "collisions_per_trial": round(sum(t["collisions"] for t in trials) / max(len(trials), 1), 2),
        "train_minutes": summary["train_minutes"],
        "cpu_minutes": summary["cpu_minutes"],
        "eval_minutes_during_training": summary["eval_minutes"],
        "collect_minutes": round(collect_s / 60, 2),
        "updates": summary["updates"],
        "frames": summary["frames"],
        "stopped_by": summary["stopped_by"],
        "dagger_rounds": rung.dagger_rounds,
        **({"expert": dict(rung.expert)} if rung.expert else {}),
        "processes": summary.get("world_size", 1),
        "cpu": summary.get("cpu"),
    }


def write_table(out: Path) -> Path:
    """results.json and table.md over every rung under `out` that has a cell.json."""
    cells = [json.loads(p.read_text()) for p in sorted(out.glob("*/cell.json"))]
    doc = {"cells": cells}
    (out / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    lines = ["| task | SR % | CR % | trials | collisions / trial | train min | updates | frames | DAgger rounds |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lines.append(f"| {c['task']} | {100 * c['sr']:.0f} | {100 * c['cr']:.0f} | {c['trials']} | "
                     f"{c['collisions_per_trial']} | {c['train_minutes']} | {c['updates']} | {c['frames']} | "
                     f"{c['dagger_rounds']} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    return out / "results.json"


def run_ladder(cfg: LadderConfig, tasks: tuple[str, ...] | None, work: Path, out: Path) -> list[dict[str, Any]]:
    """The asked rungs in order; each rung's cell lands in out/<task>/cell.json as soon as it is done."""
    names = tasks or tuple(cfg.rungs)
    bad = [t for t in names if t not in cfg.rungs]
    if bad:
        raise LadderError(f"--tasks: no rung for {bad}; rungs of {cfg.source}: {', '.join(cfg.rungs)}")
    if not (Path(cfg.start) / "model.pt").is_file():
        raise LadderError(f"start={cfg.start}: not a checkpoint directory (no model.pt)")
    cells = []
    for t in names:
        cell = run_rung(cfg.rungs[t], cfg, work / t, out / t)
        (out / t / "cell.json").write_text(json.dumps(cell, indent=2) + "\n")
        write_table(out)
        cells.append(cell)
        log.info("rung %s: SR %.0f %% CR %.0f %% after %d updates", t, 100 * cell["sr"], 100 * cell["cr"],
                 cell["updates"])
    return cells
