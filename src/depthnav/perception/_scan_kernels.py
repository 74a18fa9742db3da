"""Numba kernels of the depth-to-scan conversion (private; see depthnav.perception.scan).

Every pixel is reduced to one float32 *key*: its range in metres when it is an obstacle
within [range_min, range_max], else one of the sentinels below, ordered so that a plain
minimum gives REP 117's priority: a finite range beats "too close" (-Inf) beats "only
floor / far" (+Inf) beats "no data" (NaN).
"""

from __future__ import annotations

import numpy as np
from numba import njit

KEY_CLOSE = np.float32(1.0e36)
KEY_FAR = np.float32(2.0e36)
KEY_NONE = np.float32(3.0e36)


@njit(cache=True, fastmath=False, nogil=True, boundscheck=False)
def exact_kernel_u16(depth, rows, inv_scale, zlo, zhi, k, b0, b1, rmin, rmax, keys):  # pragma: no cover
    """Exact projection of a uint16 frame: per-pixel interval test and footprint scatter."""
    close = np.float32(1.0e36)
    far = np.float32(2.0e36)
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        v = rows[i]
        for u in range(width):
            raw = depth[v, u]
            if raw == 0:
                continue
            z = np.float32(raw) * inv_scale
            key = far
            if z > zlo[i, u] and z < zhi[i, u]:
                r = z * k[i, u]
                if r < rmin:
                    key = close
                elif r <= rmax:
                    key = r
            lo = b0[i, u]
            hi = b1[i, u]
            for b in range(lo, hi + 1):
                if key < keys[b]:
                    keys[b] = key


@njit(cache=True, fastmath=False, nogil=True, boundscheck=False)
def exact_kernel_f32(depth, rows, zlo, zhi, k, b0, b1, rmin, rmax, keys):  # pragma: no cover
    """Exact projection of a float32 (metres) frame; NaN/0/negative = no reading, -Inf = close."""
    close = np.float32(1.0e36)
    far = np.float32(2.0e36)
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        v = rows[i]
        for u in range(width):
            z = depth[v, u]
            if not z > 0.0:
                if z == -np.inf:
                    key = close
                else:
                    continue
            else:
                key = far
                if z > zlo[i, u] and z < zhi[i, u]:
                    r = z * k[i, u]
                    if r < rmin:
                        key = close
                    elif r <= rmax:
                        key = r
            lo = b0[i, u]
            hi = b1[i, u]
            for b in range(lo, hi + 1):
                if key < keys[b]:
                    keys[b] = key


@njit(cache=True, fastmath=True, nogil=True, boundscheck=False)
def column_kernel_u16(depth, rows, inv_scale, zlo, zhi, rowf, colf, rmin, rmax, colkeys):  # pragma: no cover
    """Column projection of a uint16 frame: branch-free per-column minimum over the band."""
    close = np.float32(1.0e36)
    far = np.float32(2.0e36)
    none = np.float32(3.0e36)
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        v = rows[i]
        zl = zlo[i]
        zh = zhi[i]
        rf = rowf[i] * inv_scale
        for u in range(width):
            raw = depth[v, u]
            zf = np.float32(raw)
            z = zf * inv_scale
            r = zf * rf * colf[u]
            obst = (z > zl) & (z < zh)
            inner = np.float32(r) if r <= rmax else far
            inner = close if r < rmin else inner
            key = inner if obst else far
            key = key if raw != 0 else none
            if key < colkeys[u]:
                colkeys[u] = key


@njit(cache=True, fastmath=False, nogil=True, boundscheck=False)
def column_kernel_f32(depth, rows, zlo, zhi, rowf, colf, rmin, rmax, colkeys):  # pragma: no cover
    """Column projection of a float32 (metres) frame."""
    close = np.float32(1.0e36)
    far = np.float32(2.0e36)
    width = depth.shape[1]
    for i in range(rows.shape[0]):
        v = rows[i]
        zl = zlo[i]
        zh = zhi[i]
        rf = rowf[i]
        for u in range(width):
            z = depth[v, u]
            if not z > 0.0:
                if z == -np.inf:
                    key = close
                else:
                    continue
            else:
                key = far
                if z > zl and z < zh:
                    r = z * rf * colf[u]
                    if r < rmin:
                        key = close
                    elif r <= rmax:
                        key = np.float32(r)
            if key < colkeys[u]:
                colkeys[u] = key


@njit(cache=True, nogil=True, boundscheck=False)
def scatter_columns(colkeys, cb0, cb1, keys):  # pragma: no cover
    """Spread each column's key over the bins its footprint spans (per-bin minimum)."""
    for u in range(colkeys.shape[0]):
        key = colkeys[u]
        for b in range(cb0[u], cb1[u] + 1):
            if key < keys[b]:
                keys[b] = key
