"""Tables I and II of the paper from evaluation cells, side by side with the paper's numbers."""

from __future__ import annotations

import json
from pathlib import Path

from stack.experiments.evaluate import Cell, fmt_pct

# The paper's Table I (N=10): SR, CR in percent per task, and throughput (Hz, Jetson AGX Xavier).
PAPER_TABLE1: dict[str, dict[str, tuple[float, float] | float]] = {
    "cnn": {"pedestrian": (0, 53.8), "blindspot": (30, 82), "elevator": (0, 50), "hz": 15},
    "mf-cnn": {"pedestrian": (0, 72.3), "blindspot": (20, 72), "elevator": (0, 50), "hz": 15},
    "cnn-lstm": {"pedestrian": (0, 90.1), "blindspot": (20, 88), "elevator": (0, 83), "hz": 56},
    "decision-no-memory": {"pedestrian": (0, 60.7), "blindspot": (0, 58), "elevator": (0, 38), "hz": 125},
    "decision-l1": {"pedestrian": (0, 84.6), "blindspot": (0, 58), "elevator": (20, 60), "hz": 53},
    "decision-l3": {"pedestrian": (0, 84.8), "blindspot": (10, 72), "elevator": (70, 88), "hz": 76},
    "decision": {"pedestrian": (90, 98.8), "blindspot": (90, 98), "elevator": (90, 95), "hz": 43},
    "expert": {"pedestrian": (90, 98.9), "blindspot": (90, 98), "elevator": (100, 100)},
}
# The paper's Table II (N=10): the loop with 4 turns.
PAPER_TABLE2: dict[str, tuple[float, float]] = {
    "decision-shared-memory": (0, 30),
    "decision": (90, 97.5),
    "expert": (100, 100),
}
TABLE1_TASKS = ("pedestrian", "blindspot", "elevator")
TABLE1_ROWS = tuple(PAPER_TABLE1)
TABLE2_ROWS = tuple(PAPER_TABLE2)


def _lookup(cells: list[Cell], condition: str = "default") -> dict[tuple[str, str], Cell]:
    return {(c.model, c.task): c for c in cells if c.condition == condition}


def throughput(bench_json: Path | None) -> dict[str, float]:
    """Batch-1 Hz per model (default config, fastest runtime) from `bench controller --json` output."""
    if bench_json is None or not Path(bench_json).exists():
        return {}
    out: dict[str, float] = {}
    for rec in json.loads(Path(bench_json).read_text()):
        if rec.get("config") == "default" and "hz" in rec:
            out[rec["model"]] = max(out.get(rec["model"], 0.0), float(rec["hz"]))
    return out


def table1(cells: list[Cell], hz: dict[str, float] | None = None, condition: str = "default") -> str:
    """Table I as Markdown: ours (N trials) beside the paper's, SR / CR in percent."""
    got = _lookup(cells, condition)
    hz = hz or {}
    head = "| model | " + " | ".join(f"{t} SR | {t} CR" for t in TABLE1_TASKS) + " | Hz (ours, CPU) | Hz (paper) |"
    lines = [head, "|" + "---|" * (2 + 2 * len(TABLE1_TASKS) + 1)]
    for model in TABLE1_ROWS:
        if not any((model, t) in got for t in TABLE1_TASKS):
            continue
        row = [model]
        for t in TABLE1_TASKS:
            c = got.get((model, t))
            paper = PAPER_TABLE1[model].get(t)
            ps = f" ({paper[0]:g})" if paper else ""
            pc = f" ({paper[1]:g})" if paper else ""
            row += [(fmt_pct(c.sr) if c else "-") + ps, (fmt_pct(c.cr) if c else "-") + pc]
        ours_hz = hz.get(model)
        row += [f"{ours_hz:.0f}" if ours_hz else "-", str(PAPER_TABLE1[model].get("hz", "-"))]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n\nOurs, with the paper's value in parentheses. SR and CR in percent.\n"


def table2(cells: list[Cell], condition: str = "default") -> str:
    """Table II (the loop) as Markdown, ours beside the paper's."""
    got = _lookup(cells, condition)
    lines = ["| model | SR | CR | trials |", "|---|---|---|---|"]
    for model in TABLE2_ROWS:
        c = got.get((model, "loop"))
        if c is None:
            continue
        p = PAPER_TABLE2[model]
        lines.append(f"| {model} | {fmt_pct(c.sr)} ({p[0]:g}) | {fmt_pct(c.cr)} ({p[1]:g}) | {c.trials} |")
    return "\n".join(lines) + "\n\nOurs, with the paper's value in parentheses. SR and CR in percent.\n"


def heldout_table(cells: list[Cell]) -> str:
    """Every non-default condition: SR / CR per model and task."""
    rows = [c for c in cells if c.condition != "default"]
    if not rows:
        return ""
    lines = ["| model | task | condition | SR | CR | trials |", "|---|---|---|---|---|---|"]
    lines += [f"| {c.model} | {c.task} | {c.condition} | {fmt_pct(c.sr)} | {fmt_pct(c.cr)} | {c.trials} |" for c in rows]
    return "\n".join(lines) + "\n"


def other_table(cells: list[Cell]) -> str:
    """Default-condition cells of tasks outside Tables I and II (e.g. `campus`, `corridor`)."""
    rows = [c for c in cells if c.condition == "default" and c.task not in (*TABLE1_TASKS, "loop")]
    if not rows:
        return ""
    lines = ["| model | task | SR | CR | trials |", "|---|---|---|---|---|"]
    lines += [f"| {c.model} | {c.task} | {fmt_pct(c.sr)} | {fmt_pct(c.cr)} | {c.trials} |" for c in rows]
    return "\n".join(lines) + "\n\nSR and CR in percent; these tasks are not in the paper.\n"


HELDOUT_NOTE = (
    "\n`unseen-textures` is held out: a texture family the tasks' `random` materials never produce. "
    "`night` is not: the recipe's collection draws day, dim and night lighting per episode, so a night "
    "cell is every trial in the darkest of the training lightings.\n"
)


def write_tables(out: Path, cells: list[Cell], bench_json: Path | None = None) -> Path:
    """tables.md with Table I, Table II, other tasks and the other conditions (the ones with cells)."""
    hz = throughput(bench_json)
    parts = ["# Results\n"]
    if any(c.task in TABLE1_TASKS for c in cells):
        parts += ["## Table I: navigation under partial observability\n", table1(cells, hz)]
    if any(c.task == "loop" for c in cells):
        parts += ["\n## Table II: navigation with multimodal behaviours (loop with 4 turns)\n", table2(cells)]
    other = other_table(cells)
    if other:
        parts += ["\n## Other tasks\n", other]
    held = heldout_table(cells)
    if held:
        parts += ["\n## Other conditions\n", held, HELDOUT_NOTE]
    path = Path(out) / "tables.md"
    path.write_text("".join(parts))
    return path
