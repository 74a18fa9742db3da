"""Compiled 15-state EKF / UKF steps (private; the NumPy reference is the
``compiled=False`` path of :mod:`depthnav.localization.kalman`, the tests hold them equal).

Each kernel writes its result into ``out_*`` arrays and returns a status instead of raising:
the Python wrapper falls back to the reference path (with its eigenvalue repair) whenever a
Cholesky factorisation fails, so the guarantees stay those of the reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["chol", "ekf_predict", "joseph_update", "transfer_rows", "ukf_predict"]

N = 15
COV_MAX = 1e12
STATE_MAX = 1e9
TWO_D = (2, 3, 4, 8, 9, 10, 14)


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def chol(A, L):
    """Lower Cholesky factor of ``A`` into ``L``; False when ``A`` is not positive definite,
    not finite, or a pivot falls below 1e-12 of its diagonal entry (borderline matrices go
    to the reference path and its eigenvalue repair)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not (s > 1e-12 * abs(A[i, i])) or not math.isfinite(s):
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
        for j in range(i + 1, n):
            L[i, j] = 0.0
    return True


@njit(cache=True, nogil=True)
def mahalanobis2(Ls, y):
    """``y^T S^-1 y`` from the Cholesky factor ``Ls`` of ``S`` (lower): ``|Ls^-1 y|^2`` by
    forward substitution."""
    k = y.shape[0]
    u = np.empty(k)
    for i in range(k):
        s = y[i]
        for j in range(i):
            s -= Ls[i, j] * u[j]
        u[i] = s / Ls[i, i]
    d2 = 0.0
    for i in range(k):
        d2 += u[i] * u[i]
    return d2


@njit(cache=True)
def solve_chol(L, B, out):
    """``out = (L L^T)^-1 B`` for ``B`` (k, m)."""
    k, m = B.shape
    t = np.empty(k)
    for col in range(m):
        for i in range(k):
            s = B[i, col]
            for j in range(i):
                s -= L[i, j] * t[j]
            t[i] = s / L[i, i]
        for i in range(k - 1, -1, -1):
            s = t[i]
            for j in range(i + 1, k):
                s -= L[j, i] * out[j, col]
            out[i, col] = s / L[i, i]


@njit(cache=True)
def transfer_rows(X, dt, out):
    """robot_localization's motion model on every row of ``X`` (M, 15)."""
    for m in range(X.shape[0]):
        r, p, y = X[m, 3], X[m, 4], X[m, 5]
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
            math.cos(y), math.sin(y)
        dbx = X[m, 6] * dt + 0.5 * X[m, 12] * dt * dt
        dby = X[m, 7] * dt + 0.5 * X[m, 13] * dt * dt
        dbz = X[m, 8] * dt + 0.5 * X[m, 14] * dt * dt
        for k in range(N):
            out[m, k] = X[m, k]
        out[m, 0] = X[m, 0] + cy * cp * dbx + (cy * sp * sr - sy * cr) * dby \
            + (cy * sp * cr + sy * sr) * dbz
        out[m, 1] = X[m, 1] + sy * cp * dbx + (sy * sp * sr + cy * cr) * dby \
            + (sy * sp * cr - cy * sr) * dbz
        out[m, 2] = X[m, 2] - sp * dbx + cp * sr * dby + cp * cr * dbz
        wx, wy, wz = X[m, 9], X[m, 10], X[m, 11]
        cps = cp
        if abs(cps) < 1e-9:
            cps = 1e-9 if cps >= 0 else -1e-9
        tp = sp / cps
        out[m, 3] = _wrap(r + (wx + sr * tp * wy + cr * tp * wz) * dt)
        out[m, 4] = _wrap(p + (cr * wy - sr * wz) * dt)
        out[m, 5] = _wrap(y + (sr / cps * wy + cr / cps * wz) * dt)
        out[m, 6] = X[m, 6] + X[m, 12] * dt
        out[m, 7] = X[m, 7] + X[m, 13] * dt
        out[m, 8] = X[m, 8] + X[m, 14] * dt


@njit(cache=True)
def _finish(x, P, two_d, out_x, out_P, L):
    """Bound, symmetrise, clamp, enforce two_d_mode; Cholesky check."""
    for i in range(N):
        v = x[i]
        if not math.isfinite(v):
            v = 0.0
        out_x[i] = min(max(v, -STATE_MAX), STATE_MAX)
    s = np.ones(N)
    for i in range(N):
        d = P[i, i]
        if d > COV_MAX:
            s[i] = math.sqrt(COV_MAX / d)
    for i in range(N):
        for j in range(N):
            out_P[i, j] = 0.5 * (P[i, j] + P[j, i]) * (s[i] * s[j])
    if two_d:
        for a in TWO_D:
            out_x[a] = 0.0
            for j in range(N):
                out_P[a, j] = 0.0
                out_P[j, a] = 0.0
            out_P[a, a] = 1e-9
    return chol(out_P, L)


