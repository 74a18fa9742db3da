"""Numba kernels of the mapper and scan matcher (private; see depthnav.mapping).

Grids are row-major ``(H, W)`` arrays indexed ``[iy, ix]``; a point ``(x_m, y_m)`` falls in
cell ``(floor((x - ox) / res), floor((y - oy) / res))`` with ``(ox, oy)`` the grid origin
(the lower-left corner of cell (0, 0), map_server convention). Every kernel has a plain
NumPy / Python reference (``*_ref``) with the same contract, used by the parity tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------- ray casting


@njit(cache=True, nogil=True, boundscheck=False)
def _trace(logodds, touched, x0, y0, x1, y1, hit, l_hit, l_miss, l_min, l_max):
    """Walk the cells from (x0, y0) to (x1, y1) (grid units, cell size 1) with Amanatides-Woo.

    Every cell the segment passes gets ``l_miss`` except the last one, which gets ``l_hit``
    when ``hit`` (else ``l_miss`` too). Cells outside the grid are skipped.
    """
    h, w = logodds.shape
    ix = int(math.floor(x0))
    iy = int(math.floor(y0))
    ex = int(math.floor(x1))
    ey = int(math.floor(y1))
    dx = x1 - x0
    dy = y1 - y0
    step_x = 1 if dx > 0 else -1
    step_y = 1 if dy > 0 else -1
    inf = 1e300
    if dx != 0.0:
        t_dx = abs(1.0 / dx)
        t_mx = ((ix + 1 - x0) if dx > 0 else (x0 - ix)) * t_dx
    else:
        t_dx = inf
        t_mx = inf
    if dy != 0.0:
        t_dy = abs(1.0 / dy)
        t_my = ((iy + 1 - y0) if dy > 0 else (y0 - iy)) * t_dy
    else:
        t_dy = inf
        t_my = inf
    n = abs(ex - ix) + abs(ey - iy)
    for _ in range(n):
        if 0 <= ix < w and 0 <= iy < h:
            v = logodds[iy, ix] + l_miss
            logodds[iy, ix] = min(max(v, l_min), l_max)
            touched[iy, ix] = True
        if t_mx < t_my:
            t_mx += t_dx
            ix += step_x
        else:
            t_my += t_dy
            iy += step_y
    if 0 <= ix < w and 0 <= iy < h:
        v = logodds[iy, ix] + (l_hit if hit else l_miss)
        logodds[iy, ix] = min(max(v, l_min), l_max)
        touched[iy, ix] = True


@njit(cache=True, nogil=True, boundscheck=False)
def integrate_scans(logodds, touched, poses, ranges, cos_a, sin_a, origin_x, origin_y, res,
                    range_min, range_max, max_laser_range, l_hit, l_miss, l_min, l_max,
                    free, free_margin):
    """Ray-cast scans ``ranges (S, B)`` taken at sensor poses ``(S, 3)`` into the grid.

    REP 117: NaN and -inf and finite ranges below ``range_min`` are ignored; +inf and finite
    ranges >= ``range_max`` (no return) clear up to ``max_laser_range`` without a hit; finite
    ranges beyond ``max_laser_range`` clear up to it without a hit.  ``free`` (S, B) (or an
    empty (0, 0) array: none) holds per-beam free ranges (m): a NaN beam with a free range
    clears up to ``free_margin`` short of it (the floor point next to a wall lies in the
    wall's cell; cut at ``max_laser_range``) without a hit.
    """
    s_count, b_count = ranges.shape
    has_free = free.shape[0] == s_count and free.shape[1] == b_count and s_count > 0
    inv = 1.0 / res
    for s in range(s_count):
        px = poses[s, 0]
        py = poses[s, 1]
        c = math.cos(poses[s, 2])
        sn = math.sin(poses[s, 2])
        gx0 = (px - origin_x) * inv
        gy0 = (py - origin_y) * inv
        for b in range(b_count):
            r = ranges[s, b]
            hit = True
            if math.isnan(r) and has_free:
                r = free[s, b] - free_margin
                if not r > 0.0:  # also NaN
                    continue
                r = min(r, max_laser_range)
                hit = False
            elif math.isnan(r) or r == -np.inf:
                continue
            elif r == np.inf or r >= range_max:
                r = max_laser_range
                hit = False
            elif r < range_min:
                continue
            if r > max_laser_range:
                r = max_laser_range
                hit = False
            bx = c * cos_a[b] - sn * sin_a[b]
            by = sn * cos_a[b] + c * sin_a[b]
            _trace(logodds, touched, gx0, gy0, gx0 + r * bx * inv, gy0 + r * by * inv, hit,
                   l_hit, l_miss, l_min, l_max)


def trace_cells_ref(x0: float, y0: float, x1: float, y1: float) -> list[tuple[int, int]]:
    """Reference cell walk: the cells (ix, iy) a segment crosses, in order.

    Exact: the parameters where the segment crosses the grid lines are sorted, and each
    piece between two crossings belongs to the cell holding its midpoint.
    """
    ts = [0.0, 1.0]
    for a0, a1 in ((x0, x1), (y0, y1)):
        if a1 != a0:
            lo, hi = sorted((a0, a1))
            for k in range(math.floor(lo) + 1, math.ceil(hi)):
                ts.append((k - a0) / (a1 - a0))
    ts = sorted(t for t in ts if 0.0 <= t <= 1.0)
    cells: list[tuple[int, int]] = []
    for ta, tb in zip(ts[:-1], ts[1:], strict=True):
        if tb - ta <= 1e-15:
            continue
        tm = 0.5 * (ta + tb)
        c = (math.floor(x0 + tm * (x1 - x0)), math.floor(y0 + tm * (y1 - y0)))
        if not cells or cells[-1] != c:
            cells.append(c)
    return cells


# ---------------------------------------------------------------------------- likelihood field


@njit(cache=True, nogil=True, boundscheck=False)
def smear_points(field, nearest, points, origin_x, origin_y, res, sigma_m, radius_cells):
    """``field[c] = max(field[c], exp(-d^2 / 2 sigma^2))`` for every point within the radius.

    ``d`` is the distance from the cell centre to the point (m); ``nearest[c]`` (H, W, 2)
    receives the point that set the maximum (the nearest point to the cell centre).
    """
    h, w = field.shape
    inv2s = 0.5 / (sigma_m * sigma_m)
    for k in range(points.shape[0]):
        fx = (points[k, 0] - origin_x) / res
        fy = (points[k, 1] - origin_y) / res
        cx = int(math.floor(fx))
        cy = int(math.floor(fy))
        for iy in range(cy - radius_cells, cy + radius_cells + 1):
            if iy < 0 or iy >= h:
                continue
            dy = (iy + 0.5 - fy) * res
            for ix in range(cx - radius_cells, cx + radius_cells + 1):
                if ix < 0 or ix >= w:
                    continue
                dx = (ix + 0.5 - fx) * res
                v = math.exp(-(dx * dx + dy * dy) * inv2s)
                if v > field[iy, ix]:
                    field[iy, ix] = v
                    nearest[iy, ix, 0] = points[k, 0]
                    nearest[iy, ix, 1] = points[k, 1]


def smear_points_ref(field: np.ndarray, nearest: np.ndarray, points: np.ndarray,
                     origin_x: float, origin_y: float, res: float, sigma_m: float,
                     radius_cells: int) -> None:
    h, w = field.shape
    ys, xs = np.mgrid[0:h, 0:w]
    cx_m = origin_x + (xs + 0.5) * res
    cy_m = origin_y + (ys + 0.5) * res
    for p in points:
        ix = math.floor((p[0] - origin_x) / res)
        iy = math.floor((p[1] - origin_y) / res)
        near = (np.abs(xs - ix) <= radius_cells) & (np.abs(ys - iy) <= radius_cells)
        d2 = (cx_m - p[0]) ** 2 + (cy_m - p[1]) ** 2
        v = np.where(near, np.exp(-d2 / (2 * sigma_m**2)), 0.0).astype(field.dtype)
        better = v > field
        field[better] = v[better]
        nearest[better] = p


# ---------------------------------------------------------------------------- correlative search


@njit(cache=True, nogil=True, boundscheck=False)
def _score(grid, cx, cy, ox, oy):
    h, w = grid.shape
    s = 0.0
    for k in range(cx.shape[0]):
        ix = cx[k] + ox
        iy = cy[k] + oy
        if 0 <= ix < w and 0 <= iy < h:
            s += grid[iy, ix]
    return s


@njit(cache=True, nogil=True)
def _penalty(d2, a2, inv_dvar, inv_avar, min_pen):
    """karto's motion penalty: ``max(min, 1 - 0.2 d^2 / var_d) * max(min, 1 - 0.2 a^2 / var_a)``."""
    return max(min_pen, 1.0 - 0.2 * d2 * inv_dvar) * max(min_pen, 1.0 - 0.2 * a2 * inv_avar)


@njit(cache=True, nogil=True)
def _block_near(lo, n):
    """Offset nearest to 0 among ``lo .. lo + n - 1``."""
    if lo > 0:
        return lo
    if lo + n - 1 < 0:
        return lo + n - 1
    return 0


@njit(cache=True, nogil=True, boundscheck=False)
def correlative_search(fine, coarse, factor, points, x0, y0, theta0, origin_x, origin_y, res,
                       n_lin, angles, inv_dvar, inv_avar, min_pen):
    """Exhaustive-equivalent two-level branch-and-bound correlative search.

    Candidates are ``(theta0 + angles[a], x0 + i * res, y0 + j * res)`` for ``|i|, |j| <=
    n_lin``; the score of a candidate is the sum of ``fine`` over the cells of the
    transformed ``points (M, 2)`` (scan frame, m). ``coarse[iy, ix]`` must be the maximum of
    ``fine`` over ``[iy, iy + factor) x [ix, ix + factor)`` so that a coarse score bounds
    every fine score of its block; blocks are visited best first and pruned by that bound.
    Scores are multiplied by the motion penalty of the candidate's offset from the guess
    (:func:`_penalty`; ``inv_dvar = inv_avar = 0`` switches it off), and a block's bound by
    the largest penalty within it. Returns ``(best_score, angle_index, i, j)``.
    """
    m = points.shape[0]
    n_a = angles.shape[0]
    n_blk = (2 * n_lin + 1 + factor - 1) // factor
    cx_all = np.empty((n_a, m), np.int64)
    cy_all = np.empty((n_a, m), np.int64)
    inv = 1.0 / res
    for a in range(n_a):
        c = math.cos(theta0 + angles[a])
        s = math.sin(theta0 + angles[a])
        for k in range(m):
            wx = x0 + c * points[k, 0] - s * points[k, 1]
            wy = y0 + s * points[k, 0] + c * points[k, 1]
            cx_all[a, k] = int(math.floor((wx - origin_x) * inv))
            cy_all[a, k] = int(math.floor((wy - origin_y) * inv))
    n_cand = n_a * n_blk * n_blk
    bounds = np.empty(n_cand, np.float64)
    for a in range(n_a):
        for bi in range(n_blk):
            for bj in range(n_blk):
                ni = _block_near(-n_lin + bi * factor, factor) * res
                nj = _block_near(-n_lin + bj * factor, factor) * res
                pen = _penalty(ni * ni + nj * nj, angles[a] * angles[a], inv_dvar, inv_avar,
                               min_pen)
                bounds[(a * n_blk + bi) * n_blk + bj] = pen * _score(
                    coarse, cx_all[a], cy_all[a], -n_lin + bi * factor, -n_lin + bj * factor)
    order = np.argsort(-bounds)
    best = -1.0
    best_a = 0
    best_i = 0
    best_j = 0
    for q in range(n_cand):
        idx = order[q]
        if bounds[idx] <= best:
            break
        a = idx // (n_blk * n_blk)
        rem = idx - a * n_blk * n_blk
        bi = rem // n_blk
        bj = rem - bi * n_blk
        a2 = angles[a] * angles[a]
        for di in range(factor):
            i = -n_lin + bi * factor + di
            if i > n_lin:
                break
            for dj in range(factor):
                j = -n_lin + bj * factor + dj
                if j > n_lin:
                    break
                d2 = (i * res) ** 2 + (j * res) ** 2
                sc = _penalty(d2, a2, inv_dvar, inv_avar, min_pen) * _score(
                    fine, cx_all[a], cy_all[a], i, j)
                if sc > best:
                    best = sc
                    best_a = a
                    best_i = i
                    best_j = j
    return best, best_a, best_i, best_j


def correlative_search_ref(fine: np.ndarray, points: np.ndarray, x0: float, y0: float,
                           theta0: float, origin_x: float, origin_y: float, res: float,
                           n_lin: int, angles: np.ndarray, inv_dvar: float = 0.0,
                           inv_avar: float = 0.0,
                           min_pen: float = 0.5) -> tuple[float, int, int, int]:
    """Brute-force reference of :func:`correlative_search` (every candidate scored)."""
    h, w = fine.shape
    best = (-1.0, 0, 0, 0)
    for a, da in enumerate(angles):
        c, s = math.cos(theta0 + da), math.sin(theta0 + da)
        wx = x0 + c * points[:, 0] - s * points[:, 1]
        wy = y0 + s * points[:, 0] + c * points[:, 1]
        cx = np.floor((wx - origin_x) / res).astype(np.int64)
        cy = np.floor((wy - origin_y) / res).astype(np.int64)
        for i in range(-n_lin, n_lin + 1):
            for j in range(-n_lin, n_lin + 1):
                ix, iy = cx + i, cy + j
                ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
                pen = (max(min_pen, 1 - 0.2 * ((i * res) ** 2 + (j * res) ** 2) * inv_dvar)
                       * max(min_pen, 1 - 0.2 * da * da * inv_avar))
                sc = pen * float(fine[iy[ok], ix[ok]].astype(np.float64).sum())
                if sc > best[0]:
                    best = (sc, a, i, j)
    return best
