"""Compiled AMCL sensor-model kernels (private; references in
:mod:`depthnav.localization.amcl_models`).

``poses_g`` are laser poses ``(N, 3)`` in the grid frame (metres from cell (0, 0)'s corner),
``bx`` / ``by`` the selected beams' end points ``(B,)`` in the laser frame (m); the end point
in the grid is ``(x + c bx - s by, y + s bx + c by)`` with ``c, s`` the laser heading's
cosine and sine (no trigonometry per beam), its cell ``floor(. * inv_res)``.
``pz_grid[iy, ix]`` holds the
likelihood-field value ``z_hit exp(-d^2 / 2 sigma^2) + z_rand / range_max`` of each cell and
``pz_out`` the value outside the map.  Results are written into ``out`` (N,).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["beam_kernel", "lf_kernel", "lf_prob_beamskip_kernel"]


@njit(cache=True, inline="always")
def _lookup(pz_grid, x, y, inv_res, pz_out):
    fx = math.floor(x * inv_res)
    fy = math.floor(y * inv_res)
    h, w = pz_grid.shape
    if fx < 0 or fy < 0 or fx >= w or fy >= h:
        return pz_out
    return pz_grid[int(fy), int(fx)]


@njit(cache=True)
def lf_kernel(poses_g, bx, by, pz_grid, inv_res, pz_out, log_mode, out):
    """``log_mode`` False: ``1 + sum pz^3`` (likelihood_field); True: ``exp(sum log pz)``
    (likelihood_field_prob without beam skipping)."""
    n = poses_g.shape[0]
    b = bx.shape[0]
    for i in range(n):
        x, y, th = poses_g[i, 0], poses_g[i, 1], poses_g[i, 2]
        c, s = math.cos(th), math.sin(th)
        acc = 0.0
        for j in range(b):
            pz = _lookup(pz_grid, x + c * bx[j] - s * by[j], y + s * bx[j] + c * by[j],
                         inv_res, pz_out)
            if log_mode:
                acc += math.log(pz)
            else:
                acc += pz * pz * pz
        out[i] = math.exp(acc) if log_mode else 1.0 + acc


@njit(cache=True)
def lf_prob_beamskip_kernel(poses_g, bx, by, pz_grid, dist_grid, inv_res, pz_out,
                            dist_out, skip_distance, skip_threshold, skip_error_threshold,
                            out):
    """likelihood_field_prob with amcl's beam skipping (two passes)."""
    n = poses_g.shape[0]
    b = bx.shape[0]
    pz = np.empty((n, b))
    count = np.zeros(b)
    for i in range(n):
        x, y, th = poses_g[i, 0], poses_g[i, 1], poses_g[i, 2]
        c, s = math.cos(th), math.sin(th)
        for j in range(b):
            ex = x + c * bx[j] - s * by[j]
            ey = y + s * bx[j] + c * by[j]
            pz[i, j] = _lookup(pz_grid, ex, ey, inv_res, pz_out)
            if _lookup(dist_grid, ex, ey, inv_res, dist_out) < skip_distance:
                count[j] += 1.0
    use = np.empty(b, dtype=np.bool_)
    skipped = 0
    for j in range(b):
        use[j] = count[j] / n > skip_threshold
        if not use[j]:
            skipped += 1
    if b > 0 and skipped / b > skip_error_threshold:
        use[:] = True
    for i in range(n):
        acc = 0.0
        for j in range(b):
            if use[j]:
                acc += math.log(pz[i, j])
        out[i] = math.exp(acc)


@njit(cache=True)
def beam_kernel(poses_g, ranges, angles, occ, res, range_max, z_hit, z_short, z_max, z_rand,
                sigma_hit, lambda_short, out):
    """amcl's beam model with ray casting every half cell (as the NumPy reference)."""
    n = poses_g.shape[0]
    b = ranges.shape[0]
    h, w = occ.shape
    step = res / 2
    k_max = int(math.floor(range_max / step))
    denom = 2 * sigma_hit * sigma_hit
    for i in range(n):
        x, y, th = poses_g[i, 0], poses_g[i, 1], poses_g[i, 2]
        acc = 0.0
        for j in range(b):
            a = th + angles[j]
            c, s = math.cos(a), math.sin(a)
            mr = range_max
            for k in range(1, k_max + 1):
                t = k * step
                fx = math.floor((x + t * c) / res)
                fy = math.floor((y + t * s) / res)
                if fx < 0 or fy < 0 or fx >= w or fy >= h or occ[int(fy), int(fx)] == 1:
                    mr = t
                    break
            obs = ranges[j]
            z = obs - mr
            pz = z_hit * math.exp(-(z * z) / denom)
            if z < 0:
                pz += z_short * lambda_short * math.exp(-lambda_short * obs)
            if obs >= range_max:
                pz += z_max
            else:
                pz += z_rand / range_max
            acc += pz * pz * pz
        out[i] = 1.0 + acc
