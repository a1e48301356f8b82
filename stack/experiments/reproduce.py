"""`decision-nav reproduce`: collect -> train -> eval -> tables and figures, resuming what is done.

The recipe is a committed YAML file (configs/reproduce/{small,full}.yaml). The run directory
holds one dataset per collection item (`data/<item>/`), a merged view for training
(`data/all/`, whose manifest points into the item datasets), one training run per model
(`checkpoints/<model>/`), the evaluation (`eval/`), and `timings.json` with the wall time of
every stage. A stage or item is marked done in `done/` only after it completed, so a rerun
continues with the first unfinished one.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from core.argtypes import MAX_COUNT, MAX_TRIALS, MAX_WORKERS
from core.errors import UserError
from core.outputs import check_output_dir, removed_on_failure

log = logging.getLogger(__name__)
CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "reproduce"
BUDGETS = ("small", "full")


class ReproduceError(UserError):
    """A bad reproduction recipe or run directory."""


@dataclass(frozen=True)
class CollectItem:
    """One collection item: `episodes` expert episodes of `task`, seeds from `seed`."""

    name: str
    task: str
    episodes: int
    seed: int = 0
    noise_rate: float = 0.0
    scenario: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "/" in self.name or self.name.startswith("."):
            raise ReproduceError(f"collect item name = {self.name!r}: must be a non-empty name without '/'")
        if not _is_int(self.episodes) or not 1 <= self.episodes <= MAX_COUNT:
            raise ReproduceError(f"collect item {self.name}: episodes = {self.episodes!r}, must be an integer 1..{MAX_COUNT}")
        if not _is_int(self.seed) or self.seed < 0:
            raise ReproduceError(f"collect item {self.name}: seed = {self.seed!r}, must be an integer >= 0")
        if not _is_number(self.noise_rate) or self.noise_rate < 0:
            raise ReproduceError(f"collect item {self.name}: noise_rate = {self.noise_rate!r}, must be a finite number >= 0")
        if not isinstance(self.task, str) or (self.scenario is not None and not isinstance(self.scenario, str)):
            raise ReproduceError(f"collect item {self.name}: task = {self.task!r} / scenario = {self.scenario!r}: expected names")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


SECTION_KEYS = {
    "collect": {"workers", "items"},
    "dagger": {"task", "episodes", "seed", "warmup_epochs"},
    "train": {"models", "config", "epochs", "overrides", "per_model", "hparam_check"},
    "eval": {"trials", "seed", "workers", "table1", "table2", "heldout"},
}
"""The keys each recipe section may hold (configs/reproduce/small.yaml documents them)."""


def _section(raw: dict, name: str, path: Path) -> dict:
    sec = raw.get(name) or {}
    if not isinstance(sec, dict):
        raise ReproduceError(f"recipe {path}: section {name} must be a mapping, got {sec!r}")
    unknown = sorted(set(sec) - SECTION_KEYS[name])
    if unknown:
        raise ReproduceError(f"recipe {path}: {name}: unknown keys {unknown}; valid: {sorted(SECTION_KEYS[name])}")
    return sec


def _int_in(sec: dict, key: str, default: int, lo: int, hi: int, where: str) -> int:
    v = sec.get(key, default)
    if not _is_int(v) or not lo <= v <= hi:
        raise ReproduceError(f"recipe {where}.{key} = {v!r}: expected an integer {lo}..{hi}")
    return v


def _check_models(models: Any, where: str, allow_expert: bool) -> None:
    from controller.registry import MODELS

    valid = set(MODELS) | ({"expert"} if allow_expert else set())
    if not isinstance(models, list) or not models or not all(isinstance(m, str) for m in models):
        raise ReproduceError(f"recipe {where} = {models!r}: expected a non-empty list of model names")
    bad = [m for m in models if m not in valid]
    if bad:
        raise ReproduceError(f"recipe {where}: unknown models {bad}; valid: {', '.join(sorted(valid))}")


def _check_recipe(raw: dict, path: Path) -> None:
    """Every section's keys and values, before anything runs: model and task names, counts, the
    TrainConfig of every model (unknown fields, bad values), the eval tables."""
    from sim.tasks import task_names
    from stack.experiments.evaluate import CONDITIONS

    tasks = set(task_names())
    col = _section(raw, "collect", path)
    _int_in(col, "workers", 1, 1, MAX_WORKERS, "collect")
    if not isinstance(col.get("items", []), list) or not all(isinstance(it, dict) for it in col.get("items", [])):
        raise ReproduceError(f"recipe {path}: collect.items must be a list of mappings")
    for it in col.get("items", []):
        if it.get("task") not in tasks:
            raise ReproduceError(f"recipe {path}: collect item {it.get('name')!r}: unknown task {it.get('task')!r}; "
                                 f"valid: {', '.join(sorted(tasks))}")
    dag = _section(raw, "dagger", path)
    if dag:
        if dag.get("task", "elevator") not in tasks:
            raise ReproduceError(f"recipe {path}: dagger.task = {dag.get('task')!r}: unknown; valid: {', '.join(sorted(tasks))}")
        _int_in(dag, "episodes", 20, 1, MAX_COUNT, "dagger")
        _int_in(dag, "seed", 6000, 0, 2**32 - 1, "dagger")
        _int_in(dag, "warmup_epochs", 4, 1, 10_000, "dagger")
    train = _section(raw, "train", path)
    _check_models(train.get("models"), "train.models", allow_expert=False)
    if train.get("config", "default") not in ("default", "paper"):
        raise ReproduceError(f"recipe {path}: train.config = {train.get('config')!r}: expected default or paper")
    _int_in(train, "epochs", 12, 1, 100_000, "train")
    for key in ("overrides", "per_model", "hparam_check"):
        if not isinstance(train.get(key) or {}, dict):
            raise ReproduceError(f"recipe {path}: train.{key} must be a mapping")
    extra = sorted(set(train.get("per_model") or {}) - set(train["models"]))
    if extra:
        raise ReproduceError(f"recipe {path}: train.per_model names {extra}, which train.models does not list")
    check = train.get("hparam_check") or {}
    unknown = sorted(set(check) - {"epochs", "sequences_per_epoch", "base_lr_scales"})
    if unknown:
        raise ReproduceError(f"recipe {path}: train.hparam_check: unknown keys {unknown}")
    scales = check.get("base_lr_scales") or []
    if not isinstance(scales, list) or not all(_is_number(x) and x > 0 for x in scales):
        raise ReproduceError(f"recipe {path}: train.hparam_check.base_lr_scales = {scales!r}: expected positive numbers")
    ev = _section(raw, "eval", path)
    _int_in(ev, "trials", 20, 1, MAX_TRIALS, "eval")
    _int_in(ev, "seed", 10_000, 0, 2**32 - 1, "eval")
    _int_in(ev, "workers", 2, 1, MAX_WORKERS, "eval")
    for part in ("table1", "table2", "heldout"):
        spec = ev.get(part)
        if spec is None:
            continue
        if not isinstance(spec, dict) or set(spec) - {"tasks", "models", "conditions"}:
            raise ReproduceError(f"recipe {path}: eval.{part} must be a mapping of tasks, models, conditions")
        _check_models(spec.get("models"), f"eval.{part}.models", allow_expert=True)
        bad = [t for t in spec.get("tasks") or [None] if t not in tasks]
        if bad or not isinstance(spec.get("tasks"), list):
            raise ReproduceError(f"recipe {path}: eval.{part}.tasks: unknown {bad}; valid: {', '.join(sorted(tasks))}")
        conds = spec.get("conditions", ["default"])
        if not isinstance(conds, list) or [c for c in conds if c not in CONDITIONS]:
            raise ReproduceError(f"recipe {path}: eval.{part}.conditions = {conds!r}; valid: {', '.join(CONDITIONS)}")


@dataclass(frozen=True)
class Recipe:
    """The whole reproduction recipe (see configs/reproduce/small.yaml for every field)."""

    collect: tuple[CollectItem, ...]
    collect_workers: int
    dagger: dict[str, Any]
    train: dict[str, Any]
    eval: dict[str, Any]
    source: str = ""

    @classmethod
    def load(cls, path: Path) -> Recipe:
        if not Path(path).is_file():
            raise ReproduceError(f"recipe {path}: no such file")
        try:
            raw = yaml.safe_load(Path(path).read_text()) or {}
        except (yaml.YAMLError, UnicodeDecodeError) as err:
            raise ReproduceError(f"recipe {path}: not valid YAML ({' '.join(str(err).split())})") from None
        if not isinstance(raw, dict):
            raise ReproduceError(f"recipe {path}: expected a mapping of sections collect, dagger, train, eval")
        unknown = set(raw) - {"collect", "dagger", "train", "eval"}
        if unknown:
            raise ReproduceError(f"recipe {path}: unknown sections {sorted(unknown)}; valid: collect, dagger, train, eval")
        _check_recipe(raw, Path(path))
        col = raw.get("collect") or {}
        try:
            items = tuple(CollectItem(**it) for it in col.get("items", []))
        except TypeError as err:
            raise ReproduceError(f"recipe {path}: bad collect item: {err}") from None
        if not items:
            raise ReproduceError(f"recipe {path}: collect.items is empty")
        names = [it.name for it in items]
        if len(set(names)) != len(names):
            raise ReproduceError(f"recipe {path}: duplicate collect item names {names}")
        train = raw.get("train") or {}
        if not train.get("models"):
            raise ReproduceError(f"recipe {path}: train.models is empty")
        recipe = cls(items, int(col.get("workers", 1)), raw.get("dagger") or {}, train, raw.get("eval") or {},
                     str(path))
        for model in train["models"]:  # every model's TrainConfig, before any stage runs
            try:
                _train_config(recipe, model)
            except UserError as err:
                raise ReproduceError(f"recipe {path}: train config of {model}: {err}") from None
        return recipe


class Run:
    """A reproduction run directory: done markers and stage timings."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        (self.root / "done").mkdir(parents=True, exist_ok=True)

    def done(self, step: str) -> bool:
        return (self.root / "done" / step).is_file()

    def mark(self, step: str, info: dict[str, Any]) -> None:
        path = self.root / "done" / step
        path.write_text(json.dumps(info, indent=2))
        timings_path = self.root / "timings.json"
        timings = json.loads(timings_path.read_text()) if timings_path.is_file() else {}
        timings[step] = info.get("wall_s")
        timings_path.write_text(json.dumps(timings, indent=2))


