"""Coarse localization on the map: a particle filter over (x, y, yaw, level).

Odometry motion with drift noise, gated coarse fixes, a rasterized corridor prior,
level changes through elevator rides and stairs, and recovery when lost. See
docs/localization.md. Importing the package is light: each name loads its module (scipy) at
its first use.
"""

_LAZY = {
    "LevelTracker": "localization.levels",
    "LocalizationError": "localization.config",
    "LocalizerConfig": "localization.config",
    "PoseEstimate": "localization.estimate",
    "Localizer": "localization.filter",
    "MapGrid": "localization.grid",
    "TileConfig": "localization.grid",
    "grid_for": "localization.grid",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'localization' has no attribute {name!r}")
