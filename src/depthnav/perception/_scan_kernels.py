"""Numba kernels of the depth-to-scan conversion (private; see depthnav.perception.scan).

Every pixel is reduced to one float32 *key*: its range in metres when it is an obstacle
within [range_min, range_max], else one of the sentinels below, ordered so that a plain
minimum gives REP 117's priority: a finite range beats "too close" (-Inf) beats "only
floor / far" (+Inf) beats "no data" (NaN).

The kernels are generic over the depth dtype (numba compiles one version for uint16 and one
for float32): ``z = raw * inv_scale`` (``inv_scale = 1`` for metres); ``z > 0`` is a reading
(false for 0, NaN, negatives and -Inf); -Inf means "too close"; +Inf falls out as "far".
Fast-math is limited to flags that keep IEEE NaN / Inf semantics.
"""

from __future__ import annotations

import numpy as np
from numba import njit

KEY_CLOSE = np.float32(1.0e36)
KEY_FAR = np.float32(2.0e36)
KEY_NONE = np.float32(3.0e36)

_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(fastmath=_FM, inline="always", nogil=True)
def _pixel_key_sq(z, rx, ry, rz, height_m, lo_h, hi_h, rmin2, rmax2):
    """Key of one pixel with depth z (m) on a floor-frame ray (rx, ry, rz) per metre.

    The finite key is the squared horizontal range (the square root is taken once per bin).
    Written with selects only, so that the row loop vectorises.
    """
    hz = height_m + z * rz
    r2 = (z * z) * (rx * rx + ry * ry)
    key = r2 if r2 <= rmax2 else KEY_FAR
    key = KEY_CLOSE if r2 < rmin2 else key
    key = key if (hz > lo_h) & (hz < hi_h) else KEY_FAR
    key = key if z > 0.0 else KEY_NONE
    return KEY_CLOSE if z == -np.inf else key


@njit(fastmath=_FM, inline="always", nogil=True)
def _gather_row(i, buf, first_bin, n_row_bins, gather, extra_ptr, extra_bin, extra_px, keys):
    """Bin-centric reduction of one row: ``keys[b] = min(keys[b], buf[pixels of b])``.

    ``gather[i, k]`` is the pixel whose footprint holds bin ``first_bin[i] + k``'s centre
    (``W`` -> the row buffer's no-data slot); the few further pixels of a bin (narrow
    pixels assigned to the bin of their centre) form the CSR list ``extra_*``.
    """
    b0 = first_bin[i]
    g = gather[i]
    for k in range(n_row_bins[i]):
        keys[b0 + k] = min(keys[b0 + k], buf[g[k]])
    for e in range(extra_ptr[i], extra_ptr[i + 1]):
        b = extra_bin[e]
        keys[b] = min(keys[b], buf[extra_px[e]])


@njit(fastmath=_FM, inline="always", nogil=True)
def _supported(depth, v, u, inv_scale, tol, min_n):
    """Whether pixel (v, u) has >= ``min_n`` of its 8 neighbours at its depth (+- tol * z).

    A "too close" pixel (-Inf) is supported by -Inf neighbours; NaN, 0 and +Inf never
    support anything.
    """
    h, w = depth.shape
    z = np.float32(depth[v, u]) * inv_scale
    close = z == -np.inf
    dz = tol * z
    n = 0
    for dv in range(-1, 2):
        vv = v + dv
        if vv < 0 or vv >= h:
            continue
        for du in range(-1, 2):
            uu = u + du
            if (dv == 0 and du == 0) or uu < 0 or uu >= w:
                continue
            zn = np.float32(depth[vv, uu]) * inv_scale
            if close:
                if zn == -np.inf:
                    n += 1
            elif zn > 0.0 and zn < np.inf and abs(zn - z) <= dz:
                n += 1
    return n >= min_n


@njit(inline="always", nogil=True)
def _drop_unsupported(depth, v, buf, inv_scale, tol, min_n):
    """Set the key of every obstacle / too-close pixel of image row ``v`` without support to
    KEY_NONE (``buf`` holds the row's keys)."""
    for u in range(depth.shape[1]):
        if buf[u] <= KEY_CLOSE and not _supported(depth, v, u, inv_scale, tol, min_n):
            buf[u] = KEY_NONE


