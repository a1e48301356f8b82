"""Scene decoration: doors and posters on the walls, never across an elevator's doorway; episodes of an
older generation of a task's worlds refused."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point

import sim
from sim.collect import check_world_version, collect
from sim.errors import SimError
from sim.recorder import EpisodeInfo, read_manifest
from sim.tasks import TASKS
from sim.tasks.base import DECORATION_CLEARANCE_M, decorate
from sim.tasks.elevator import task_cabin
from sim.world import World, rect


def _decorations(world: World, level: float) -> list[tuple[str, float, float]]:
    items = [("door", d.x, d.y) for d in world.doors if d.level == level]
    return items + [("poster", o.x, o.y) for o in world.obstacles if o.kind == "poster" and o.level == level]


def test_decorate_keeps_doors_and_posters_off_an_elevators_doorway():
    e = task_cabin()
    x0 = e.x + e.front_u()
    world = World({1.0: rect(x0, -5.0, x0 + 6.0, 5.0)}, elevators=[e])  # the hall's wall runs across the doorway
    decorate(world, np.random.default_rng(0), 1.0, n_doors=30, n_posters=30, n_clutter=0)
    items = _decorations(world, 1.0)
    on_front = [it for it in items if abs(it[1] - x0) < 0.05]
    assert len(on_front) >= 3  # the front wall still gets its share, beside the doorway
    gap = e.doorway()
    assert min(gap.distance(Point(x, y)) for _, x, y in items) >= DECORATION_CLEARANCE_M


def test_no_elevator_task_world_hangs_a_door_or_poster_in_the_doorway():
    """Generation 1 drew a decoration door across the doorway in 9 of the 20 evaluation seeds."""
    gap = task_cabin().doorway()
    env = sim.make_env("elevator", render=False)
    try:
        for seed in range(10000, 10020):
            env.reset(seed=seed)
            for level in (1.0, 2.0):
                for kind, x, y in _decorations(env.session.world, level):
                    assert gap.distance(Point(x, y)) >= DECORATION_CLEARANCE_M, (seed, level, kind, x, y)
    finally:
        env.close()


def test_episodes_of_older_worlds_are_refused(tmp_path, monkeypatch):
    def episode(task, **extra):
        return EpisodeInfo("episodes/e.npz", 3, task, 4003, 10, True, 4, 4, [], extra)

    assert TASKS["elevator"].WORLD_VERSION == 2
    check_world_version(tmp_path, [episode("elevator", world_version=2), episode("corridor")])
    for old in ({}, {"world_version": 1}):  # recorded before the manifest carried it, or on generation 1
        with pytest.raises(SimError, match="episode 3 was recorded on elevator worlds of generation 1, today's are "
                                           "generation 2"):
            check_world_version(tmp_path, [episode("elevator", **old)])

    from stack.experiments.ladder import DataItem, Rung, _collect, _mark

    rung = Rung(task="corridor", collect=(DataItem(episodes=1, seed=50),), budget_minutes=1, max_updates=1)
    out = tmp_path / "data" / rung.collect[0].name
    collect("corridor", 1, out, seed=50, progress=False)
    assert read_manifest(out)[0].extra["world_version"] == 1
    _mark(tmp_path, f"collect-{rung.collect[0].name}", {})
    _collect(rung, tmp_path, workers=1)  # today's worlds: taken as collected
    monkeypatch.setattr(TASKS["corridor"], "WORLD_VERSION", 2)
    with pytest.raises(SimError, match="generation 1, today's are generation 2"):
        _collect(rung, tmp_path, workers=1)  # a collection marked done is checked too
    with pytest.raises(SimError, match="generation 1"):
        collect("corridor", 1, out, seed=51, resume=True, progress=False)
