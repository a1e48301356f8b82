"""Seeded evaluation trials of controllers (and the expert) on the simulator's tasks.

`evaluate(EvalConfig)` runs N trials of every (model, task, condition) cell and
returns `Cell`s with SR and CR computed by `sim.metrics` (the one SR/CR module).
Trial i of every cell uses seed `seed + i`, so all models face the same worlds.
Trials are spread over worker processes (one thread each: the simulator and the
model share the cores).
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from core.argtypes import MAX_TRIALS
from core.errors import UserError

log = logging.getLogger(__name__)

EXPERT = "expert"

# Held-out test conditions, as scenario parameter overrides (no code per condition).
CONDITIONS: dict[str, dict[str, object]] = {
    "default": {},
    "night": {"lighting": "night"},
    "unseen-textures": {"textures": "unseen"},
}


class EvalError(UserError):
    """Bad evaluation input: unknown model, task, condition, or a missing checkpoint."""


@dataclass(frozen=True)
class EvalConfig:
    """What to evaluate: models (registry names or `expert`), tasks, conditions, trials per cell."""

    models: tuple[str, ...]
    tasks: tuple[str, ...]
    trials: int = 20
    seed: int = 10_000
    conditions: tuple[str, ...] = ("default",)
    checkpoints: Path = Path("results/checkpoints")
    scenario: Path | None = None
    runtime: str = "auto"
    workers: int = 2
    record_trajectories: bool = True

    def __post_init__(self) -> None:
        if not self.models:
            raise EvalError("models: give at least one model name (or `expert`)")
        if not self.tasks and self.scenario is None:
            raise EvalError("tasks: give at least one task name, or a --scenario file")
        if not isinstance(self.trials, int) or not 1 <= self.trials <= MAX_TRIALS:
            raise EvalError(f"trials = {self.trials!r}: must be an integer 1..{MAX_TRIALS} (run several seeds for more)")
        if not isinstance(self.workers, int) or self.workers < 1:
            raise EvalError(f"workers = {self.workers!r}: must be an integer >= 1")
        bad = [c for c in self.conditions if c not in CONDITIONS]
        if bad:
            raise EvalError(f"conditions: unknown {bad}; valid: {', '.join(CONDITIONS)}")
        if self.scenario is not None and not Path(self.scenario).is_file():
            raise EvalError(f"scenario = {str(self.scenario)!r}: no such file")
        if self.scenario is not None:
            from sim.env import load_scenario

            load_scenario(None, Path(self.scenario))  # the simulator's validator: unknown keys, bad values


@dataclass
class Trial:
    """One trial's outcome, with the driven path (x, y, yaw, level per step) when recorded."""

    model: str
    task: str
    condition: str
    seed: int
    n_steps: int
    steps_done: int
    collisions: int
    time_s: float
    events: list[str] = field(default_factory=list)
    path: list[list[float]] = field(default_factory=list)


@dataclass
class Cell:
    """One row of the results: SR and CR (fractions) of a model on a task under a condition."""

    model: str
    task: str
    condition: str
    trials: int
    sr: float
    cr: float

    @property
    def sr_ci95(self) -> tuple[float, float]:
        """The Wilson 95 % interval of `sr` (results.json carries it beside sr)."""
        from sim.metrics import wilson_interval

        lo, hi = wilson_interval(round(self.sr * self.trials), self.trials)
        return round(lo, 4), round(hi, 4)

    def to_dict(self) -> dict:
        return {**asdict(self), "sr_ci95": list(self.sr_ci95)}


def checkpoint_path(checkpoints: Path, model: str) -> Path:
    """Where the reproduction pipeline keeps (and eval looks for) the checkpoint of `model`."""
    return Path(checkpoints) / model / "best"


def _scenario_for(task: str, condition: str, scenario: Path | None):
    overrides = CONDITIONS[condition]
    if scenario is not None:
        import yaml

        spec = yaml.safe_load(Path(scenario).read_text())
        spec.setdefault("params", {}).update(overrides)
        return spec
    return {"task": task, "params": dict(overrides)} if overrides else None


