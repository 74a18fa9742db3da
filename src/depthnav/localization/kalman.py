"""EKF and UKF over robot_localization's 15-dimensional state.

State (robot_localization order, REP 103/105): ``x y z`` (m, world frame), ``roll pitch
yaw`` (rad, world frame), ``vx vy vz`` (m/s, body frame), ``vroll vpitch vyaw`` (rad/s,
body frame), ``ax ay az`` (m/s^2, body frame).  Motion model (robot_localization's
omnidirectional kinematics): the position moves by the body velocity and acceleration
rotated into the world, the Euler angles by the body rates mapped through the Euler-rate
matrix, velocities integrate the accelerations, accelerations are constant.  Process noise
is ``process_noise_covariance * dt``.

Numerical robustness, the point where filterpy's UKF fails on this model:

* the measurement update (robot_localization's measurements select state entries, so the
  unscented and the linear update coincide) is the Joseph form
  ``P = (I - KH) P (I - KH)^T + K R K^T``, symmetrised;
* the UKF prediction centres sigma-point deviations on the propagated mean point and sums
  only non-negative terms: ``P' = sum_i w_i d_i d_i^T + (beta - alpha^2) m m^T + Q dt``
  (algebraically the scaled unscented transform, without its huge cancelling weights at
  robot_localization's alpha = 1e-3);
* every covariance passes a Cholesky check; a failure (only reachable with absurd inputs)
  clips the eigenvalues to a floor.  Non-finite measurements are refused (InputError).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError

__all__ = [
    "ANGLE_INDICES",
    "DEFAULT_PROCESS_NOISE",
    "EKF",
    "STATE_NAMES",
    "STATE_SIZE",
    "TWO_D_INDICES",
    "UKF",
    "ensure_pd",
    "transfer",
]

F64 = NDArray[np.float64]
STATE_SIZE = 15
STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "vroll", "vpitch",
               "vyaw", "ax", "ay", "az")
ANGLE_INDICES = (3, 4, 5)
#: entries two_d_mode holds at zero: z, roll, pitch, vz, vroll, vpitch, az
TWO_D_INDICES = (2, 3, 4, 8, 9, 10, 14)
_TWO_D_MASK = np.zeros(15, dtype=bool)
_TWO_D_MASK[list(TWO_D_INDICES)] = True
#: variance the two_d_mode entries are held at
TWO_D_VARIANCE = 1e-9
#: robot_localization's default process_noise_covariance diagonal
DEFAULT_PROCESS_NOISE = np.diag([0.05, 0.05, 0.06, 0.03, 0.03, 0.06, 0.025, 0.025, 0.04,
                                 0.01, 0.01, 0.02, 0.01, 0.01, 0.015])
#: smallest eigenvalue a covariance is clipped to when its Cholesky factorisation fails
EIG_FLOOR = 1e-12
#: largest variance kept: a state nobody measures (or one driven through the Euler-angle
#: singularity at pitch = +-90 deg) would otherwise grow its covariance to overflow
COV_MAX = 1e12
#: largest state magnitude kept (m, rad, m/s...), far beyond any robot
STATE_MAX = 1e9


def ensure_pd(P: F64) -> F64:
    """Symmetrise ``P``; if it is not positive definite, clip its eigenvalues to a floor
    (``EIG_FLOOR`` or 1e-10 of the largest, whichever is larger)."""
    P = 0.5 * (P + P.T)
    try:
        np.linalg.cholesky(P)
        return P
    except np.linalg.LinAlgError:
        pass
    w, V = np.linalg.eigh(np.nan_to_num(P, nan=0.0, posinf=1e300, neginf=-1e300))
    floor = max(EIG_FLOOR, 1e-10 * float(np.max(np.abs(w))))
    while True:
        Pc = (V * np.clip(w, floor, None)) @ V.T
        Pc = 0.5 * (Pc + Pc.T)
        try:
            np.linalg.cholesky(Pc)
            return Pc
        except np.linalg.LinAlgError:
            floor *= 10.0


def _lapack_checked(P: F64) -> F64:
    """``P`` if LAPACK factorises it, else its eigenvalue repair (the compiled kernels'
    own check can pass a matrix at the edge that LAPACK refuses)."""
    try:
        np.linalg.cholesky(P)
        return P
    except np.linalg.LinAlgError:
        return ensure_pd(P)


def bound_covariance(P: F64) -> F64:
    """Scale rows and columns whose variance exceeds ``COV_MAX`` down to it: ``S P S`` with
    a positive diagonal ``S`` (a congruence, so positive definiteness is kept)."""
    d = np.diag(P)
    if not np.all(np.isfinite(P)) or d.max() > COV_MAX:
        P = np.nan_to_num(P, nan=0.0, posinf=COV_MAX, neginf=-COV_MAX)
        d = np.abs(np.diag(P))
        s = np.sqrt(np.minimum(1.0, COV_MAX / np.maximum(d, 1e-300)))
        P = P * s[:, None] * s[None, :]
    return P


def _wrap(a: F64) -> F64:
    return (a + np.pi) % (2 * np.pi) - np.pi


def transfer(X: F64, dt: float) -> F64:
    """The motion model applied to states ``X`` ``(M, 15)`` (or one (15,) state) over
    ``dt`` seconds (vectorised); returns ``(M, 15)``."""
    X = np.atleast_2d(X)
    out = X.copy()
    r, p, y = X[:, 3], X[:, 4], X[:, 5]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    # body -> world rotation R = Rz(y) Ry(p) Rx(r)
    R = np.empty((X.shape[0], 3, 3))
    R[:, 0, 0] = cy * cp
    R[:, 0, 1] = cy * sp * sr - sy * cr
    R[:, 0, 2] = cy * sp * cr + sy * sr
    R[:, 1, 0] = sy * cp
    R[:, 1, 1] = sy * sp * sr + cy * cr
    R[:, 1, 2] = sy * sp * cr - cy * sr
    R[:, 2, 0] = -sp
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    d_body = X[:, 6:9] * dt + 0.5 * X[:, 12:15] * dt * dt
    out[:, 0:3] = X[:, 0:3] + np.einsum("mij,mj->mi", R, d_body)
    wx, wy, wz = X[:, 9], X[:, 10], X[:, 11]
    cp_safe = np.where(np.abs(cp) < 1e-9, np.copysign(1e-9, cp), cp)
    tp = sp / cp_safe
    out[:, 3] = _wrap(r + (wx + sr * tp * wy + cr * tp * wz) * dt)
    out[:, 4] = _wrap(p + (cr * wy - sr * wz) * dt)
    out[:, 5] = _wrap(y + (sr / cp_safe * wy + cr / cp_safe * wz) * dt)
    out[:, 6:9] = X[:, 6:9] + X[:, 12:15] * dt
    return out


def _diff(A: F64, b: F64) -> F64:
    """State differences ``A - b`` with the angle entries wrapped."""
    d = A - b
    d[..., 3:6] = _wrap(d[..., 3:6])
    return d


@dataclass
class _Base:
    """Shared state, prediction bookkeeping and the Joseph-form update."""

    process_noise: F64 = field(default_factory=lambda: DEFAULT_PROCESS_NOISE.copy())
    initial_covariance: F64 = field(default_factory=lambda: np.eye(STATE_SIZE) * 1e-9)
    two_d_mode: bool = False
    #: use the compiled steps (``_kalman_kernels``); False runs the NumPy reference
    compiled: bool = True

    def __post_init__(self) -> None:
        for name in ("process_noise", "initial_covariance"):
            m = np.asarray(getattr(self, name), dtype=np.float64)
            if m.shape != (STATE_SIZE, STATE_SIZE) or not np.all(np.isfinite(m)):
                raise ConfigError(f"{name} must be a finite 15 x 15 matrix, got shape {m.shape}")
            setattr(self, name, 0.5 * (m + m.T))
        self.x = np.zeros(STATE_SIZE)
        self.P = ensure_pd(self.initial_covariance.copy())
        self.rejected = 0

    def set_state(self, x: ArrayLike, P: ArrayLike | None = None) -> None:
        self.x = np.asarray(x, dtype=np.float64).reshape(STATE_SIZE).copy()
        if P is not None:
            self.P = ensure_pd(np.asarray(P, dtype=np.float64).reshape(STATE_SIZE, STATE_SIZE))
        self._enforce_2d()

    def _enforce_2d(self) -> None:
        if not np.all(np.abs(self.x) <= STATE_MAX):
            self.x = np.clip(np.nan_to_num(self.x, nan=0.0), -STATE_MAX, STATE_MAX)
        if not self.two_d_mode:
            return
        # as robot_localization, which fuses zero measurements of these entries with a
        # variance of 1e-9 at every step: value 0, variance 1e-9, uncorrelated
        idx = list(TWO_D_INDICES)
        self.x[idx] = 0.0
        self.P[idx, :] = 0.0
        self.P[:, idx] = 0.0
        self.P[idx, idx] = TWO_D_VARIANCE

    def _process_noise(self, dt: float) -> F64:
        return self.process_noise * dt

    def predict(self, dt: float) -> None:
        raise NotImplementedError

    def update(self, indices: ArrayLike, z: ArrayLike, R: ArrayLike,
               rejection_threshold: float = math.inf) -> bool:
        """Fuse a measurement of the state entries ``indices`` (values ``z``, covariance
        ``R``).  Returns False when the Mahalanobis distance exceeds the threshold (then the
        state is unchanged), True otherwise."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        zv: F64 = np.asarray(z, dtype=np.float64).reshape(-1)
        Rm: F64 = np.asarray(R, dtype=np.float64).reshape(idx.size, idx.size)
        if self.two_d_mode:
            keep = ~_TWO_D_MASK[idx]
            if not keep.all():
                idx, zv, Rm = idx[keep], zv[keep], Rm[np.ix_(keep, keep)]
        if idx.size == 0:
            return True
        if not (np.isfinite(zv).all() and np.isfinite(Rm).all()):
            raise InputError("a measurement holds NaN or infinite values")
        Rm = 0.5 * (Rm + Rm.T)
        # robot_localization: zero or negative variances become a small epsilon
        d = Rm.diagonal()
        if (d < 1e-9).any():
            np.fill_diagonal(Rm, np.maximum(d, 1e-9))
        Rm = ensure_pd(Rm)
        if self.compiled:
            from depthnav.localization import _kalman_kernels as KK  # numba: compiled on first use

            xo, Po = np.empty(STATE_SIZE), np.empty((STATE_SIZE, STATE_SIZE))
            thr2 = rejection_threshold ** 2 if math.isfinite(rejection_threshold) else math.inf
            st = KK.joseph_update(self.x, self.P, idx, zv, Rm, thr2, self.two_d_mode, xo, Po)
            if st == 0:
                self.x, self.P = xo, _lapack_checked(Po)
                return True
            if st == 1:
                self.rejected += 1
                return False
        return self._update_reference(idx, zv, Rm, rejection_threshold)

    def _update_reference(self, idx: np.ndarray, z: F64, R: F64,
                          rejection_threshold: float) -> bool:
        y = z - self.x[idx]
        ang = np.isin(idx, ANGLE_INDICES)
        y[ang] = _wrap(y[ang])
        PHt = self.P[:, idx]
        S = PHt[idx, :] + R
        S = 0.5 * (S + S.T)
        try:
            Lc = np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            S = ensure_pd(S)
            Lc = np.linalg.cholesky(S)
        u = np.linalg.solve(Lc, y)
        if math.isfinite(rejection_threshold) and float(u @ u) >= rejection_threshold ** 2:
            self.rejected += 1
            return False
        # K = P H^T S^-1 via the Cholesky factor
        K = np.linalg.solve(Lc.T, np.linalg.solve(Lc, PHt.T)).T
        self.x = self.x + K @ y
        self.x[3:6] = _wrap(self.x[3:6])
        IKH = np.eye(STATE_SIZE)
        IKH[:, idx] -= K
        self.P = ensure_pd(IKH @ self.P @ IKH.T + K @ R @ K.T)
        self._enforce_2d()
        return True


