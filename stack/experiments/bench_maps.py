"""`decision-nav bench maps`: start-up time and peak memory of the simulator on every committed real map.

For each map (default: the bundled campus, tests/data/*.osm*, any other map in ../shared/maps, and a generated
2 km x 2 km campus of footways, `maps.synthetic.campus_grid_osm`) and each part, a fresh process
(`python -m stack.experiments.bench_maps --child PART --map PATH`) measures from before the map is loaded:

- `sim`: `sim.mapworld.map_session` at the map's first place until the first camera frame, then
  `steps` control periods of driving with a frame each (ms per step), then the world following the
  robot to the place farthest away on its level (the re-crop's seconds);
- `emulator`: the Spot emulator on the map (`supervisor.cli.campus_session`, what `decision-nav sim
  spot-emulator --map FILE` runs) until it serves a camera frame;
- `run`: `decision-nav run --robot sim`'s components (`stack.runtime.launch.build`: map, localizer with its
  map prior, planner, controller policy, the real-time sim backend; no bus) until the backend has a
  frame; `grid_tiles` / `grid_mb`: the localizer's map prior (`localization.MapGrid.memory()`).

Each records its seconds (`start_s`: from the process's spawn, interpreter start and imports included,
to the first frame; `*_s` of the steps on the way from before the map is loaded) and the process's
peak resident memory (`ru_maxrss`). The targets of the
issue (start under 30 s and under 2 GB) are checked for every part. Run it alone on an idle
machine: the numbers are wall-clock.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from core.errors import UserError
from core.outputs import write_json

log = logging.getLogger(__name__)
PARTS = ("sim", "emulator", "run")
TARGET_START_S = 30.0
TARGET_PEAK_MB = 2048.0
ROOT = Path(__file__).resolve().parents[2]
SYNTHETIC = "synthetic:campus-2km"


def default_maps() -> list[str]:
    """The bundled campus ("bundled"), the real maps committed in tests/data (then any other map of
    ../shared/maps: one tests/data has under the same name is not measured twice) and the generated 2 km campus."""
    found, names = ["bundled"], set()
    for folder in (ROOT / "tests" / "data", ROOT.parent / "shared" / "maps"):
        if folder.is_dir():
            new = [p for p in sorted(folder.glob("*.osm*")) if p.name.split(".")[0] not in names]
            found += [str(p) for p in new]
            names |= {p.name.split(".")[0] for p in new}
    return [*found, SYNTHETIC]


def _shown(path: str) -> str:
    """A map as the result names it: relative to the repository when inside it, else its file name."""
    if path in ("bundled", SYNTHETIC):
        return path
    p = Path(path).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return p.name


def _peak_mb() -> float:
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)


def _wait_frame(get, what: str):
    """Poll `get()` until it gives a frame (a hang guard of 10 minutes, then RuntimeError)."""
    t_end = time.monotonic() + 600.0
    while time.monotonic() < t_end:
        frame = get()
        if frame is not None:
            return frame
        time.sleep(0.02)
    raise RuntimeError(f"{what}: no camera frame in 10 minutes")


def _child_sim(map_path: str | None, steps: int, t0: float) -> dict:
    from maps import load_map
    from sim.mapworld import map_session

    m = load_map(map_path)
    t_load = time.perf_counter()
    s = map_session(m, m.places[0].node, render=True, seed=0)
    t_world = time.perf_counter()
    frame = s.render()
    t_frame = time.perf_counter()
    out = {"load_s": t_load - t0, "world_s": t_world - t_load, "start_s": t_frame - t0, "peak_mb_at_start": _peak_mb(),
           "frame_mean": round(float(frame.mean()), 1), "levels": len(m.levels), "world_levels": len(s.world.levels),
           "nodes": m.graph.number_of_nodes(), "extent_m": [round(b - a) for a, b in zip(m.bounds()[:2], m.bounds()[2:])],
           "window_m": None if s.bounds is None else round(s.bounds[2] - s.bounds[0]), "geoms": s.built.n_geoms,
           "drawn_geoms": s.built.drawn_geoms(s.level)}
    t = time.perf_counter()
    for _ in range(steps):
        s.apply_command(0.8, 0.0)
        s.advance()
        s.auto_elevators.update()
        s.render()
    out["step_render_ms"] = (time.perf_counter() - t) / max(steps, 1) * 1e3
    x, y, _, lv = s.pose()
    far = max((p for p in m.places if p.level == lv), key=lambda p: math.hypot(p.x - x, p.y - y))
    fx, fy, fyaw, flv = m.node_pose(far.node)
    t = time.perf_counter()
    s.teleport(fx, fy, fyaw, flv)
    frame = s.render()
    out.update(far_m=round(math.hypot(fx - x, fy - y)), recrops=s.recrops, follow_s=time.perf_counter() - t,
               far_frame_mean=round(float(frame.mean()), 1), far_drawn_geoms=s.built.drawn_geoms(s.level))
    s.close()
    return out


def _child_emulator(map_path: str | None, t0: float) -> dict:
    from supervisor.cli import campus_session
    from supervisor.emulator import SpotEmulator

    with SpotEmulator(lambda: campus_session(map_path, None, 0)) as emu:
        t_up = time.perf_counter()
        frame = _wait_frame(lambda: emu.robot.latest_frame(timeout=0.5), "emulator")
        t_frame = time.perf_counter()
    return {"server_s": t_up - t0, "start_s": t_frame - t0, "frame_mean": round(float(frame.mean()), 1)}


def _child_run(map_path: str | None, t0: float) -> dict:
    from stack.runtime.launch import GROUPS, RunConfig, build

    nodes = tuple(n for g in GROUPS.values() for n in g)
    c = build(RunConfig(robot="sim", map_path=map_path), nodes)
    try:
        t_built = time.perf_counter()
        frame = _wait_frame(c.backend.latest_frame, "run --robot sim")
        t_frame = time.perf_counter()
    finally:
        c.close()
    grid = c.localizer.grid.memory()  # the localizer's map prior: tiles near the walkable area
    return {"build_s": t_built - t0, "start_s": t_frame - t0, "frame_mean": round(float(frame.mean()), 1),
            "grid_tiles": grid["eager_tiles"], "grid_mb": round(grid["nbytes"] / 2**20, 1)}


def _child(part: str, map_arg: str, steps: int, spawned: float | None = None) -> dict:
    """One measurement in this (fresh) process; the times count from before the map is loaded, and
    `start_s` from `spawned` (`time.time()` when the parent started this process) when given."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    map_path = None if map_arg == "bundled" else map_arg
    if part == "sim":
        out = _child_sim(map_path, steps, t0)
    elif part == "emulator":
        out = _child_emulator(map_path, t0)
    else:
        out = _child_run(map_path, t0)
    if spawned is not None:  # the start as a user waits for it: interpreter and imports included
        out["start_in_process_s"] = out["start_s"]
        out["start_s"] = out["start_s"] + (time.time() - spawned) - (time.perf_counter() - t0)
    out = {k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()}
    out["peak_mb"] = _peak_mb()
    return out