def make_agent(model: str, task: str, checkpoints: Path, runtime: str) -> Callable:
    """An `act(obs, env) -> action` callable with a `reset()` for a model name or the expert."""
    if model == EXPERT:
        return _ExpertAgent(task)
    from controller import Policy

    path = checkpoint_path(checkpoints, model)
    if not path.exists():
        raise EvalError(f"no checkpoint for model {model!r} at {path}; train it first "
                        f"(decision-nav train --model {model} ...) or pass --checkpoints DIR")
    return _PolicyAgent(Policy.load(path, runtime=runtime))


class _ExpertAgent:
    """The simulator's privileged expert (it reads the env's true state), as an agent."""

    def __init__(self, task: str) -> None:
        self.task = task
        self.expert = None

    def reset(self) -> None:
        self.expert = None  # built on the first step, for the episode's env

    def act(self, obs: dict, env) -> np.ndarray:
        if self.expert is None:
            from sim import make_expert

            self.expert = make_expert(env)
            self.expert.reset()
        return np.asarray(self.expert.act(env), dtype=np.float64)


class _PolicyAgent:
    """Adapts a controller Policy (frame, mode -> command) to the trial loop.

    The policy was trained on frames `fps / step_hz` simulator steps apart, so it
    is stepped on every such frame and its command is held in between, as the
    running stack does.
    """

    def __init__(self, policy, env_hz: float = 15.0) -> None:
        self.policy = policy
        self.every = max(1, round(env_hz / float(getattr(policy, "step_hz", env_hz))))
        self._t = 0
        self._action = np.zeros(2)

    def reset(self) -> None:
        self.policy.reset()
        self._t = 0
        self._action = np.zeros(2)

    def act(self, obs: dict, env) -> np.ndarray:
        if self._t % self.every == 0:
            cmd = self.policy.step(obs["rgb"], int(obs["mode"]))
            self._action = np.array([cmd.velocity, cmd.yaw_rate], dtype=np.float64)
        self._t += 1
        return self._action


def run_trial(agent, task: str, seed: int, condition: str = "default", scenario: Path | None = None,
              model: str = "", record_path: bool = True) -> Trial:
    """Drive one seeded trial to its end and return its step accounting."""
    from sim import make_env

    env = make_env(task, scenario=_scenario_for(task, condition, scenario), seed=seed)
    try:
        obs, info = env.reset(seed=seed)
        agent.reset()
        path: list[list[float]] = []
        collisions = 0
        while True:
            action = agent.act(obs, env)
            obs, _, terminated, truncated, info = env.step(action)
            collisions += int(bool(info.get("collision", False)))
            if record_path:
                path.append([round(float(v), 3) for v in info["pose"]])
            if terminated or truncated:
                break
        return Trial(model, task, condition, seed, int(info["n_steps"]), int(info["steps_done"]),
                     collisions, float(info["time_s"]), list(info.get("events", [])), path)
    finally:
        close = getattr(env, "close", None)
        if close is not None:
            close()


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)
    os.environ.setdefault("LP_NUM_THREADS", "0")


_AGENTS: dict[tuple, object] = {}  # a worker's loaded agents, by everything that decides the weights


def _run_job(job: tuple) -> Trial:
    model, task, condition, seed, scenario, checkpoints, runtime, record = job
    key = (model, task, str(checkpoints), runtime)
    if key not in _AGENTS:
        _AGENTS[key] = make_agent(model, task, checkpoints, runtime)
    return run_trial(_AGENTS[key], task, seed, condition, scenario, model, record)


def jobs_for(cfg: EvalConfig) -> list[tuple]:
    """Every (model, task, condition, seed) trial of the config, as picklable jobs."""
    tasks = cfg.tasks or (str(_scenario_for("", "default", cfg.scenario)["task"]),)
    return [
        (model, task, cond, cfg.seed + i, cfg.scenario, cfg.checkpoints, cfg.runtime, cfg.record_trajectories)
        for model in cfg.models for task in tasks for cond in cfg.conditions for i in range(cfg.trials)
    ]