@dataclass
class EKF(_Base):
    """Extended Kalman filter; the motion Jacobian by central differences (one vectorised
    call of :func:`transfer` on 30 perturbed states)."""

    jacobian_step: float = 1e-6

    def jacobian(self, dt: float) -> F64:
        """The motion model's (15, 15) Jacobian at the current state over ``dt`` s."""
        h = self.jacobian_step
        E = np.eye(STATE_SIZE) * h
        X = np.vstack([self.x + E, self.x - E])
        Y = transfer(X, dt)
        return (_diff(Y[:STATE_SIZE], Y[STATE_SIZE:]) / (2 * h)).T

    def predict(self, dt: float) -> None:
        """Propagate the state and covariance over ``dt`` s (no-op when ``dt <= 0``)."""
        if dt <= 0:
            return
        if self.compiled:
            from depthnav.localization import _kalman_kernels as KK  # numba: compiled on first use

            xo, Po = np.empty(STATE_SIZE), np.empty((STATE_SIZE, STATE_SIZE))
            if KK.ekf_predict(self.x, self.P, self.process_noise, float(dt),
                              self.jacobian_step, self.two_d_mode, xo, Po):
                self.x, self.P = xo, _lapack_checked(Po)
                return
        F = self.jacobian(dt)
        self.x = transfer(self.x, dt)[0]
        self.P = ensure_pd(bound_covariance(F @ self.P @ F.T + self._process_noise(dt)))
        self._enforce_2d()


