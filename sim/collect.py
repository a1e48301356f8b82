"""Expert runs and dataset collection: `run_episode` (expert, noise injection, HG-DAgger takeover) and
`collect` (many episodes over worker processes into a dataset directory)."""

from __future__ import annotations

import logging
import multiprocessing as mp
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.expert import driving_style, expert_config, make_expert
from sim.metrics import TrialResult
from sim.recorder import DatasetWriter, EpisodeBuffer, write_episode_file

log = logging.getLogger(__name__)

Learner = Callable[[dict], np.ndarray]  # obs -> action
Takeover = Callable[..., bool]  # (env, expert_action, learner_action, expert_driving) -> expert drives next


@dataclass
class DeviationTakeover:
    """HG-DAgger gate: the expert takes over when the learner's command deviates from its own by more
    than the thresholds or an obstacle is close, and hands back after `hold_s` of agreement."""

    velocity_tol: float = 0.3
    yaw_rate_tol: float = 0.35
    min_clearance_m: float = 0.35
    hold_s: float = 1.0
    _agree_s: float = 0.0

    def __call__(self, env, expert_action, learner_action, expert_driving: bool) -> bool:
        d = np.abs(np.asarray(expert_action) - np.asarray(learner_action))
        close = env.session.clearance().obstacle_m < self.min_clearance_m
        bad = d[0] > self.velocity_tol or d[1] > self.yaw_rate_tol or close
        if bad:
            self._agree_s = 0.0
            return True
        if expert_driving:
            self._agree_s += env.dt
            return self._agree_s < self.hold_s
        return False


def run_episode(
    env,
    expert,
    *,
    seed: int | None = None,
    learner: Learner | None = None,
    takeover: Takeover | None = None,
    record: bool = True,
):
    """One episode. The executed action is the expert's (with its noise injection) or, with a learner,
    the learner's unless `takeover` hands control to the expert. Labels are always the expert's.

    Returns (EpisodeBuffer or None, TrialResult, last info).
    """
    obs, info = env.reset(seed=seed)
    expert.reset()
    if learner is not None and hasattr(learner, "reset"):
        learner.reset()
    takeover = takeover or (DeviationTakeover() if learner is not None else None)
    buf = EpisodeBuffer() if record else None
    expert_driving = learner is None
    while True:
        label = expert.act(env)
        if learner is None:
            executed = expert.perturb(label, env)
        else:
            proposal = np.asarray(learner(obs), float)
            expert_driving = bool(takeover(env, label, proposal, expert_driving))
            executed = label if expert_driving else proposal
        if buf is not None:
            buf.add(obs["rgb"], obs["mode"], label, executed, info["pose"], info["time_s"], expert_driving)
        obs, _, term, trunc, info = env.step(executed)
        if term or trunc:
            return buf, info["result"], info


@dataclass
class CollectJob:
    task: str
    scenario: str | None
    index: int
    seed: int
    root: str
    noise_rate: float
    compress: bool = True
    learner: str | None = None  # "package.module:factory" (HG-DAgger), factory() -> callable obs -> action
    noise_phases: tuple[str, ...] = ()
    expert: tuple[tuple[str, object], ...] = ()  # ExpertConfig fields over its defaults


_worker_env = {}
_worker_learner = {}


def load_learner(spec: str):
    """Import a learner factory from "package.module:function" and call it (no arguments)."""
    import importlib

    from sim.errors import SimError

    mod_name, _, fn_name = spec.partition(":")
    if not mod_name or not fn_name:
        raise SimError(f"--learner {spec!r}: expected package.module:function")
    try:
        factory = getattr(importlib.import_module(mod_name), fn_name)
    except (ImportError, AttributeError) as err:
        raise SimError(f"--learner {spec!r}: cannot import: {err}") from err
    return factory()


def _work(job: CollectJob) -> dict:
    """Worker: run one episode and write its file; returns the manifest entry (without file/n_frames)."""
    from sim.env import make_env

    key = (job.task, job.scenario)
    if key not in _worker_env:
        _worker_env.clear()
        _worker_env[key] = make_env(job.task, scenario=job.scenario, render=True)
    env = _worker_env[key]
    cfg = expert_config(dict(job.expert), noise_rate_per_s=job.noise_rate, noise_phases=job.noise_phases, seed=job.seed)
    expert = make_expert(env, cfg)
    learner = None
    if job.learner:
        if job.learner not in _worker_learner:
            _worker_learner[job.learner] = load_learner(job.learner)
        learner = _worker_learner[job.learner]
    buf, res, _ = run_episode(env, expert, seed=job.seed, learner=learner)
    arrays = buf.arrays()
    rel = write_episode_file(Path(job.root), job.index, arrays, job.compress)
    return {
        "file": rel,
        "episode": job.index,
        "task": job.task,
        "seed": job.seed,
        "n_frames": len(buf),
        "success": res.success,
        "sr_steps": res.steps_done,
        "n_steps": res.n_steps,
        "steps_done": res.steps_done,
        "events": list(res.events),
        "scenario": job.scenario or job.task,
        "world_version": type(env.task).WORLD_VERSION,
        "expert_noise": job.noise_rate,
        "noise_phases": list(job.noise_phases),
        **({"expert": dict(job.expert)} if job.expert else {}),
        "expert_style": driving_style(cfg),
        "takeover": learner is not None,
        "learner": job.learner,
        "expert_frames": int(arrays["expert_driving"].sum()),
    }