def evaluate(cfg: EvalConfig, progress: Callable[[Iterable], Iterable] | None = None) -> tuple[list[Cell], list[Trial]]:
    """Run every trial of `cfg` and aggregate SR/CR per cell (with `sim.metrics`)."""
    from sim import task_names

    valid = set(task_names())
    bad = [t for t in cfg.tasks if t not in valid]
    if bad:
        raise EvalError(f"tasks: unknown {bad}; valid: {', '.join(sorted(valid))}")
    for model in cfg.models:  # fail before any trial runs
        if model != EXPERT:
            from controller import MODELS

            if model not in MODELS:
                raise EvalError(f"models: unknown {model!r}; valid: {EXPERT}, {', '.join(MODELS)}")
            if not checkpoint_path(cfg.checkpoints, model).exists():
                raise EvalError(f"no checkpoint for model {model!r} at {checkpoint_path(cfg.checkpoints, model)}")
            from controller.checkpoint import read_meta

            read_meta(checkpoint_path(cfg.checkpoints, model))  # a broken config.json fails here, not in a worker
    jobs = jobs_for(cfg)
    wrap = progress or (lambda it: it)
    if cfg.workers == 1:
        _worker_init()
        _AGENTS.clear()  # in this process: the weights under a checkpoint path may have changed since
        trials = [t for t in wrap(map(_run_job, jobs))]
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(cfg.workers, mp_context=mp.get_context("spawn"), initializer=_worker_init) as pool:
            trials = list(wrap(pool.map(_run_job, jobs)))
    return aggregate(trials), trials


def evaluate_checkpoint(checkpoint: Path, model: str, tasks: tuple[str, ...], trials: int, seed: int, *,
                        scenario: Path | None = None, workers: int = 1,
                        record_trajectories: bool = True) -> tuple[list[Cell], list[Trial]]:
    """`evaluate` one checkpoint directory wherever it lies (a training run's last/, say), through a
    temporary CHECKPOINTS/<model>/best link, in the torch runtime."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="eval-checkpoint-") as d:
        (Path(d) / model).mkdir()
        (Path(d) / model / "best").symlink_to(Path(checkpoint).resolve(), target_is_directory=True)
        cfg = EvalConfig(models=(model,), tasks=tuple(tasks), trials=trials, seed=seed, checkpoints=Path(d),
                         scenario=scenario, runtime="torch", workers=workers,
                         record_trajectories=record_trajectories)
        return evaluate(cfg)


def aggregate(trials: list[Trial]) -> list[Cell]:
    """SR/CR per (model, task, condition), in first-seen order."""
    from sim.metrics import TrialResult, completion_rate, success_rate

    groups: dict[tuple[str, str, str], list[TrialResult]] = {}
    for t in trials:
        groups.setdefault((t.model, t.task, t.condition), []).append(
            TrialResult(t.task, t.n_steps, t.steps_done, t.seed, tuple(t.events)))
    return [Cell(m, task, c, len(rs), success_rate(rs), completion_rate(rs)) for (m, task, c), rs in groups.items()]


def write_results(out: Path, cells: list[Cell], trials: list[Trial], meta: dict | None = None) -> Path:
    """results.json (`{"cells": [...]}` plus metadata), results.csv, and trials.jsonl under `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"cells": [c.to_dict() for c in cells], **(meta or {})}
    lines = ["model,task,condition,trials,sr,cr"]
    lines += [f"{c.model},{c.task},{c.condition},{c.trials},{c.sr:.3f},{c.cr:.3f}" for c in cells]
    # results.json last, each file replaced whole: a results.json is never beside another run's trials
    _write_atomic(out / "trials.jsonl", "".join(json.dumps(asdict(t)) + "\n" for t in trials))
    _write_atomic(out / "results.csv", "\n".join(lines) + "\n")
    path = out / "results.json"
    _write_atomic(path, json.dumps(doc, indent=2))
    return path


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def fmt_pct(x: float) -> str:
    """A fraction as a percentage for tables (`-` when missing)."""
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.0f}"
