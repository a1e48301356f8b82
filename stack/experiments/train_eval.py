"""The closed-loop evaluator a training run calls every `eval_every` updates (`decision-nav train --eval-every`).

It drives seeded trials of each task with the run's current weights (`last/`) in the simulator and
returns one learning-curve row per task (controller.curve). The controller layer only sees the
callable; this module lives at the top because it needs the simulator.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CurveEvaluator:
    """Trials per task at the seeds seed .. seed + trials - 1, `workers` processes, torch runtime
    (`scenario`: a scenario YAML file of the task instead of its default world)."""

    model: str
    tasks: tuple[str, ...]
    trials: int = 5
    seed: int = 20_000
    workers: int = 2
    scenario: Path | None = None

    def __call__(self, checkpoint: Path, updates: int) -> list[dict[str, Any]]:
        from stack.experiments.evaluate import evaluate_checkpoint

        cells, trials = evaluate_checkpoint(checkpoint, self.model, self.tasks, self.trials, self.seed,
                                            scenario=self.scenario, workers=self.workers,
                                            record_trajectories=False)
        rows = []
        for c in cells:
            hits = [t.collisions for t in trials if t.task == c.task]
            rows.append({"task": c.task, "trials": c.trials, "sr": round(c.sr, 4), "cr": round(c.cr, 4),
                         "collisions_per_trial": round(sum(hits) / max(len(hits), 1), 2)})
        return rows


def make_evaluator(model: str, tasks: tuple[str, ...], trials: int, seed: int, workers: int) -> Callable:
    """The evaluator of `decision-nav train --eval-every` (checked before training starts)."""
    from sim import task_names
    from stack.experiments.evaluate import EvalError

    bad = [t for t in tasks if t not in task_names()]
    if bad:
        raise EvalError(f"--eval-tasks: unknown {bad}; valid: {', '.join(sorted(task_names()))}")
    return CurveEvaluator(model, tuple(tasks), trials, seed, workers)
