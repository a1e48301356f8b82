"""Writing teleoperated demonstrations in the simulator's dataset format (docs/sim.md).

Frames are resized (nearest neighbour) to the dataset's image size; episodes
are written by the simulator's recorder (atomic episode file, then one fsynced
manifest line), so a crash never leaves a listed episode unreadable.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import UserError
from core.modes import Mode
from sim.recorder import FORMAT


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
    """Appends teleoperated episodes to a dataset directory (created if missing), through the
    simulator's recorder (`sim.recorder.DatasetWriter`, `write_episode_file`), so teleop data and
    collected data are one format written one way. An existing dataset keeps its image size and fps."""

    def __init__(self, root: str | Path, image_size: tuple[int, int] = (112, 112), fps: float = 15.0,
                 task: str = "teleop") -> None:
        from core.errors import DatasetError
        from sim.recorder import DatasetWriter

        self.root, self.task = Path(root), task
        meta_path = self.root / "dataset.json"
        if meta_path.exists():
            meta = json.loads(meta_path.read_text())
            if meta.get("format") != FORMAT:
                raise DemoError(f"{self.root} holds a {meta.get('format')!r} dataset, not {FORMAT!r}")
            image_size, fps = tuple(meta["image_size"]), float(meta["fps"])
        self.image_size = (int(image_size[0]), int(image_size[1]))
        try:
            self._writer = DatasetWriter(self.root, fps=fps, image_size=self.image_size, resume=True)
        except DatasetError as err:
            raise DemoError(str(err)) from None

    @property
    def next_index(self) -> int:
        """The index the next episode gets (after the last one listed in the manifest)."""
        return self._writer.next_index()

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
        from sim.recorder import write_episode_file

        if not len(ep):
            return None
        i = self.next_index
        arrays = {"frames": np.stack(ep.frames).astype(np.uint8), "modes": np.asarray(ep.modes, np.int8),
                  "actions": np.asarray(ep.actions, np.float32), "executed": np.asarray(ep.executed, np.float32),
                  "poses": np.asarray(ep.poses, np.float32), "time": np.asarray(ep.time, np.float64),
                  "expert_driving": np.ones(len(ep), bool)}
        rel = write_episode_file(self.root, i, arrays)
        self._writer.append({"file": rel, "episode": i, "task": self.task, "seed": -1, "n_frames": len(ep),
                             "success": success, "sr_steps": int(success), "n_steps": 1,
                             "steps_done": int(success), "events": events or [], "scenario": "teleop",
                             "expert_noise": 0.0, "takeover": False, "expert_frames": len(ep)})
        return self.root / rel
