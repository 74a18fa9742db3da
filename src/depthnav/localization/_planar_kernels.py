"""Compiled steps of the planar UKF (private; the NumPy reference is the ``compiled=False``
path of :mod:`depthnav.localization.planar`, the tests hold them equal).

State ``[x, y, yaw, v, w, ...]`` of any size ``n >= 5`` (the entries past ``w`` are constant
in the motion model).  Each kernel writes into ``out_*`` and returns a status instead of
raising; the wrapper falls back to the reference path (with its eigenvalue repair) when a
Cholesky factorisation fails.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from depthnav.localization._kalman_kernels import chol, mahalanobis2, solve_chol

__all__ = ["H_GYRO", "H_ODOM", "joseph_select", "planar_transfer", "ukf_predict",
           "ukf_update"]

YAW = 2
#: measurement models of :func:`ukf_update`: ``H_GYRO`` z = w + b_g (state 5);
#: ``H_ODOM`` z = (v, k_w w + k_d v) (states 6, 7: yaw-rate scale and speed coupling)
H_GYRO, H_ODOM, H_ACC = 1, 2, 3
STATE_MAX = 1e9
COV_MAX = 1e12


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def planar_transfer(xin, dt, out):
    """Unicycle over ``dt``: the pose moves along the mid-step heading, ``v`` and ``w``
    and the rest stay."""
    n = xin.shape[0]
    for k in range(n):
        out[k] = xin[k]
    a = xin[2] + 0.5 * xin[4] * dt
    out[0] = xin[0] + xin[3] * dt * math.cos(a)
    out[1] = xin[1] + xin[3] * dt * math.sin(a)
    out[2] = _wrap(xin[2] + xin[4] * dt)


@njit(cache=True)
def _finish(xn, Pn, out_x, out_P, L):
    """Clamp, bound, symmetrise; Cholesky check into ``L``."""
    n = xn.shape[0]
    for i in range(n):
        v = xn[i]
        if not math.isfinite(v):
            v = 0.0
        out_x[i] = min(max(v, -STATE_MAX), STATE_MAX)
    out_x[YAW] = _wrap(out_x[YAW])
    s = np.ones(n)
    for i in range(n):
        d = Pn[i, i]
        if d > COV_MAX:
            s[i] = math.sqrt(COV_MAX / d)
    for i in range(n):
        for j in range(i, n):
            v = 0.5 * (Pn[i, j] + Pn[j, i]) * s[i] * s[j]
            out_P[i, j] = v
            out_P[j, i] = v
    return chol(out_P, L)


@njit(cache=True)
def ukf_predict(x, P, Q, dt, c, w, wm, out_x, out_P):
    """Robust scaled unscented prediction (see :mod:`depthnav.localization.kalman`):
    deviations centred on the propagated mean point, non-negative weights only,
    ``P' = w sum d d^T + wm m m^T + Q dt``."""
    n = x.shape[0]
    L = np.empty((n, n))
    if not chol(P, L):
        return False
    sc = math.sqrt(c)
    y0 = np.empty(n)
    planar_transfer(x, dt, y0)
    D = np.empty((2 * n, n))
    m = np.zeros(n)
    xi = np.empty(n)
    yi = np.empty(n)
    for i in range(2 * n):
        sgn = 1.0 if i < n else -1.0
        col = i if i < n else i - n
        for k in range(n):
            xi[k] = x[k] + sgn * sc * L[k, col]
        planar_transfer(xi, dt, yi)
        for k in range(n):
            d = yi[k] - y0[k]
            if k == YAW:
                d = _wrap(d)
            D[i, k] = d
            m[k] += w * d
    xn = np.empty(n)
    for k in range(n):
        xn[k] = y0[k] + m[k]
    Pn = np.empty((n, n))
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for i in range(2 * n):
                s += D[i, a] * D[i, b]
            v = w * s + wm * m[a] * m[b] + Q[a, b] * dt
            Pn[a, b] = v
            Pn[b, a] = v
    return _finish(xn, Pn, out_x, out_P, L)


@njit(cache=True)
def _joseph(x, P, PHt, S, y, H, Reff, thr2, out_x, out_P):
    """Gain ``K = PHt S^-1``, Mahalanobis test, ``P' = (I - KH) P (I - KH)^T + K Reff K^T``.
    Status 0 fused, 1 rejected, 2 a factorisation failed."""
    n, k = PHt.shape
    Ls = np.empty((k, k))
    if not chol(S, Ls):
        return 2
    d2 = mahalanobis2(Ls, y)
    if d2 >= thr2:
        return 1
    Kt = np.empty((k, n))
    solve_chol(Ls, PHt.T.copy(), Kt)
    xn = x.copy()
    for i in range(n):
        s = 0.0
        for j in range(k):
            s += Kt[j, i] * y[j]
        xn[i] += s
    IKH = np.eye(n)
    for i in range(n):
        for j in range(n):
            s = 0.0
            for a in range(k):
                s += Kt[a, i] * H[a, j]
            IKH[i, j] -= s
    Pn = IKH @ P @ IKH.T + Kt.T @ Reff @ Kt
    L = np.empty((n, n))
    if not _finish(xn, Pn, out_x, out_P, L):
        return 2
    return 0