def _init_worker() -> None:
    import os

    os.environ.setdefault("LP_NUM_THREADS", "0")
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def check_world_version(root: str | Path, episodes: list) -> None:
    """A SimError when an episode of dataset `root` was recorded on an older generation of its task's
    worlds (`Task.WORLD_VERSION`; 1 where the manifest predates it): the same seed now builds another
    world, so such episodes must not be resumed or trained on beside today's."""
    from sim.errors import SimError
    from sim.tasks import TASKS

    for e in episodes:
        task = TASKS.get(e.task)
        have = e.extra.get("world_version", 1)
        if task is not None and have != task.WORLD_VERSION:
            raise SimError(f"{root}: episode {e.episode} was recorded on {e.task} worlds of generation {have}, "
                           f"today's are generation {task.WORLD_VERSION} (sim/tasks/{e.task}.py, WORLD_VERSION); "
                           "remove the folder or give another output folder")


def collect(
    task: str,
    episodes: int,
    out: str | Path,
    *,
    workers: int = 1,
    seed: int = 0,
    scenario: str | None = None,
    noise_rate: float = 0.0,
    resume: bool = False,
    progress: bool = True,
    compress: bool = True,
    learner: str | None = None,
    noise_phases: tuple[str, ...] = (),
    expert: dict | None = None,
) -> list[dict]:
    """Collect `episodes` episodes into dataset `out`; episode i uses seed + i and task i mod len(tasks).

    task: one task or a comma-separated list (mixed datasets). learner: "package.module:factory" for
    HG-DAgger collection (the learner drives, the expert takes over; labels are the expert's).
    noise_phases: the task phases in which noise bursts start (empty: all; see ExpertConfig).
    expert: ExpertConfig fields over its defaults (recorded in each manifest entry).
    """
    from sim.env import load_scenario
    from sim.errors import SimError
    from sim.tasks import get_task

    tasks = [t.strip() for t in task.split(",") if t.strip()]
    if scenario is not None and len(tasks) > 1:
        raise SimError("--scenario applies to one task; give one --task with it")
    configs = [load_scenario(t, scenario).session for t in tasks]
    cam, dt = configs[0].camera, configs[0].dt_s
    for t, c in zip(tasks, configs, strict=True):
        if (c.camera.height, c.camera.width, c.dt_s) != (cam.height, cam.width, dt):
            raise SimError(f"task {t}: its camera/dt differ from {tasks[0]}'s; one dataset has one image size and rate")
    noise_phases = tuple(noise_phases)
    expert_config(expert, noise_rate_per_s=noise_rate, noise_phases=noise_phases)  # fail early on a bad value
    for t in tasks:
        have = get_task(t).PHASES
        if set(noise_phases) - set(have):
            raise SimError(f"--noise-phases {','.join(noise_phases)}: task {t} has no such phases "
                           f"(its phases: {', '.join(have) or 'none'})")
    if learner is not None:
        load_learner(learner)  # fail early, in the parent, with a clear message
    writer = DatasetWriter(out, fps=1.0 / dt, image_size=(cam.height, cam.width), resume=resume)
    check_world_version(writer.root, writer.existing)
    start = writer.next_index()
    jobs = [
        CollectJob(tasks[i % len(tasks)], scenario, i, seed + i, str(writer.root), noise_rate, compress, learner,
                   noise_phases, tuple(sorted((expert or {}).items())))
        for i in range(start, start + episodes)
    ]
    entries = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc=f"collect {task}", unit="ep")
    if workers <= 1:
        _init_worker()
        results = map(_work, jobs)
        pool = None
    else:
        # fork starts fast (the parent holds no GL context: it only validated the scenario); spawn elsewhere
        import sim.gl

        fork_ok = "fork" in mp.get_all_start_methods() and sim.gl._backend is None
        method = "fork" if fork_ok else "spawn"
        pool = mp.get_context(method).Pool(workers, initializer=_init_worker)
        results = pool.imap_unordered(_work, jobs)
    try:
        for entry in results:
            writer.append(entry)
            entries.append(entry)
            if bar is not None:
                bar.update(1)
    finally:
        if pool is not None:
            pool.terminate()
        if bar is not None:
            bar.close()
        _worker_env.clear()
        _worker_learner.clear()
    return entries


def evaluate_expert(
    task: str, trials: int, *, seed: int = 0, scenario: str | None = None, render: bool = False, progress: bool = False
) -> list[TrialResult]:
    """Run the expert for `trials` seeded trials (seed + i) and return their results."""
    from sim.env import make_env

    env = make_env(task, scenario=scenario, render=render)
    expert = make_expert(env)
    out = []
    it = range(trials)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"expert {task}", unit="trial")
    try:
        for i in it:
            _, res, _ = run_episode(env, expert, seed=seed + i, record=False)
            out.append(res)
    finally:
        env.close()
    return out


def evaluate_policy(
    task: str, policy: Learner, trials: int, *, seed: int = 0, scenario=None, progress: bool = False, **overrides
) -> list[TrialResult]:
    """Run a policy (obs -> [velocity, yaw_rate]; optional `reset()` per trial) for `trials` seeded trials
    of `task` with rendering on, and return their results (SR/CR with `sim.metrics`)."""
    from sim.env import make_env

    env = make_env(task, scenario=scenario, render=True, **overrides)
    out = []
    it = range(trials)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"policy {task}", unit="trial")
    try:
        for i in it:
            obs, _ = env.reset(seed=seed + i)
            if hasattr(policy, "reset"):
                policy.reset()
            while True:
                obs, _, term, trunc, info = env.step(np.asarray(policy(obs), float))
                if term or trunc:
                    out.append(info["result"])
                    break
    finally:
        env.close()
    return out
