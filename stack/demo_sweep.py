"""`decision-nav demo --runs N`: the demo on N seeds in a row, to measure how often it reaches the goal.

Run k uses seed `cfg.seed + k` (scene, odometry noise, fixes) and writes its pictures and summary into
`OUT/seed-<seed>/`; every finished run appends its summary as one line of `OUT/sweep.jsonl` at once,
so an interrupted sweep keeps what it finished, and `OUT/sweep.md` tabulates them at the end.
"""

from __future__ import annotations

import json
import logging
import threading
from dataclasses import replace
from pathlib import Path

from stack.demo import DemoConfig, DemoResult, run_demo

log = logging.getLogger(__name__)

COLUMNS = ("seed", "reached", "time_s", "elevator_rides", "stack_arrived", "goal_level_ok", "goal_error_m",
           "collisions", "stopped_by")


def run_sweep(cfg: DemoConfig, runs: int, stop: threading.Event | None = None,
              progress: bool = True) -> list[tuple[int, DemoResult]]:
    """Run the demo on seeds cfg.seed .. cfg.seed + runs - 1; [(seed, result)] of the finished runs."""
    from tqdm import tqdm

    if not (isinstance(runs, int) and runs >= 1):
        raise ValueError(f"runs must be an int >= 1, got {runs!r}")
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = out / "sweep.jsonl"
    lines.write_text("")
    done: list[tuple[int, DemoResult]] = []
    bar = tqdm(range(runs), desc="demo runs", unit="run", disable=not progress)
    for k in bar:
        if stop is not None and stop.is_set():
            break
        seed = cfg.seed + k
        result = run_demo(replace(cfg, seed=seed, out=str(out / f"seed-{seed}")), stop=stop)
        if result.stopped_by == "interrupted":
            break
        done.append((seed, result))
        with lines.open("a") as f:
            f.write(json.dumps({"seed": seed, **result.to_dict()}) + "\n")
        bar.set_postfix(reached=f"{sum(r.reached for _, r in done)}/{len(done)}")
    (out / "sweep.md").write_text(format_sweep(cfg, done))
    return done


def format_sweep(cfg: DemoConfig, done: list[tuple[int, DemoResult]]) -> str:
    """A Markdown table of the runs and the count of those that reached the goal."""
    reached = [s for s, r in done if r.reached]
    rode = sum(r.elevator_rides > 0 for _, r in done)
    false_arrivals = sum(r.stack_arrived and not r.reached for _, r in done)
    head = (f"# demo {cfg.start} -> {cfg.goal}: reached in {len(reached)} of {len(done)} runs\n\n"
            f"Seeds {cfg.seed}..{cfg.seed + len(done) - 1}, timeout {cfg.timeout_s:g} s, checkpoint "
            f"{cfg.checkpoint or 'the shipped one'}. Reached on seeds {reached or 'none'}; rode an elevator in "
            f"{rode}; the stack believed it arrived where it had not in {false_arrivals}.\n\n")
    rows = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for seed, r in done:
        d = {"seed": seed, **r.to_dict()}
        rows.append("| " + " | ".join(_cell(d[c]) for c in COLUMNS) + " |")
    return head + "\n".join(rows) + "\n"


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.1f}"
    return str(v)


__all__ = ["format_sweep", "run_sweep"]
