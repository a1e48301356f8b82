"""The demo's pictures: `map.png` (top-down, one panel per level) and `frames.png` (camera strip).

map.png: the walkable corridors, the planned route (dashed), the true path from the simulator
(coloured by the intention in force), the localization estimate (thin black), the clutter (brown
squares), the pedestrian's walk (purple), start, goal and where each intention began.
frames.png: camera frames spread over the run (and one at every intention change), each titled
with its time and the intention, with a coloured border of the intention's colour.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLOURS = {"go-forward": "tab:blue", "turn-left": "tab:green", "turn-right": "tab:orange",
           "take-elevator": "tab:red"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _mode_at(intentions, t: float) -> str:
    mode = intentions[0][1] if intentions else "go-forward"
    for ti, label in intentions:
        if ti <= t + 1e-9:
            mode = label
    return mode


def write_pictures(out: Path, su, trace, result, n_frames: int = 10) -> list[Path]:
    """Write map.png and (when frames were kept) frames.png into `out`; returns the paths."""
    written = [draw_map(out / "map.png", su, trace, result)]
    if trace.frames:
        written.append(draw_strip(out / "frames.png", trace, n_frames))
    return written


def draw_map(path: Path, su, trace, result) -> Path:
    """The top-down picture (see the module docstring)."""
    from shapely.geometry import box

    plt = _plt()
    route = su.route.polyline
    levels = sorted({lv for _, _, lv in route} | {p[4] for p in trace.truth})
    pts = np.array([(x, y) for x, y, _ in route] + [(p[1], p[2]) for p in trace.truth])
    lo, hi = pts.min(axis=0) - 5.0, pts.max(axis=0) + 5.0
    clip = box(lo[0], lo[1], hi[0], hi[1])
    fig, axes = plt.subplots(1, len(levels), figsize=(6.5 * len(levels), 6.0), squeeze=False, layout="constrained")
    for ax, lv in zip(axes[0], levels, strict=False):
        area = su.parts.campus_map.corridors(lv).intersection(clip)
        for poly in getattr(area, "geoms", [area]):
            if poly.is_empty or not hasattr(poly, "exterior"):
                continue
            ax.fill(*poly.exterior.xy, color="0.88", zorder=0, lw=0)
            for ring in poly.interiors:
                ax.fill(*ring.xy, color="white", zorder=0, lw=0)
        r = np.array([(x, y) for x, y, lev in route if lev == lv])
        if len(r):
            ax.plot(r[:, 0], r[:, 1], "--", color="0.35", lw=1.5, label="planned route", zorder=1)
        truth = [p for p in trace.truth if p[4] == lv]
        for label, colour in COLOURS.items():
            seg = np.array([(p[1], p[2]) for p in truth if _mode_at(trace.intentions, p[0]) == label])
            if len(seg):
                ax.scatter(seg[:, 0], seg[:, 1], s=3, color=colour, label=f"driven: {label}", zorder=3)
        est = np.array([(e[1], e[2]) for e in trace.estimates if e[3] == lv])
        if len(est):
            ax.plot(est[:, 0], est[:, 1], color="k", lw=0.7, alpha=0.7, label="localization estimate", zorder=4)
        clutter = [o for o in su.scene.clutter() if o.level == lv]
        if clutter:
            ax.scatter([o.x for o in clutter], [o.y for o in clutter], marker="s", s=40, color="saddlebrown",
                       label="clutter", zorder=5)
        for w in su.scene.walkers:
            if w.level != lv:
                continue
            ax.plot([w.a[0], w.b[0]], [w.a[1], w.b[1]], color="purple", lw=4, alpha=0.25, zorder=2)
            x, y, _ = w.position()
            ax.scatter([x], [y], marker="o", s=60, color="purple", label="pedestrian (walks the lane)", zorder=5)
        for t, label in trace.intentions:
            p = min(trace.truth, key=lambda q: abs(q[0] - t)) if trace.truth else None
            if p is not None and p[4] == lv and label != "go-forward":
                ax.annotate(f"{label} {t:.0f}s", (p[1], p[2]), fontsize=7, color=COLOURS.get(label, "k"),
                            xytext=(6, 6), textcoords="offset points", zorder=6)
        if route[0][2] == lv:
            ax.scatter([route[0][0]], [route[0][1]], marker="^", s=120, color="green", label="start", zorder=7)
        if route[-1][2] == lv:
            ax.scatter([route[-1][0]], [route[-1][1]], marker="*", s=220, color="red", label="goal", zorder=7)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"level {lv:g}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        leg = ax.legend(loc="best", fontsize=7)
        for h in leg.legend_handles:
            if hasattr(h, "set_sizes"):
                h.set_sizes([25])
    where = result.shortfall()
    status = ("reached" if result.reached else f"NOT reached ({result.stopped_by})") if where is None else (
        f"NOT reached (the stack believed it arrived; the robot is {where})")
    fig.suptitle(f"{result.start} -> {result.goal}: {status}, {result.time_s:.0f} s, {result.distance_m:.0f} m, "
                 f"{result.collisions} collision(s), {result.interventions} intervention(s) [{result.controller}]",
                 fontsize=10)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def draw_strip(path: Path, trace, n_frames: int = 10) -> Path:
    """The camera strip (see the module docstring)."""
    plt = _plt()
    frames = trace.frames
    times = np.array([f[0] for f in frames])
    pick = set(np.linspace(0, len(frames) - 1, min(n_frames, len(frames))).astype(int).tolist())
    for t, _ in trace.intentions[1:]:
        after = np.nonzero(times >= t)[0]
        if len(after) and len(pick) < n_frames + 6:
            pick.add(int(after[0]))
    pick = sorted(pick)
    cols = min(len(pick), 8)
    rows = (len(pick) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(2.0 * cols, 2.3 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, i in zip(axes.ravel(), pick, strict=False):
        t, img, mode = frames[i]
        colour = COLOURS.get(mode, "k")
        ax.imshow(img)
        ax.set_title(f"{t:.1f} s\n{mode}", fontsize=8, color=colour)
        for spine in ax.spines.values():
            spine.set_visible(True)
            spine.set_color(colour)
            spine.set_linewidth(3)
        ax.axis("on")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout(h_pad=1.2)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


__all__ = ["draw_map", "draw_strip", "write_pictures"]
