"""The map layer's one user-facing error type."""

from __future__ import annotations


class MapError(Exception):
    """A map file or a map query a user can fix (missing file, broken XML, unknown level...).

    The message says what was wrong and, where possible, what the valid choices are.
    """
