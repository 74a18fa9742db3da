"""Numba kernels of the depth-to-scan conversion (private; see depthnav.perception.scan).

Every pixel is reduced to one float32 *key*: its range in metres when it is an obstacle
within [range_min, range_max], else one of the sentinels below, ordered so that a plain
minimum gives REP 117's priority: a finite range beats "too close" (-Inf) beats "only
floor / far" (+Inf) beats "no data" (NaN); the sentinels live in
:mod:`depthnav.perception._scan_keys` (no numba there).

The kernels are generic over the depth dtype (numba compiles one version for uint16 and one
for float32): ``z = raw * inv_scale`` (``inv_scale = 1`` for metres); ``z > 0`` is a reading
(false for 0, NaN, negatives and -Inf); -Inf means "too close"; +Inf falls out as "far".
Fast-math is limited to flags that change no value: IEEE NaN / Inf semantics, and no
contraction into FMA or reassociation (each float32 operation rounds as written), so that
:mod:`depthnav.perception._scan_numpy` reproduces every kernel bit for bit on any CPU.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from depthnav.core._prefetch import prefetch_line, prefetch_row
from depthnav.perception._scan_keys import (
    FAR_DEPTH_M,
    KEY_CLOSE,
    KEY_FAR,
    KEY_NONE,
    KEY_NONE_BITS,
    PAIR_BIN_MASK,
    PAIR_SHIFT,
    RUN_BIN_MASK,
    RUN_COL_SHIFT,
    RUN_KEEP_SHIFT,
    RUN_SPAN_SHIFT,
)

#: no "contract" (FMA) nor "reassoc": both change results in the last bit, differently per CPU
_FM = {"nsz", "arcp", "afn"}


@njit(fastmath=_FM, inline="always", nogil=True)
def _pixel_key_sq(z, rx, ry, rz, lo_rel, hi_rel, rmin2, rmax2, float_input):
    """Key of one pixel with depth reading z on a floor-frame ray (rx, ry, rz) per unit.

    ``z`` is the raw reading (any unit; the thresholds are in the same unit): the height
    above the camera is ``z * rz`` and the band is ``(lo_rel, hi_rel)``; the finite key is
    the squared horizontal range ``z^2 (rx^2 + ry^2)`` in [rmin2, rmax2] (the square root
    and the unit are applied once per bin).  Written with selects only, so that the row loop
    vectorises; ``float_input`` (loop-invariant: compiled as two loops) adds the -Inf ("too
    close") test that integer frames cannot need.
    """
    hz = z * rz
    r2 = (z * z) * (rx * rx + ry * ry)
    key = r2 if r2 <= rmax2 else KEY_FAR
    key = KEY_CLOSE if r2 < rmin2 else key
    key = key if (hz > lo_rel) & (hz < hi_rel) else KEY_FAR
    key = key if z > 0.0 else KEY_NONE
    if float_input:
        key = KEY_CLOSE if z == -np.inf else key
    return key


@njit(fastmath=_FM, inline="always", nogil=True)
def _supports(zn, z, dz):
    """1 when neighbour depth ``zn`` supports depth ``z`` (finite, positive, within dz)."""
    return (zn > 0.0) & (zn < np.inf) & (abs(zn - z) <= dz)


@njit(fastmath=_FM, inline="always", nogil=True)
def _supported(depth, v, u, inv_scale, tol, min_n):
    """Whether pixel (v, u) has >= ``min_n`` of its 8 neighbours at its depth (+- tol * z).

    A "too close" pixel (-Inf) is supported by -Inf neighbours; NaN, 0 and +Inf never
    support anything.  An interior pixel with a finite depth takes a straight-line,
    branch-free count (the common case); the image border and -Inf take the loop.
    """
    h, w = depth.shape
    z = np.float32(depth[v, u]) * inv_scale
    close = z == -np.inf
    dz = tol * z
    if not close and 0 < v < h - 1 and 0 < u < w - 1:
        up = depth[v - 1]
        mid = depth[v]
        dn = depth[v + 1]
        n = (np.int64(_supports(np.float32(up[u - 1]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(up[u]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(up[u + 1]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(mid[u - 1]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(mid[u + 1]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(dn[u - 1]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(dn[u]) * inv_scale, z, dz))
             + np.int64(_supports(np.float32(dn[u + 1]) * inv_scale, z, dz)))
        return n >= min_n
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


@njit(fastmath=_FM, inline="always", nogil=True)
def _drop_unsupported(depth, v, buf, inv_scale, tol, min_n):
    """Set the key of every obstacle / too-close pixel of image row ``v`` without support to
    KEY_NONE (``buf`` holds the row's keys).

    Interior pixels: the neighbour count of every pixel of the row, straight-line and
    branch-free (vectorises); a -Inf ("too close") pixel and the first / last column take
    :func:`_supported`.
    """
    h, w = depth.shape
    if v == 0 or v == h - 1 or w < 3:
        for u in range(w):
            if buf[u] <= KEY_CLOSE and not _supported(depth, v, u, inv_scale, tol, min_n):
                buf[u] = KEY_NONE
        return
    n_cand = 0
    for u in range(w):
        n_cand += np.int64(buf[u] <= KEY_CLOSE)
    if n_cand == 0:
        return  # nothing to check (a floor row)
    up = depth[v - 1]
    mid = depth[v]
    dn = depth[v + 1]
    n_close = 0
    # the test |zn - z| <= tol z is the same in raw units: no scaling per neighbour
    for u in range(1, w - 1):
        z = np.float32(mid[u])
        dz = tol * z
        n = (np.int64(_supports(np.float32(up[u - 1]), z, dz))
             + np.int64(_supports(np.float32(up[u]), z, dz))
             + np.int64(_supports(np.float32(up[u + 1]), z, dz))
             + np.int64(_supports(np.float32(mid[u - 1]), z, dz))
             + np.int64(_supports(np.float32(mid[u + 1]), z, dz))
             + np.int64(_supports(np.float32(dn[u - 1]), z, dz))
             + np.int64(_supports(np.float32(dn[u]), z, dz))
             + np.int64(_supports(np.float32(dn[u + 1]), z, dz)))
        close = z == -np.inf
        n_close += np.int64(close)
        drop = (buf[u] <= KEY_CLOSE) & (n < min_n) & (not close)
        buf[u] = KEY_NONE if drop else buf[u]
    for u in (0, w - 1):
        if buf[u] <= KEY_CLOSE and not _supported(depth, v, u, inv_scale, tol, min_n):
            buf[u] = KEY_NONE
    if n_close > 0:  # float frames only: -Inf pixels are supported by -Inf neighbours
        for u in range(1, w - 1):
            if np.float32(mid[u]) == -np.inf and buf[u] <= KEY_CLOSE \
                    and not _supported(depth, v, u, inv_scale, tol, min_n):
                buf[u] = KEY_NONE



@njit(fastmath=_FM, inline="always", nogil=True)
def _flush(i, flush_ptr, flush_pair, acc, accrow, keys, win, stride, track):
    """Fold the column minima whose bin set ends before band row ``i`` into their bins.

    ``acc[u]`` holds the smallest key of column ``u`` since the column's bins last changed
    (``accrow[u]``: the band row of that key, when ``track``).  Row ``i``'s pairs
    ``flush_ptr[i] .. flush_ptr[i + 1]`` hand ``acc[u]`` to bin ``b`` (``flush_pair =
    u << PAIR_SHIFT | b``; one pair per bin of the finished span); those columns then start
    again from row ``i`` (:func:`_restart`).  Branch-free (selects):
    the comparisons are data dependent and would mispredict.  Keys are compared as unsigned
    integers.
    """
    if track:
        for f in range(flush_ptr[i], flush_ptr[i + 1]):
            pk = flush_pair[f]
            u = pk >> PAIR_SHIFT
            b = pk & PAIR_BIN_MASK
            v = acc[u]
            cur = keys[b]
            lt = v < cur
            keys[b] = v if lt else cur
            win[b] = accrow[u] * stride + u if lt else win[b]
    else:
        for f in range(flush_ptr[i], flush_ptr[i + 1]):
            pk = flush_pair[f]
            b = pk & PAIR_BIN_MASK
            keys[b] = min(keys[b], acc[pk >> PAIR_SHIFT])


@njit(fastmath=_FM, inline="always", nogil=True)
def _restart(i, reset_ptr, reset_col, buf, acc, accrow, track):
    """The columns whose bin span changes at band row ``i`` start again from this row's key
    (after :func:`_accumulate`: scalar stores long before the next row's vector loads of
    ``acc``, so that no store has to be forwarded into a vector load)."""
    for r in range(reset_ptr[i], reset_ptr[i + 1]):
        u = reset_col[r]
        acc[u] = buf[u]
        if track:
            accrow[u] = i


@njit(fastmath=_FM, inline="always", nogil=True)
def _accumulate(i, buf, acc, accrow, width, track):
    """``acc[u] = min(acc[u], buf[u])`` over the row (unsigned integers: vectorises), with
    the row of each new minimum in ``accrow`` when ``track``."""
    if track:
        for u in range(width):
            v = buf[u]
            lt = v < acc[u]
            acc[u] = v if lt else acc[u]
            accrow[u] = i if lt else accrow[u]
    else:
        for u in range(width):
            acc[u] = min(acc[u], buf[u])


@njit(fastmath=_FM, inline="always", nogil=True)
def _pixel_free_sq(z, rx, ry, rz, lo_rel, hi_rel, rmax2, far):
    """Squared free distance of one pixel in raw units (see the free-range section below);
    0 for none.  Thresholds as :func:`_pixel_key_sq`; ``far`` is FAR_DEPTH_M in raw units
    (a +Inf reading saw nothing out to there).  Selects only, so that the loop vectorises.
    """
    zc = z if z < far else far  # (a NaN z is dropped at the end)
    hz = zc * rz
    r2 = (zc * zc) * (rx * rx + ry * ry)
    obst = (hz > lo_rel) & (hz < hi_rel)
    f2 = r2 if r2 < rmax2 else rmax2
    f2 = np.float32(0.0) if hz >= hi_rel else f2  # above the band: no evidence
    f2 = np.float32(0.0) if obst & (r2 <= rmax2) else f2
    # z > 0 is false for NaN, 0, negatives and -Inf; abs: never a -0.0, whose bits would
    # win the unsigned maximum
    return abs(f2) if z > 0.0 else np.float32(0.0)


@njit(fastmath=_FM, inline="always", nogil=True)
def _flush_max(i, ptr, pair, acc, out):
    """:func:`_flush` for the free distances into the two own bins ``b - 1`` and ``b`` of
    each pair, ``out`` holding a guard slot at each end (index ``b`` is bin ``b - 1``):
    ``out[b] = max(out[b], acc[u])`` and the same for ``b + 1`` (unsigned integers: the
    distances are non-negative floats)."""
    for f in range(ptr[i], ptr[i + 1]):
        pk = pair[f]
        b = pk & PAIR_BIN_MASK
        a = acc[pk >> PAIR_SHIFT]
        out[b] = max(out[b], a)
        out[b + 1] = max(out[b + 1], a)


@njit(fastmath=_FM, inline="always", nogil=True)
def _fold_row(i, depth, rows, buf, acc, accrow, reset_ptr, reset_col, track, min_n, inv_scale,
              tol, want_free, fbuf, facc, own_reset_ptr, own_reset_col):
    """Row ``i``'s keys (``buf``) into the column minima and its free distances (``fbuf``)
    into the column maxima; the columns whose span changes here restart from this row."""
    width = buf.shape[0] - 1
    if min_n > 0:
        _drop_unsupported(depth, rows[i], buf, inv_scale, tol, min_n)
    bufu = buf.view(np.uint32)
    _accumulate(i, bufu, acc, accrow, width, track)
    _restart(i, reset_ptr, reset_col, bufu, acc, accrow, track)
    if want_free:
        fb = fbuf.view(np.uint32)
        for u in range(width):
            facc[u] = max(facc[u], fb[u])
        for r in range(own_reset_ptr[i], own_reset_ptr[i + 1]):
            facc[own_reset_col[r]] = fb[own_reset_col[r]]


@njit(fastmath=_FM, inline="always", nogil=True)
def _uint_views(acc, keys, facc, free):
    """The running minima / maxima and the bins as ``uint32`` (see :func:`exact_separable`),
    the minima started at KEY_NONE and the maxima at 0."""
    accu = acc.view(np.uint32)
    faccu = facc.view(np.uint32)
    accu[:] = KEY_NONE_BITS
    faccu[:] = 0
    return accu, keys.view(np.uint32), faccu, free.view(np.uint32)


@njit(fastmath=_FM, inline="always", nogil=True)
def _flush_both(i, flush_ptr, flush_pair, accu, accrow, keysu, win, stride, track, want_free,
                own_ptr, own_pair, faccu, freeu):
    """:func:`_flush` of the keys and (``want_free``) :func:`_flush_max` of the free
    distances before band row ``i`` (``i = R``: the end)."""
    _flush(i, flush_ptr, flush_pair, accu, accrow, keysu, win, stride, track)
    if want_free:
        _flush_max(i, own_ptr, own_pair, faccu, freeu)


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def exact_separable(depth, rows, inv_scale, lo_rel, hi_rel, ax, ay, az, bx, by, bz,
                    flush_ptr, flush_pair, reset_ptr, reset_col,
                    rmin2, rmax2, keys, buf, acc, accrow, win, min_n, tol, float_input,
                    want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free,
                    fbuf, facc):
    """Exact projection, undistorted camera; finite keys are squared ranges in raw units.

    The floor-frame ray of pixel (i, u) is ``a[u] + b[i]``.  Thresholds are in raw depth
    units (see :func:`_pixel_key_sq`): ``lo_rel = (band low - camera height) / inv_scale``,
    ``rmin2 = (range_min / inv_scale)^2`` and so on; a finite key times ``inv_scale^2`` is
    the squared range in metres.  Per row: the keys (vectorised selects), then each column's
    running minimum (:func:`_accumulate`); a column's minimum reaches its bins only where
    its bin span changes (:func:`_flush`, ~15 % of the columns per row), instead of a gather
    per bin and row.  ``acc`` (W, float32) and ``accrow`` (W, int32) are scratch.  Keys are
    non-negative floats or the positive sentinels, whose order is that of their bits as
    unsigned integers: the minima run on ``uint32`` views (a float minimum without nnan
    does not vectorise; a stray -0.0 would sort after every key: harmless).  A non-empty
    ``win`` (int32, one per bin) receives each bin's winning pixel as ``i * (W + 1) + u``.
    ``min_n > 0`` drops every obstacle / too-close pixel without minimum support.

    ``want_free``: the same pass also gives each bin's squared free distance in raw units
    (``free``, float32, n + 2 with a guard slot at each end, zeroed by the caller): per
    pixel :func:`_pixel_free_sq`, a running maximum per column (``facc``, ``fbuf``: W
    float32 scratch), handed to the pixel's two own bins where the column's own bins change
    (``own_*``, one pair per run: :func:`_flush_max`).
    """
    width = depth.shape[1]
    track = win.shape[0] > 0
    stride = width + 1
    accu, keysu, faccu, freeu = _uint_views(acc, keys, facc, free)
    n_rows = rows.shape[0]
    for i in range(n_rows):
        _flush_both(i, flush_ptr, flush_pair, accu, accrow, keysu, win, stride, track,
                    want_free, own_ptr, own_pair, faccu, freeu)
        row = depth[rows[i]]
        if i + 1 < n_rows:
            prefetch_row(depth[rows[i + 1]])  # see exact_fused
        cx, cy, cz = bx[i], by[i], bz[i]
        if want_free:
            for u in range(width):
                z = np.float32(row[u])
                rx, ry, rz = ax[u] + cx, ay[u] + cy, az[u] + cz
                buf[u] = _pixel_key_sq(z, rx, ry, rz, lo_rel, hi_rel, rmin2, rmax2,
                                       float_input)
                fbuf[u] = _pixel_free_sq(z, rx, ry, rz, lo_rel, hi_rel, rmax2, far)
        else:
            for u in range(width):
                buf[u] = _pixel_key_sq(np.float32(row[u]), ax[u] + cx, ay[u] + cy,
                                       az[u] + cz, lo_rel, hi_rel, rmin2, rmax2, float_input)
        _fold_row(i, depth, rows, buf, accu, accrow, reset_ptr, reset_col, track, min_n,
                  inv_scale, tol, want_free, fbuf, faccu, own_reset_ptr, own_reset_col)
    _flush_both(n_rows, flush_ptr, flush_pair, accu, accrow, keysu, win, stride, track,
                want_free, own_ptr, own_pair, faccu, freeu)


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def exact_rays(depth, rows, inv_scale, lo_rel, hi_rel, rays,
               flush_ptr, flush_pair, reset_ptr, reset_col,
               rmin2, rmax2, keys, buf, acc, accrow, win, min_n, tol, float_input,
               want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free,
               fbuf, facc):
    """Exact projection with a per-pixel ray table ``rays[i, u, :]`` (distorted cameras);
    arguments as :func:`exact_separable`."""
    width = depth.shape[1]
    track = win.shape[0] > 0
    stride = width + 1
    accu, keysu, faccu, freeu = _uint_views(acc, keys, facc, free)
    n_rows = rows.shape[0]
    for i in range(n_rows):
        _flush_both(i, flush_ptr, flush_pair, accu, accrow, keysu, win, stride, track,
                    want_free, own_ptr, own_pair, faccu, freeu)
        row = depth[rows[i]]
        if i + 1 < n_rows:
            prefetch_row(depth[rows[i + 1]])  # and the rays' next row, as exact_fused
            nxt = rays[i + 1, :, 0]
            for j in range(0, width, 5):
                prefetch_line(nxt, j)
        for u in range(width):
            z = np.float32(row[u])
            rx, ry, rz = rays[i, u, 0], rays[i, u, 1], rays[i, u, 2]
            buf[u] = _pixel_key_sq(z, rx, ry, rz, lo_rel, hi_rel, rmin2, rmax2, float_input)
            if want_free:
                fbuf[u] = _pixel_free_sq(z, rx, ry, rz, lo_rel, hi_rel, rmax2, far)
        _fold_row(i, depth, rows, buf, accu, accrow, reset_ptr, reset_col, track, min_n,
                  inv_scale, tol, want_free, fbuf, faccu, own_reset_ptr, own_reset_col)
    _flush_both(n_rows, flush_ptr, flush_pair, accu, accrow, keysu, win, stride, track,
                want_free, own_ptr, own_pair, faccu, freeu)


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
    Four rows per pass so each column's running minimum is loaded and stored once per four
    (four rows at a time stream well: a prefetch of the next four measured no faster).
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


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def finish_keys(keys, scale):
    """In place: each finite key (a squared range in raw units) -> its range in metres,
    ``sqrt(key) * scale`` (float32, rounded as ``np.sqrt(key) * scale``)."""
    for b in range(keys.shape[0]):
        k = keys[b]
        keys[b] = np.sqrt(k) * scale if k < KEY_CLOSE else k


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def decode_ranges(keys, out):
    """``out`` = the REP 117 ranges of ``keys`` (as ``scan.decode_keys``): finite keys as
    they are, "too close" -Inf, "far / floor only" +Inf, "no data" NaN."""
    for b in range(keys.shape[0]):
        k = keys[b]
        r = -np.inf if k == KEY_CLOSE else k
        r = np.inf if k == KEY_FAR else r
        out[b] = np.nan if k == KEY_NONE else r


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

@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def free_columns(depth, rows, inv_scale, zlo, zhi, rowf, colf, xmax, row_rz, height_m, hi_h,
                 own_lo, own_hi, out, best):
    """Column projection: per-bin free distance (m, not squared).

    A valid pixel that is neither an obstacle within range nor above the band (height
    ``height_m + z row_rz[i] >= hi_h``) shows its column free up to its compensated forward
    distance ``x = z rowf[i]`` (capped at ``xmax[u]``); the column's maximum times
    ``colf[u]`` goes to the column's own bins ``own_lo[u]``, ``own_hi[u]``.  Row by row
    (selects, vectorised; ``best``: 2 W float32 scratch), then the columns into their bins.
    """
    width = depth.shape[1]
    acc = best[:width]
    fb = best[width:]
    accu = acc.view(np.uint32)
    fbu = fb.view(np.uint32)
    accu[:] = 0
    for i in range(rows.shape[0]):
        row = depth[rows[i]]
        zl, zh, rf, rz = zlo[i], zhi[i], rowf[i], row_rz[i]
        for u in range(width):
            z = np.float32(row[u]) * inv_scale
            obst = (z > zl) & (z < zh)
            zc = z if z < FAR_DEPTH_M else FAR_DEPTH_M
            x = zc * rf
            xmx = xmax[u]
            f = x if x < xmx else xmx
            f = np.float32(0.0) if obst & (x <= xmx) else f
            f = np.float32(0.0) if (not obst) & (height_m + zc * rz >= hi_h) else f
            f = f if (z > 0.0) & (f > 0.0) else np.float32(0.0)  # NaN, 0, -Inf; backward
            fb[u] = abs(f)  # no -0.0: its bits would win the unsigned maximum
        for u in range(width):  # non-negative floats: the unsigned maximum vectorises
            accu[u] = max(accu[u], fbu[u])
    for u in range(width):
        for b in range(own_lo[u], own_hi[u] + 1):
            out[b] = max(out[b], acc[u] * colf[u])


@njit(cache=True, fastmath=_FM, nogil=True, boundscheck=False)
def exact_fused(depth, rows, lo_rel, hi_rel, ax, ay, az, bx, by, bz, rays,
                run_ptr, run_end, rmin2, rmax2, keys, acc, accrow, win, float_input,
                want_free, far, own_run_ptr, own_run_end, free, facc):
    """Exact projection without minimum support, in one pass per pixel: the results of
    :func:`exact_separable` / :func:`exact_rays` with ``min_n = 0``, bit for bit.

    The rays are ``a[u] + b[i]`` (undistorted camera) or, when ``rays`` is not empty,
    ``rays[i, u]``.  The hand-overs are the run ends ``run_ptr`` / ``run_end`` (see
    ``scan._run_tables``): ``keys`` (and ``win``, when tracked) hold one guard slot past
    the scan's bins, ``free`` three (one before, two after).  ``own_run_ptr`` /
    ``own_run_end``: the own bins' run ends (the free distances).  Other arguments as
    :func:`exact_separable`.  What makes it fast (``depthnav bench scan``, frames streamed
    from memory; keys only, 640x480: 0.27 ms with the two-pass kernels' flush pairs and
    restarts, 0.18 ms now):

    * each pixel's key goes straight into its column's running minimum (and the minimum's
      row) and its free distance into the running maximum: float selects (keys and free
      distances are never NaN nor -0.0, so float and unsigned order agree), no row buffer;
    * the next band row is prefetched while this one is folded in (0.185 -> 0.105 ms for
      the keys alone: the CPU's own prefetchers stop at each 4 KiB page);
    * one entry per finished run (of up to two bins; more take more entries) hands the
      column's minimum to its bins and restarts the column (minimum KEY_NONE, free maximum
      0; an own run is always one entry), both bins read before either is written: the
      same extrema as restarts after the row from its keys;
    * the hand-overs are written out here, not in helpers taking arrays: numba counts the
      references of every array argument at each call (~0.06 ms per frame at a call per
      row).
    """
    width = depth.shape[1]
    track = win.shape[0] > 0
    stride = width + 1
    separable = rays.shape[0] == 0
    accu = acc.view(np.uint32)
    keysu = keys.view(np.uint32)
    faccu = facc.view(np.uint32)
    freeu = free.view(np.uint32)
    accu[:] = KEY_NONE_BITS
    faccu[:] = 0
    n_rows = rows.shape[0]
    for i in range(n_rows + 1):
        # the runs that ended before row i: their minima into their bins, and a restart
        if track:
            for e in range(run_ptr[i], run_ptr[i + 1]):
                p = run_end[e]
                u = p >> RUN_COL_SHIFT
                b = p & RUN_BIN_MASK
                v = accu[u]
                w = accrow[u] * stride + u
                cur = keysu[b]
                lt = v < cur
                keysu[b] = v if lt else cur
                win[b] = w if lt else win[b]
                b += (p >> RUN_SPAN_SHIFT) & 1  # the second bin (or the first again)
                cur = keysu[b]
                lt = v < cur
                keysu[b] = v if lt else cur
                win[b] = w if lt else win[b]
                if (p >> RUN_KEEP_SHIFT) & 1 == 0:
                    accu[u] = KEY_NONE_BITS
        else:
            for e in range(run_ptr[i], run_ptr[i + 1]):
                p = run_end[e]
                u = p >> RUN_COL_SHIFT
                b = p & RUN_BIN_MASK
                b2 = b + ((p >> RUN_SPAN_SHIFT) & 1)
                v = accu[u]
                c1 = keysu[b]
                c2 = keysu[b2]  # before the store to b: b2 == b stores the same value twice
                keysu[b] = min(c1, v)
                keysu[b2] = min(c2, v)
                accu[u] = v if (p >> RUN_KEEP_SHIFT) & 1 else KEY_NONE_BITS
        if want_free:
            for e in range(own_run_ptr[i], own_run_ptr[i + 1]):
                p = own_run_end[e]
                u = p >> RUN_COL_SHIFT
                b = p & RUN_BIN_MASK
                a = faccu[u]
                c1 = freeu[b]
                c2 = freeu[b + 1]
                freeu[b] = max(c1, a)
                freeu[b + 1] = max(c2, a)
                faccu[u] = 0
        if i == n_rows:
            break
        row = depth[rows[i]]
        if i + 1 < n_rows:
            prefetch_row(depth[rows[i + 1]])
            if not separable:  # and the next row's rays: 12 bytes a pixel, a line per 5
                nxt = rays[i + 1, :, 0]
                for j in range(0, width, 5):
                    prefetch_line(nxt, j)
        if not separable:
            for u in range(width):
                z = np.float32(row[u])
                rx, ry, rz = rays[i, u, 0], rays[i, u, 1], rays[i, u, 2]
                k = _pixel_key_sq(z, rx, ry, rz, lo_rel, hi_rel, rmin2, rmax2, float_input)
                o = acc[u]
                if want_free:
                    fv = _pixel_free_sq(z, rx, ry, rz, lo_rel, hi_rel, rmax2, far)
                    fo = facc[u]
                    facc[u] = fv if fv > fo else fo
                lt = k < o
                acc[u] = k if lt else o
                accrow[u] = i if lt else accrow[u]
        else:
            cx, cy, cz = bx[i], by[i], bz[i]
            if want_free and track:
                for u in range(width):
                    z = np.float32(row[u])
                    rx, ry, rz = ax[u] + cx, ay[u] + cy, az[u] + cz
                    k = _pixel_key_sq(z, rx, ry, rz, lo_rel, hi_rel, rmin2, rmax2,
                                      float_input)
                    fv = _pixel_free_sq(z, rx, ry, rz, lo_rel, hi_rel, rmax2, far)
                    o = acc[u]
                    lt = k < o
                    acc[u] = k if lt else o
                    accrow[u] = i if lt else accrow[u]
                    fo = facc[u]
                    facc[u] = fv if fv > fo else fo
            elif want_free:  # no winners to track: no row store
                for u in range(width):
                    z = np.float32(row[u])
                    rx, ry, rz = ax[u] + cx, ay[u] + cy, az[u] + cz
                    k = _pixel_key_sq(z, rx, ry, rz, lo_rel, hi_rel, rmin2, rmax2,
                                      float_input)
                    fv = _pixel_free_sq(z, rx, ry, rz, lo_rel, hi_rel, rmax2, far)
                    o = acc[u]
                    acc[u] = k if k < o else o
                    fo = facc[u]
                    facc[u] = fv if fv > fo else fo
            elif track:
                for u in range(width):
                    k = _pixel_key_sq(np.float32(row[u]), ax[u] + cx, ay[u] + cy, az[u] + cz,
                                      lo_rel, hi_rel, rmin2, rmax2, float_input)
                    o = acc[u]
                    lt = k < o
                    acc[u] = k if lt else o
                    accrow[u] = i if lt else accrow[u]
            else:  # the issue-15 case: floor removal and height band only
                for u in range(width):
                    k = _pixel_key_sq(np.float32(row[u]), ax[u] + cx, ay[u] + cy, az[u] + cz,
                                      lo_rel, hi_rel, rmin2, rmax2, float_input)
                    o = acc[u]
                    acc[u] = k if k < o else o