@njit(fastmath=_FM, inline="always", nogil=True)
def _gather_row_win(i, buf, first_bin, n_row_bins, gather, extra_ptr, extra_bin, extra_px,
                    keys, win, stride):
    """:func:`_gather_row` that also records each bin's winning pixel as ``i * stride + u``."""
    b0 = first_bin[i]
    g = gather[i]
    base = i * stride
    for k in range(n_row_bins[i]):
        v = buf[g[k]]
        if v < keys[b0 + k]:
            keys[b0 + k] = v
            win[b0 + k] = base + g[k]
    for e in range(extra_ptr[i], extra_ptr[i + 1]):
        b = extra_bin[e]
        v = buf[extra_px[e]]
        if v < keys[b]:
            keys[b] = v
            win[b] = base + extra_px[e]


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def exact_separable(depth, rows, inv_scale, height_m, lo_h, hi_h, ax, ay, az, bx, by, bz,
                    first_bin, n_row_bins, gather, extra_ptr, extra_bin, extra_px,
                    rmin2, rmax2, keys, buf, win, min_n, tol):
    """Exact projection, undistorted camera; finite keys are squared ranges.

    The floor-frame ray of pixel (i, u) is ``a[u] + b[i]``.  Pass 1 computes the row's keys
    with selects only (vectorised); pass 2 reduces them per bin (:func:`_gather_row`).
    ``buf`` has ``W + 1`` slots, the last one holding KEY_NONE.  A non-empty ``win`` (int32,
    one per bin) receives each bin's winning pixel as ``i * (W + 1) + u``.  ``min_n > 0``
    drops every obstacle / too-close pixel without minimum support (:func:`_supported`).
    """
    width = depth.shape[1]
    buf[width] = KEY_NONE
    track = win.shape[0] > 0
    for i in range(rows.shape[0]):
        row = depth[rows[i]]
        cx, cy, cz = bx[i], by[i], bz[i]
        for u in range(width):
            z = np.float32(row[u]) * inv_scale
            buf[u] = _pixel_key_sq(z, ax[u] + cx, ay[u] + cy, az[u] + cz,
                                   height_m, lo_h, hi_h, rmin2, rmax2)
        if min_n > 0:
            _drop_unsupported(depth, rows[i], buf, inv_scale, tol, min_n)
        if track:
            _gather_row_win(i, buf, first_bin, n_row_bins, gather, extra_ptr, extra_bin,
                            extra_px, keys, win, width + 1)
        else:
            _gather_row(i, buf, first_bin, n_row_bins, gather, extra_ptr, extra_bin, extra_px,
                        keys)


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def exact_rays(depth, rows, inv_scale, height_m, lo_h, hi_h, rays,
               first_bin, n_row_bins, gather, extra_ptr, extra_bin, extra_px,
               rmin2, rmax2, keys, buf, win, min_n, tol):
    """Exact projection with a per-pixel ray table ``rays[i, u, :]`` (distorted cameras)."""
    width = depth.shape[1]
    buf[width] = KEY_NONE
    track = win.shape[0] > 0
    for i in range(rows.shape[0]):
        row = depth[rows[i]]
        for u in range(width):
            z = np.float32(row[u]) * inv_scale
            buf[u] = _pixel_key_sq(z, rays[i, u, 0], rays[i, u, 1], rays[i, u, 2],
                                   height_m, lo_h, hi_h, rmin2, rmax2)
        if min_n > 0:
            _drop_unsupported(depth, rows[i], buf, inv_scale, tol, min_n)
        if track:
            _gather_row_win(i, buf, first_bin, n_row_bins, gather, extra_ptr, extra_bin,
                            extra_px, keys, win, width + 1)
        else:
            _gather_row(i, buf, first_bin, n_row_bins, gather, extra_ptr, extra_bin, extra_px,
                        keys)


