"""sim layer: MuJoCo worlds, a kinematic Spot, the paper's tasks, SR/CR, experts, the dataset recorder.

Public API (heavy imports happen lazily inside the functions):
`make_env`, `TASKS`, `task_names`, `make_expert`, `SimSession`, `world_from_map`.
"""

from __future__ import annotations


def make_env(task, *, scenario=None, seed=None, render=True, **overrides):
    """A NavEnv for a task (see `sim.env.make_env`)."""
    from sim.env import make_env as _make_env

    return _make_env(task, scenario=scenario, seed=seed, render=render, **overrides)


def make_expert(task_or_env, config=None):
    """The privileged expert of a task (see `sim.expert.make_expert`)."""
    from sim.expert import make_expert as _make_expert

    return _make_expert(task_or_env, config)


def __getattr__(name):
    if name in ("TASKS", "get_task", "task_names"):
        from sim import tasks

        return getattr(tasks, name)
    if name == "SimSession":
        from sim.session import SimSession

        return SimSession
    if name == "world_from_map":
        from sim.mapworld import world_from_map

        return world_from_map
    raise AttributeError(f"module 'sim' has no attribute {name!r}")


__all__ = ["TASKS", "SimSession", "get_task", "make_env", "make_expert", "task_names", "world_from_map"]
