"""`DemoError`: what the demo refuses (bad options, unknown places, a missing checkpoint). Its own module
so that `stack.apps.demo` and the drive loops it calls (`stack.apps.demo_drive`) both import it, one way.
"""

from __future__ import annotations

from core.errors import UserError


class DemoError(UserError):
    """The demo cannot run as asked (unknown place, no checkpoint, a bad option)."""
