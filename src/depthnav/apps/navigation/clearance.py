"""Clearance geometry: distances from the footprint (convex polygons) or a plan's points to
the scene's objects, metres (0 = contact).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from depthnav.nav.footprint import footprint_polygons
from depthnav.sim.scene import Box


def _convex_distance(poly_a: np.ndarray, poly_b: np.ndarray) -> np.ndarray:
    """Distance between convex polygons, batched over the first axis of ``poly_a``.

    poly_a : (T, N, 2), poly_b : (M, 2); 0 where they overlap (separating-axis test).
    """
    def seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        # p (..., P, 2), segments a, b (..., S, 2) -> min over P x S
        d = b - a
        dd = np.maximum((d * d).sum(-1), 1e-18)
        ap = p[..., :, None, :] - a[..., None, :, :]
        t = np.clip((ap * d[..., None, :, :]).sum(-1) / dd[..., None, :], 0.0, 1.0)
        q = ap - t[..., None] * d[..., None, :, :]
        return np.sqrt((q * q).sum(-1)).min(axis=(-1, -2))

    T = poly_a.shape[0]
    b = np.broadcast_to(poly_b, (T, *poly_b.shape))
    d1 = seg_dist(poly_a, b, np.roll(b, -1, axis=1))
    d2 = seg_dist(b, poly_a, np.roll(poly_a, -1, axis=1))
    dist = np.minimum(d1, d2)
    # separating axes: edge normals of both polygons
    overlap = np.ones(T, dtype=bool)
    for poly in (poly_a, b):
        e = np.roll(poly, -1, axis=1) - poly
        n = np.stack([-e[..., 1], e[..., 0]], axis=-1)  # (T, K, 2)
        pa = np.einsum("tkc,tnc->tkn", n, poly_a)
        pb = np.einsum("tkc,tnc->tkn", n, b)
        sep = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
        overlap &= ~sep.any(-1)
    return np.where(overlap, 0.0, dist)


def _point_polygon_distance(poly: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from point c (2,) to convex polygons poly (T, N, 2); 0 inside."""
    a, b = poly, np.roll(poly, -1, axis=1)
    d = b - a
    t = np.clip(((c - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-18), 0.0, 1.0)
    q = a + t[..., None] * d - c
    dist = np.sqrt((q * q).sum(-1)).min(-1)
    cross = d[..., 0] * (c[1] - a[..., 1]) - d[..., 1] * (c[0] - a[..., 0])
    inside = (cross >= 0).all(-1) | (cross <= 0).all(-1)
    return np.where(inside, 0.0, dist)


def clearance_to_objects(scene: Any, footprint: np.ndarray, poses: np.ndarray,
                         z_lo: float, z_hi: float) -> dict[str, float]:
    """Minimum distance (m) from the ``footprint`` polygon (base frame, m) at ``poses``
    (T, 3) to every ``scene`` object with a part reaching into the height band
    ``(z_lo, z_hi)`` (m above the floor); 0 means contact.  By object name."""

    if len(poses) == 0:
        return {}
    fp_w = footprint_polygons(np.asarray(footprint, float), np.asarray(poses, float))
    out: dict[str, float] = {}
    for p in scene.primitives:
        if not (p.z_max_m > z_lo and p.z_min_m < z_hi):
            continue
        obj = p.name.split("/")[0]
        if isinstance(p, Box):
            d = _convex_distance(fp_w, p.corners_xy()).min()
        else:
            d = max(0.0, float((_point_polygon_distance(fp_w, np.array([p.cx_m, p.cy_m]))
                                - p.radius_m).min()))
        out[obj] = min(out.get(obj, math.inf), float(d))
    return dict(sorted(out.items()))


def path_clearance(scene: Any, xy: np.ndarray, obj: str, z_lo: float, z_hi: float) -> float:
    """Minimum distance (m) of the points ``xy`` (a plan's centre line) to object ``obj``'s
    parts in ``scene`` reaching into the height band ``(z_lo, z_hi)`` (m above the floor);
    0 when a point lies inside a part (under the table top); inf when no part is in it."""

    best = math.inf
    pts = np.asarray(xy, float)
    for p in scene.primitives:
        if p.name.split("/")[0] != obj or not (p.z_max_m > z_lo and p.z_min_m < z_hi):
            continue
        if isinstance(p, Box):
            d = _many_point_dist(p.corners_xy(), pts)
        else:
            d = np.hypot(pts[:, 0] - p.cx_m, pts[:, 1] - p.cy_m) - p.radius_m
        best = min(best, float(np.min(d)))
    return best


def _many_point_dist(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Signed-ish distance of many points to one convex polygon: 0 inside, else the
    distance to the boundary."""
    a, b = poly[None, :, :], np.roll(poly, -1, axis=0)[None, :, :]
    d = b - a
    c = pts[:, None, :]
    t = np.clip(((c - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-18), 0.0, 1.0)
    q = a + t[..., None] * d - c
    dist = np.sqrt((q * q).sum(-1)).min(-1)
    cross = d[..., 0] * (c[..., 1] - a[..., 1]) - d[..., 1] * (c[..., 0] - a[..., 0])
    inside = (cross >= 0).all(-1) | (cross <= 0).all(-1)
    return np.where(inside, 0.0, dist)
