"""Errors of the sim layer a user can fix (the CLI prints them as one line)."""

from __future__ import annotations

from core.errors import UserError


class SimError(UserError):
    """A bad simulator input: task name, scenario, option."""


class ScenarioError(SimError):
    """A scenario file or dict that does not validate (unknown key, bad value)."""


class RenderBackendError(SimError):
    """No offscreen OpenGL backend (EGL or OSMesa) could be started."""