@njit(cache=True)
def _prep_R(z, R):
    """(ok, R'): False when ``z`` or ``R`` hold non-finite values; else ``R`` symmetrised,
    its diagonal floored at 1e-12 (robot_localization's epsilon for zero variances)."""
    k = z.shape[0]
    Rc = np.empty((k, k))
    for a in range(k):
        if not math.isfinite(z[a]):
            return False, Rc
        for b in range(k):
            if not math.isfinite(R[a, b]):
                return False, Rc
            Rc[a, b] = 0.5 * (R[a, b] + R[b, a])
        if Rc[a, a] < 1e-12:
            Rc[a, a] = 1e-12
    return True, Rc


@njit(cache=True)
def joseph_select(x, P, idx, z, R, thr2, out_x, out_P):
    """Linear update of the state entries ``idx`` (Joseph form; the yaw innovation wrapped).
    Status 0 fused, 1 rejected, 2 a factorisation failed, 3 non-finite input."""
    n = x.shape[0]
    k = idx.shape[0]
    ok, R = _prep_R(z, R)
    if not ok:
        return 3
    for j in range(k):
        if idx[j] < 0 or idx[j] >= n:
            return 4
    PHt = np.empty((n, k))
    H = np.zeros((k, n))
    for j in range(k):
        H[j, idx[j]] = 1.0
        for i in range(n):
            PHt[i, j] = P[i, idx[j]]
    S = np.empty((k, k))
    for a in range(k):
        for b in range(k):
            S[a, b] = 0.5 * (PHt[idx[a], b] + PHt[idx[b], a]) + R[a, b]
    y = np.empty(k)
    for j in range(k):
        v = z[j] - x[idx[j]]
        if idx[j] == YAW:
            v = _wrap(v)
        y[j] = v
    return _joseph(x, P, PHt, S, y, H, R, thr2, out_x, out_P)


@njit(cache=True)
def _h(kind, X, out):
    if kind == H_GYRO:
        out[0] = X[4] + X[5]
    elif kind == H_ACC:
        out[0] = X[3] * X[4]
    else:  # H_ODOM
        out[0] = X[3]
        out[1] = X[6] * X[4] + X[7] * X[3]


@njit(cache=True)
def ukf_update(x, P, kind, z, R, c, w, wm, thr2, out_x, out_P):
    """Unscented update with the model ``kind`` (``H_GYRO``, ``H_ODOM``), in Joseph form
    with the statistical linearisation ``H = Pxz^T P^-1`` and ``Reff = R + Pzz - H P H^T``
    (algebraically ``P - K S K^T``, but a sum of PSD terms).  Status as
    :func:`joseph_select`."""
    n = x.shape[0]
    k = z.shape[0]
    ok, R = _prep_R(z, R)
    if not ok:
        return 3
    L = np.empty((n, n))
    if not chol(P, L):
        return 2
    sc = math.sqrt(c)
    z0 = np.empty(k)
    _h(kind, x, z0)
    dZ = np.empty((2 * n, k))
    mz = np.zeros(k)
    Pxz = np.zeros((n, k))
    xi = np.empty(n)
    zi = np.empty(k)
    for i in range(2 * n):
        sgn = 1.0 if i < n else -1.0
        col = i if i < n else i - n
        for a in range(n):
            xi[a] = x[a] + sgn * sc * L[a, col]
        _h(kind, xi, zi)
        for b in range(k):
            d = zi[b] - z0[b]
            dZ[i, b] = d
            mz[b] += w * d
            for a in range(n):
                Pxz[a, b] += w * sgn * sc * L[a, col] * d
    Pzz = np.empty((k, k))
    for a in range(k):
        for b in range(k):
            s = 0.0
            for i in range(2 * n):
                s += dZ[i, a] * dZ[i, b]
            Pzz[a, b] = w * s + wm * mz[a] * mz[b]
    Ht = np.empty((n, k))
    solve_chol(L, Pxz, Ht)
    H = Ht.T.copy()
    HPHt = Pxz.T @ Ht
    Reff = np.empty((k, k))
    S = np.empty((k, k))
    y = np.empty(k)
    for a in range(k):
        y[a] = z[a] - (z0[a] + mz[a])
        for b in range(k):
            e = Pzz[a, b] - 0.5 * (HPHt[a, b] + HPHt[b, a])
            Reff[a, b] = R[a, b] + e
            S[a, b] = Pzz[a, b] + R[a, b]
    return _joseph(x, P, Pxz, S, y, H, Reff, thr2, out_x, out_P)
