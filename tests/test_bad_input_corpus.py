"""The bad-input corpus (tests/bad_input_corpus.py): every case is rejected cleanly.

Clean: exit code 2, one visible line on stderr that names the problem (a word the case gives), no
traceback, nothing left in the case's output location, every input file unchanged (hashed before and
after), and no pickle payload run. The commands run in-process (`stack.cli.main`) on inputs generated
once per module; the corpus's size is printed by `test_corpus_size`.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path

import pytest

from stack.cli import main

_spec = importlib.util.spec_from_file_location("bad_input_corpus", Path(__file__).with_name("bad_input_corpus.py"))
corpus_mod = importlib.util.module_from_spec(_spec)
sys.modules["bad_input_corpus"] = corpus_mod  # dataclasses look their module up
_spec.loader.exec_module(corpus_mod)
CASES = corpus_mod.cases()


_CONTENT: dict[str, str] = {}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("bad-input")
    corpus_mod.build(root)
    _CONTENT["built"] = tree_hash(root / "in")
    yield root
    (root / "in" / "locked").chmod(0o700)  # let pytest clean up


def tree_hash(root: Path) -> str:
    """One hash of every path and file content under `root` (a new, removed or changed file changes it)."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        h.update(str(p.relative_to(root)).encode() + b"\0")
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def tree_stat(root: Path) -> dict[str, tuple[int, int, int]]:
    """Every path under `root` with its size, modification time (ns) and mode: what each case compares
    (cheap); the contents are hashed once after the build and once after the last case."""
    return {str(p.relative_to(root)): (st.st_size, st.st_mtime_ns, st.st_mode)
            for p in root.rglob("*") for st in (p.lstat(),)}


def visible_lines(err: str) -> list[str]:
    """The lines a terminal shows: per line, the text after its last carriage return (progress bars that
    cleared themselves show nothing), blank lines dropped."""
    return [seg for line in err.split("\n") if (seg := line.split("\r")[-1].strip())]


def test_corpus_size_and_variants(corpus):
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    built = {p.name.removeprefix("ckpt-") for p in (corpus / "in").glob("ckpt-*")} - {"good"}
    assert built == set(corpus_mod._checkpoint_names())
    built = {p.name.removeprefix("data-") for p in (corpus / "in").glob("data-*")} - {"good", "empty"}
    assert built == set(corpus_mod._dataset_names())
    assert len(CASES) >= 300
    print(f"bad-input corpus: {len(CASES)} cases")


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_rejected_cleanly(case, corpus, capsys):
    before = tree_stat(corpus / "in")
    try:
        code = main(case.args(corpus))
    except SystemExit as exc:  # argparse
        code = exc.code
    captured = capsys.readouterr()
    lines = visible_lines(captured.err)
    assert "Traceback" not in captured.err, captured.err
    assert code == 2, (code, captured.err[-2000:])
    assert len(lines) == 1, lines
    assert case.expect.lower() in lines[0].lower(), lines[0]
    assert lines[0].startswith("decision-nav"), lines[0]
    assert not (corpus / "out" / case.id).exists(), sorted((corpus / "out" / case.id).rglob("*"))
    after = tree_stat(corpus / "in")
    assert after == before, sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not (corpus / corpus_mod.PWNED).exists(), "a pickle payload ran"


@pytest.mark.parametrize("case", corpus_mod.CONTROLS, ids=[c.id for c in corpus_mod.CONTROLS])
def test_valid_input_is_accepted(case, corpus, capsys):
    """The controls: each surface's valid input passes the same loaders (exit 0, no traceback)."""
    code = main(case.args(corpus))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err, captured.err
    assert code in (0, None), (code, captured.err[-2000:])


def test_inputs_unchanged_after_the_whole_corpus(corpus):
    """Runs last (pytest keeps the file's order): the input tree's contents, hashed, as built."""
    assert tree_hash(corpus / "in") == _CONTENT["built"]
