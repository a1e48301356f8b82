"""Coarse localization on the map: a particle filter over (x, y, yaw, level).

Odometry motion with drift noise, gated coarse fixes, a rasterized corridor prior,
level changes through elevator rides and stairs, and recovery when lost. See
docs/localization.md. Importing the package is light: each name loads its module (scipy) at
its first use.
"""

from core.lazy import lazy_exports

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

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
