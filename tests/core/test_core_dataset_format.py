"""The dataset format's one home: what the recorder writes the trainer reads, a crash's torn line
anywhere in the manifest included; dataset.json checks; episode files that are not episodes."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from controller.dataset import read_meta
from core import dataset_format as fmt
from core.errors import DatasetError
from sim.recorder import DatasetWriter, EpisodeBuffer, read_dataset, read_manifest


def _record(root, n, resume=False):
    w = DatasetWriter(root, fps=15.0, image_size=(8, 8), resume=resume)
    for i in range(w.next_index(), w.next_index() + n):
        buf = EpisodeBuffer()
        for t in range(3):
            buf.add(np.zeros((8, 8, 3), np.uint8), 0, (0.5, 0.0), (0.5, 0.0), (t, 0, 0, 0), t / 15, True)
        w.write(i, buf, {"task": "corridor", "seed": i})
    return w


def test_a_crash_mid_line_then_a_resume_reads_the_same_in_sim_and_controller(tmp_path):
    root = tmp_path / "ds"
    _record(root, 2)
    with open(root / fmt.MANIFEST, "a") as f:
        f.write('{"file": "episodes/episode_000002.npz", "epis')  # killed mid-write
    _record(root, 2, resume=True)  # the resumed collection starts on a new line
    lines = (root / fmt.MANIFEST).read_text().splitlines()
    assert len(lines) == 5 and not lines[2].endswith("}")  # the torn line sits between complete ones
    sim_eps = [e.episode for e in read_manifest(root)]
    meta, entries = read_meta(root)
    assert sim_eps == [e["episode"] for e in entries] == [0, 1, 2, 3]
    assert meta["format"] == fmt.FORMAT and read_dataset(root).meta == meta


@pytest.mark.parametrize(("meta", "field"), [
    ([1, 2], "JSON object"),
    ({"format": "something-else"}, "unsupported format"),
    ({"format": fmt.FORMAT, "format_version": fmt.FORMAT_VERSION + 1}, "unsupported format"),
    ({"fps": 0}, "fps=0"),
    ({"fps": True}, "fps=True"),
    ({"image_size": [8]}, "image_size=[8]"),
    ({"parts": "a"}, "parts='a'"),
])
def test_dataset_json_errors_name_the_field(tmp_path, meta, field):
    (tmp_path / fmt.META).write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=re.escape(field)) as err:
        fmt.read_meta(tmp_path)
    assert "\n" not in str(err.value)


def test_manifest_entries_without_a_file_or_outside_the_dataset_are_refused(tmp_path):
    meta = fmt.new_meta(15.0, 8, 8)
    (tmp_path / fmt.MANIFEST).write_text('{"episode": 0}\n')
    with pytest.raises(DatasetError, match="line 1: expected an object with a `file`"):
        fmt.manifest_entries(tmp_path, meta)
    (tmp_path / fmt.MANIFEST).write_text('{"file": "../elsewhere.npz"}\n')
    with pytest.raises(DatasetError, match="outside"):
        fmt.manifest_entries(tmp_path, meta)


@pytest.mark.parametrize("content", [b"", b"not a zip", b"PK\x03\x04garbage"])
def test_a_file_that_is_not_an_episode_is_one_line(tmp_path, content):
    path = tmp_path / "episode_000000.npz"
    path.write_bytes(content)
    with pytest.raises(DatasetError, match="episode file") as err, fmt.open_episode(path) as z:
        z["frames"]
    assert str(path) in str(err.value)


def test_array_header_reads_shape_and_dtype_without_the_data(tmp_path):
    rel = fmt.write_episode_file(tmp_path, 7, {"frames": np.zeros((4, 8, 8, 3), np.uint8)})
    assert rel == fmt.episode_name(7) and not list(tmp_path.rglob("*.tmp"))
    with fmt.open_episode(tmp_path / rel) as z:
        assert fmt.array_header(z, "frames") == ((4, 8, 8, 3), np.dtype(np.uint8))
