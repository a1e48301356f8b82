"""`decision-nav bench sim`: render+step frames/s per process at 112x112, collection throughput."""

from __future__ import annotations

import os
import shutil
import tempfile
import time

import numpy as np


def bench_render_step(
    tasks=("blindspot", "pedestrian", "elevator", "loop"), frames: int = 600, rounds: int = 4, seed: int = 0
) -> dict:
    """Frames/s of step+render for full task scenes (the expert driving) and of render alone.

    The tasks are measured in interleaved rounds and the median round is kept, so that load from other
    processes on a shared machine hits every task alike.
    """
    from sim.env import make_env
    from sim.expert import make_expert

    envs = {t: make_env(t, render=True, lighting="day") for t in tasks}
    experts = {t: make_expert(e) for t, e in envs.items()}
    for t, e in envs.items():
        e.reset(seed=seed)
        experts[t].reset()
    per = max(1, frames // rounds)
    step_fps = {t: [] for t in tasks}
    render_fps = {t: [] for t in tasks}
    try:
        for r in range(rounds):
            for t in tasks:
                env, ex = envs[t], experts[t]
                t0 = time.perf_counter()
                for i in range(per):
                    _, _, term, trunc, _ = env.step(ex.act(env))
                    if term or trunc:
                        env.reset(seed=seed + 1000 * r + i)
                        ex.reset()
                step_fps[t].append(per / (time.perf_counter() - t0))
                t0 = time.perf_counter()
                for _ in range(per // 3 + 1):
                    env.session.render()
                render_fps[t].append((per // 3 + 1) / (time.perf_counter() - t0))
        return {
            t: {
                "frames": per * rounds,
                "frames_per_s": float(np.median(step_fps[t])),
                "render_only_per_s": float(np.median(render_fps[t])),
                "geoms": envs[t].session.built.model.ngeom,
                "rounds_frames_per_s": [round(v, 1) for v in step_fps[t]],
            }
            for t in tasks
        }
    finally:
        for e in envs.values():
            e.close()


def bench_bare(frames: int = 600) -> dict:
    """Baseline in the same run: a bare corridor (floor, ceiling, 2 walls, 5 plain cylinders) step+render."""
    from sim.session import SimSession
    from sim.world import Obstacle, World, rect

    world = World(
        {1.0: rect(0, -1.25, 30, 1.25)}, obstacles=[Obstacle(f"b{i}", "bin", 4 + 5 * i, 0.6) for i in range(5)]
    )
    s = SimSession(world, start=(1.0, 0.0, 0.0, 1.0), seed=0)
    t0 = time.perf_counter()
    for i in range(frames):
        if i % 300 == 0:
            s.teleport(1.0, 0.0, 0.0)
        s.apply_command(0.8, 0.0)
        s.advance()
        s.render()
    fps = frames / (time.perf_counter() - t0)
    n = s.built.model.ngeom
    s.close()
    return {"bare_frames_per_s": fps, "bare_geoms": n}


def bench_collect(task: str = "blindspot", episodes: int = 4, workers: int = 2) -> dict:
    from sim.collect import collect

    root = tempfile.mkdtemp(prefix="sim_bench_")
    try:
        t0 = time.perf_counter()
        entries = collect(task, episodes, os.path.join(root, "ds"), workers=workers, progress=False)
        dt = time.perf_counter() - t0
    finally:
        shutil.rmtree(root, ignore_errors=True)
    frames = sum(e["n_frames"] for e in entries)
    return {
        "collect_frames_per_s": frames / dt,
        "collect_frames": frames,
        "collect_episodes": episodes,
        "collect_workers": workers,
        "collect_wall_s": dt,
    }


def run_bench(quick: bool = False) -> dict:
    """The full sim benchmark (machine shared with other work: absolute numbers are noisy)."""
    from sim.gl import gl_backend

    out = {
        "backend": gl_backend(),
        "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS"),
        "image": [112, 112],
        "cpus": os.cpu_count(),
        "loadavg_1min_before": os.getloadavg()[0],
        "lighting": "day (fixed, for comparable scenes)",
        "note": "measured on a shared 2-core machine while other engineers worked; numbers are noisy",
    }
    out.update(bench_bare(300 if quick else 600))
    per_task = bench_render_step(frames=160 if quick else 600)
    out["tasks"] = per_task
    out["frames_per_s"] = float(np.median([v["frames_per_s"] for v in per_task.values()]))
    out["frames_per_s_min"] = float(min(v["frames_per_s"] for v in per_task.values()))
    out["full_over_bare"] = out["frames_per_s"] / out["bare_frames_per_s"]
    base = bench_collect(episodes=2 if quick else 4, workers=1)
    out["collect_1worker_frames_per_s"] = base["collect_frames_per_s"]
    out.update(bench_collect(episodes=2 if quick else 6, workers=2))
    out["collect_speedup_2_workers"] = out["collect_frames_per_s"] / base["collect_frames_per_s"]
    out["target_frames_per_s"] = 200
    out["loadavg_1min_after"] = os.getloadavg()[0]
    return out
