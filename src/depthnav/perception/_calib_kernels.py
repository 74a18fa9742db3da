"""Numba kernels of the floor calibration's per-frame scoring (private; see
depthnav.perception.floor_calibration, whose NumPy code is their reference).

Each replaces a chain of NumPy temporaries over all candidates or all grid pixels with one
pass: the residual of every point against a plane, its noise band, and the verdict.
float64 throughout, no fast-math: the results equal the NumPy expressions (up to the order of
three products in a dot product).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(inline="always", nogil=True)
def _sigma(z, s0, quad, z0, quantum2_12):
    """``sqrt(sigma(z)^2 + quantum^2 / 12)`` with ``sigma(z) = s0 + quad (z - z0)^2``."""
    s = s0 + quad * (z - z0) * (z - z0)
    return math.sqrt(s * s + quantum2_12)


@njit(cache=True, nogil=True, boundscheck=False)
def score_inliers(z, sel, rays, n, d, s0, quad, z0, quantum2_12, dist_m, sigmas,
                  refit_dist_m, refit_sigmas, allowed, out):
    """``out[k]``: candidate ``sel[k]`` (depth ``z[sel[k]]`` m, ray ``rays[sel[k]]``) lies
    within its band of the plane ``n . p + d = 0`` (and ``allowed[k]`` when ``allowed`` is
    not empty); returns the count.  The band is the smaller of ``dist_m + sigmas * s`` and
    ``refit_dist_m + refit_sigmas * |n . ray| * s``, ``s`` the depth noise with the
    quantisation (:func:`_sigma`)."""
    use_allowed = allowed.shape[0] > 0
    count = 0
    for k in range(sel.shape[0]):
        j = sel[k]
        zk = np.float64(z[j])
        nr = rays[j, 0] * n[0] + rays[j, 1] * n[1] + rays[j, 2] * n[2]
        res = abs(zk * nr + d)
        s = _sigma(zk, s0, quad, z0, quantum2_12)
        tight = min(dist_m + sigmas * s, refit_dist_m + refit_sigmas * abs(nr) * s)
        ok = res <= tight
        if use_allowed:
            ok = ok and allowed[k]
        out[k] = ok
        count += ok
    return count


@njit(cache=True, nogil=True, boundscheck=False)
def count_below(grid_z, rays, n, d, s0, quad, z0, margin_m, sigmas):
    """How many grid pixels with a finite depth lie more than ``margin_m + sigmas *
    sigma(z)`` below the plane (signed distance ``z n . ray + d`` below that, negative)."""
    count = 0
    for j in range(grid_z.shape[0]):
        zj = np.float64(grid_z[j])
        if not math.isfinite(zj):
            continue
        nr = rays[j, 0] * n[0] + rays[j, 1] * n[1] + rays[j, 2] * n[2]
        s = s0 + quad * (zj - z0) * (zj - z0)
        if zj * nr + d < -(margin_m + sigmas * s):
            count += 1
    return count


@njit(cache=True, nogil=True, boundscheck=False)
def objects_above(grid_z, rays, n, d, s0, quad, z0, quantum2_12, dist_m, sigmas,
                  refit_dist_m, refit_sigmas, gh, gw, k, blocked):
    """``blocked`` (G bool, grid rows of ``gw``): a grid pixel with a reading above the
    plane beyond its band (as :func:`score_inliers`) within ``k`` grid rows above it."""
    for j in range(gh * gw):
        blocked[j] = False
    for r in range(gh):
        for c in range(gw):
            j = r * gw + c
            zj = np.float64(grid_z[j])
            if not math.isfinite(zj):
                continue
            nr = rays[j, 0] * n[0] + rays[j, 1] * n[1] + rays[j, 2] * n[2]
            s = _sigma(zj, s0, quad, z0, quantum2_12)
            band = min(dist_m + sigmas * s, refit_dist_m + refit_sigmas * abs(nr) * s)
            if zj * nr + d > band:
                for rr in range(r + 1, min(r + k, gh - 1) + 1):
                    blocked[rr * gw + c] = True


@njit(cache=True, nogil=True, boundscheck=False)
def reselect(pts, rays, sig, thr, n, d, refit_dist_m, refit_sigmas, allowed, out):
    """Indices of the points within their band of the plane ``n . p + d = 0`` into ``out``;
    returns their count.  Point ``j`` is kept when ``|n . pts[j] + d| <= min(thr[j],
    refit_dist_m + refit_sigmas * |n . rays[j]| * sig[j])`` (and ``allowed[j]`` when
    ``allowed`` is not empty)."""
    use_allowed = allowed.shape[0] > 0
    m = 0
    for j in range(pts.shape[0]):
        res = abs(pts[j, 0] * n[0] + pts[j, 1] * n[1] + pts[j, 2] * n[2] + d)
        nr = rays[j, 0] * n[0] + rays[j, 1] * n[1] + rays[j, 2] * n[2]
        tight = refit_dist_m + refit_sigmas * abs(nr) * sig[j]
        ok = res <= min(thr[j], tight)
        if use_allowed:
            ok = ok and allowed[j]
        if ok:
            out[m] = j
            m += 1
    return m


@njit(cache=True, nogil=True, boundscheck=False)
def weighted_moments(pts, rays, sig, use, n, centroid, scatter):
    """The weighted centroid (3,) and scatter matrix (3, 3) of ``pts[use]`` with weights
    ``1 / max(|n . rays[j]| sig[j], 1e-6)^2`` (the refit's noise weights along the current
    normal ``n``), normalised weights as :func:`depthnav.perception._ransac.
    weighted_plane_fit`; two passes (centroid, then the scatter about it)."""
    sw = 0.0
    cx = cy = cz = 0.0
    for k in range(use.shape[0]):
        j = use[k]
        nr = abs(rays[j, 0] * n[0] + rays[j, 1] * n[1] + rays[j, 2] * n[2])
        w = 1.0 / max(nr * sig[j], 1e-6) ** 2
        sw += w
        cx += w * pts[j, 0]
        cy += w * pts[j, 1]
        cz += w * pts[j, 2]
    cx /= sw
    cy /= sw
    cz /= sw
    sxx = sxy = sxz = syy = syz = szz = 0.0
    for k in range(use.shape[0]):
        j = use[k]
        nr = abs(rays[j, 0] * n[0] + rays[j, 1] * n[1] + rays[j, 2] * n[2])
        w = 1.0 / max(nr * sig[j], 1e-6) ** 2 / sw
        qx = pts[j, 0] - cx
        qy = pts[j, 1] - cy
        qz = pts[j, 2] - cz
        sxx += w * qx * qx
        sxy += w * qx * qy
        sxz += w * qx * qz
        syy += w * qy * qy
        syz += w * qy * qz
        szz += w * qz * qz
    centroid[0], centroid[1], centroid[2] = cx, cy, cz
    scatter[0, 0], scatter[0, 1], scatter[0, 2] = sxx, sxy, sxz
    scatter[1, 0], scatter[1, 1], scatter[1, 2] = sxy, syy, syz
    scatter[2, 0], scatter[2, 1], scatter[2, 2] = sxz, syz, szz
