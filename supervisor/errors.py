"""Exceptions of the supervisor layer that a user can fix (listed in `supervisor.cli.USER_ERRORS`)."""

from __future__ import annotations


class SupervisorError(Exception):
    """A supervisor, backend or emulator problem a user can fix (bad option, missing extra, no robot)."""


class BackendError(SupervisorError):
    """A robot backend could not be found, connected or driven; the message says why."""
