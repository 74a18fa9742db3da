"""NumPy versions of the scan kernels, bit for bit (private; see depthnav.perception.scan).

Each function takes the arguments of the kernel of the same name in
:mod:`depthnav.perception._scan_kernels` and writes the same outputs, with the same float32
operations in the same order (the kernels use no fast-math flag that changes a value:
no contraction into FMA, no reassociation), the same minimum / maximum on the keys' bits
and the same tie-breaking of the winners (the first pixel in the kernel's visiting order).
:class:`~depthnav.perception.scan.DepthToScan` runs them while the compiled kernels are
not loaded yet (``kernels="auto"``: the first frame of a process needs no numba) or always
(``kernels="numpy"``).  They cost ~4 ms (column) / ~14 ms (exact) per 640x480 frame,
against ~0.3 / ~0.8 ms compiled (``depthnav bench scan``).
"""

from __future__ import annotations

import numpy as np

from depthnav.perception._scan_keys import (
    FAR_DEPTH_M,
    KEY_CLOSE,
    KEY_FAR,
    KEY_NONE,
    PAIR_BIN_MASK,
    PAIR_SHIFT,
    RUN_BIN_MASK,
    RUN_COL_SHIFT,
    RUN_KEEP_SHIFT,
    RUN_SPAN_SHIFT,
    csr_ptr,
    expand_counts,
)

__all__ = ["column_band", "column_band_filtered", "column_band_win", "decode_ranges",
           "exact_fused", "exact_rays", "exact_separable", "finish_keys", "free_columns",
           "scatter_columns", "unsupported_winners"]

_F0 = np.float32(0.0)
_U32_MAX = np.uint64(0xFFFFFFFF)


