"""A tiny ray caster for the core tests: a floor plane and axis-aligned boxes.

Independent of the simulator; it only uses the mount's rotation (itself checked against
closed forms in tests/geometry).  Depth is the optical-axis z of the first hit.
"""

from __future__ import annotations

import numpy as np

from depthnav import CameraModel, SensorMount
from depthnav.geometry.rays import floor_rays


def render_m(
    camera: CameraModel,
    mount: SensorMount,
    boxes: list[tuple[float, float, float, float, float, float]] = (),
    floor: bool = True,
    max_depth_m: float = 8.0,
) -> np.ndarray:
    """Depth in metres (float64, NaN = no hit within max_depth_m), shape (H, W).

    ``boxes`` are (xmin, xmax, ymin, ymax, zmin, zmax) in the floor frame, metres.
    """
    d = floor_rays(camera, mount)  # per metre of depth
    o = np.array([0.0, 0.0, mount.height_m])
    t = np.full(camera.shape, np.inf)
    if floor:
        with np.errstate(divide="ignore", invalid="ignore"):
            tf = np.where(d[..., 2] < 0, o[2] / -d[..., 2], np.inf)
        t = np.minimum(t, tf)
    for (x0, x1, y0, y1, z0, z1) in boxes:
        lo = np.array([x0, y0, z0])
        hi = np.array([x1, y1, z1])
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo - o) / d
            tb = (hi - o) / d
        tmin = np.minimum(ta, tb)
        tmax = np.maximum(ta, tb)
        # rays parallel to a slab: inside -> (-inf, inf), outside -> empty
        par = d == 0
        inside = (o >= lo) & (o <= hi)
        tmin = np.where(par, np.where(inside, -np.inf, np.inf), tmin)
        tmax = np.where(par, np.where(inside, np.inf, -np.inf), tmax)
        tn = np.nanmax(tmin, axis=-1)
        tx = np.nanmin(tmax, axis=-1)
        hit = (tn <= tx) & (tn > 0)
        t = np.where(hit, np.minimum(t, tn), t)
    t[t > max_depth_m] = np.inf
    return np.where(np.isfinite(t), t, np.nan)


def to_u16(depth_m: np.ndarray) -> np.ndarray:
    """Metres -> 16UC1 millimetres (0 = no reading)."""
    out = np.rint(np.nan_to_num(depth_m, nan=0.0) * 1000.0)
    return np.clip(out, 0, 65535).astype(np.uint16)


def to_f32(depth_m: np.ndarray) -> np.ndarray:
    """Metres -> 32FC1 (NaN = no reading)."""
    return depth_m.astype(np.float32)