def _merge(root: Path, parts: list[Path]) -> Path:
    """A dataset `root` whose manifest lists the episodes of every dataset in `parts` (missing ones skipped)."""
    from core.errors import DatasetError
    from sim.recorder import merge_datasets

    if not any((part / "dataset.json").is_file() for part in parts):
        raise ReproduceError(f"no collected data under {root.parent}")
    try:
        return merge_datasets(root, parts, skip_missing=True)
    except DatasetError as e:
        raise ReproduceError(str(e)) from None


def stage_collect(run: Run, recipe: Recipe) -> None:
    """Every collection item into data/<item>/, resuming a partly collected item."""
    from sim.collect import check_world_version, collect
    from sim.recorder import read_manifest

    for item in recipe.collect:
        step = f"collect-{item.name}"
        out = run.root / "data" / item.name
        episodes = read_manifest(out) if (out / "manifest.jsonl").is_file() else []
        check_world_version(out, episodes)  # a run folder of older worlds must not be trained on
        if run.done(step):
            continue
        have = len(episodes)
        t0 = time.monotonic()
        if have < item.episodes:
            collect(item.task, item.episodes - have, out, workers=recipe.collect_workers, seed=item.seed,
                    scenario=item.scenario, noise_rate=item.noise_rate, resume=have > 0 or out.exists())
        run.mark(step, {"wall_s": round(time.monotonic() - t0, 1), "episodes": item.episodes})


