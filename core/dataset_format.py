"""The recorded dataset's on-disk format (docs/sim.md, "Dataset format"), in one place.

`sim.recorder` writes it, `controller.dataset` reads it for training: both use what is here, so a
change of the format is a change of this file. A dataset is a folder with `dataset.json` (written once),
`manifest.jsonl` (one line per complete episode, appended only after the episode's file is in place)
and `episodes/episode_XXXXXX.npz`. A crash mid-collection leaves a torn manifest line; a resumed
collection starts its next line on a new line, so a torn line may sit anywhere in the file and every
reader skips it. Errors are one-line `DatasetError`s naming the file.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import time
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import DatasetError, confined_path
from core.modes import Mode

FORMAT = "decision-nav-sim-dataset"
FORMAT_VERSION = 1
ARRAYS = ("frames", "modes", "actions", "executed", "poses", "time", "expert_driving")
"""The arrays of an episode file (shapes and dtypes in docs/sim.md)."""

META = "dataset.json"
MANIFEST = "manifest.jsonl"

NPZ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error, pickle.UnpicklingError)
"""What numpy raises for a file that is not a readable .npz (garbage, truncated, a pickle)."""


def new_meta(fps: float, height: int, width: int, producer: str = "decision-nav sim collect") -> dict[str, Any]:
    """The dataset.json of a new dataset of `height` x `width` frames at `fps`."""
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
        "producer": producer,
    }


def check_meta(path: Path, meta: Any) -> dict[str, Any]:
    """`meta` (read from `path`) if it describes a dataset this code reads: an object of this format
    (or without `format`, as hand-made test sets are), a version not newer than ours, `fps` (when given)
    a finite rate > 0, `image_size` (when given) [height, width] in pixels >= 1, `parts` a list of folders."""
    if not isinstance(meta, dict):
        raise DatasetError(f"{path}: expected a JSON object, got {type(meta).__name__}")
    fmt, version = meta.get("format", FORMAT), meta.get("format_version", FORMAT_VERSION)
    if fmt != FORMAT or not isinstance(version, int) or version > FORMAT_VERSION:
        raise DatasetError(f"{path}: unsupported format {fmt!r} v{version!r} (this version reads {FORMAT} "
                           f"v{FORMAT_VERSION} and older)")
    fps = meta.get("fps", 15.0)
    if not (isinstance(fps, int | float) and not isinstance(fps, bool) and math.isfinite(fps) and fps > 0):
        raise DatasetError(f"{path}: fps={fps!r}: expected a finite frame rate > 0 (the recorder's, e.g. 15)")
    size = meta.get("image_size")
    if size is not None and not (
        isinstance(size, list) and len(size) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in size)
    ):
        raise DatasetError(f"{path}: image_size={size!r}: expected [height, width] in pixels")
    parts = meta.get("parts", [])
    if not (isinstance(parts, list) and all(isinstance(p, str) and p for p in parts)):
        raise DatasetError(f"{path}: parts={parts!r}: expected a list of dataset folders")
    return meta


def read_meta(root: Path) -> dict[str, Any]:
    """The checked dataset.json of the dataset folder `root`."""
    if not root.is_dir():
        raise DatasetError(f"dataset directory {root} does not exist")
    path = root / META
    if not path.is_file():
        raise DatasetError(f"{root}: no {META} (not a recorded dataset; see docs/sim.md)")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DatasetError(f"{path}: invalid JSON ({err})") from None
    return check_meta(path, meta)


def episode_folders(root: Path, meta: dict[str, Any]) -> list[Path]:
    """Where a dataset's episode files may be: its folder and, for a merged dataset, its `parts`."""
    return [root, *(root / p for p in meta.get("parts", []))]


def manifest_entries(root: Path, meta: dict[str, Any]) -> list[dict[str, Any]]:
    """The manifest's entries in file order: objects with a `file` inside the dataset's folders (torn
    lines from a crash skipped; the file's existence is not checked here)."""
    man = root / MANIFEST
    entries = []
    for i, line in enumerate(man.read_text().splitlines() if man.is_file() else []):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line torn by a crash mid-write
        if not isinstance(entry, dict) or not isinstance(entry.get("file"), str) or not entry["file"]:
            raise DatasetError(f"{man}: line {i + 1}: expected an object with a `file` (the episode's path): "
                               f"{line[:80]!r}")
        confined_path(episode_folders(root, meta), entry["file"], f"{man}: line {i + 1}", "file", DatasetError)
        entries.append(entry)
    return entries


def episode_name(index: int) -> str:
    """The file of episode `index`, relative to its dataset."""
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


def append_manifest(root: Path, entry: dict[str, Any]) -> None:
    """Append one manifest line in one write, fsynced; after a torn last line it starts on a new line."""
    line = json.dumps(entry, separators=(",", ":")) + "\n"
    man = root / MANIFEST
    fd = os.open(man, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        if os.fstat(fd).st_size > 0:
            with open(man, "rb") as f:
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":
                    line = "\n" + line
        os.write(fd, line.encode())
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def open_episode(path: Path) -> Iterator[Any]:
    """An episode's open .npz (no pickles); a garbage, truncated or foreign file, when opened or read
    inside the block, is a one-line DatasetError naming it."""
    try:
        z = np.load(path, allow_pickle=False)
    except NPZ_ERRORS as err:
        raise DatasetError(f"{path}: not a readable episode file ({' '.join(str(err).split())[:120]})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise DatasetError(f"{path}: not an episode file (.npz of frames, modes, actions)")
    try:
        with z:
            yield z
    except NPZ_ERRORS as err:
        raise DatasetError(f"{path}: corrupt episode file ({' '.join(str(err).split())[:120]})") from None


def array_header(z: Any, name: str) -> tuple[tuple[int, ...], np.dtype]:
    """(shape, dtype) of array `name` of an open .npz, from its .npy header (nothing else decompressed)."""
    with z.zip.open(f"{name}.npy") as f:
        version = np.lib.format.read_magic(f)
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(f)
    return tuple(shape), np.dtype(dtype)
