"""Ray geometry shared by scan conversion, cliff detection, calibration and the simulator.

One source for the per-row and per-pixel tables: the thesis' formulas (digest
section 2) with the exact pinhole ray angle, and the exact per-pixel rays in the
floor frame (x forward, y left, z up; see :mod:`depthnav.geometry.mount`).
"""

from __future__ import annotations

import numpy as np

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount

__all__ = [
    "floor_depth_m",
    "floor_rays",
    "ray_angle_linear_rad",
    "ray_angle_rad",
    "tilt_compensation_factor",
]


def ray_angle_rad(v: np.ndarray | float, camera: CameraModel) -> np.ndarray:
    """Exact angle of row ``v``'s ray below the optical axis of ``camera``, rad:
    ``atan((v - cy) / fy)``."""
    return np.arctan((np.asarray(v, dtype=np.float64) - camera.cy) / camera.fy)


def ray_angle_linear_rad(
    v: np.ndarray | float, camera: CameraModel, fov_v_rad: float
) -> np.ndarray:
    """The thesis' linear approximation (4.6) of row ``v``'s ray angle:
    ``theta_v (v - cy - 1/2) / (H - 1)`` with ``theta_v = fov_v_rad`` and ``cy``, ``H`` of
    ``camera``."""
    v = np.asarray(v, dtype=np.float64)
    return fov_v_rad * (v - camera.cy - 0.5) / (camera.height - 1)


def floor_depth_m(delta_rad: np.ndarray, height_m: float, tilt_rad: float) -> np.ndarray:
    """Depth z of the floor on a ray ``delta_rad`` below the axis (4.8), metres.

    ``h cos(delta) / sin(delta + alpha)``; ``+inf`` where the ray does not reach the
    floor (``delta + alpha <= 0``).

    Parameters
    ----------
    delta_rad : ndarray
        Ray angles below the optical axis, rad.
    height_m : float
        Camera height ``h``, m.
    tilt_rad : float
        Downward tilt ``alpha``, rad.
    """
    d = np.asarray(delta_rad, dtype=np.float64)
    s = np.sin(d + tilt_rad)
    with np.errstate(divide="ignore"):
        out = np.where(s > 1e-12, height_m * np.cos(d) / np.where(s > 1e-12, s, 1.0), np.inf)
    return out


def tilt_compensation_factor(delta_rad: np.ndarray, tilt_rad: float) -> np.ndarray:
    """Horizontal forward distance per unit depth (4.5): ``cos(delta + alpha) / cos(delta)``
    for rays ``delta_rad`` below the axis of a camera tilted ``tilt_rad`` (``alpha``)."""
    d = np.asarray(delta_rad, dtype=np.float64)
    return np.cos(d + tilt_rad) / np.cos(d)


def floor_rays(camera: CameraModel, mount: SensorMount, u: np.ndarray | None = None,
               v: np.ndarray | None = None) -> np.ndarray:
    """Per-pixel ray in the floor frame per metre of depth, shape (H, W, 3), float64.

    A pixel with depth ``z`` lies at ``(0, 0, height_m) + z * ray``.  With ``u`` and ``v``
    given (same shape, pixel coordinates, may be fractional) the rays of those image
    positions are returned instead, shape ``u.shape + (3,)``.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics (and distortion) of the image.
    mount : SensorMount
        Height, tilt and roll of the camera over the floor.
    u, v : ndarray, optional
        Pixel coordinates to compute the rays of (default: every pixel centre).
    """
    if u is None or v is None:
        rays_cam = camera.pixel_rays
    else:
        xn, yn = camera.normalized_coords(u, v)
        rays_cam = np.stack([xn, yn, np.ones_like(xn)], axis=-1)
    return rays_cam @ mount.rotation_floor_from_optical().T
