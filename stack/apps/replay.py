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

from stack.runtime import messages as m
from stack.runtime.bus import Bus
from stack.runtime.record import RecordingError, read_bag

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


def _is_truth(key: str) -> bool:
    """The simulator's true pose (`sim/truth`, a `PoseEstimate` too), which no node reads: not an estimate."""
    return key.endswith("/sim/truth")


def tracks(path: str | Path, robot: str | None = None) -> tuple[list, list, list, list]:
    """What `render` draws, from a bag: pose estimates `(x, y, mode, level)` (the simulator's true pose
    on `sim/truth` left out), odometry `(x, y)`, frames `(t_ns, image, mode)`, gated commands `(t_ns, v, w)`."""
    poses, odoms, frames, safe = [], [], [], []
    mode = "go-forward"
    for rec in read_bag(path, robot):
        msg = rec.msg
        if isinstance(msg, m.Intention):
            mode = msg.mode.label
        elif isinstance(msg, m.PoseEstimate) and not _is_truth(rec.key):
            poses.append((msg.x, msg.y, mode, msg.level))
        elif isinstance(msg, m.Odometry):
            odoms.append((msg.x, msg.y))
        elif isinstance(msg, m.Frame):
            frames.append((rec.t_ns, msg.image, mode))
        elif isinstance(msg, m.SafeCommand):
            safe.append((rec.t_ns, msg.velocity, msg.yaw_rate))
    return poses, odoms, frames, safe


def render(path: str | Path, out_dir: str | Path, robot: str | None = None, n_frames: int = 8,
           campus_map=None) -> list[Path]:
    """Write `path.png` (top-down driven path, over the map's corridors if given) and `frames.png`
    (camera strip) under `out_dir`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    poses, odoms, frames, _safe = tracks(path, robot)
    if not (poses or odoms or frames):
        raise RecordingError(f"{path} holds no poses, odometry or frames to render")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    fig, ax = plt.subplots(figsize=(7, 7))
    if campus_map is not None and poses:
        _draw_corridors(ax, campus_map, sorted({lv for _, _, _, lv in poses}), poses)
    if odoms:
        o = np.asarray(odoms)
        ax.plot(o[:, 0], o[:, 1], color="0.6", lw=1, label="odometry")
    for label, colour in COLOURS.items():
        pts = np.asarray([(x, y) for x, y, md, _ in poses if md == label])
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


def _draw_corridors(ax, campus_map, levels, poses, margin_m: float = 15.0) -> None:
    """The walkable area of `levels` around the driven poses, in light grey."""
    xs, ys = [p[0] for p in poses], [p[1] for p in poses]
    box = (min(xs) - margin_m, min(ys) - margin_m, max(xs) + margin_m, max(ys) + margin_m)
    from shapely.geometry import box as make_box

    clip = make_box(*box)
    for lv, shade in zip(levels, ("0.85", "0.92", "0.95")):
        area = campus_map.corridors(lv).intersection(clip)
        for poly in getattr(area, "geoms", [area]):
            if poly.is_empty or not hasattr(poly, "exterior"):
                continue
            x, y = poly.exterior.xy
            ax.fill(x, y, color=shade, zorder=0, lw=0)
            for ring in poly.interiors:
                x, y = ring.xy
                ax.fill(x, y, color="white", zorder=0, lw=0)
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])


def through_nodes(path: str | Path, policy=None, robot: str | None = None, cfg=None) -> dict:
    """Play a bag through fresh node cores offline, on the recorded receive times, and compare.

    The cores are built as the run built them, by the composition root (`stack.runtime.compose`) from `cfg`
    (a `RunConfig`, e.g. of the run's `--config FILE`; None: the defaults):
    - the supervisor gate (`make_gate`: the `supervisor` section) sees the recorded commands, frames and
      poses and its output is compared with the recorded `cmd/safe`;
    - with `policy` (a `controller.Policy`), the controller core (`controller_config`: `run.rate_hz`, the
      `controller` section, the behaviours) sees the recorded intentions, frames, poses, odometry and
      supervisor states (its behaviours too) and its commands are compared with the recorded `cmd/controller`.
    Returns counts and the largest differences.
    """
    from stack.runtime.compose import controller_config, make_gate
    from stack.runtime.nodes.controller import ControllerCore
    from stack.runtime.nodes.supervisor import SupervisorCore
    from stack.runtime.runconfig import RunConfig

    cfg = cfg if cfg is not None else RunConfig()
    sup = SupervisorCore(make_gate(cfg))
    ctl = ControllerCore(policy, controller_config(cfg)) if policy is not None else None
    recorded_cmds = {}
    replayed_cmds = {}
    safe_rec, safe_new = [], []
    t_first = None
    for rec in read_bag(path, robot):
        t = rec.t_ns * 1e-9
        t_first = t if t_first is None else t_first
        msg = rec.msg
        if isinstance(msg, m.Command) and rec.key.endswith(f"/cmd/{msg.source}"):
            if msg.source == "controller":
                recorded_cmds[round(msg.stamp * 1e6)] = (msg.velocity, msg.yaw_rate)
            sup.on_command(msg.source, msg, t, t)
        elif isinstance(msg, m.Frame):
            sup.on_frame(msg, t, t)
            if ctl is not None:
                out = ctl.on_frame(msg, now_wall=t)
                if out is not None:
                    replayed_cmds[round(msg.stamp * 1e6)] = (out.velocity, out.yaw_rate)
        elif isinstance(msg, m.PoseEstimate) and not _is_truth(rec.key):
            sup.on_pose(msg, t, t)
            if ctl is not None:
                ctl.on_pose(msg, now_wall=t)
        elif isinstance(msg, m.SupervisorState) and ctl is not None:
            ctl.on_supervisor(msg, now_wall=t)
        elif isinstance(msg, m.Odometry) and ctl is not None:
            ctl.on_odom(msg, now_wall=t)
        elif isinstance(msg, m.Intention) and ctl is not None:
            ctl.on_intention(msg, now_wall=t)
        elif isinstance(msg, m.SafeCommand):
            safe_rec.append((msg.velocity, msg.yaw_rate))
            out, _ = sup.tick(t, t)
            safe_new.append((out.velocity, out.yaw_rate))
    if t_first is None:
        raise RecordingError(f"{path} is empty")
    safe_diff = [max(abs(a[0] - b[0]), abs(a[1] - b[1])) for a, b in zip(safe_rec, safe_new)]
    result = {"safe_commands": len(safe_rec), "safe_max_diff": max(safe_diff, default=0.0),
              "safe_moving_recorded": sum(1 for v, w in safe_rec if v or w),
              "safe_moving_replayed": sum(1 for v, w in safe_new if v or w)}
    if ctl is not None:
        common = sorted(set(recorded_cmds) & set(replayed_cmds))
        diffs = [max(abs(recorded_cmds[k][0] - replayed_cmds[k][0]), abs(recorded_cmds[k][1] - replayed_cmds[k][1]))
                 for k in common]
        result.update(controller_commands=len(recorded_cmds), controller_replayed=len(replayed_cmds),
                      controller_compared=len(common), controller_max_diff=max(diffs, default=0.0))
    return result
