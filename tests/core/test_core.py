"""The ground floor (`core/`): modes, confined paths, and the protocols the real collaborators fit."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from core import protocols
from core.errors import UserError, confined_path
from core.modes import MODE_LABELS, NUM_MODES, Mode


def test_mode_parse():
    assert MODE_LABELS == ("go-forward", "turn-left", "turn-right", "take-elevator") and NUM_MODES == 4
    assert Mode.parse("turn-left") is Mode.parse("TURN_LEFT") is Mode.parse(1) is Mode.TURN_LEFT
    for bad in ("left", 4, True, None):
        with pytest.raises(ValueError, match="valid modes: go-forward"):
            Mode.parse(bad)


def test_confined_path(tmp_path: Path):
    assert confined_path(tmp_path, "a/b.npz", "x.json", "file") == tmp_path / "a/b.npz"
    for bad in ("../b.npz", str(tmp_path / "b.npz"), "", 3):
        with pytest.raises(UserError, match=r"x.json: file=.*a path outside"):
            confined_path(tmp_path, bad, "x.json", "file")


def _methods(proto) -> dict[str, inspect.Signature]:
    return {name: inspect.signature(fn) for name, fn in vars(proto).items()
            if not name.startswith("_") and inspect.isfunction(fn)}


@pytest.mark.parametrize("proto, real", [
    ("Policy", "controller.policy:Policy"),
    ("RoutePlanner", "planner.planner:Planner"),
    ("Tracker", "planner.tracker:RouteTracker"),
    ("Localizer", "localization.filter:Localizer"),
    ("VelocityBackend", "supervisor.backends.base:RobotBackend"),
])
def test_the_real_collaborators_fit_the_protocols(proto, real):
    import importlib

    module, _, name = real.partition(":")
    cls = getattr(importlib.import_module(module), name)
    for method, sig in _methods(getattr(protocols, proto)).items():
        assert callable(getattr(cls, method, None)), f"{real} has no {method}()"
        params = inspect.signature(getattr(cls, method)).parameters
        missing = [p for p in sig.parameters if p not in params]
        assert not missing, f"{real}.{method} takes no {missing} ({proto}.{method}{sig})"


def test_shown_paths_are_relative_to_the_working_directory_when_inside_it(tmp_path, monkeypatch):
    """What checkpoints record as their dataset and the demo as its checkpoint."""
    from core.outputs import shown_path

    monkeypatch.chdir(tmp_path)
    assert shown_path(tmp_path / "runs" / "data") == "runs/data"  # an absolute path inside: relative
    assert shown_path("runs/data") == "runs/data"
    outside = tmp_path.parent / "elsewhere"
    assert shown_path(outside) == str(outside)  # outside the working directory: as given
