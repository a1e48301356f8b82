"""Writing teleoperated demonstrations in the simulator's dataset format (docs/sim.md, format_version 1).

Frames are resized (nearest neighbour) to the dataset's image size; each
episode is written as `episodes/episode_XXXXXX.npz.tmp`, renamed into place,
and only then listed in `manifest.jsonl` (one flushed, fsynced line), so a
crash never leaves a listed episode unreadable.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stack.errors import UserError
from stack.modes import Mode

FORMAT = "decision-nav-sim-dataset"
FORMAT_VERSION = 1


class DemoError(UserError):
    """A dataset directory that cannot be written (a different format or image size)."""


def resize_nearest(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) uint8 -> (size[0], size[1], 3) by nearest neighbour."""
    h, w = image.shape[:2]
    if (h, w) == tuple(size):
        return image
    rows = (np.arange(size[0]) * h // size[0]).clip(0, h - 1)
    cols = (np.arange(size[1]) * w // size[1]).clip(0, w - 1)
    return image[rows][:, cols]


@dataclass
class Episode:
    """Steps of one demonstration being recorded."""

    frames: list = field(default_factory=list)
    modes: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    executed: list = field(default_factory=list)
    poses: list = field(default_factory=list)
    time: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.frames)


class DemoWriter:
    """Appends teleoperated episodes to a dataset directory (created if missing)."""

    def __init__(self, root: str | Path, image_size: tuple[int, int] = (112, 112), fps: float = 15.0,
                 task: str = "teleop") -> None:
        self.root, self.task = Path(root), task
        (self.root / "episodes").mkdir(parents=True, exist_ok=True)
        meta_path = self.root / "dataset.json"
        if meta_path.exists():
            meta = json.loads(meta_path.read_text())
            if meta.get("format") != FORMAT:
                raise DemoError(f"{self.root} holds a {meta.get('format')!r} dataset, not {FORMAT!r}")
            image_size = tuple(meta["image_size"])
        else:
            meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "fps": fps, "dt_s": 1.0 / fps,
                    "image_size": list(image_size), "action_units": "velocity m/s, yaw_rate rad/s",
                    "action_names": ["velocity", "yaw_rate"],
                    "mode_labels": {str(int(m)): m.label for m in Mode}, "pose_fields": ["x", "y", "yaw", "level"],
                    "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                    "producer": "decision-nav teleop"}
            tmp = meta_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(meta, indent=2))
            os.replace(tmp, meta_path)
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.next_index = self._next_index()

    def _next_index(self) -> int:
        manifest = self.root / "manifest.jsonl"
        last = -1
        if manifest.exists():
            for line in manifest.read_text().splitlines():
                try:
                    last = max(last, int(json.loads(line)["episode"]))
                except (ValueError, KeyError, TypeError):
                    continue  # a trailing partial line
        return last + 1

    def add_step(self, ep: Episode, image: np.ndarray, mode: Mode, action: tuple[float, float],
                 executed: tuple[float, float], pose: tuple[float, float, float, float], t: float) -> None:
        ep.frames.append(resize_nearest(image, self.image_size))
        ep.modes.append(int(mode))
        ep.actions.append(action)
        ep.executed.append(executed)
        ep.poses.append(pose)
        ep.time.append(t)

    def write(self, ep: Episode, success: bool = True, events: list[str] | None = None) -> Path | None:
        """Write one episode; returns its file (None for an empty episode)."""
        if not len(ep):
            return None
        i = self.next_index
        rel = f"episodes/episode_{i:06d}.npz"
        path = self.root / rel
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            np.savez(f, frames=np.stack(ep.frames).astype(np.uint8), modes=np.asarray(ep.modes, np.int8),
                     actions=np.asarray(ep.actions, np.float32), executed=np.asarray(ep.executed, np.float32),
                     poses=np.asarray(ep.poses, np.float32), time=np.asarray(ep.time, np.float64),
                     expert_driving=np.ones(len(ep), bool))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        line = {"file": rel, "episode": i, "task": self.task, "seed": -1, "n_frames": len(ep), "success": success,
                "sr_steps": int(success), "n_steps": 1, "steps_done": int(success), "events": events or [],
                "scenario": "teleop", "expert_noise": 0.0, "takeover": False, "expert_frames": len(ep)}
        with open(self.root / "manifest.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.next_index += 1
        return path
