"""depthnav: a tilted depth camera as a laser scanner, and a 2D navigation stack around it.

Frames follow REP 103 (floor frame x forward, y left, z up; optical frame x right, y down,
z forward), ranges follow REP 117, angles are radians and lengths metres throughout the
Python API (degrees only at the CLI / YAML edges).
"""

from depthnav.core.errors import ConfigError, DepthnavError, InputError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.cliff import CliffDetector
from depthnav.perception.floor_calibration import FloorPrior, calibrate_floor
from depthnav.perception.floor_tracker import FloorTracker
from depthnav.perception.scan import DepthToScan, ScanConfig

__version__ = "0.1.0"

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
