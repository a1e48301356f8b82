"""The dataset recorder: one npz per complete episode plus an append-only manifest (docs/sim.md).

A crash mid-collection leaves every episode listed in `manifest.jsonl` readable: an episode file is
written to a `.tmp` name and renamed into place, and only then is its manifest line appended
(one write, flushed and fsynced). Readers ignore a torn last line and files without a line.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import confined_path
from core.modes import Mode
from sim.errors import DatasetError

FORMAT = "decision-nav-sim-dataset"
FORMAT_VERSION = 1
ARRAYS = ("frames", "modes", "actions", "executed", "poses", "time", "expert_driving")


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


def _meta(fps: float, height: int, width: int) -> dict:
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "fps": fps,
        "dt_s": 1.0 / fps,
        "image_size": [height, width],
        "action_units": "velocity m/s, yaw_rate rad/s",
        "action_names": ["velocity", "yaw_rate"],
        "mode_labels": {str(m.value): m.label for m in Mode},
        "pose_fields": ["x", "y", "yaw", "level"],
        "arrays": list(ARRAYS),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "producer": "decision-nav sim collect",
    }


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


def episode_name(index: int) -> str:
    return f"episodes/episode_{index:06d}.npz"


def write_episode_file(root: Path, index: int, arrays: dict[str, np.ndarray], compress: bool = True) -> str:
    """Write an episode atomically (tmp name, fsync, rename). Returns its relative file name."""
    rel = episode_name(index)
    final = root / rel
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(final.name + ".tmp")
    with open(tmp, "wb") as f:
        (np.savez_compressed if compress else np.savez)(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, final)
    return rel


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
            self.meta = json.loads(meta_path.read_text())
            if self.meta.get("format") != FORMAT:
                raise DatasetError(f"{meta_path}: not a {FORMAT} (format={self.meta.get('format')!r})")
            if list(self.meta["image_size"]) != list(image_size) or abs(self.meta["fps"] - fps) > 1e-9:
                raise DatasetError(
                    f"{self.root}: holds {self.meta['image_size']} at {self.meta['fps']} fps, "
                    f"cannot append {list(image_size)} at {fps} fps"
                )
        else:
            (self.root / "episodes").mkdir(parents=True, exist_ok=True)
            self.meta = _meta(fps, *image_size)
            tmp = meta_path.with_name("dataset.json.tmp")
            tmp.write_text(json.dumps(self.meta, indent=2))
            os.replace(tmp, meta_path)
        self.manifest = self.root / "manifest.jsonl"
        self.done = {e.episode for e in read_manifest(self.root)}

    def next_index(self) -> int:
        return max(self.done) + 1 if self.done else 0

    def append(self, entry: dict) -> None:
        """Append one manifest line (the episode file must already be in place)."""
        line = json.dumps(entry, separators=(",", ":")) + "\n"
        fd = os.open(self.manifest, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            # a torn previous line (a crash mid-write) must not glue onto this one
            if os.fstat(fd).st_size > 0:
                with open(self.manifest, "rb") as f:
                    f.seek(-1, os.SEEK_END)
                    if f.read(1) != b"\n":
                        line = "\n" + line
            os.write(fd, line.encode())
            os.fsync(fd)
        finally:
            os.close(fd)
        self.done.add(int(entry["episode"]))

    def write(self, index: int, buf: EpisodeBuffer, entry: dict, compress: bool = True) -> dict:
        rel = write_episode_file(self.root, index, buf.arrays(), compress)
        entry = {"file": rel, "episode": index, "n_frames": len(buf), **entry}
        self.append(entry)
        return entry


def _episode_folders(root: Path) -> list[Path]:
    """The dataset's folder and, for a merged one, the folders of its `parts` (dataset.json, relative)."""
    try:
        parts = json.loads((root / "dataset.json").read_text()).get("parts", [])
    except (OSError, ValueError, AttributeError):
        parts = []
    return [root, *(root / p for p in parts if isinstance(p, str) and p)]


def read_manifest(root: str | Path) -> list[EpisodeInfo]:
    """The complete episodes of a dataset (torn lines and missing files skipped), by episode index."""
    root = Path(root)
    path = root / "manifest.jsonl"
    out: dict[int, EpisodeInfo] = {}
    if not path.exists():
        return []
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        try:
            d = json.loads(line)
        except json.JSONDecodeError:
            continue  # a torn line from a crash
        if not isinstance(d, dict):
            raise DatasetError(f"{path}: an entry that is not an object: {line[:80]!r}")
        file = confined_path(_episode_folders(root), d.get("file"), path, "file", DatasetError)
        if not file.exists():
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
    meta_path = root / "dataset.json"
    if not meta_path.exists():
        raise DatasetError(f"{root}: no dataset.json (not a dataset directory)")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") != FORMAT or int(meta.get("format_version", 0)) > FORMAT_VERSION:
        raise DatasetError(f"{meta_path}: unsupported format {meta.get('format')!r} v{meta.get('format_version')}")
    return Dataset(root, meta, read_manifest(root))


def load_episode(root: str | Path, info: EpisodeInfo) -> Episode:
    """Load one episode's arrays."""
    with np.load(Path(root) / info.file) as z:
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
    for part in map(Path, parts):
        if not (part / "dataset.json").is_file():
            if skip_missing:
                continue
            raise DatasetError(f"{part}: no dataset.json (not a recorded dataset; see docs/sim.md)")
        try:
            m = json.loads((part / "dataset.json").read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise DatasetError(f"{part / 'dataset.json'}: invalid JSON ({err})") from None
        if not isinstance(m, dict) or "fps" not in m or "image_size" not in m:
            raise DatasetError(f"{part / 'dataset.json'}: not a recorded dataset's description (needs fps, image_size)")
        if meta is None:
            meta = m
        elif (m["fps"], m["image_size"]) != (meta["fps"], meta["image_size"]):
            raise DatasetError(f"{part}: fps {m['fps']} / image size {m['image_size']} differ from the other "
                               f"datasets' ({meta['fps']} / {meta['image_size']}); cannot merge")
        man = part / "manifest.jsonl"
        for line in (man.read_text().splitlines() if man.is_file() else []):
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue  # a partial last line of an interrupted collection
            if not isinstance(entry, dict) or not isinstance(entry.get("file"), str):
                raise DatasetError(f"{man}: an entry without a `file`: {line[:80]!r}")
            confined_path(_episode_folders(part), entry["file"], man, "file", DatasetError)
            entry["file"] = os.path.relpath(part / entry["file"], root)
            entry["part"], entry["part_episode"] = part.name, entry.get("episode")
            entry["episode"] = len(lines)  # unique in the merged dataset (read_manifest keys on it)
            lines.append(json.dumps(entry))
    if meta is None:
        raise DatasetError(f"nothing to merge into {root}: none of {[str(p) for p in parts]} is a dataset")
    # where the entries' files are (read_manifest and the training reader refuse paths outside these)
    meta = {**meta, "parts": sorted({os.path.relpath(f, root) for p in map(Path, parts)
                                     if (p / "dataset.json").is_file() for f in _episode_folders(p)})}
    root.mkdir(parents=True, exist_ok=True)
    for name, text in (("dataset.json", json.dumps(meta, indent=2)), ("manifest.jsonl", "\n".join(lines) + "\n")):
        tmp = root / f".{name}.{os.getpid()}.tmp"  # atomic: parallel trainings may merge at once
        tmp.write_text(text)
        os.replace(tmp, root / name)
    return root
