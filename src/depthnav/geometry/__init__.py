"""Camera and mount geometry: intrinsics, the camera's pose above the floor, ray tables,
and mount placement analysis (thesis ch. 4.5)."""

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount, rotation_floor_from_optical
from depthnav.geometry.rays import (
    floor_depth_m,
    floor_rays,
    ray_angle_linear_rad,
    ray_angle_rad,
    tilt_compensation_factor,
)

__all__ = [
    "CameraModel",
    "SensorMount",
    "floor_depth_m",
    "floor_rays",
    "ray_angle_linear_rad",
    "ray_angle_rad",
    "rotation_floor_from_optical",
    "tilt_compensation_factor",
]
