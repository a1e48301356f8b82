"""`decision-nav bench cli`: start-up time of the light commands, each in a fresh process.

Times `decision-nav --help` and `decision-nav places` (the bundled map), plus `python -c pass` as the
interpreter's own start-up, `repeats` times each after one warm-up run (file cache), and records
whether torch or MuJoCo were imported on the way (neither should be: heavy imports belong to the
handlers that need them). Uses the `decision-nav` console script beside this interpreter when it is
installed, else `python -m stack.cli`.
"""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

from core.errors import UserError
from core.outputs import write_json

HEAVY = ("torch", "mujoco")
COMMANDS = {"--help": ["--help"], "places": ["places"]}

_PROBE = """import contextlib, io, sys
from stack import cli
with contextlib.redirect_stdout(io.StringIO()):
    try:
        rc = cli.main(sys.argv[1:])
    except SystemExit as err:
        rc = err.code
print(",".join(m for m in {heavy!r} if m in sys.modules))
sys.exit(rc)
"""


def _entry() -> list[str]:
    script = Path(sys.executable).with_name("decision-nav")
    return [str(script)] if script.exists() else [sys.executable, "-m", "stack.cli"]


def _shown(arg: str) -> str:
    """`arg` as the result records it: a path inside the repository relative to it (no machine paths)."""
    root = Path(__file__).resolve().parents[2]
    try:
        return str(Path(arg).relative_to(root)) if Path(arg).is_absolute() else arg
    except ValueError:
        return Path(arg).name


def _time(argv: list[str], repeats: int) -> dict:
    """Wall seconds of `argv` in a fresh process: one warm-up run, then `repeats` runs."""
    runs = []
    for i in range(repeats + 1):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if i:
            runs.append(time.perf_counter() - t0)
    return {"argv": [_shown(a) for a in argv], "median_s": round(statistics.median(runs), 3), "min_s": round(min(runs), 3),
            "max_s": round(max(runs), 3), "runs_s": [round(r, 3) for r in runs]}


def heavy_imports(args: list[str]) -> list[str]:
    """The heavy modules (`HEAVY`) that `decision-nav ARGS` imports, run in a fresh interpreter (`python -c`:
    import `stack.cli`, build the parser, run the command); RuntimeError when the command fails."""
    r = subprocess.run([sys.executable, "-c", _PROBE.format(heavy=HEAVY), *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"decision-nav {' '.join(args)} failed (exit {r.returncode}): {r.stderr[-2000:]}")
    return [m for m in r.stdout.strip().split(",") if m]


def run_bench(repeats: int = 5) -> dict:
    """Run the benchmark; returns the result dict (seconds)."""
    if repeats < 1:
        raise UserError(f"--repeats must be at least 1, got {repeats}")
    entry = _entry()
    result = {"benchmark": "cli", "repeats": repeats, "entry": " ".join(_shown(a) for a in entry),
              "python_startup": _time([sys.executable, "-c", "pass"], repeats), "commands": {}}
    for name, args in COMMANDS.items():
        result["commands"][name] = {**_time([*entry, *args], repeats), "heavy_imports": heavy_imports(args)}
    from controller.config import cpu_facts

    result["machine"] = {**cpu_facts(), "cpu_count": os.cpu_count(), "platform": platform.platform(),
                         "python": platform.python_version(), "load_average_1min": round(os.getloadavg()[0], 2)}
    result["command"] = f"decision-nav bench cli --repeats {repeats} --out results/bench"
    return result


def format_result(r: dict) -> str:
    lines = [f"cli bench: {r['entry']}, median of {r['repeats']} fresh processes (min, max)",
             f"  python -c pass: {r['python_startup']['median_s']:.2f} s"]
    for name, c in r["commands"].items():
        heavy = ", ".join(c["heavy_imports"]) or "none"
        lines.append(f"  decision-nav {name}: {c['median_s']:.2f} s ({c['min_s']:.2f}, {c['max_s']:.2f}); "
                     f"heavy imports: {heavy}")
    return "\n".join(lines)


def write_result(r: dict, out: str) -> Path:
    """Write the JSON to `out` (a file, or a directory: `cli.json` in it)."""
    return write_json(r, out, "cli.json")


__all__ = ["COMMANDS", "HEAVY", "format_result", "heavy_imports", "run_bench", "write_result"]
