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

from stack.apps.demo import DemoConfig, DemoResult, run_demo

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
    return format_sweep_rows(cfg, [{"seed": seed, **r.to_dict()} for seed, r in done])


def format_sweep_rows(cfg: DemoConfig, rows: list[dict]) -> str:
    """`format_sweep` of the runs' summaries (`{"seed", **DemoResult.to_dict()}`, as in sweep.jsonl)."""
    reached = [d["seed"] for d in rows if d["reached"]]
    rode = sum(d["elevator_rides"] > 0 for d in rows)
    false_arrivals = sum(d["stack_arrived"] and not d["reached"] for d in rows)
    kinds = [[b["kind"] for b in d.get("behaviors") or []] for d in rows]
    rec = [(d["seed"], d["reached"]) for d, k in zip(rows, kinds) if "recovery" in k]
    lift = [(d["seed"], d["reached"]) for d in rows if any(
        b["kind"] == "recovery" and "take-elevator" in str(b.get("reason", "")) for b in d.get("behaviors") or [])]
    stuck = [d["seed"] for d in rows if d["stopped_by"] == "stuck"]
    first = rows[0]["seed"] if rows else cfg.seed
    head = (f"# demo {cfg.start} -> {cfg.goal}: reached in {len(reached)} of {len(rows)} runs\n\n"
            f"Seeds {first}..{first + len(rows) - 1}, timeout {cfg.timeout_s:g} s, checkpoint "
            f"{cfg.checkpoint or 'the shipped one'}. Reached on seeds {reached or 'none'}; rode an elevator in "
            f"{rode}; the stack believed it arrived where it had not in {false_arrivals}. Recoveries in "
            f"{len(rec)} run(s) ({', '.join(f'seed {s}: ' + ('reached' if ok else 'not reached') for s, ok in rec) or 'none'}); "
            f"turns in place in {sum('turn' in k for k in kinds)}. Recoveries in take-elevator (stalls) in "
            f"{len(lift)} run(s) ({', '.join(f'seed {s}: ' + ('reached' if ok else 'not reached') for s, ok in lift) or 'none'}); "
            f"gave up (`stuck`) in {len(stuck)} ({', '.join(f'seed {s}' for s in stuck) or 'none'}).\n\n")
    cols = (*COLUMNS, "turns", "recoveries")
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for d, k in zip(rows, kinds):
        cells = [_cell(d[c]) for c in COLUMNS] + [str(k.count("turn")), str(k.count("recovery"))]
        lines.append("| " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.1f}"
    return str(v)


__all__ = ["format_sweep", "format_sweep_rows", "run_sweep"]