def _train_config(recipe: Recipe, model: str, **extra: Any):
    from controller.train import TrainConfig

    d = {"epochs": int(recipe.train.get("epochs", 12)), **recipe.train.get("overrides", {}),
         **recipe.train.get("per_model", {}).get(model, {}), **extra}
    return TrainConfig.from_dict(d)


def _train(run: Run, step: str, model: str, data: Path, out: Path, cfg, model_cfg: str) -> dict[str, Any]:
    from controller.train import train

    if run.done(step):
        return json.loads((run.root / "done" / step).read_text())
    t0 = time.monotonic()
    resume = (out / "last" / "train_state.pt").is_file()
    res = train(model, data, out, cfg, model_cfg=model_cfg, resume=resume)
    info = {"wall_s": round(time.monotonic() - t0, 1), "train_loss": res.train_loss, "val_loss": res.val_loss,
            "frames_per_s": res.frames_per_s, "epochs": res.epochs_done, "config": cfg.to_dict()}
    run.mark(step, info)
    return info


def stage_dagger(run: Run, recipe: Recipe) -> None:
    """HG-DAgger for the elevator: a warm-up `decision` drives, the expert corrects, both recorded."""
    dag = recipe.dagger
    if not dag or run.done("dagger"):
        return
    expert_data = _merge(run.root / "data" / "expert", [run.root / "data" / it.name for it in recipe.collect])
    warm = run.root / "checkpoints" / "_dagger-warmup"
    cfg = _train_config(recipe, "decision", epochs=int(dag.get("warmup_epochs", 4)))
    _train(run, "dagger-warmup", "decision", expert_data, warm, cfg, recipe.train.get("config", "default"))
    t0 = time.monotonic()
    n = collect_dagger(warm / "best", run.root / "data" / "dagger", dag.get("task", "elevator"),
                       int(dag.get("episodes", 20)), int(dag.get("seed", 6000)))
    run.mark("dagger", {"wall_s": round(time.monotonic() - t0, 1), "episodes": n})


