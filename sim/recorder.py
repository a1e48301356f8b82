"""The dataset recorder: one npz per complete episode plus an append-only manifest (docs/sim.md).

A crash mid-collection leaves every episode listed in `manifest.jsonl` readable: an episode file is
written to a `.tmp` name and renamed into place, and only then is its manifest line appended
(one write, flushed and fsynced). Readers ignore a torn last line and files without a line.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core import dataset_format as fmt
from core.dataset_format import ARRAYS, FORMAT, write_episode_file
from core.errors import DatasetError
from core.outputs import write_text_atomic

__all__ = ["ARRAYS", "FORMAT", "Dataset", "DatasetWriter", "Episode", "EpisodeBuffer", "EpisodeInfo",
           "iter_episodes", "load_episode", "merge_datasets", "read_dataset", "read_manifest", "write_episode_file"]


@dataclass
class EpisodeInfo:
    """One manifest line."""

    file: str
    episode: int
    task: str
    seed: int
    n_frames: int
    success: bool
    sr_steps: int
    n_steps: int
    events: list
    extra: dict


@dataclass
class Episode:
    """One episode's arrays (shapes in docs/sim.md): frames (T,H,W,3) uint8, modes (T,) int8, ..."""

    info: EpisodeInfo
    frames: np.ndarray
    modes: np.ndarray
    actions: np.ndarray
    executed: np.ndarray
    poses: np.ndarray
    time: np.ndarray
    expert_driving: np.ndarray


@dataclass
class Dataset:
    """A dataset's metadata and the complete episodes of its manifest."""

    root: Path
    meta: dict
    episodes: list[EpisodeInfo]

    def load(self, i: int) -> Episode:
        return load_episode(self.root, self.episodes[i])


class EpisodeBuffer:
    """Collects one episode's steps in memory."""

    def __init__(self) -> None:
        self.frames, self.modes, self.actions, self.executed = [], [], [], []
        self.poses, self.time, self.expert_driving = [], [], []

    def add(self, frame, mode, action, executed, pose, t, expert_driving: bool) -> None:
        self.frames.append(np.asarray(frame, np.uint8))
        self.modes.append(int(mode))
        self.actions.append(np.asarray(action, np.float32))
        self.executed.append(np.asarray(executed, np.float32))
        self.poses.append(np.asarray(pose, np.float32))
        self.time.append(float(t))
        self.expert_driving.append(bool(expert_driving))

    def __len__(self) -> int:
        return len(self.frames)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "frames": np.stack(self.frames),
            "modes": np.asarray(self.modes, np.int8),
            "actions": np.stack(self.actions).astype(np.float32),
            "executed": np.stack(self.executed).astype(np.float32),
            "poses": np.stack(self.poses).astype(np.float32),
            "time": np.asarray(self.time, np.float64),
            "expert_driving": np.asarray(self.expert_driving, bool),
        }


class DatasetWriter:
    """Creates or opens a dataset directory and appends complete episodes to it."""

    def __init__(
        self, root: str | Path, *, fps: float = 15.0, image_size: tuple[int, int] = (112, 112), resume: bool = False
    ) -> None:
        self.root = Path(root)
        meta_path = self.root / "dataset.json"
        if meta_path.exists():
            if not resume:
                raise DatasetError(f"{self.root} already holds a dataset; use --resume to append or pick a new --out")
            self.meta = fmt.read_meta(self.root)
            if self.meta.get("format") != FORMAT:
                raise DatasetError(f"{meta_path}: not a {FORMAT} (format={self.meta.get('format')!r})")
            if list(self.meta["image_size"]) != list(image_size) or abs(self.meta["fps"] - fps) > 1e-9:
                raise DatasetError(
                    f"{self.root}: holds {self.meta['image_size']} at {self.meta['fps']} fps, "
                    f"cannot append {list(image_size)} at {fps} fps"
                )
        else:
            (self.root / "episodes").mkdir(parents=True, exist_ok=True)
            self.meta = fmt.new_meta(fps, *image_size)
            write_text_atomic(meta_path, json.dumps(self.meta, indent=2))
        self.manifest = self.root / "manifest.jsonl"
        self.existing = read_manifest(self.root)  # the entries it opened with (a resumed dataset's)
        self.done = {e.episode for e in self.existing}

    def next_index(self) -> int:
        return max(self.done) + 1 if self.done else 0

    def append(self, entry: dict) -> None:
        """Append one manifest line (the episode file must already be in place)."""
        fmt.append_manifest(self.root, entry)
        self.done.add(int(entry["episode"]))

    def write(self, index: int, buf: EpisodeBuffer, entry: dict, compress: bool = True) -> dict:
        rel = write_episode_file(self.root, index, buf.arrays(), compress)
        entry = {"file": rel, "episode": index, "n_frames": len(buf), **entry}
        self.append(entry)
        return entry


