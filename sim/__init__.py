"""sim layer: MuJoCo worlds, a kinematic Spot, the paper's tasks, SR/CR, experts, the dataset recorder.

Public API (heavy imports happen lazily inside the functions):
`make_env`, `TASKS`, `task_names`, `make_expert`, `SimSession`, `world_from_map`.
"""

from __future__ import annotations

from core.lazy import lazy_exports


def make_env(task, *, scenario=None, seed=None, render=True, **overrides):
    """A NavEnv for a task (see `sim.env.make_env`)."""
    from sim.env import make_env as _make_env

    return _make_env(task, scenario=scenario, seed=seed, render=render, **overrides)


def make_expert(task_or_env, config=None):
    """The privileged expert of a task (see `sim.expert.make_expert`)."""
    from sim.expert import make_expert as _make_expert

    return _make_expert(task_or_env, config)


_LAZY = {
    "TASKS": "sim.tasks",
    "get_task": "sim.tasks",
    "task_names": "sim.tasks",
    "SimSession": "sim.session",
    "world_from_map": "sim.mapworld",
}

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)


__all__ = ["TASKS", "SimSession", "get_task", "make_env", "make_expert", "task_names", "world_from_map"]