@dataclass
class UKF(_Base):
    """Unscented Kalman filter with robot_localization's ``alpha`` / ``kappa`` / ``beta``
    (defaults 1e-3, 0, 2); see the module docstring for the robust prediction."""

    alpha: float = 1e-3
    kappa: float = 0.0
    beta: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        n = STATE_SIZE
        if not (math.isfinite(self.alpha) and 0 < self.alpha <= 1):
            raise ConfigError(f"alpha must be in (0, 1], got {self.alpha!r}")
        if not (math.isfinite(self.kappa) and n + self.kappa > 0):
            raise ConfigError(f"kappa must be > -{n}, got {self.kappa!r}")
        if not math.isfinite(self.beta):
            raise ConfigError(f"beta must be finite, got {self.beta!r}")
        lam = self.alpha ** 2 * (n + self.kappa) - n
        self._c = n + lam
        self._w = 1.0 / (2 * self._c)
        # weight of the mean-shift term; kept >= 0 so that the sum stays PSD
        self._wm = max(self.beta - self.alpha ** 2, 0.0)

    def predict(self, dt: float) -> None:
        """Propagate the sigma points over ``dt`` s, robustly (see the module docstring);
        no-op when ``dt <= 0``."""
        if dt <= 0:
            return
        if self.compiled:
            from depthnav.localization import _kalman_kernels as KK  # numba: compiled on first use

            xo, Po = np.empty(STATE_SIZE), np.empty((STATE_SIZE, STATE_SIZE))
            if KK.ukf_predict(self.x, self.P, self.process_noise, float(dt), self._c,
                              self._w, self._wm, self.two_d_mode, xo, Po):
                self.x, self.P = xo, _lapack_checked(Po)
                return
        L = np.linalg.cholesky(self.P) * math.sqrt(self._c)
        X = np.vstack([self.x, self.x + L.T, self.x - L.T])
        Y = transfer(X, dt)
        y0 = Y[0]
        D = _diff(Y[1:], y0)
        m = self._w * D.sum(axis=0)
        x_new = y0 + m
        x_new[3:6] = _wrap(x_new[3:6])
        Dc = D * math.sqrt(self._w)
        P = Dc.T @ Dc + self._wm * np.outer(m, m) + self._process_noise(dt)
        self.x = x_new
        self.P = ensure_pd(bound_covariance(P))
        self._enforce_2d()
