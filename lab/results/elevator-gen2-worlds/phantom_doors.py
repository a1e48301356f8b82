"""Which elevator trial seeds drew a decoration across the doorway in generation 1 of the task's worlds,
beside where trials failed.

    python lab/results/elevator-gen2-worlds/phantom_doors.py [<trials.jsonl> ...]
    python lab/results/elevator-gen2-worlds/phantom_doors.py --count FIRST:N [FIRST:N ...]

Generation 1 (before sim/tasks/base.py kept decorations DECORATION_CLEARANCE_M clear of elevator
doorways) is rebuilt here by decorating as if the world had no elevator: the random draws are the same,
so each seed's generation-1 world is reproduced. Per seed 10000-10019: the decoration doors (0.9 m wide)
overlapping the 1.1 m doorway and the posters within 0.5 m of it, on the hall's side of the cabin's front
wall; per trials file, the seeds that failed. Then, per file, failures on seeds with a door across the
doorway against the others. With --count: only how many of the seeds FIRST .. FIRST + N - 1 had a door
across the doorway (a collection's episode i has seed FIRST + i).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import sim.tasks.base as base
from sim.env import make_env
from sim.tasks.elevator import task_cabin

SEEDS = range(10000, 10020)


def generation_1_items(seed: int) -> list[str]:
    real = base.decorate

    def without_elevators(world, *args, **kwargs):
        kept, world.elevators = world.elevators, []
        try:
            real(world, *args, **kwargs)
        finally:
            world.elevators = kept

    base.decorate = without_elevators
    try:
        env = make_env("elevator", seed=seed, render=False)
        env.reset(seed=seed)
        world = env.session.world
        env.close()
    finally:
        base.decorate = real
    e = task_cabin()
    x0, half = e.x + e.front_u(), e.door_width_m / 2
    items = [f"door {d.y:+.2f}" for d in world.doors
             if d.level == 1.0 and abs(d.x - x0) < 0.05 and abs(d.y - e.y) < half + d.width_m / 2]
    items += [f"poster {o.y:+.2f}" for o in world.obstacles
              if o.kind == "poster" and o.level == 1.0 and abs(o.x - x0) < 0.05 and abs(o.y - e.y) < half + 0.5]
    return items


def failed_seeds(path: str) -> set[int]:
    trials = [json.loads(line) for line in Path(path).read_text().splitlines()]
    return {t["seed"] for t in trials if t["steps_done"] < t["n_steps"]}


def has_door(items: list[str]) -> bool:
    return any(i.startswith("door") for i in items)


def count(ranges: list[str]) -> None:
    total = hit = 0
    for r in ranges:
        first, n = (int(v) for v in r.split(":"))
        k = sum(has_door(generation_1_items(s)) for s in range(first, first + n))
        print(f"seeds {first}..{first + n - 1}: {k} of {n} had a decoration door across the doorway")
        total, hit = total + n, hit + k
    print(f"all: {hit} of {total} ({100 * hit / total:.0f} %)")


def main(paths: list[str]) -> None:
    items = {s: generation_1_items(s) for s in SEEDS}
    failed = {p: failed_seeds(p) for p in paths}
    for s in SEEDS:
        marks = " ".join("F" if s in failed[p] else "." for p in paths)
        print(f"{s}  {marks}  {', '.join(items[s]) or '-'}")
    door = {s for s in SEEDS if has_door(items[s])}
    print(f"{len(door)} of {len(SEEDS)} seeds had a decoration door across the doorway")
    for p in paths:
        f = failed[p]
        print(f"{p}: failed {len(f & door)} of {len(door)} with a door across, {len(f - door)} of "
              f"{len(SEEDS) - len(door)} without")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--count"]:
        count(sys.argv[2:])
    else:
        main(sys.argv[1:])
