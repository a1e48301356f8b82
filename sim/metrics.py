"""Success rate and completion rate exactly as the paper defines them (section V).

A task has n steps; a trial i records s_i, the number of steps completed; success = all n steps
completed error-free. SR = (1/N) sum 1[s_i = n];  CR = (1/N) sum s_i / n.
(The pedestrian task's n varies a little per trial: each trial carries its own n.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field


@dataclass(frozen=True)
class TrialResult:
    """One trial: its task, seed, step count n and completed steps s."""

    task: str
    n_steps: int
    steps_done: int
    seed: int | None = None
    events: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.n_steps < 1:
            raise ValueError(f"n_steps = {self.n_steps}: a trial has at least one step")
        if not 0 <= self.steps_done <= self.n_steps:
            raise ValueError(f"steps_done = {self.steps_done}: must be in [0, n_steps={self.n_steps}]")

    @property
    def success(self) -> bool:
        return self.steps_done == self.n_steps

    @property
    def completion(self) -> float:
        return self.steps_done / self.n_steps


def success_rate(trials: Iterable[TrialResult]) -> float:
    """SR: the fraction of trials that completed all their steps."""
    trials = list(trials)
    if not trials:
        raise ValueError("success_rate of no trials")
    return sum(t.success for t in trials) / len(trials)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success fraction (z = 1.96: 95 %). At N = 20 it is 20-40 points
    wide, so two SR cells of 20 trials that differ by 15-20 points are not told apart by it."""
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"wilson_interval: successes = {successes}, n = {n}; need n >= 1 and 0 <= successes <= n")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def completion_rate(trials: Iterable[TrialResult]) -> float:
    """CR: the mean over trials of s_i / n."""
    trials = list(trials)
    if not trials:
        raise ValueError("completion_rate of no trials")
    return sum(t.completion for t in trials) / len(trials)


@dataclass
class StepTracker:
    """Counts a trial's steps as a task resolves them; records events ("<t>:<event>")."""

    n_steps: int = 0  # steps known so far (fixed tasks set it up front)
    done: int = 0
    failed: int = 0
    events: list[str] = field(default_factory=list)

    def event(self, t: float, what: str) -> str:
        s = f"{t:.2f}:{what}"
        self.events.append(s)
        return s

    def ok(self, t: float, name: str) -> str:
        self.done += 1
        return self.event(t, f"step_ok:{name}")

    def fail(self, t: float, name: str) -> str:
        self.failed += 1
        return self.event(t, f"step_fail:{name}")

    @property
    def resolved(self) -> int:
        return self.done + self.failed

    def result(self, task: str, seed: int | None = None) -> TrialResult:
        """The trial's result; unresolved steps count as not completed."""
        n = max(self.n_steps, self.resolved, 1)
        return TrialResult(task, n, self.done, seed, tuple(self.events))
