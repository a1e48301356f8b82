"""Controller test set-up: one torch thread, and a synthetic dataset in the simulator's recorder format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

torch.set_num_threads(1)


def write_synthetic_dataset(
    root: Path,
    episodes: int = 4,
    frames: int = 40,
    size: int = 32,
    modes: tuple[int, ...] = (0, 1, 2, 3),
    seed: int = 0,
    fps: float = 15.0,
) -> Path:
    """A dataset directory in the format of docs/sim.md: episodes cycling through `modes`.

    Each episode holds segments of the given modes; the frames encode the yaw rate as a
    brightness gradient so a model can learn something.
    """
    rng = np.random.default_rng(seed)
    (root / "episodes").mkdir(parents=True, exist_ok=True)
    meta = {
        "format": "decision-nav-sim-dataset",
        "format_version": 1,
        "fps": fps,
        "dt_s": 1.0 / fps,
        "image_size": [size, size],
        "action_units": "velocity m/s, yaw_rate rad/s",
        "action_names": ["velocity", "yaw_rate"],
        "mode_labels": {"0": "go-forward", "1": "turn-left", "2": "turn-right", "3": "take-elevator"},
        "pose_fields": ["x", "y", "yaw", "level"],
        "created_utc": "2026-12-12T16:00:00Z",
        "producer": "tests",
    }
    (root / "dataset.json").write_text(json.dumps(meta))
    lines = []
    for e in range(episodes):
        seg = np.array_split(np.arange(frames), len(modes))
        mode = np.zeros(frames, np.int8)
        for k, idx in enumerate(seg):
            mode[idx] = modes[(k + e) % len(modes)]
        yaw = np.select([mode == 1, mode == 2], [0.6, -0.6], 0.0).astype(np.float32)
        yaw = yaw + rng.normal(0, 0.05, frames).astype(np.float32)
        vel = np.where(mode == 3, 0.2, 0.8).astype(np.float32)
        img = rng.integers(0, 60, (frames, size, size, 3), dtype=np.uint8)
        ramp = np.linspace(0, 1, size, dtype=np.float32)[None, None, :, None]
        img = np.clip(img + 120 * (0.5 + 0.5 * yaw[:, None, None, None]) * ramp, 0, 255).astype(np.uint8)
        t = np.arange(frames) / fps
        np.savez(
            root / "episodes" / f"episode_{e:06d}.npz",
            frames=img,
            modes=mode,
            actions=np.stack([vel, yaw], 1),
            executed=np.stack([vel, yaw], 1),
            poses=np.zeros((frames, 4), np.float32),
            time=t,
            expert_driving=np.ones(frames, bool),
        )
        lines.append(
            json.dumps(
                {
                    "file": f"episodes/episode_{e:06d}.npz",
                    "episode": e,
                    "task": "corridor",
                    "seed": seed + e,
                    "n_frames": frames,
                    "success": True,
                }
            )
        )
    (root / "manifest.jsonl").write_text("\n".join(lines) + "\n")
    return root


@pytest.fixture
def synthetic_dataset(tmp_path: Path) -> Path:
    """A small 4-mode dataset (4 episodes x 40 frames, 32x32)."""
    return write_synthetic_dataset(tmp_path / "data")


@pytest.fixture
def make_dataset():
    """The `write_synthetic_dataset` function, for tests that need other shapes."""
    return write_synthetic_dataset