def collect_dagger(checkpoint: Path, out: Path, task: str, episodes: int, seed: int,
                   scenario: str | None = None, takeover: bool = True, expert: dict | None = None) -> int:
    """Learner-driven episodes labelled by the privileged expert (sim.collect.run_episode), appended to `out`.

    takeover True (HG-DAgger): the expert takes over when the learner deviates; False (DAgger,
    on-policy): the learner drives every step and the expert labels every frame it sees.
    `scenario` is a scenario name or YAML path of `task` (default: the task's own). Returns the
    number of episodes in `out`. `expert`: ExpertConfig fields over its defaults.
    """
    from tqdm import tqdm

    from controller import Policy
    from sim.collect import run_episode
    from sim.env import make_env
    from sim.expert import driving_style, expert_config, make_expert
    from sim.recorder import DatasetWriter, write_episode_file
    from stack.experiments.evaluate import _PolicyAgent

    env = make_env(task, scenario=scenario, render=True)
    agent = _PolicyAgent(Policy.load(checkpoint, runtime="torch"), env_hz=1.0 / env.config.dt_s)
    cam = env.config.camera  # the writer creates `out`: only after the task and checkpoint are known good
    writer = DatasetWriter(out, fps=1.0 / env.config.dt_s, image_size=(cam.height, cam.width),
                           resume=out.exists())
    start = writer.next_index()
    for i in tqdm(range(start, episodes), desc=f"{'hg-dagger' if takeover else 'dagger'} {task}", unit="ep"):
        labeller = make_expert(env, expert_config(expert, seed=seed + i))
        agent.reset()
        gate = None if takeover else (lambda *_: False)
        buf, res, _ = run_episode(env, labeller, seed=seed + i, learner=lambda obs: agent.act(obs, env),
                                  takeover=gate)
        arrays = buf.arrays()
        rel = write_episode_file(out, i, arrays)
        writer.append({"file": rel, "episode": i, "task": task, "seed": seed + i, "n_frames": len(buf),
                       "success": res.success, "sr_steps": res.steps_done, "n_steps": res.n_steps,
                       "steps_done": res.steps_done, "events": list(res.events), "scenario": scenario or task,
                       "expert_noise": 0.0, **({"expert": dict(expert)} if expert else {}),
                       "expert_style": driving_style(labeller.config), "takeover": takeover, "on_policy": not takeover,
                       "expert_frames": int(arrays["expert_driving"].sum())})
    return episodes


