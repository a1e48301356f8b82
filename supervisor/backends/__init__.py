"""Robot backends behind one interface (`RobotBackend`), looked up by name.

    backend = create_backend("sim", world=session)          # or "spot", config=SpotConfig(...)
    with backend:
        backend.send_velocity(0.5, 0.0, duration_s=0.3)

Backends are registered explicitly below by import path, so `spot` (bosdyn) is only
imported when asked for.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from supervisor.backends.base import BackendStatus, Odometry, RobotBackend
from supervisor.errors import BackendError

_REGISTRY: dict[str, str | Callable[..., RobotBackend]] = {}


def register_backend(name: str, factory: str | Callable[..., RobotBackend]) -> None:
    """Register a backend factory (a callable, or "module:attribute" imported on first use)."""
    if not name or not isinstance(name, str):
        raise ValueError(f"backend name must be a non-empty string, got {name!r}")
    _REGISTRY[name] = factory


def backend_names() -> tuple[str, ...]:
    """The registered backend names."""
    return tuple(sorted(_REGISTRY))


def get_backend(name: str) -> Callable[..., RobotBackend]:
    """The factory of backend `name`; BackendError listing the valid names if unknown."""
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise BackendError(f"unknown robot backend {name!r}; valid backends: {', '.join(backend_names())}") from None
    if isinstance(factory, str):
        module, _, attr = factory.partition(":")
        factory = getattr(importlib.import_module(module), attr)
        _REGISTRY[name] = factory
    return factory


def create_backend(name: str, **kwargs) -> RobotBackend:
    """An unconnected backend `name` built with `kwargs` (see each backend's constructor)."""
    return get_backend(name)(**kwargs)


register_backend("sim", "supervisor.backends.sim:SimBackend")
register_backend("spot", "supervisor.backends.spot:SpotBackend")

__all__ = [
    "BackendStatus",
    "Odometry",
    "RobotBackend",
    "backend_names",
    "create_backend",
    "get_backend",
    "register_backend",
]
