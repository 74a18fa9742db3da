"""A planar UKF for wheeled robots, and depthnav's self-calibrating variant.

Beyond robot_localization: its 15-state filter has no sensor-error states, so a gyro bias or
a wrong wheel radius / track width goes straight into the heading.  Here the state is

* ``[x, y, yaw, v, w]`` (5 states, :data:`PLANAR_STATES`): pose in the world frame (m, rad,
  REP 103/105) and the body's forward speed (m/s) and yaw rate (rad/s);
* plus ``[b_g, k_w, k_d]`` (8 states, :data:`CALIBRATED_STATES`): the gyro's z bias
  (rad/s; the gyro reads ``w + b_g``), and the wheel odometry's yaw-rate model
  ``w_odom = k_w w + k_d v`` (``k_w``: true / assumed effective track, 1 when right;
  ``k_d`` (rad/m): the yaw a wheel-radius difference adds per metre driven).

Motion model: a unicycle along the mid-step heading; ``v``, ``w`` and the calibration
states are random walks (``process_noise * dt``).  Measurements: any state entries
(:meth:`PlanarUKF.update`, linear), the gyro (:meth:`PlanarUKF.update_gyro`) and the
odometry twist (:meth:`PlanarUKF.update_odometry`) through their models.

What the data can tell (the simulator's sensors, ``depthnav.sim.robots``): ``b_g`` is seen
whenever the odometry says how fast the robot turns (exactly when it stands still);
``k_w`` from gyro against odometry in turns; ``k_d`` only when the speed changes (with a
constant speed ``k_d v`` looks like a gyro bias), so on a loop driven at one speed it stays
near its prior.  The random wheel slip is seen by nothing: the heading's low-frequency error
is the odometry's.

Numerics as :mod:`depthnav.localization.kalman`: the robust unscented prediction, updates in
Joseph form (the unscented ones through the statistical linearisation ``H = Pxz^T P^-1``
with the linearisation error added to ``R``), every covariance Cholesky-checked.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError
from depthnav.localization.kalman import ensure_pd

__all__ = ["CALIBRATED_STATES", "PLANAR_STATES", "PlanarUKF", "planar_transfer"]

F64 = NDArray[np.float64]
PLANAR_STATES = ("x", "y", "yaw", "v", "w")
CALIBRATED_STATES = (*PLANAR_STATES, "b_g", "k_w", "k_d")
YAW = 2
COV_MAX = 1e12
STATE_MAX = 1e9
H_GYRO, H_ODOM, H_ACC = 1, 2, 3


def _wrap(a: F64 | float) -> F64:
    return np.asarray((np.asarray(a) + np.pi) % (2 * np.pi) - np.pi)


def planar_transfer(X: ArrayLike, dt: float) -> F64:
    """The motion model on states ``X`` ``(M, n)`` (or one ``(n,)`` state) over ``dt`` s
    (NumPy, vectorised); returns ``(M, n)``."""
    X = np.atleast_2d(np.asarray(X, dtype=np.float64))
    out = X.copy()
    a = X[:, 2] + 0.5 * X[:, 4] * dt
    out[:, 0] = X[:, 0] + X[:, 3] * dt * np.cos(a)
    out[:, 1] = X[:, 1] + X[:, 3] * dt * np.sin(a)
    out[:, 2] = _wrap(X[:, 2] + X[:, 4] * dt)
    return out


def _h(kind: int, X: F64) -> F64:
    X = np.atleast_2d(X)
    if kind == H_GYRO:
        return (X[:, 4] + X[:, 5])[:, None]
    if kind == H_ACC:
        return (X[:, 3] * X[:, 4])[:, None]
    return np.column_stack([X[:, 3], X[:, 6] * X[:, 4] + X[:, 7] * X[:, 3]])


class PlanarUKF:
    """Unscented Kalman filter over ``[x, y, yaw, v, w]`` (5 states) or
    ``[x, y, yaw, v, w, b_g, k_w, k_d]`` (8 states, the calibrating variant).

    Parameters
    ----------
    process_noise : (n, n) array
        Process noise per second (``Q dt`` is added each prediction).
    initial_covariance : (n, n) array
    initial_state : (n,) array, optional
        Default zeros, with ``k_w = 1`` in the 8-state filter.
    alpha, kappa, beta : float
        robot_localization's UKF parameters (1e-3, 0, 2).
    compiled : bool
        Use the compiled steps (``_planar_kernels``); False runs the NumPy reference.

    ``x`` (n,) and ``P`` (n, n) are the state and covariance; the compiled steps write into
    scratch arrays and swap them in, so copy ``x`` / ``P`` to keep a snapshot.
    """

    def __init__(self, process_noise: ArrayLike, initial_covariance: ArrayLike,
                 initial_state: ArrayLike | None = None, alpha: float = 1e-3,
                 kappa: float = 0.0, beta: float = 2.0, compiled: bool = True) -> None:
        Q = np.asarray(process_noise, dtype=np.float64)
        P0 = np.asarray(initial_covariance, dtype=np.float64)
        n = Q.shape[0] if Q.ndim == 2 else 0
        if n not in (5, 8) or Q.shape != (n, n) or not np.all(np.isfinite(Q)):
            raise ConfigError(f"process_noise must be a finite 5 x 5 or 8 x 8 matrix, got "
                              f"shape {Q.shape}")
        if P0.shape != (n, n) or not np.all(np.isfinite(P0)):
            raise ConfigError(f"initial_covariance must be a finite {n} x {n} matrix, got "
                              f"shape {P0.shape}")
        if not (math.isfinite(alpha) and 0 < alpha <= 1):
            raise ConfigError(f"alpha must be in (0, 1], got {alpha!r}")
        if not (math.isfinite(kappa) and n + kappa > 0):
            raise ConfigError(f"kappa must be > -{n}, got {kappa!r}")
        if not math.isfinite(beta):
            raise ConfigError(f"beta must be finite, got {beta!r}")
        self.n = n
        self.Q = 0.5 * (Q + Q.T)
        self.P = ensure_pd(P0.copy())
        x0 = np.zeros(n)
        if n == 8:
            x0[6] = 1.0
        if initial_state is not None:
            x0 = np.asarray(initial_state, dtype=np.float64).reshape(n).copy()
        self.x = x0
        lam = alpha ** 2 * (n + kappa) - n
        self._c = n + lam
        self._w = 1.0 / (2 * self._c)
        self._wm = max(beta - alpha ** 2, 0.0)
        self.compiled = compiled
        self.rejected = 0
        self._xo = np.empty(n)
        self._Po = np.empty((n, n))
        self._z1, self._R1 = np.empty(1), np.empty((1, 1))
        self._z2 = np.empty(2)
        self._idx_w = np.array([4], dtype=np.int64)
        self._idx_vw = np.array([3, 4], dtype=np.int64)
        if compiled:
            from depthnav.localization import _planar_kernels as PK  # numba: compiled on first use

            self._K = PK

    @property
    def names(self) -> tuple[str, ...]:
        return CALIBRATED_STATES if self.n == 8 else PLANAR_STATES

    def _swap(self) -> None:
        self.x, self._xo = self._xo, self.x
        self.P, self._Po = self._Po, self.P

    # ------------------------------------------------------------------ predict
    def predict(self, dt: float) -> None:
        """Advance by ``dt`` seconds (nothing for ``dt <= 0``)."""
        if not dt > 0:
            return
        if self.compiled and self._K.ukf_predict(self.x, self.P, self.Q, dt, self._c,
                                                 self._w, self._wm, self._xo, self._Po):
            self._swap()
            return
        self._predict_reference(float(dt))

    def _sigma(self) -> tuple[F64, F64]:
        L = np.linalg.cholesky(self.P) * math.sqrt(self._c)
        dX = np.vstack([L.T, -L.T])
        return self.x + dX, dX

    def _predict_reference(self, dt: float) -> None:
        try:
            X, _ = self._sigma()
        except np.linalg.LinAlgError:
            self.P = ensure_pd(self.P)
            X, _ = self._sigma()
        y0 = planar_transfer(self.x, dt)[0]
        D = planar_transfer(X, dt) - y0
        D[:, YAW] = _wrap(D[:, YAW])
        m = self._w * D.sum(axis=0)
        P = self._w * D.T @ D + self._wm * np.outer(m, m) + self.Q * dt
        self._set(y0 + m, P)

    def _set(self, x: F64, P: F64) -> None:
        x = np.clip(np.nan_to_num(x, nan=0.0), -STATE_MAX, STATE_MAX)
        x[YAW] = _wrap(x[YAW])
        d = np.abs(np.diag(P))
        s = np.sqrt(np.minimum(1.0, COV_MAX / np.maximum(d, 1e-300)))
        P = np.nan_to_num(P, nan=0.0, posinf=COV_MAX, neginf=-COV_MAX) * s[:, None] * s[None, :]
        self.x, self.P = x, ensure_pd(P)

    # ------------------------------------------------------------------ updates
    def update(self, indices: ArrayLike, z: ArrayLike, R: ArrayLike,
               rejection_threshold: float = math.inf) -> bool:
        """Fuse a direct measurement of the entries ``indices`` (values ``z``, covariance
        ``R``); False (state unchanged) when its Mahalanobis distance exceeds
        ``rejection_threshold`` (in standard deviations; inf: never)."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size == 0:
            return True
        zv = np.asarray(z, dtype=np.float64).reshape(idx.size)
        Rm = np.asarray(R, dtype=np.float64).reshape(idx.size, idx.size)
        return self._select(idx, zv, Rm, rejection_threshold)

    def _select(self, idx: NDArray[np.int64], zv: F64, Rm: F64, threshold: float) -> bool:
        thr2 = threshold * threshold if threshold < math.inf else math.inf
        if self.compiled:
            st = self._K.joseph_select(self.x, self.P, idx, zv, Rm, thr2, self._xo, self._Po)
            if st != 2:
                return self._status(st, idx)
        self._raise_bad(idx, zv, Rm)
        Rm = self._check_R(Rm)
        H = np.zeros((idx.size, self.n))
        H[np.arange(idx.size), idx] = 1.0
        y = zv - self.x[idx]
        y[idx == YAW] = _wrap(y[idx == YAW])
        PHt = self.P[:, idx]
        return self._joseph_reference(PHt, PHt[idx, :] + Rm, y, H, Rm, thr2)

    def _raise_bad(self, idx: NDArray[np.int64] | None, z: F64, R: F64) -> None:
        if idx is not None and (idx.min() < 0 or idx.max() >= self.n):
            raise InputError(f"state indices must be in [0, {self.n}), got {idx.tolist()}")
        if not (np.isfinite(z).all() and np.isfinite(R).all()):
            raise InputError("a measurement holds NaN or infinite values")

    @staticmethod
    def _check_R(R: F64) -> F64:
        R = 0.5 * (R + R.T)
        d = R.diagonal()
        if (d < 1e-12).any():
            R = R.copy()
            np.fill_diagonal(R, np.maximum(d, 1e-12))
        return R

    def update_gyro(self, gyro_z_radps: float, variance: float,
                    rejection_threshold: float = math.inf) -> bool:
        """Fuse a gyro z rate ``gyro_z_radps`` (rad/s; ``variance`` rad^2/s^2): ``w`` alone
        in the 5-state filter, ``w + b_g`` in the 8-state one; ``rejection_threshold`` as in
        :meth:`update`.  False when rejected."""
        z, R = self._z1, self._R1
        z[0] = gyro_z_radps
        R[0, 0] = variance
        if self.n == 5:
            return self._select(self._idx_w, z, R, rejection_threshold)
        return self._unscented(H_GYRO, z, R, rejection_threshold)

    def update_lateral_acceleration(self, acc_y_mps2: float, variance: float,
                                    rejection_threshold: float = math.inf) -> bool:
        """Fuse the accelerometer's lateral specific force ``acc_y_mps2`` (m/s^2, body y;
        ``variance`` m^2/s^4): the centripetal ``v w`` of a robot on a level floor;
        ``rejection_threshold`` as in :meth:`update`.  False when rejected."""
        z, R = self._z1, self._R1
        z[0] = acc_y_mps2
        R[0, 0] = variance
        return self._unscented(H_ACC, z, R, rejection_threshold)

    def update_odometry(self, v_mps: float, w_radps: float, R: ArrayLike,
                        rejection_threshold: float = math.inf) -> bool:
        """Fuse the wheel odometry's twist (``v_mps`` forward m/s, ``w_radps`` yaw rad/s;
        ``R`` its 2 x 2 covariance): ``(v, w)`` in the 5-state filter, ``(v, k_w w + k_d v)``
        in the 8-state one; ``rejection_threshold`` as in :meth:`update`.  False when
        rejected."""
        z = self._z2
        z[0] = v_mps
        z[1] = w_radps
        if not (type(R) is np.ndarray and R.dtype == np.float64 and R.shape == (2, 2)):
            R = np.asarray(R, dtype=np.float64).reshape(2, 2)
        if self.n == 5:
            return self._select(self._idx_vw, z, R, rejection_threshold)
        return self._unscented(H_ODOM, z, R, rejection_threshold)

    def _unscented(self, kind: int, z: F64, R: F64, threshold: float) -> bool:
        thr2 = threshold * threshold if threshold < math.inf else math.inf
        if self.compiled:
            st = self._K.ukf_update(self.x, self.P, kind, z, R, self._c, self._w, self._wm,
                                    thr2, self._xo, self._Po)
            if st != 2:
                return self._status(st, None)
        self._raise_bad(None, z, R)
        R = self._check_R(R)
        try:
            X, dX = self._sigma()
        except np.linalg.LinAlgError:
            self.P = ensure_pd(self.P)
            X, dX = self._sigma()
        z0 = _h(kind, self.x)[0]
        dZ = _h(kind, X) - z0
        mz = self._w * dZ.sum(axis=0)
        Pzz = self._w * dZ.T @ dZ + self._wm * np.outer(mz, mz)
        Pxz = self._w * dX.T @ dZ
        H = np.linalg.solve(self.P, Pxz).T
        Reff = R + Pzz - 0.5 * (H @ Pxz + (H @ Pxz).T)
        return self._joseph_reference(Pxz, Pzz + R, z - z0 - mz, H, Reff, thr2)

    def _status(self, st: int, idx: NDArray[np.int64] | None) -> bool:
        if st == 0:
            self._swap()
            return True
        if st == 1:
            self.rejected += 1
            return False
        self._raise_bad(idx, self._z1[:0], self._R1[:0, :0])  # indices out of range
        raise InputError("a measurement holds NaN or infinite values")

    def _joseph_reference(self, PHt: F64, S: F64, y: F64, H: F64, Reff: F64,
                          thr2: float) -> bool:
        S = ensure_pd(S)
        Lc = np.linalg.cholesky(S)
        u = np.linalg.solve(Lc, y)
        if float(u @ u) >= thr2:
            self.rejected += 1
            return False
        K = np.linalg.solve(S, PHt.T).T
        IKH = np.eye(self.n) - K @ H
        self._set(self.x + K @ y, IKH @ self.P @ IKH.T + K @ Reff @ K.T)
        return True
