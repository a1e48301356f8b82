"""The supervisor layer: the command gate, robot backends (sim, Spot SDK) and the Spot emulator.

See docs/supervisor.md. Importing this package is light: backends and the emulator are
imported from their own modules (`supervisor.backends`, `supervisor.emulator`).
"""

from supervisor.config import SupervisorConfig, SupervisorConfigError
from supervisor.core import STOP, SafeCommand, Status, Supervisor, SupervisorState
from supervisor.errors import BackendError, SupervisorError

__all__ = [
    "STOP",
    "BackendError",
    "SafeCommand",
    "Status",
    "Supervisor",
    "SupervisorConfig",
    "SupervisorConfigError",
    "SupervisorError",
    "SupervisorState",
]
