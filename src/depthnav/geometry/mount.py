"""Pose of the depth camera relative to the floor.

Floor frame (REP 103): origin on the floor directly below the camera's optical centre,
x forward (the optical axis projected on the floor), y left, z up, metres.
Optical frame: x right, y down, z forward.

Sign conventions (as the thesis' ROS packages): ``tilt_rad > 0`` when the camera looks
toward the floor (pitch down); ``roll_rad > 0`` when the image's right side dips toward
the floor (rotation about the optical axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_finite

__all__ = ["SensorMount", "rotation_floor_from_optical"]


@dataclass(frozen=True)
class SensorMount:
    """Height, tilt and roll of the depth camera's optical centre above a flat floor.

    Parameters
    ----------
    height_m : float
        Height of the optical centre above the floor, metres (> 0).
    tilt_rad : float
        Pitch, positive toward the floor, rad (|tilt| < pi/2).
    roll_rad : float
        Roll about the optical axis, positive when the image's right side dips, rad
        (|roll| < pi/2).
    """

    height_m: float
    tilt_rad: float
    roll_rad: float = 0.0

    def __post_init__(self) -> None:
        h = require_finite("height_m", self.height_m)
        if h <= 0:
            raise ConfigError(f"height_m must be > 0 (camera above the floor), got {h}")
        t = require_finite("tilt_rad", self.tilt_rad)
        if abs(t) >= math.pi / 2:
            raise ConfigError(
                f"tilt_rad must satisfy |tilt| < 90 deg, got {math.degrees(t):.3f} deg"
            )
        r = require_finite("roll_rad", self.roll_rad)
        if abs(r) >= math.pi / 2:
            raise ConfigError(
                f"roll_rad must satisfy |roll| < 90 deg, got {math.degrees(r):.3f} deg"
            )
        object.__setattr__(self, "height_m", h)
        object.__setattr__(self, "tilt_rad", t)
        object.__setattr__(self, "roll_rad", r)

    @classmethod
    def from_degrees(cls, height_m: float, tilt_deg: float, roll_deg: float = 0.0) -> SensorMount:
        """Build from ``height_m`` (m) and ``tilt_deg`` / ``roll_deg`` in degrees (the CLI / YAML
        edge)."""
        return cls(height_m, math.radians(tilt_deg), math.radians(roll_deg))

    @property
    def tilt_deg(self) -> float:
        return math.degrees(self.tilt_rad)

    @property
    def roll_deg(self) -> float:
        return math.degrees(self.roll_rad)

    def rotation_floor_from_optical(self) -> np.ndarray:
        """3x3 rotation ``R`` with ``p_floor = R @ p_optical + [0, 0, height_m]``."""
        return rotation_floor_from_optical(self.tilt_rad, self.roll_rad)

    def optical_to_floor(self, points_cam: np.ndarray) -> np.ndarray:
        """Transform optical-frame points (..., 3) into the floor frame (..., 3), metres."""
        p = np.asarray(points_cam, dtype=np.float64)
        return p @ self.rotation_floor_from_optical().T + np.array([0.0, 0.0, self.height_m])

    def floor_to_optical(self, points_floor: np.ndarray) -> np.ndarray:
        """Transform floor-frame points (..., 3) into the optical frame (..., 3), metres."""
        p = np.asarray(points_floor, dtype=np.float64) - np.array([0.0, 0.0, self.height_m])
        return p @ self.rotation_floor_from_optical()

    def floor_plane_optical(self) -> np.ndarray:
        """Floor plane ``[a, b, c, d]`` in the optical frame: ``a x + b y + c z + d = 0``.

        ``(a, b, c)`` is the unit floor normal (pointing up) in optical coordinates and
        ``d = height_m``.
        """
        n = self.rotation_floor_from_optical()[2, :]  # floor z axis seen in optical frame
        return np.array([n[0], n[1], n[2], self.height_m])


def rotation_floor_from_optical(tilt_rad: float, roll_rad: float = 0.0) -> np.ndarray:
    """Rotation floor <- optical for a camera tilted ``tilt_rad`` down and rolled ``roll_rad``.

    Columns are the optical x (right), y (down), z (forward) axes in the floor frame.
    """
    ca, sa = math.cos(tilt_rad), math.sin(tilt_rad)
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    forward = np.array([ca, 0.0, -sa])
    right0 = np.array([0.0, -1.0, 0.0])
    down0 = np.array([-sa, 0.0, -ca])
    right = cr * right0 + sr * down0
    down = -sr * right0 + cr * down0
    return np.stack([right, down, forward], axis=1)