@njit(fastmath=_FM, inline="always", nogil=True)
def _column_key(raw, inv_scale, zl, zh, rf, xmn, xmx):
    z = np.float32(raw) * inv_scale
    x = z * rf
    key = KEY_CLOSE if x < xmn else x
    key = KEY_FAR if x > xmx else key
    key = key if (z > zl) & (z < zh) else KEY_FAR
    key = key if z > 0.0 else KEY_NONE
    return KEY_CLOSE if z == -np.inf else key


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def column_band(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax, colkeys):
    """Column projection: per-column minimum of the compensated forward distance x.

    A pixel is an obstacle when ``zlo[i] < z < zhi[i]`` (per-row floor / height test) and in
    range when ``xmin[u] <= x <= xmax[u]`` (``x = z rowf[i]``; range = ``x colf[u]``).
    Four rows per pass so each column's running minimum is loaded and stored once per four.
    """
    width = depth.shape[1]
    n = rows.shape[0]
    i = 0
    while i + 3 < n:
        r0 = depth[rows[i]]
        r1 = depth[rows[i + 1]]
        r2 = depth[rows[i + 2]]
        r3 = depth[rows[i + 3]]
        for u in range(width):
            xmn = xmin[u]
            xmx = xmax[u]
            k0 = _column_key(r0[u], inv_scale, zlo[i], zhi[i], rowf[i], xmn, xmx)
            k1 = _column_key(r1[u], inv_scale, zlo[i + 1], zhi[i + 1], rowf[i + 1], xmn, xmx)
            k2 = _column_key(r2[u], inv_scale, zlo[i + 2], zhi[i + 2], rowf[i + 2], xmn, xmx)
            k3 = _column_key(r3[u], inv_scale, zlo[i + 3], zhi[i + 3], rowf[i + 3], xmn, xmx)
            colkeys[u] = min(min(min(k0, k1), min(k2, k3)), colkeys[u])
        i += 4
    while i < n:
        r0 = depth[rows[i]]
        for u in range(width):
            k0 = _column_key(r0[u], inv_scale, zlo[i], zhi[i], rowf[i], xmin[u], xmax[u])
            colkeys[u] = min(k0, colkeys[u])
        i += 1


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def column_band_win(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax, colkeys, colrow):
    """:func:`column_band` that also records each column's winning band row in ``colrow``
    (selects only, four rows per pass as there)."""
    width = depth.shape[1]
    n = rows.shape[0]
    i = 0
    while i + 3 < n:
        r0 = depth[rows[i]]
        r1 = depth[rows[i + 1]]
        r2 = depth[rows[i + 2]]
        r3 = depth[rows[i + 3]]
        for u in range(width):
            xmn = xmin[u]
            xmx = xmax[u]
            best = colkeys[u]
            brow = colrow[u]
            k = _column_key(r0[u], inv_scale, zlo[i], zhi[i], rowf[i], xmn, xmx)
            brow = i if k < best else brow
            best = min(k, best)
            k = _column_key(r1[u], inv_scale, zlo[i + 1], zhi[i + 1], rowf[i + 1], xmn, xmx)
            brow = i + 1 if k < best else brow
            best = min(k, best)
            k = _column_key(r2[u], inv_scale, zlo[i + 2], zhi[i + 2], rowf[i + 2], xmn, xmx)
            brow = i + 2 if k < best else brow
            best = min(k, best)
            k = _column_key(r3[u], inv_scale, zlo[i + 3], zhi[i + 3], rowf[i + 3], xmn, xmx)
            brow = i + 3 if k < best else brow
            colkeys[u] = min(k, best)
            colrow[u] = brow
        i += 4
    while i < n:
        r0 = depth[rows[i]]
        for u in range(width):
            k = _column_key(r0[u], inv_scale, zlo[i], zhi[i], rowf[i], xmin[u], xmax[u])
            colrow[u] = i if k < colkeys[u] else colrow[u]
            colkeys[u] = min(k, colkeys[u])
        i += 1


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def column_band_filtered(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax, colkeys, min_n,
                         tol):
    """:func:`column_band` dropping obstacle / too-close pixels without minimum support."""
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        r0 = depth[rows[i]]
        for u in range(width):
            k = _column_key(r0[u], inv_scale, zlo[i], zhi[i], rowf[i], xmin[u], xmax[u])
            if k <= KEY_CLOSE and not _supported(depth, rows[i], u, inv_scale, tol, min_n):
                k = KEY_NONE
            colkeys[u] = min(k, colkeys[u])


@njit(cache=True, nogil=True, boundscheck=False)
def unsupported_winners(depth, rows, keys, win, stride, inv_scale, tol, min_n, out_v, out_u):
    """Pixels that won a bin (``keys <= KEY_CLOSE``) without support; returns their count.

    ``win[b] = i * stride + u`` (band row ``i``; the column kernels use stride = 0 with
    ``win`` indexed by column and holding ``i``: then ``u = b``).
    """
    n = 0
    for b in range(keys.shape[0]):
        if keys[b] > KEY_CLOSE or win[b] < 0:
            continue
        if stride > 0:
            i = win[b] // stride
            u = win[b] - i * stride
        else:
            i = win[b]
            u = b
        v = rows[i]
        if not _supported(depth, v, u, inv_scale, tol, min_n):
            out_v[n] = v
            out_u[n] = u
            n += 1
    return n


@njit(cache=True, nogil=True, boundscheck=False)
def scatter_columns(colkeys, colf, cb0, cb1, keys):
    """Spread each column's key over the bins it spans; finite x becomes range x colf[u]."""
    for u in range(colkeys.shape[0]):
        key = colkeys[u]
        if key < KEY_CLOSE:
            key = key * colf[u]
        for b in range(cb0[u], cb1[u] + 1):
            if key < keys[b]:
                keys[b] = key


# ---------------------------------------------------------------------------- free range
# Per bin, the farthest horizontal distance (squared, m^2) up to which the obstacle band was
# seen free: a valid pixel on the floor (or below it) or an obstacle beyond range_max shows
# the band free along its own ray up to its horizontal distance, capped at range_max.  A
# point above the band counts for nothing (its ray crossed the band only part of the way;
# the fraction would cost a division per pixel, four times the rest of the pass).  The
# evidence goes to the pixel's own bins (the two whose centres bracket its centre bearing)
# only, not to every bin of its footprint: a wide bottom-row pixel's floor point says
# nothing about the bearings beside its ray, and along a wall seen at a grazing angle those
# would cross the wall.  0 where nothing was seen.

