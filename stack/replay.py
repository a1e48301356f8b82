"""`decision-nav replay`: play a recorded run back through the nodes, or render it to pictures.

Playback republishes the recorded sensor messages (camera frames, odometry,
fixes; `--all`: every message) on the bus with their original spacing,
re-stamped to the present so the nodes' freshness checks accept them; run the
nodes you want to exercise (e.g. `decision-nav run`) beside it. Rendering
draws the driven path (pose estimates and odometry) coloured by the
intention in force, and a strip of camera frames with the intention written on them.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

import numpy as np

from stack import messages as m
from stack.bus import Bus
from stack.record import RecordingError, read_bag

log = logging.getLogger(__name__)
SENSORS = ("camera/rgb", "odom", "fix")
COLOURS = {"go-forward": "tab:blue", "turn-left": "tab:green", "turn-right": "tab:orange", "take-elevator": "tab:red"}


def play(bus: Bus, path: str | Path, speed: float = 1.0, everything: bool = False) -> int:
    """Republish a bag; returns the number of messages sent."""
    if not speed > 0:
        raise RecordingError(f"--speed must be > 0, got {speed}")
    pubs: dict[str, object] = {}
    t0_rec = t0_wall = None
    sent = 0
    for rec in read_bag(path, bus.keys.robot):
        suffix = rec.key.split("/", 2)[2]
        if not everything and suffix not in SENSORS:
            continue
        if t0_rec is None:
            t0_rec, t0_wall = rec.t_ns, time.monotonic()
        due = t0_wall + (rec.t_ns - t0_rec) * 1e-9 / speed
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        pub = pubs.get(rec.key)
        if pub is None:
            pub = pubs[rec.key] = bus.publisher(rec.key)
            time.sleep(0.05)  # let the route settle before the first sample
        pub.put(dataclasses.replace(rec.msg, stamp=time.time()))
        sent += 1
    return sent


def render(path: str | Path, out_dir: str | Path, robot: str | None = None, n_frames: int = 8) -> list[Path]:
    """Write `path.png` (top-down driven path) and `frames.png` (camera strip) under `out_dir`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    poses, odoms, frames, safe = [], [], [], []
    mode = "go-forward"
    for rec in read_bag(path, robot):
        msg = rec.msg
        if isinstance(msg, m.Intention):
            mode = msg.mode.label
        elif isinstance(msg, m.PoseEstimate):
            poses.append((msg.x, msg.y, mode))
        elif isinstance(msg, m.Odometry):
            odoms.append((msg.x, msg.y))
        elif isinstance(msg, m.Frame):
            frames.append((rec.t_ns, msg.image, mode))
        elif isinstance(msg, m.SafeCommand):
            safe.append((rec.t_ns, msg.velocity, msg.yaw_rate))
    if not (poses or odoms or frames):
        raise RecordingError(f"{path} holds no poses, odometry or frames to render")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    fig, ax = plt.subplots(figsize=(7, 7))
    if odoms:
        o = np.asarray(odoms)
        ax.plot(o[:, 0], o[:, 1], color="0.6", lw=1, label="odometry")
    for label, colour in COLOURS.items():
        pts = np.asarray([(x, y) for x, y, md in poses if md == label])
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=4, color=colour, label=f"pose ({label})")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{Path(path).name}: driven path")
    ax.legend(loc="best", fontsize=8)
    p = out / "path.png"
    fig.savefig(p, dpi=120, bbox_inches="tight")
    plt.close(fig)
    written.append(p)
    if frames:
        pick = np.linspace(0, len(frames) - 1, min(n_frames, len(frames))).astype(int)
        fig, axes = plt.subplots(1, len(pick), figsize=(2.2 * len(pick), 2.6), squeeze=False)
        t0 = frames[0][0]
        for a, i in zip(axes[0], pick):
            t, img, md = frames[i]
            a.imshow(img)
            a.set_title(f"{(t - t0) * 1e-9:.1f}s {md}", fontsize=8, color=COLOURS.get(md, "k"))
            a.axis("off")
        p = out / "frames.png"
        fig.savefig(p, dpi=120, bbox_inches="tight")
        plt.close(fig)
        written.append(p)
    return written