@njit(cache=True)
def ukf_predict(x, P, Q, dt, c, w, wm, two_d, out_x, out_P):
    L = np.empty((N, N))
    if not chol(P, L):
        return False
    sc = math.sqrt(c)
    X = np.empty((2 * N + 1, N))
    for k in range(N):
        X[0, k] = x[k]
    for i in range(N):
        for k in range(N):
            X[1 + i, k] = x[k] + sc * L[k, i]
            X[1 + N + i, k] = x[k] - sc * L[k, i]
    Y = np.empty_like(X)
    transfer_rows(X, dt, Y)
    D = np.empty((2 * N, N))
    m = np.zeros(N)
    for i in range(2 * N):
        for k in range(N):
            d = Y[1 + i, k] - Y[0, k]
            if 3 <= k <= 5:
                d = _wrap(d)
            D[i, k] = d
            m[k] += w * d
    xn = np.empty(N)
    for k in range(N):
        xn[k] = Y[0, k] + m[k]
    for k in range(3, 6):
        xn[k] = _wrap(xn[k])
    Pn = np.empty((N, N))
    for a in range(N):
        for b in range(a, N):
            s = 0.0
            for i in range(2 * N):
                s += D[i, a] * D[i, b]
            v = w * s + wm * m[a] * m[b] + Q[a, b] * dt
            Pn[a, b] = v
            Pn[b, a] = v
    return _finish(xn, Pn, two_d, out_x, out_P, L)


@njit(cache=True)
def ekf_predict(x, P, Q, dt, h, two_d, out_x, out_P):
    X = np.empty((2 * N + 1, N))
    for i in range(N):
        for k in range(N):
            X[i, k] = x[k]
            X[N + i, k] = x[k]
        X[i, i] += h
        X[N + i, i] -= h
    for k in range(N):
        X[2 * N, k] = x[k]
    Y = np.empty_like(X)
    transfer_rows(X, dt, Y)
    F = np.empty((N, N))
    for i in range(N):
        for k in range(N):
            d = Y[i, k] - Y[N + i, k]
            if 3 <= k <= 5:
                d = _wrap(d)
            F[k, i] = d / (2 * h)
    FP = F @ P
    Pn = FP @ F.T
    for a in range(N):
        for b in range(N):
            Pn[a, b] += Q[a, b] * dt
    L = np.empty((N, N))
    return _finish(Y[2 * N].copy(), Pn, two_d, out_x, out_P, L)


@njit(cache=True)
def joseph_update(x, P, idx, z, R, threshold2, two_d, out_x, out_P):
    """Status 0 fused, 1 rejected (Mahalanobis), 2 a factorisation failed (use the
    reference path)."""
    k = idx.shape[0]
    S = np.empty((k, k))
    PHt = np.empty((N, k))
    for i in range(N):
        for j in range(k):
            PHt[i, j] = P[i, idx[j]]
    for a in range(k):
        for b in range(k):
            S[a, b] = 0.5 * (PHt[idx[a], b] + PHt[idx[b], a]) + R[a, b]
    Ls = np.empty((k, k))
    if not chol(S, Ls):
        return 2
    y = np.empty(k)
    for j in range(k):
        v = z[j] - x[idx[j]]
        if 3 <= idx[j] <= 5:
            v = _wrap(v)
        y[j] = v
    d2 = mahalanobis2(Ls, y)
    if d2 >= threshold2:
        return 1
    # K = PHt S^-1: solve S K^T = PHt^T with the factor
    Kt = np.empty((k, N))
    solve_chol(Ls, PHt.T.copy(), Kt)
    xn = x.copy()
    for i in range(N):
        s = 0.0
        for j in range(k):
            s += Kt[j, i] * y[j]
        xn[i] += s
    for i in range(3, 6):
        xn[i] = _wrap(xn[i])
    IKH = np.eye(N)
    for i in range(N):
        for j in range(k):
            IKH[i, idx[j]] -= Kt[j, i]
    Pn = IKH @ P @ IKH.T + Kt.T @ R @ Kt
    L = np.empty((N, N))
    if not _finish(xn, Pn, two_d, out_x, out_P, L):
        return 2
    return 0
