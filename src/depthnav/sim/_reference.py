"""Plain-NumPy ray cast of a scene: the reference of the compiled kernels (tests) and the peer
of ``depthnav bench sim`` (private).

Every ray against every primitive at once: the slab test for boxes (in each box's own frame),
the quadratic for cylinders (side and top), the floor with its holes.  float64 throughout.
"""

from __future__ import annotations

import math

import numpy as np

from depthnav.sim.raycast import FLOOR
from depthnav.sim.scene import Box, Scene

__all__ = ["cast_rays_reference"]


def cast_rays_reference(scene: Scene, origin: tuple[float, float, float] | np.ndarray,
                        dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t, part)`` of rays from ``origin`` (world, m) along ``dirs`` (world, (..., 3)):
    ``t`` in units of the direction's length (inf: no hit), ``part`` the primitive index,
    FLOOR, or -1 (no hit; a ray through a hole is no hit)."""
    o = np.asarray(origin, dtype=np.float64)
    d = dirs.reshape(-1, 3)
    n = d.shape[0]
    best = np.full(n, np.inf)
    part = np.full(n, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
    px, py = o[0] + tf * d[:, 0], o[1] + tf * d[:, 1]
    in_hole = np.zeros(n, bool)
    for h in scene.holes:
        in_hole |= h.contains(px, py) & np.isfinite(tf)
    floor = np.isfinite(tf) & ~in_hole
    best[floor], part[floor] = tf[floor], FLOOR
    for i, p in enumerate(scene.primitives):
        if isinstance(p, Box):
            c, s = math.cos(p.yaw_rad), math.sin(p.yaw_rad)
            lo = np.array([c * (o[0] - p.cx_m) + s * (o[1] - p.cy_m),
                           -s * (o[0] - p.cx_m) + c * (o[1] - p.cy_m), o[2]])
            ld = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)
            lo_b = np.array([-p.sx_m / 2, -p.sy_m / 2, p.z_min_m])
            hi_b = np.array([p.sx_m / 2, p.sy_m / 2, p.z_max_m])
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (lo_b - lo) / ld
                t2 = (hi_b - lo) / ld
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
            t = np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)
        else:
            qx, qy = o[0] - p.cx_m, o[1] - p.cy_m
            a = d[:, 0] ** 2 + d[:, 1] ** 2
            b = qx * d[:, 0] + qy * d[:, 1]
            cc = qx * qx + qy * qy - p.radius_m**2
            disc = b * b - a * cc
            with np.errstate(invalid="ignore", divide="ignore"):
                ts = (-b - np.sqrt(disc)) / a
            z = o[2] + ts * d[:, 2]
            t = np.where((disc >= 0) & (ts > 0) & (z >= p.z_min_m) & (z <= p.z_max_m), ts, np.inf)
            with np.errstate(invalid="ignore", divide="ignore"):
                tc = np.where(d[:, 2] < 0, (p.z_max_m - o[2]) / d[:, 2], np.inf)
            inside = (qx + tc * d[:, 0]) ** 2 + (qy + tc * d[:, 1]) ** 2 <= p.radius_m**2
            t = np.where(inside & (tc > 0) & (tc < t), tc, t)
        closer = t < best
        best[closer], part[closer] = t[closer], i
    return best.reshape(dirs.shape[:-1]), part.reshape(dirs.shape[:-1])
