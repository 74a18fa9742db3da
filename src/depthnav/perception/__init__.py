"""Perception: depth-to-scan conversion, floor calibration (height / tilt / roll from the
floor), and cliff detection (negative obstacles).

The names below are imported on first use (PEP 562), so that ``import depthnav.perception``
or a depth-to-scan conversion does not pay for the floor calibration and cliff modules.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the lazy names, for type checkers and IDEs
    from depthnav.perception.cliff import (
        CliffConfig,
        CliffDetector,
        CliffResult,
        parse_cliff_params,
    )
    from depthnav.perception.floor_calibration import (
        STATUSES,
        FloorCalibration,
        FloorCalibrationConfig,
        FloorCalibrator,
        FloorPrior,
        PlaneCandidate,
        calibrate_floor,
        depth_sigma_m,
        mount_from_plane,
    )
    from depthnav.perception.floor_tracker import FloorEstimate, FloorTracker, TrackerConfig
    from depthnav.perception.scan import DepthToScan, ScanConfig

#: public name -> the module defining it
_LAZY = {
    **dict.fromkeys(("CliffConfig", "CliffDetector", "CliffResult", "parse_cliff_params"),
                    "depthnav.perception.cliff"),
    **dict.fromkeys(("STATUSES", "FloorCalibration", "FloorCalibrationConfig",
                     "FloorCalibrator", "FloorPrior", "PlaneCandidate", "calibrate_floor",
                     "depth_sigma_m", "mount_from_plane"),
                    "depthnav.perception.floor_calibration"),
    **dict.fromkeys(("FloorEstimate", "FloorTracker", "TrackerConfig"),
                    "depthnav.perception.floor_tracker"),
    **dict.fromkeys(("DepthToScan", "ScanConfig"), "depthnav.perception.scan"),
}


def __getattr__(name: str) -> object:
    """Import a public name (or a submodule) of this package on first use."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if not name.startswith("_"):  # a submodule the eager imports used to bind
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "STATUSES",
    "CliffConfig",
    "CliffDetector",
    "CliffResult",
    "DepthToScan",
    "FloorCalibration",
    "FloorCalibrationConfig",
    "FloorCalibrator",
    "FloorEstimate",
    "FloorPrior",
    "FloorTracker",
    "PlaneCandidate",
    "ScanConfig",
    "TrackerConfig",
    "calibrate_floor",
    "depth_sigma_m",
    "mount_from_plane",
    "parse_cliff_params",
]
