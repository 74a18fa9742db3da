"""depthnav: a tilted depth camera as a laser scanner, and a 2D navigation stack around it.

Frames follow REP 103 (floor frame x forward, y left, z up; optical frame x right, y down,
z forward), ranges follow REP 117, angles are radians and lengths metres throughout the
Python API (degrees only at the CLI / YAML edges).

The names below are imported on first use (PEP 562): ``import depthnav`` costs next to
nothing, ``from depthnav import DepthToScan`` imports the conversion only (never numba,
see :class:`DepthToScan`'s ``kernels``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from depthnav.core.errors import ConfigError, DepthnavError, InputError

if TYPE_CHECKING:  # the lazy names, for type checkers and IDEs
    from depthnav.core.laserscan import LaserScan
    from depthnav.geometry.camera import CameraModel
    from depthnav.geometry.mount import SensorMount
    from depthnav.perception.cliff import CliffDetector
    from depthnav.perception.floor_calibration import FloorPrior, calibrate_floor
    from depthnav.perception.floor_tracker import FloorTracker
    from depthnav.perception.scan import DepthToScan, ScanConfig

__version__ = "0.1.0"

#: public name -> the module defining it
_LAZY = {
    "LaserScan": "depthnav.core.laserscan",
    "CameraModel": "depthnav.geometry.camera",
    "SensorMount": "depthnav.geometry.mount",
    "CliffDetector": "depthnav.perception.cliff",
    "FloorPrior": "depthnav.perception.floor_calibration",
    "calibrate_floor": "depthnav.perception.floor_calibration",
    "FloorTracker": "depthnav.perception.floor_tracker",
    "DepthToScan": "depthnav.perception.scan",
    "ScanConfig": "depthnav.perception.scan",
}


def __getattr__(name: str) -> object:
    """The public names on first use; ``depthnav.mount`` (the mount-analysis facade) is now
    ``depthnav.mount_analysis``, so that it no longer shares a name with
    :mod:`depthnav.geometry.mount`; the old attribute works for one release with a
    DeprecationWarning (``import depthnav.mount`` does not)."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name == "mount":
        import warnings

        warnings.warn("depthnav.mount is deprecated, use depthnav.mount_analysis",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module("depthnav.mount_analysis")
    raise AttributeError(f"module 'depthnav' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "CameraModel",
    "CliffDetector",
    "ConfigError",
    "DepthToScan",
    "DepthnavError",
    "FloorPrior",
    "FloorTracker",
    "InputError",
    "LaserScan",
    "ScanConfig",
    "SensorMount",
    "__version__",
    "calibrate_floor",
]
