"""Core types shared by every layer: errors, the LaserScan message, validation helpers."""

from depthnav.core.errors import (
    BagError,
    CalibrationError,
    ConfigError,
    DepthnavError,
    InputError,
    NoPathFound,
    OutOfBounds,
    SceneError,
    StartOccupied,
)
from depthnav.core.laserscan import LaserScan

__all__ = [
    "BagError",
    "CalibrationError",
    "ConfigError",
    "DepthnavError",
    "InputError",
    "LaserScan",
    "NoPathFound",
    "OutOfBounds",
    "SceneError",
    "StartOccupied",
]
