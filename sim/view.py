"""A picture of one episode: a strip of camera frames beside a top-down view with the robot's path."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def render_episode_picture(task: str, seed: int, out: str | Path, *, scenario=None, n_frames: int = 6) -> dict:
    """Run the expert on (task, seed), save a PNG to `out`; returns a small summary dict."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.collect import run_episode
    from sim.env import make_env
    from sim.expert import make_expert

    env = make_env(task, scenario=scenario, render=True)
    try:
        buf, res, _ = run_episode(env, make_expert(env), seed=seed)
        world = env.session.world
    finally:
        env.close()
    arr = buf.arrays()
    idx = np.linspace(0, len(buf) - 1, n_frames).astype(int)
    fig = plt.figure(figsize=(4 + 2.0 * ((n_frames + 1) // 2), 5))
    gs = fig.add_gridspec(2, (n_frames + 1) // 2 + 2)
    for j, i in enumerate(idx):
        ax = fig.add_subplot(gs[j % 2, j // 2])
        ax.imshow(arr["frames"][i])
        ax.set_title(f"t={arr['time'][i]:.1f}s {_mode_label(arr['modes'][i])}", fontsize=7)
        ax.axis("off")
    ax = fig.add_subplot(gs[:, (n_frames + 1) // 2 :])
    poses = arr["poses"]
    for level in world.levels:
        area = world.full_walkable(level)
        polys = list(area.geoms) if hasattr(area, "geoms") else [area]
        for p in polys:
            for ring in (p.exterior, *p.interiors):
                xs, ys = ring.xy
                ax.plot(xs, ys, color="0.3" if level == world.levels[0] else "0.7", lw=1)
    for o in world.obstacles:
        if o.collides and o.kind != "pedestrian":
            ax.add_patch(plt.Circle((o.x, o.y), o.radius_m, color="tab:blue" if o.kind == "basket" else "tab:gray"))
    sc = ax.scatter(poses[:, 0], poses[:, 1], c=arr["time"], s=2, cmap="viridis")
    ax.scatter(poses[idx, 0], poses[idx, 1], marker="x", color="red", s=20)
    ax.set_aspect("equal")
    ax.set_title(f"{task} seed {seed}: {res.steps_done}/{res.n_steps} steps", fontsize=9)
    fig.colorbar(sc, ax=ax, label="time s", shrink=0.7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return {"task": task, "seed": seed, "frames": len(buf), "steps_done": res.steps_done, "n_steps": res.n_steps}


def _mode_label(v: int) -> str:
    from core.modes import Mode

    return Mode(int(v)).label
