"""The task registry: name -> Task class (explicit registration)."""

from __future__ import annotations

from sim.errors import SimError
from sim.tasks.base import Task
from sim.tasks.campus import CampusTask
from sim.tasks.elevator import ElevatorTask
from sim.tasks.pedestrian import PedestrianTask
from sim.tasks.route import BlindspotTask, CorridorTask, LoopTask

TASKS: dict[str, type[Task]] = {}


def register_task(cls: type[Task]) -> type[Task]:
    """Add a task class under its `name`."""
    if cls.name in TASKS:
        raise ValueError(f"task {cls.name!r} is already registered")
    TASKS[cls.name] = cls
    return cls


for _cls in (PedestrianTask, BlindspotTask, ElevatorTask, LoopTask, CorridorTask, CampusTask):
    register_task(_cls)


def task_names() -> list[str]:
    """The registered task names."""
    return list(TASKS)


def get_task(name: str) -> type[Task]:
    """The task class of `name`; the error lists the valid names."""
    try:
        return TASKS[name]
    except KeyError:
        raise SimError(f"unknown task {name!r}; valid tasks: {', '.join(TASKS)}") from None
