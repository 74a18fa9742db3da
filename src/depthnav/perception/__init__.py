"""Perception: depth-to-scan conversion, floor calibration (height / tilt / roll from the
floor), and cliff detection (negative obstacles)."""

from depthnav.perception.cliff import CliffConfig, CliffDetector, CliffResult, parse_cliff_params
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