def _measure(part: str, map_arg: str, steps: int) -> dict:
    """`_child` in a fresh process (its own peak memory); an error becomes {"error": ...}."""
    argv = [sys.executable, "-m", "stack.experiments.bench_maps", "--child", part, "--map", map_arg, "--steps", str(steps),
            "--spawned", repr(time.time())]
    t = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    wall = round(time.perf_counter() - t, 3)
    if r.returncode != 0:
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}",
                "process_s": wall}
    return {**json.loads(r.stdout.strip().splitlines()[-1]), "process_s": wall}


def run_bench(maps: list[str] | None = None, parts: tuple[str, ...] = PARTS, steps: int = 150) -> dict:
    """Measure every part on every map (fresh processes); returns the result dict."""
    bad = [p for p in parts if p not in PARTS]
    if bad or not parts:
        raise UserError(f"--parts {','.join(parts)}: each must be one of {', '.join(PARTS)}")
    if steps < 1:
        raise UserError(f"--steps must be at least 1, got {steps}")
    maps = list(maps) if maps else default_maps()
    missing = [m for m in maps if m not in ("bundled", SYNTHETIC) and not Path(m).is_file()]
    if missing:
        raise UserError(f"--map {missing[0]}: no such file")
    from controller.config import cpu_facts

    load_before = round(os.getloadavg()[0], 2)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-maps-") as tmp:
        for m in maps:
            path = m
            if m == SYNTHETIC:
                from maps.synthetic import campus_grid_osm

                path = str(Path(tmp) / "campus-2km.osm")
                Path(path).write_text(campus_grid_osm(2000.0))
            row: dict = {"map": _shown(m)}
            for part in parts:
                log.info("bench maps: %s on %s", part, row["map"])
                row[part] = _measure(part, path, steps)
            row["within_targets"] = {p: _within(row[p]) for p in parts}
            rows.append(row)
    shown = " ".join(f"--map {_shown(m)}" for m in maps) if maps != default_maps() else ""
    return {"benchmark": "maps", "targets": {"start_s": TARGET_START_S, "peak_mb": TARGET_PEAK_MB},
            "parts": list(parts), "steps": steps, "maps": rows,
            "machine": {**cpu_facts(), "cpu_count": os.cpu_count(), "platform": platform.platform(),
                        "python": platform.python_version(), "load_average_1min_before": load_before,
                        "load_average_1min_after": round(os.getloadavg()[0], 2)},
            "command": " ".join(x for x in ("decision-nav bench maps", shown, "--out results/bench") if x)}


def _within(r: dict) -> bool:
    return "error" not in r and r["start_s"] < TARGET_START_S and r["peak_mb"] < TARGET_PEAK_MB


def format_result(r: dict) -> str:
    lines = [f"maps bench (targets: start < {r['targets']['start_s']:g} s, peak < {r['targets']['peak_mb']:g} MB); "
             f"{r['machine']['cpu']}, load {r['machine']['load_average_1min_before']}"]
    for row in r["maps"]:
        cells = []
        for part in r["parts"]:
            p = row[part]
            cells.append(f"{part} " + (f"ERROR {p['error']}" if "error" in p else
                                       f"{p['start_s']:.1f} s {p['peak_mb']:.0f} MB"))
        lines.append(f"  {row['map']}: " + "; ".join(cells))
    return "\n".join(lines)


def write_result(r: dict, out: str) -> Path:
    """Write the JSON to `out` (a file, or a directory: `maps.json` in it)."""
    return write_json(r, out, "maps.json")


def main(argv: list[str] | None = None) -> int:
    """The child process: `--child PART --map PATH [--steps N]` prints one JSON line."""
    ap = argparse.ArgumentParser(prog="python -m stack.experiments.bench_maps")
    ap.add_argument("--child", choices=PARTS, required=True)
    ap.add_argument("--map", required=True)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--spawned", type=float, default=None, help="time.time() when the parent started this process")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    print(json.dumps(_child(args.child, args.map, args.steps, args.spawned)))
    return 0


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["PARTS", "default_maps", "format_result", "run_bench", "write_result"]
