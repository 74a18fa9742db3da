"""Numba kernels of the costmap layers (private; see the layer modules).

All kernels work in *grid coordinates*: continuous cell units, cell ``(ix, iy)`` spans
``[ix, ix + 1) x [iy, iy + 1)``, arrays indexed ``[iy, ix]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

LETHAL = np.uint8(254)
INSCRIBED = np.uint8(253)
UNKNOWN = np.uint8(255)


@njit(cache=True, nogil=True, boundscheck=False)
def raytrace_clear(grid, ox, oy, ex, ey, max_len_cells, value):
    """Clear (set ``value``) along rays from (ox, oy) to each (ex[k], ey[k]), grid coords.

    ObstacleLayer::raytraceFreespace (ROS 1): endpoints are clipped to the grid, the line
    is walked with Bresenham from the origin cell for at most ``max_len_cells`` steps of
    its dominant axis, the last visited cell included.  The origin must lie on the grid.
    Returns the number of rays traced.
    """
    h, w = grid.shape
    x0 = int(math.floor(ox))
    y0 = int(math.floor(oy))
    if x0 < 0 or y0 < 0 or x0 >= w or y0 >= h:
        return 0
    n = 0
    for k in range(ex.shape[0]):
        wx = ex[k]
        wy = ey[k]
        a = wx - ox
        b = wy - oy
        if wx < 0.0:
            t = (0.0 - ox) / a
            wx = 0.0
            wy = oy + b * t
        if wy < 0.0:
            t = (0.0 - oy) / b
            wx = ox + a * t
            wy = 0.0
        if wx > w:
            t = (w - ox) / a
            wx = w - 0.001
            wy = oy + b * t
        if wy > h:
            t = (h - oy) / b
            wx = ox + a * t
            wy = h - 0.001
        x1 = int(math.floor(wx))
        y1 = int(math.floor(wy))
        if x1 < 0 or y1 < 0 or x1 >= w or y1 >= h:
            continue
        n += 1
        dx = x1 - x0
        dy = y1 - y0
        adx = abs(dx)
        ady = abs(dy)
        sx = 1 if dx > 0 else (-1 if dx < 0 else 0)
        sy = 1 if dy > 0 else (-1 if dy < 0 else 0)
        dist = math.hypot(dx, dy)
        scale = 1.0 if dist == 0.0 else min(1.0, max_len_cells / dist)
        cx = x0
        cy = y0
        if adx >= ady:
            end = min(int(scale * adx), adx)
            err = adx // 2
            for _ in range(end):
                grid[cy, cx] = value
                cx += sx
                err += ady
                if err >= adx:
                    cy += sy
                    err -= adx
        else:
            end = min(int(scale * ady), ady)
            err = ady // 2
            for _ in range(end):
                grid[cy, cx] = value
                cy += sy
                err += adx
                if err >= ady:
                    cx += sx
                    err -= ady
        if 0 <= cx < w and 0 <= cy < h:
            grid[cy, cx] = value
    return n


@njit(cache=True, nogil=True, boundscheck=False)
def mark_points(grid, gx, gy, value):
    """Set ``value`` at the cells of grid points (gx, gy); off-grid points are skipped."""
    h, w = grid.shape
    for k in range(gx.shape[0]):
        ix = int(math.floor(gx[k]))
        iy = int(math.floor(gy[k]))
        if 0 <= ix < w and 0 <= iy < h:
            grid[iy, ix] = value


@njit(cache=True, nogil=True, boundscheck=False)
def _vertical_distance(master, si0, si1, sj0, sj1, cap):
    """Per cell of the source region: cells to the nearest LETHAL cell in its column (<= cap)."""
    nw = si1 - si0
    nh = sj1 - sj0
    g = np.empty((nh, nw), dtype=np.int16)
    for c in range(nw):
        g[0, c] = 0 if master[sj0, si0 + c] == LETHAL else cap
    for rr in range(1, nh):
        row = sj0 + rr
        for c in range(nw):
            if master[row, si0 + c] == LETHAL:
                g[rr, c] = 0
            else:
                v = g[rr - 1, c] + 1
                g[rr, c] = v if v < cap else cap
    for rr in range(nh - 2, -1, -1):
        for c in range(nw):
            v = g[rr + 1, c] + 1
            if v < g[rr, c]:
                g[rr, c] = v
    return g


@njit(cache=True, nogil=True, boundscheck=False, inline="always")
def _inflate_row(master, g, near, j, rr, i0, i1, si0, nw, r, cap, lut, inflate_unknown):
    r2 = r * r
    big = 2 * cap * cap
    # near[c]: column distance to the nearest column whose g < cap (cap + 1 if none)
    last = -10 * cap
    for c in range(nw):
        if g[rr, c] < cap:
            last = c
        near[c] = c - last
    last = 10 * cap + nw
    for c in range(nw - 1, -1, -1):
        if g[rr, c] < cap:
            last = c
        d = last - c
        if d < near[c]:
            near[c] = d
    for i in range(i0, i1):
        c = i - si0
        kmin = near[c]
        if kmin > r:
            continue
        gv = g[rr, c]
        best = gv * gv if gv < cap else big
        if best == 0:
            continue  # a lethal cell keeps its value
        k = kmin if kmin > 1 else 1
        while k <= r and k * k < best:
            cl = c - k
            if cl >= 0:
                gl = g[rr, cl]
                if gl < cap:
                    d = k * k + gl * gl
                    if d < best:
                        best = d
            cr = c + k
            if cr < nw:
                gr = g[rr, cr]
                if gr < cap:
                    d = k * k + gr * gr
                    if d < best:
                        best = d
            k += 1
        if best > r2:
            continue
        cost = lut[best]
        old = master[j, i]
        if old == UNKNOWN:
            if (inflate_unknown and cost > 0) or cost >= INSCRIBED:
                master[j, i] = cost
        elif cost > old:
            master[j, i] = cost


@njit(cache=True, nogil=True, boundscheck=False, inline="always")
def _source_window(shape, i0, j0, i1, j1, r):
    """The window grown by ``r`` cells (where sources lie), clipped; ``ok`` False if empty."""
    h, w = shape
    si0 = max(0, i0 - r)
    si1 = min(w, i1 + r)
    sj0 = max(0, j0 - r)
    sj1 = min(h, j1 + r)
    ok = si1 > si0 and sj1 > sj0 and i1 > i0 and j1 > j0
    return si0, si1, sj0, sj1, ok


@njit(cache=True, nogil=True, boundscheck=False)
def inflate_window(master, i0, j0, i1, j1, radius_cells, lut, inflate_unknown):
    """Inflate LETHAL cells of ``master`` into the window [i0, i1) x [j0, j1) in place.

    Exact Euclidean distance (cell centres) to the nearest LETHAL cell within
    ``radius_cells`` (sources looked up to ``radius_cells`` outside the window), cost
    ``lut[d2]`` for squared distance ``d2 <= radius_cells**2``.  Writes follow
    costmap_2d InflationLayer::updateCosts: an unknown master cell takes the cost only
    when it is >= INSCRIBED (or > 0 with ``inflate_unknown``), others take the maximum.
    """
    r = radius_cells
    cap = r + 1
    si0, si1, sj0, sj1, ok = _source_window(master.shape, i0, j0, i1, j1, r)
    if not ok:
        return
    nw = si1 - si0
    g = _vertical_distance(master, si0, si1, sj0, sj1, cap)
    near = np.empty(nw, dtype=np.int32)
    for j in range(j0, j1):
        _inflate_row(master, g, near, j, j - sj0, i0, i1, si0, nw, r, cap, lut, inflate_unknown)


@njit(cache=True, nogil=True, boundscheck=False, parallel=True)
def inflate_window_parallel(master, i0, j0, i1, j1, radius_cells, lut, inflate_unknown):
    """:func:`inflate_window` with the row pass spread over threads (large grids)."""
    r = radius_cells
    cap = r + 1
    si0, si1, sj0, sj1, ok = _source_window(master.shape, i0, j0, i1, j1, r)
    if not ok:
        return
    nw = si1 - si0
    g = _vertical_distance(master, si0, si1, sj0, sj1, cap)
    nthreads = 16
    rows = j1 - j0
    for t in prange(nthreads):
        near = np.empty(nw, dtype=np.int32)
        a = j0 + (rows * t) // nthreads
        b = j0 + (rows * (t + 1)) // nthreads
        for j in range(a, b):
            _inflate_row(master, g, near, j, j - sj0, i0, i1, si0, nw, r, cap, lut,
                         inflate_unknown)


@njit(cache=True, nogil=True, boundscheck=False)
def footprint_costs(data, gx0, gy0, c0, s0, inv_res, xs, ys, yaws, px, py, unknown_is_lethal,
                    out):
    """Per pose: max cost over the centre cell and outline points (base_local_planner).

    ``(gx0, gy0)``, ``(c0, s0)``: world -> grid transform (grid = R0^T (p - o) / res given
    as origin and the cos/sin of the grid yaw).  Writes ``out[n]``: the maximum cost, or
    -1.0 when an outline point / the centre hits LETHAL (or UNKNOWN with
    ``unknown_is_lethal``), -3.0 when the centre or an outline point is off the grid
    (which takes precedence over -1).
    """
    h, w = data.shape
    m = px.shape[0]
    for n in range(xs.shape[0]):
        c = math.cos(yaws[n])
        s = math.sin(yaws[n])
        best = -1.0
        res = 0.0
        # centre
        wx = xs[n] - gx0
        wy = ys[n] - gy0
        gx = (c0 * wx + s0 * wy) * inv_res
        gy = (-s0 * wx + c0 * wy) * inv_res
        ix = int(math.floor(gx))
        iy = int(math.floor(gy))
        if ix < 0 or iy < 0 or ix >= w or iy >= h:
            out[n] = -3.0
            continue
        v = data[iy, ix]
        if v == LETHAL or (v == UNKNOWN and unknown_is_lethal):
            out[n] = -1.0
            continue
        best = float(v)
        for k in range(m):
            qx = xs[n] + c * px[k] - s * py[k] - gx0
            qy = ys[n] + s * px[k] + c * py[k] - gy0
            gx = (c0 * qx + s0 * qy) * inv_res
            gy = (-s0 * qx + c0 * qy) * inv_res
            ix = int(math.floor(gx))
            iy = int(math.floor(gy))
            if ix < 0 or iy < 0 or ix >= w or iy >= h:
                res = -3.0
                break
            v = data[iy, ix]
            if v == LETHAL or (v == UNKNOWN and unknown_is_lethal):
                res = -1.0  # keep looking: leaving the grid (-3) takes precedence
                continue
            if v > best:
                best = float(v)
        out[n] = res if res < 0.0 else best


@njit(cache=True, nogil=True, boundscheck=False)
def fill_polygon(grid, vx, vy, value):
    """Set ``value`` in every cell whose centre lies inside the polygon (grid coords)."""
    h, w = grid.shape
    m = vx.shape[0]
    xmin = vx.min()
    xmax = vx.max()
    ymin = vy.min()
    ymax = vy.max()
    i0 = max(0, int(math.floor(xmin)))
    i1 = min(w - 1, int(math.floor(xmax)))
    j0 = max(0, int(math.floor(ymin)))
    j1 = min(h - 1, int(math.floor(ymax)))
    for j in range(j0, j1 + 1):
        cy = j + 0.5
        for i in range(i0, i1 + 1):
            cx = i + 0.5
            inside = False
            jj = m - 1
            for k in range(m):
                if (vy[k] > cy) != (vy[jj] > cy):
                    xint = (vx[jj] - vx[k]) * (cy - vy[k]) / (vy[jj] - vy[k]) + vx[k]
                    if cx < xint:
                        inside = not inside
                jj = k
            if inside:
                grid[j, i] = value
