"""Output paths at the CLI boundary, shared by every layer's CLI (stdlib only).

`check_output_dir` / `check_output_file` say in one line, before any work starts, that an output
path is a file where a folder is wanted (or the reverse) or cannot be written; `removed_on_failure`
takes back a folder a command created when the command then fails, so that a failed run leaves
nothing behind (a folder that existed before is left alone); `write_text_atomic` and `write_json` write
a file whole or not at all; `shown_path` names a path as outputs and reports record it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

from core.errors import UserError


class OutputPathError(UserError):
    """An output path that cannot be used: a file where a folder is wanted, or not writable."""


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_creatable(path: Path, option: str) -> None:
    base = _nearest_existing(path)
    if not base.is_dir():
        raise OutputPathError(f"{option} {path}: {base} is a file, not a folder; choose another {option}")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {path}: {base} is not writable; choose another {option}")


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """`path` as an output folder: an existing writable folder, or one that can be created."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputPathError(f"{option} {p}: is a file, not a folder; choose another {option}")
    _check_creatable(p, option)
    return p


def check_output_file(path: str | Path, option: str = "--out") -> Path:
    """`path` as an output file: not a folder, in a folder that exists or can be created, writable."""
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(f"{option} {p}: is a folder, not a file; give a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputPathError(f"{option} {p}: is not writable; choose another {option}")
    _check_creatable(p.parent, option)
    return p


@contextlib.contextmanager
def removed_on_failure(path: str | Path, keep: Callable[[], bool] | None = None) -> Iterator[Path]:
    """Run the block; when it raises and `path` did not exist before it, remove `path` (unless `keep()`
    says the block got far enough to leave a resumable result). An interrupt (Ctrl-C) keeps it."""
    p = Path(path)
    existed = p.exists() or p.is_symlink()
    top = p.absolute()  # the outermost folder the block may create (out/a/b with out/ missing: out/)
    while not top.parent.exists() and top.parent != top:
        top = top.parent
    try:
        yield p
    except Exception:
        if not existed and (keep is None or not keep()):
            if top.is_dir() and not top.is_symlink():
                shutil.rmtree(top, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    top.unlink()
        raise


def shown_path(path: str | Path) -> str:
    """`path` relative to the working directory when inside it (so that committed outputs name no
    machine's folders), else as given."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Replace `path` by `text` whole or not at all: a temporary sibling (one per process, so parallel
    writers do not share it) renamed when complete."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_json(obj, out: str | Path, default_name: str) -> Path:
    """Write `obj` as indented JSON to `out` (a file, or a folder: `default_name` in it), through a
    temporary sibling renamed when complete; returns the path written."""
    p = Path(out)
    if p.is_dir() or not p.suffix:
        p = p / default_name
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(p, json.dumps(obj, indent=2) + "\n")
    return p
