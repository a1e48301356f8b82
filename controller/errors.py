"""Errors of the controller layer that a user can fix (the CLI prints them as one line)."""

from __future__ import annotations

from core.errors import UserError


class ControllerError(UserError):
    """Base class of the controller's user-facing errors."""


class ConfigError(ControllerError, ValueError):
    """A config field has an invalid value (the message names the field and the value)."""


class UnknownModelError(ControllerError, KeyError):
    """A model or config name not in the registry (the message lists the valid names)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class CheckpointError(ControllerError):
    """A checkpoint that is missing, incomplete or inconsistent."""


class PolicyInputError(ControllerError, ValueError):
    """Bad input to `Policy.step`: wrong shape or dtype, NaN, unknown mode."""
