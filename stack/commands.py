"""Top-level subcommands that span layers: run, demo, goto, status, teleop, replay."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the stack-level subcommands to `decision-nav`."""
