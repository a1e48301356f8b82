"""Coarse localization on the map: a particle filter over (x, y, yaw, level).

Odometry motion with drift noise, gated coarse fixes, a rasterized corridor prior,
level changes through elevator rides and stairs, and recovery when lost. See
docs/localization.md.
"""

from localization.config import LocalizationError, LocalizerConfig
from localization.estimate import PoseEstimate
from localization.filter import Localizer
from localization.grid import MapGrid, grid_for

__all__ = ["LocalizationError", "Localizer", "LocalizerConfig", "MapGrid", "PoseEstimate", "grid_for"]
