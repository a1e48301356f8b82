"""CLI subcommands of the controller layer (registered by stack.cli)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this layer's subcommands to `decision-nav`."""