def read_manifest(root: str | Path) -> list[EpisodeInfo]:
    """The complete episodes of a dataset (torn lines and missing files skipped), by episode index."""
    root = Path(root)
    path = root / fmt.MANIFEST
    if not path.exists():
        return []
    meta = fmt.read_meta(root) if (root / fmt.META).is_file() else {}
    out: dict[int, EpisodeInfo] = {}
    for d in fmt.manifest_entries(root, meta):
        if not (root / d["file"]).exists():
            continue
        known = {"file", "episode", "task", "seed", "n_frames", "success", "sr_steps", "n_steps", "events"}
        try:
            info = EpisodeInfo(
                d["file"],
                int(d["episode"]),
                str(d.get("task", "")),
                int(d.get("seed", -1)),
                int(d["n_frames"]),
                bool(d.get("success", False)),
                int(d.get("sr_steps", 0)),
                int(d.get("n_steps", 0)),
                list(d.get("events", [])),
                {k: v for k, v in d.items() if k not in known},
            )
        except KeyError as err:
            raise DatasetError(f"{path}: {d['file']!r}: no {err.args[0]!r} in its entry (a manifest line of "
                               "`decision-nav sim collect` has file, episode and n_frames)") from None
        except (TypeError, ValueError) as err:
            raise DatasetError(f"{path}: {d['file']!r}: a field of the wrong type ({err})") from None
        out[info.episode] = info
    return [out[k] for k in sorted(out)]


def read_dataset(root: str | Path) -> Dataset:
    """Open a dataset directory: its dataset.json and the manifest's complete episodes."""
    root = Path(root)
    meta = fmt.read_meta(root)
    return Dataset(root, meta, read_manifest(root))


def load_episode(root: str | Path, info: EpisodeInfo) -> Episode:
    """Load one episode's arrays."""
    with fmt.open_episode(Path(root) / info.file) as z:
        missing = [k for k in ARRAYS if k not in z]
        if missing:
            raise DatasetError(f"{Path(root) / info.file}: missing arrays {missing}")
        arrays = {k: z[k] for k in ARRAYS}
    return Episode(info, **arrays)


def iter_episodes(root: str | Path) -> Iterator[Episode]:
    """Iterate over the complete episodes of a dataset, in index order."""
    ds = read_dataset(root)
    for info in ds.episodes:
        yield load_episode(ds.root, info)


def merge_datasets(root: str | Path, parts: list[str | Path], skip_missing: bool = False) -> Path:
    """Make `root` a dataset whose manifest lists every episode of the datasets in `parts`.

    No frames are copied: the manifest entries point at the parts' episode files (relative
    paths, so the tree can move as a whole); each entry gets `part` (the part's name) and
    `part_episode` (its index there) and is renumbered so that episode indices stay unique.
    The parts must share fps and image size. Parts without a dataset.json raise DatasetError,
    or are skipped with `skip_missing`. Files are replaced atomically.
    """
    root = Path(root)
    meta = None
    lines = []
    folders: set[str] = set()
    for part in map(Path, parts):
        if not (part / fmt.META).is_file():
            if skip_missing:
                continue
            raise DatasetError(f"{part}: no {fmt.META} (not a recorded dataset; see docs/sim.md)")
        m = fmt.read_meta(part)
        if "fps" not in m or "image_size" not in m:
            raise DatasetError(f"{part / fmt.META}: not a recorded dataset's description (needs fps, image_size)")
        if meta is None:
            meta = m
        elif (m["fps"], m["image_size"]) != (meta["fps"], meta["image_size"]):
            raise DatasetError(f"{part}: fps {m['fps']} / image size {m['image_size']} differ from the other "
                               f"datasets' ({meta['fps']} / {meta['image_size']}); cannot merge")
        for entry in fmt.manifest_entries(part, m):
            entry["file"] = os.path.relpath(part / entry["file"], root)
            entry["part"], entry["part_episode"] = part.name, entry.get("episode")
            entry["episode"] = len(lines)  # unique in the merged dataset (read_manifest keys on it)
            lines.append(json.dumps(entry))
        folders.update(os.path.relpath(f, root) for f in fmt.episode_folders(part, m))
    if meta is None:
        raise DatasetError(f"nothing to merge into {root}: none of {[str(p) for p in parts]} is a dataset")
    # where the entries' files are (read_manifest and the training reader refuse paths outside these)
    meta = {**meta, "parts": sorted(folders)}
    root.mkdir(parents=True, exist_ok=True)
    # atomic, with a temporary name per process: parallel trainings may merge at once
    write_text_atomic(root / fmt.META, json.dumps(meta, indent=2))
    write_text_atomic(root / fmt.MANIFEST, "\n".join(lines) + "\n")
    return root