def stage_train(run: Run, recipe: Recipe, models: tuple[str, ...] | None = None) -> None:
    """A short learning-rate check per model, then the full training on all the data."""
    parts = [run.root / "data" / it.name for it in recipe.collect] + [run.root / "data" / "dagger"]
    data = _merge(run.root / "data" / "all", parts)
    check = recipe.train.get("hparam_check") or {}
    model_cfg = recipe.train.get("config", "default")
    for model in models or tuple(recipe.train["models"]):
        scale = 1.0
        scales = check.get("base_lr_scales") or []
        if len(scales) > 1:
            results = {}
            for s in scales:
                base = _train_config(recipe, model)
                cfg = _train_config(recipe, model, epochs=int(check.get("epochs", 2)), base_lr=base.base_lr * s)
                if check.get("sequences_per_epoch"):
                    cfg = dataclasses.replace(cfg, dataset=dataclasses.replace(
                        cfg.dataset, sequences_per_epoch=int(check["sequences_per_epoch"])))
                info = _train(run, f"hparam-{model}-x{s:g}", model, data, run.root / "hparam" / f"{model}-x{s:g}",
                              cfg, model_cfg)
                results[s] = info["val_loss"] if info["val_loss"] is not None else info["train_loss"]
            scale = min(results, key=results.get)
            (run.root / "hparam").mkdir(exist_ok=True)
            (run.root / "hparam" / f"{model}.json").write_text(json.dumps(
                {"tried_base_lr_scales": {str(k): v for k, v in results.items()}, "chosen": scale}, indent=2))
        base = _train_config(recipe, model)
        cfg = dataclasses.replace(base, base_lr=base.base_lr * scale)
        _train(run, f"train-{model}", model, data, run.root / "checkpoints" / model, cfg, model_cfg)
        if not run.done(f"export-{model}"):
            from controller.export import export_checkpoint

            rec = export_checkpoint(run.root / "checkpoints" / model / "best")  # runtime "auto" picks the faster
            run.mark(f"export-{model}", {"wall_s": None, **{k: v for k, v in rec.items() if k.endswith("hz")}})


def stage_eval(run: Run, recipe: Recipe, bench_json: Path | None) -> list:
    """Tables I, II and the held-out conditions, N trials per cell, into eval/."""
    from tqdm import tqdm

    from stack.experiments.evaluate import EXPERT, EvalConfig, checkpoint_path, evaluate, jobs_for, write_results
    from stack.experiments.report import write_tables

    ev = recipe.eval
    all_cells, all_trials = [], []
    missing: set[str] = set()
    t0 = time.monotonic()
    for part in ("table1", "table2", "heldout"):
        spec = ev.get(part)
        if not spec:
            continue
        trained = [m for m in spec["models"] if m == EXPERT or checkpoint_path(run.root / "checkpoints", m).is_dir()]
        missing |= set(spec["models"]) - set(trained)
        if not trained:
            continue
        if len(trained) < len(spec["models"]):
            log.warning("eval %s: no checkpoint for %s (not trained yet); their rows stay empty", part,
                        ", ".join(sorted(set(spec["models"]) - set(trained))))
        spec = {**spec, "models": trained}
        cache = run.root / "eval" / part / "trials.jsonl"
        marker = run.root / "done" / f"eval-{part}"
        same = marker.is_file() and json.loads(marker.read_text()).get("models") == trained
        if same and cache.is_file():
            from stack.experiments.evaluate import Trial, aggregate

            trials = [Trial(**json.loads(line)) for line in cache.read_text().splitlines() if line.strip()]
            cells = aggregate(trials)
        else:
            cfg = EvalConfig(models=tuple(spec["models"]), tasks=tuple(spec["tasks"]),
                             trials=int(ev.get("trials", 20)), seed=int(ev.get("seed", 10_000)),
                             conditions=tuple(spec.get("conditions", ["default"])),
                             checkpoints=run.root / "checkpoints", workers=int(ev.get("workers", 2)))
            total = len(jobs_for(cfg))
            cells, trials = evaluate(cfg, progress=lambda it, t=total, p=part: tqdm(it, total=t, desc=f"eval {p}"))
            write_results(run.root / "eval" / part, cells, trials)
            run.mark(f"eval-{part}", {"wall_s": round(time.monotonic() - t0, 1), "models": trained})
        all_cells += cells
        all_trials += trials
    write_results(run.root / "eval", all_cells, all_trials,
                  {"recipe": Path(recipe.source).name, "not_trained": sorted(missing)})
    write_tables(run.root / "eval", all_cells, bench_json)
    return all_cells