def _band(depth: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The band rows as float32 (``np.float32(raw)``, exact for uint16)."""
    return depth[rows].astype(np.float32)


def _pixel_key_sq(z, s2, rz, lo_rel, hi_rel, rmin2, rmax2, float_input):
    """Kernel ``_pixel_key_sq`` over arrays (``s2 = rx * rx + ry * ry``); each select of
    the kernel is one masked store, in the kernel's order, its test on the inputs."""
    hz = z * rz
    key = z * z
    key *= s2  # r2 = (z * z) * (rx * rx + ry * ry)
    far = ~(key <= rmax2)
    close = key < rmin2
    np.copyto(key, KEY_FAR, where=far)
    np.copyto(key, KEY_CLOSE, where=close)
    np.copyto(key, KEY_FAR, where=~((hz > lo_rel) & (hz < hi_rel)))
    np.copyto(key, KEY_NONE, where=~(z > 0.0))
    if float_input:
        np.copyto(key, KEY_CLOSE, where=z == -np.inf)
    return key


def _pixel_free_sq(z, s2, rz, lo_rel, hi_rel, rmax2, far):
    """Kernel ``_pixel_free_sq`` over arrays (``s2`` as :func:`_pixel_key_sq`)."""
    zc = z.copy()
    np.copyto(zc, far, where=~(z < far))
    hz = zc * rz
    f2 = zc * zc
    f2 *= s2  # r2
    within = f2 <= rmax2
    obst = (hz > lo_rel) & (hz < hi_rel)
    np.copyto(f2, rmax2, where=~(f2 < rmax2))
    np.copyto(f2, _F0, where=hz >= hi_rel)
    np.copyto(f2, _F0, where=obst & within)
    np.abs(f2, out=f2)
    np.copyto(f2, _F0, where=~(z > 0.0))
    return f2


def _neighbour_counts(depth: np.ndarray, v: np.ndarray, u: np.ndarray, scale, tol,
                      close_rule: bool) -> np.ndarray:
    """Per pixel ``(v[k], u[k])``: how many of its 8 neighbours support it.

    ``z = np.float32(raw) * scale`` (``scale`` None: the raw value), ``dz = tol * z``; a
    neighbour inside the image supports when ``zn > 0``, ``zn < inf`` and
    ``|zn - z| <= dz`` (kernel ``_supports``); with ``close_rule`` a -Inf pixel counts its
    -Inf neighbours instead (kernel ``_supported``).
    """
    h, w = depth.shape
    z = depth[v, u].astype(np.float32)
    if scale is not None:
        z = z * scale
    dz = tol * z
    close = z == -np.inf
    n = np.zeros(v.shape, np.int64)
    with np.errstate(invalid="ignore"):
        for dv in (-1, 0, 1):
            for du in (-1, 0, 1):
                if dv == 0 and du == 0:
                    continue
                vv = v + dv
                uu = u + du
                inside = (vv >= 0) & (vv < h) & (uu >= 0) & (uu < w)
                zn = depth[np.clip(vv, 0, h - 1), np.clip(uu, 0, w - 1)].astype(np.float32)
                if scale is not None:
                    zn = zn * scale
                ok = (zn > 0.0) & (zn < np.inf) & (np.abs(zn - z) <= dz)
                if close_rule:
                    ok = np.where(close, zn == -np.inf, ok)
                n += ok & inside
    return n


def _supported(depth, v, u, inv_scale, tol, min_n) -> np.ndarray:
    """Kernel ``_supported`` for the pixels ``(v[k], u[k])``."""
    return _neighbour_counts(depth, v, u, inv_scale, tol, True) >= min_n


def _drop_unsupported(depth, rows, key, inv_scale, tol, min_n):
    """Kernel ``_drop_unsupported`` for every band row: the keys (R, W) with each obstacle /
    too-close pixel without support set to KEY_NONE (raw-unit test for interior pixels of
    interior rows, the scaled ``_supported`` for -Inf pixels, border columns and rows)."""
    h, w = depth.shape
    cand = key <= KEY_CLOSE
    iv, iu = np.nonzero(cand)
    if iv.size == 0:
        return key
    v = rows[iv]
    u = iu
    scaled_ok = _supported(depth, v, u, inv_scale, tol, min_n)
    border = (v == 0) | (v == h - 1) | (w < 3) | (u == 0) | (u == w - 1)
    z = depth[v, u].astype(np.float32)
    close = z == -np.inf
    raw_ok = _neighbour_counts(depth, v, u, None, tol, False) >= min_n
    ok = np.where(border | close, scaled_ok, raw_ok)
    out = key.copy()
    out[iv[~ok], iu[~ok]] = KEY_NONE
    return out


def _segments(reset_ptr: np.ndarray, reset_col: np.ndarray, n_rows: int, width: int):
    """The runs of rows over which a column keeps its bins, in the column-major flat index
    ``u * R + i``: the sorted start of every run (each column starts one at row 0) and, per
    flat index, the number of its run."""
    rr = expand_counts(np.diff(reset_ptr))[0]
    flag = np.zeros(n_rows * width, bool)
    flag[::n_rows] = True
    flag[reset_col.astype(np.int64) * n_rows + rr] = True
    return np.flatnonzero(flag), np.cumsum(flag) - 1


def _pairs(ptr: np.ndarray, pair: np.ndarray, seg_id: np.ndarray, n_rows: int):
    """Per flush pair (in the kernel's order): its bin, its column and the run it hands
    over (the run of its column that holds the row before the flush row)."""
    row = expand_counts(np.diff(ptr))[0]
    col = (pair >> np.uint32(PAIR_SHIFT)).astype(np.int64)
    b = (pair & np.uint32(PAIR_BIN_MASK)).astype(np.int64)
    return b, col, seg_id[col * n_rows + (row - 1)]


def _exact(depth, rows, inv_scale, lo_rel, hi_rel, rx, ry, rz,
           flush_ptr, flush_pair, reset_ptr, reset_col,
           rmin2, rmax2, keys, win, min_n, tol, float_input,
           want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free):
    """The exact kernels on per-pixel rays ``rx, ry, rz`` (R, W) float32."""
    n_rows, width = rx.shape
    z = _band(depth, rows)
    with np.errstate(invalid="ignore", over="ignore"):
        s2 = rx * rx
        s2 += ry * ry
        key = _pixel_key_sq(z, s2, rz, lo_rel, hi_rel, rmin2, rmax2, float_input)
        if min_n > 0:
            key = _drop_unsupported(depth, rows, key, inv_scale, tol, min_n)
        fpix = (_pixel_free_sq(z, s2, rz, lo_rel, hi_rel, rmax2, far)
                if want_free else None)
    if n_rows == 0:
        return
    # the column minima over each run, then the runs into their bins (the flush pairs)
    flat = np.ascontiguousarray(key.T).view(np.uint32).ravel()
    starts, seg_id = _segments(reset_ptr, reset_col, n_rows, width)
    pb, pcol, pseg = _pairs(flush_ptr, flush_pair, seg_id, n_rows)
    keysu = keys.view(np.uint32)
    if win.shape[0] == 0:
        np.minimum.at(keysu, pb, np.minimum.reduceat(flat, starts)[pseg])
    else:
        # the winner of a run: its first row at the minimum (key and row in one uint64);
        # of a bin: the first pair (the kernel's flush order) holding the smallest key
        # below the bin's key on entry
        rowidx = np.tile(np.arange(n_rows, dtype=np.uint64), width)
        segc = np.minimum.reduceat((flat.astype(np.uint64) << np.uint64(32)) | rowidx, starts)
        cand = segc[pseg] >> np.uint64(32)
        best = (keysu.astype(np.uint64) << np.uint64(32)) | _U32_MAX
        np.minimum.at(best, pb, (cand << np.uint64(32)) | np.arange(pb.size, dtype=np.uint64))
        won = (best >> np.uint64(32)) < keysu
        p = (best[won] & _U32_MAX).astype(np.int64)
        i = (segc[pseg[p]] & _U32_MAX).astype(np.int64)
        win[won] = (i * (width + 1) + pcol[p]).astype(win.dtype)
        keysu[won] = cand[p].astype(np.uint32)
    if want_free:
        assert fpix is not None
        fflat = np.ascontiguousarray(fpix.T).view(np.uint32).ravel()
        fstarts, fseg_id = _segments(own_reset_ptr, own_reset_col, n_rows, width)
        segmax = np.maximum.reduceat(fflat, fstarts)
        ob, _, oseg = _pairs(own_ptr, own_pair, fseg_id, n_rows)
        freeu = free.view(np.uint32)
        np.maximum.at(freeu, ob, segmax[oseg])
        np.maximum.at(freeu, ob + 1, segmax[oseg])


def exact_separable(depth, rows, inv_scale, lo_rel, hi_rel, ax, ay, az, bx, by, bz,
                    flush_ptr, flush_pair, reset_ptr, reset_col,
                    rmin2, rmax2, keys, buf, acc, accrow, win, min_n, tol, float_input,
                    want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free,
                    fbuf, facc):
    """Kernel ``exact_separable`` (``buf``, ``acc``, ``accrow``, ``fbuf``, ``facc``: the
    kernel's scratch, unused here)."""
    rx = ax[None, :] + bx[:, None]
    ry = ay[None, :] + by[:, None]
    rz = az[None, :] + bz[:, None]
    _exact(depth, rows, inv_scale, lo_rel, hi_rel, rx, ry, rz, flush_ptr, flush_pair,
           reset_ptr, reset_col, rmin2, rmax2, keys, win, min_n, tol, float_input,
           want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free)


def exact_rays(depth, rows, inv_scale, lo_rel, hi_rel, rays,
               flush_ptr, flush_pair, reset_ptr, reset_col,
               rmin2, rmax2, keys, buf, acc, accrow, win, min_n, tol, float_input,
               want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free,
               fbuf, facc):
    """Kernel ``exact_rays`` (scratch arguments unused)."""
    _exact(depth, rows, inv_scale, lo_rel, hi_rel, rays[..., 0], rays[..., 1], rays[..., 2],
           flush_ptr, flush_pair, reset_ptr, reset_col, rmin2, rmax2, keys, win, min_n, tol,
           float_input, want_free, far, own_ptr, own_pair, own_reset_ptr, own_reset_col, free)


def _flush_lists(run_ptr: np.ndarray, run_end: np.ndarray, n_rows: int, guard: int,
                 second: bool):
    """The flush pairs and restarts (``scan._flush_tables``' layout) of the run ends
    ``run_ptr`` / ``run_end`` (``scan._run_tables``), in the kernel's order: per run, its
    first bin and (``second`` and its bit set) the next one, none for the ``guard`` bin;
    a restart per entry without its ``keep`` bit."""
    row = expand_counts(np.diff(run_ptr))[0]
    col = (run_end >> np.uint32(RUN_COL_SHIFT)).astype(np.int64)
    first = (run_end & np.uint32(RUN_BIN_MASK)).astype(np.int64)
    two = ((run_end >> np.uint32(RUN_SPAN_SHIFT)) & np.uint32(1)).astype(np.int64)
    keep = ((run_end >> np.uint32(RUN_KEEP_SHIFT)) & np.uint32(1)).astype(bool)
    n_pairs = np.where(first == guard, 0, 1 + (two if second else 0))
    e, j = expand_counts(n_pairs)
    restart = (row < n_rows) & ~keep
    return (csr_ptr(row[e], n_rows),
            (col[e].astype(np.uint32) << np.uint32(PAIR_SHIFT))
            | (first[e] + j).astype(np.uint32),
            csr_ptr(row[restart], n_rows), col[restart].astype(np.int32))


def exact_fused(depth, rows, lo_rel, hi_rel, ax, ay, az, bx, by, bz, rays,
                run_ptr, run_end, rmin2, rmax2, keys, acc, accrow, win, float_input,
                want_free, far, own_run_ptr, own_run_end, free, facc):
    """Kernel ``exact_fused``: ``exact_separable`` / ``exact_rays`` without minimum support
    (``rays`` empty: the separable rays; ``keys`` with the guard bin, ``free`` with its
    three guard slots; scratch arguments unused)."""
    if rays.shape[0] == 0:
        rx = ax[None, :] + bx[:, None]
        ry = ay[None, :] + by[:, None]
        rz = az[None, :] + bz[:, None]
    else:
        rx, ry, rz = rays[..., 0], rays[..., 1], rays[..., 2]
    n_rows = rows.shape[0]
    flush = _flush_lists(run_ptr, run_end, n_rows, keys.shape[0] - 1, True)
    own = (_flush_lists(own_run_ptr, own_run_end, n_rows, free.shape[0] - 2, False)
           if want_free else (None, None, None, None))
    _exact(depth, rows, np.float32(1.0), lo_rel, hi_rel, rx, ry, rz, *flush, rmin2, rmax2,
           keys, win, 0, np.float32(0.0), float_input, want_free, far, *own, free)


def finish_keys(keys, scale):
    """Kernel ``finish_keys``: finite keys (squared, raw units) -> ranges in metres."""
    fin = keys < KEY_CLOSE
    keys[fin] = np.sqrt(keys[fin]) * scale


def decode_ranges(keys, out):
    """Kernel ``decode_ranges``: keys -> REP 117 ranges into ``out``."""
    out[:] = keys
    out[keys == KEY_CLOSE] = -np.inf
    out[keys == KEY_FAR] = np.inf
    out[keys == KEY_NONE] = np.nan


def _column_keys(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax):
    """Kernel ``_column_key`` of every band pixel, (R, W) float32 (masked stores in the
    kernel's order, as :func:`_pixel_key_sq`)."""
    z = _band(depth, rows)
    z *= inv_scale
    with np.errstate(invalid="ignore", over="ignore"):
        key = z * rowf[:, None]  # x
        close = key < xmin[None, :]
        far = key > xmax[None, :]
        np.copyto(key, KEY_CLOSE, where=close)
        np.copyto(key, KEY_FAR, where=far)
        np.copyto(key, KEY_FAR, where=~((z > zlo[:, None]) & (z < zhi[:, None])))
        np.copyto(key, KEY_NONE, where=~(z > 0.0))
        np.copyto(key, KEY_CLOSE, where=z == -np.inf)
    return key


def column_band(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax, colkeys):
    """Kernel ``column_band``."""
    if rows.shape[0]:
        np.minimum(colkeys, _column_keys(depth, rows, inv_scale, zlo, zhi, rowf, xmin,
                                         xmax).min(axis=0), out=colkeys)


def column_band_win(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax, colkeys, colrow):
    """Kernel ``column_band_win``: ``colrow[u]`` becomes the first band row holding the
    column's minimum when that is below ``colkeys[u]`` on entry."""
    if not rows.shape[0]:
        return
    key = _column_keys(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax)
    i = np.ascontiguousarray(key.T).argmin(axis=1)  # the first row at the minimum
    m = key[i, np.arange(key.shape[1])]
    lt = m < colkeys
    colrow[lt] = i[lt]
    colkeys[lt] = m[lt]


def column_band_filtered(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax, colkeys, min_n,
                         tol):
    """Kernel ``column_band_filtered``."""
    if not rows.shape[0]:
        return
    key = _column_keys(depth, rows, inv_scale, zlo, zhi, rowf, xmin, xmax)
    iv, iu = np.nonzero(key <= KEY_CLOSE)
    ok = _supported(depth, rows[iv], iu, inv_scale, tol, min_n)
    key[iv[~ok], iu[~ok]] = KEY_NONE
    np.minimum(colkeys, key.min(axis=0), out=colkeys)


def unsupported_winners(depth, rows, keys, win, stride, inv_scale, tol, min_n, out_v, out_u):
    """Kernel ``unsupported_winners``: returns the count, the pixels in ``out_v, out_u`` in
    bin order."""
    b = np.flatnonzero(~((keys > KEY_CLOSE) | (win < 0)))
    w = win[b].astype(np.int64)
    if stride > 0:
        i = w // stride
        u = w - i * stride
    else:
        i = w
        u = b
    v = rows[i]
    bad = ~_supported(depth, v, u, inv_scale, tol, min_n)
    n = int(bad.sum())
    out_v[:n] = v[bad]
    out_u[:n] = u[bad]
    return n


def scatter_columns(colkeys, colf, cb0, cb1, keys):
    """Kernel ``scatter_columns``."""
    key = np.where(colkeys < KEY_CLOSE, colkeys * colf, colkeys).astype(np.float32)
    span = np.maximum(cb1.astype(np.int64) - cb0 + 1, 0)
    col, rank = expand_counts(span)
    b = cb0.astype(np.int64)[col] + rank
    np.minimum.at(keys, b, key[col])


def free_columns(depth, rows, inv_scale, zlo, zhi, rowf, colf, xmax, row_rz, height_m, hi_h,
                 own_lo, own_hi, out, best):
    """Kernel ``free_columns`` (``best``: scratch, unused)."""
    width = depth.shape[1]
    acc = np.zeros(width, np.float32)
    if rows.shape[0]:
        z = _band(depth, rows)
        z *= inv_scale
        with np.errstate(invalid="ignore", over="ignore"):
            obst = (z > zlo[:, None]) & (z < zhi[:, None])
            zc = z.copy()
            np.copyto(zc, FAR_DEPTH_M, where=~(z < FAR_DEPTH_M))
            f = zc * rowf[:, None]  # x
            xmx = xmax[None, :]
            within = f <= xmx
            np.copyto(f, np.broadcast_to(xmx, f.shape), where=~(f < xmx))
            np.copyto(f, _F0, where=obst & within)
            hz = zc
            hz *= row_rz[:, None]
            hz += height_m  # height_m + zc * rz
            np.copyto(f, _F0, where=~obst & (hz >= hi_h))
            np.copyto(f, _F0, where=~((z > 0.0) & (f > 0.0)))
        np.abs(f, out=f)
        acc = f.view(np.uint32).max(axis=0).view(np.float32)
    val = (acc * colf).astype(np.float32)
    span = np.maximum(own_hi.astype(np.int64) - own_lo + 1, 0)
    col, rank = expand_counts(span)
    b = own_lo.astype(np.int64)[col] + rank
    np.maximum.at(out, b, val[col])