#: a +Inf depth ("too far") is taken at this depth (m): its ray saw nothing up to range_max
FAR_DEPTH_M = np.float32(1.0e6)


@njit(fastmath=_FM, inline="always", nogil=True)
def _pixel_free_sq(z, rx, ry, rz, height_m, lo_h, hi_h, rmax2):
    """Squared free distance of one pixel (see the section comment); 0 for none.

    Written with selects only, so that the row loop vectorises.
    """
    zc = z if z < FAR_DEPTH_M else FAR_DEPTH_M  # (a NaN z is dropped at the end)
    hz = height_m + zc * rz
    r2 = (zc * zc) * (rx * rx + ry * ry)
    obst = (hz > lo_h) & (hz < hi_h)
    f2 = r2 if r2 < rmax2 else rmax2
    f2 = np.float32(0.0) if hz >= hi_h else f2  # above the band: no evidence
    f2 = np.float32(0.0) if obst & (r2 <= rmax2) else f2
    # z > 0 is false for NaN, 0, negatives and -Inf
    return f2 if z > 0.0 else np.float32(0.0)


@njit(fastmath=_FM, inline="always", nogil=True)
def _scatter_max(buf, lo, hi, out):
    """``out[b] = max(out[b], buf[u])`` for the bins ``lo[u]`` and ``hi[u]`` (at most two,
    ``lo <= hi <= lo + 1``; none when ``lo > hi``) of every pixel u."""
    for u in range(buf.shape[0]):
        v = buf[u]
        b0 = lo[u]
        b1 = hi[u]
        if b1 < b0:
            continue
        out[b0] = max(out[b0], v)
        out[b1] = max(out[b1], v)


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def free_separable(depth, rows, inv_scale, height_m, lo_h, hi_h, ax, ay, az, bx, by, bz,
                   own_lo, own_hi, rmax2, out, buf):
    """Per-bin squared free distance, exact projection, undistorted camera (``out`` starts
    at 0; pixel (i, u)'s own bins are ``own_lo[i, u] .. own_hi[i, u]``, empty for an unused
    pixel).  Pass 1 computes the row's values with selects only (vectorised, into ``buf``,
    ``W`` slots); pass 2 takes the per-bin maxima."""
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        row = depth[rows[i]]
        cx, cy, cz = bx[i], by[i], bz[i]
        for u in range(width):
            z = np.float32(row[u]) * inv_scale
            buf[u] = _pixel_free_sq(z, ax[u] + cx, ay[u] + cy, az[u] + cz, height_m, lo_h,
                                    hi_h, rmax2)
        _scatter_max(buf, own_lo[i], own_hi[i], out)


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def free_rays(depth, rows, inv_scale, height_m, lo_h, hi_h, rays, own_lo, own_hi, rmax2,
              out, buf):
    """:func:`free_separable` with a per-pixel ray table (distorted cameras)."""
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        row = depth[rows[i]]
        for u in range(width):
            z = np.float32(row[u]) * inv_scale
            buf[u] = _pixel_free_sq(z, rays[i, u, 0], rays[i, u, 1], rays[i, u, 2], height_m,
                                    lo_h, hi_h, rmax2)
        _scatter_max(buf, own_lo[i], own_hi[i], out)


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def free_columns(depth, rows, inv_scale, zlo, zhi, rowf, colf, xmax, row_rz, height_m, hi_h,
                 own_lo, own_hi, out):
    """Column projection: per-bin free distance (m, not squared).

    A valid pixel that is neither an obstacle within range nor above the band (height
    ``height_m + z row_rz[i] >= hi_h``) shows its column free up to its compensated forward
    distance ``x = z rowf[i]`` (capped at ``xmax[u]``); the column's maximum times
    ``colf[u]`` goes to the column's own bins ``own_lo[u]``, ``own_hi[u]``.
    """
    width = depth.shape[1]
    for u in range(width):
        if own_hi[u] < own_lo[u]:
            continue
        best = np.float32(0.0)
        xmx = xmax[u]
        for i in range(rows.shape[0]):
            z = np.float32(depth[rows[i], u]) * inv_scale
            if not z > 0.0:  # NaN, 0, negatives, -Inf
                continue
            obst = (z > zlo[i]) & (z < zhi[i])
            zc = min(z, FAR_DEPTH_M)
            x = zc * rowf[i]
            if obst & (x <= xmx):
                continue
            if (not obst) and height_m + zc * row_rz[i] >= hi_h:  # above the band
                continue
            best = max(best, min(x, xmx))
        for b in range(own_lo[u], own_hi[u] + 1):
            out[b] = max(out[b], best * colf[u])