def recipe_path(budget: str, config: Path | None) -> Path:
    """The recipe file of a budget, or the user's own."""
    if config is not None:
        return Path(config)
    if budget not in BUDGETS:
        raise ReproduceError(f"budget = {budget!r}; valid: {', '.join(BUDGETS)}")
    return CONFIG_DIR / f"{budget}.yaml"


def stage_figures(run: Run, recipe: Recipe) -> list[Path]:
    """t-SNE of pooled features (decision vs shared memory), loop trajectories, training curves."""
    from stack.experiments.evaluate import EXPERT
    from stack.experiments.figures import load_trials, pooled_features, training_curves, trajectories, tsne

    figs = run.root / "figures"
    out = []
    curves = {m: run.root / "checkpoints" / m / "losses.csv" for m in recipe.train["models"]
              if (run.root / "checkpoints" / m / "losses.csv").is_file()}
    out.append(training_curves(curves, figs / "training_curves.png"))
    trials_path = run.root / "eval" / "trials.jsonl"
    pair = ("decision", "decision-shared-memory")
    if trials_path.is_file():
        trials = load_trials(trials_path)
        out.append(trajectories(trials, pair, "loop", figs / "loop_trajectories.png"))
        evaluated = {t["model"] for t in trials if t["task"] == "blindspot"}
        models = tuple(m for m in ("decision", "cnn-lstm", "decision-no-memory", EXPERT) if m in evaluated)
        if models:
            out.append(trajectories(trials, models, "blindspot", figs / "blindspot_trajectories.png"))
    data = run.root / "data" / "all"
    feats = {}
    for model in pair:
        ckpt = run.root / "checkpoints" / model / "best"
        if ckpt.is_dir():
            feats[model] = pooled_features(ckpt, data, tasks=("loop", "corridor"))
    if feats:
        out.append(tsne(feats, figs / "tsne_modes.png"))
    return out


def reproduce(budget: str = "small", out: Path = Path("runs/repro"), config: Path | None = None,
              stages: tuple[str, ...] = ("collect", "dagger", "train", "eval", "figures"),
              models: tuple[str, ...] | None = None, bench_json: Path | None = None) -> dict[str, Any]:
    """The whole pipeline; each stage skips what its done markers say is finished."""
    recipe = Recipe.load(recipe_path(budget, config))
    valid = ("collect", "dagger", "train", "eval", "figures")
    bad = [s for s in stages if s not in valid]
    if bad:
        raise ReproduceError(f"stages: unknown {bad}; valid: {', '.join(valid)}")
    if models is not None:
        unknown = sorted(set(models) - set(recipe.train["models"]))
        if unknown:
            raise ReproduceError(f"--models: {unknown} not in the recipe's train.models {recipe.train['models']}")
    out = check_output_dir(out)

    def started() -> bool:  # a step done or data written: kept, for the rerun to resume
        done = out / "done"
        return (done.is_dir() and any(done.iterdir())) or any(
            p.name not in ("done", "recipe.yaml") for p in (out.iterdir() if out.is_dir() else ()))

    # a run that fails before it wrote anything leaves nothing behind
    with removed_on_failure(out, keep=started):
        return _run_stages(Run(out), recipe, valid, stages, models, bench_json)


def _run_stages(run: Run, recipe: Recipe, valid: tuple[str, ...], stages: tuple[str, ...],
                models: tuple[str, ...] | None, bench_json: Path | None) -> dict[str, Any]:
    (run.root / "recipe.yaml").write_text(Path(recipe.source).read_text())
    for stage in valid:
        if stage not in stages:
            continue
        t0 = time.monotonic()
        log.info("stage %s", stage)
        if stage == "collect":
            stage_collect(run, recipe)
        elif stage == "dagger":
            stage_dagger(run, recipe)
        elif stage == "train":
            stage_train(run, recipe, models)
        elif stage == "eval":
            stage_eval(run, recipe, bench_json)
        else:
            stage_figures(run, recipe)
        log.info("stage %s took %.0f s", stage, time.monotonic() - t0)
    timings = run.root / "timings.json"
    return json.loads(timings.read_text()) if timings.is_file() else {}
