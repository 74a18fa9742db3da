"""Madgwick orientation filter for an IMU (gyro + accelerometer), imu_filter_madgwick's
parameters, with gyro-bias estimation and gravity removal.

Frames: the IMU sample is in its body frame (REP 103: x forward, y left, z up; the
accelerometer reads about ``+9.81`` on z when level and still, as sensor_msgs/Imu does); the
orientation is the body's in the world frame, ``world_frame`` ``enu`` (REP 103/105) or
``nwu``.  Without a magnetometer the yaw reference is the start heading, so the two world
frames coincide; with ``use_mag`` (the MARG update, imu_filter_madgwick's
``madgwickAHRSupdate``) the heading is magnetic: magnetic north along +y (``enu``) or +x
(``nwu``), the magnetometer in its body frame in any unit (only its direction is used).

The update is Madgwick's gradient-descent step (Madgwick 2010) with ``gain`` (beta).
``zeta`` (gyro drift gain) acts only in the magnetometer update, as in imu_filter_madgwick:
the gradient's angular error is integrated into a gyro drift estimate.  ``stateless``: every
sample's orientation comes from the accelerometer (roll and pitch) and, with ``use_mag``, the
magnetometer (yaw); else yaw 0.  The first sample initialises the orientation the same way.
The static gyro bias is the mean rate over the first ``bias_calibration_s`` seconds (the
robot must stand still then; 0 disables it).

:meth:`MadgwickFilter.update` is one compiled call on scalars (the filter's state is one
float64 array), no array allocated but the returned quaternion.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError

__all__ = [
    "MadgwickConfig",
    "MadgwickFilter",
    "madgwick_batch",
    "madgwick_step",
    "marg_step",
    "orientation_from_acc_mag",
    "orientation_from_accel",
    "remove_gravity",
]

F64 = NDArray[np.float64]
GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class MadgwickConfig:
    """imu_filter_madgwick's parameters (``gain`` 0.1, ``zeta`` 0, ``world_frame`` enu,
    ``use_mag`` false, ``stateless`` false) plus the gyro-bias window."""

    gain: float = 0.1
    zeta: float = 0.0
    world_frame: str = "enu"
    use_mag: bool = False
    stateless: bool = False
    bias_calibration_s: float = 0.0

    def __post_init__(self) -> None:
        for n in ("gain", "zeta", "bias_calibration_s"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or v < 0:
                raise ConfigError(f"{n} must be a finite number >= 0, got {v!r}")
        if self.world_frame not in ("enu", "nwu"):
            raise ConfigError(f"world_frame must be 'enu' or 'nwu' (ned is not supported), "
                              f"got {self.world_frame!r}")
        for n in ("use_mag", "stateless"):
            if not isinstance(getattr(self, n), bool):
                raise ConfigError(f"{n} must be true or false, got {getattr(self, n)!r}")


def _q_mul(a: F64, b: F64) -> F64:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def madgwick_step(q: ArrayLike, gyro: ArrayLike, acc: ArrayLike, dt: float,
                  beta: float) -> F64:
    """One Madgwick IMU update (plain NumPy reference); returns the new unit quaternion.

    Parameters
    ----------
    q : array (4,)
        The orientation quaternion ``(w, x, y, z)``, body in world.
    gyro : array (3,)
        Body rates, rad/s (REP 103 body frame).
    acc : array (3,)
        Specific force, m/s^2 (about ``+9.81`` on z when level); a zero vector skips the
        correction.
    dt : float
        Step, s.
    beta : float
        The filter gain (imu_filter_madgwick's ``gain``).
    """
    q = np.asarray(q, dtype=np.float64)
    g = np.asarray(gyro, dtype=np.float64)
    a = np.asarray(acc, dtype=np.float64)
    qdot = 0.5 * _q_mul(q, np.array([0.0, *g]))
    n = float(np.linalg.norm(a))
    if n > 0:
        a = a / n
        w, x, y, z = q
        # gradient of |q* (0,0,1) q - a|^2 (the objective of Madgwick's eq. 25 / 26)
        f = np.array([2 * (x * z - w * y) - a[0], 2 * (w * x + y * z) - a[1],
                      2 * (0.5 - x * x - y * y) - a[2]])
        J = np.array([[-2 * y, 2 * z, -2 * w, 2 * x],
                      [2 * x, 2 * w, 2 * z, 2 * y],
                      [0.0, -4 * x, -4 * y, 0.0]])
        s = J.T @ f
        sn = float(np.linalg.norm(s))
        if sn > 0:
            qdot = qdot - beta * s / sn
    q = q + qdot * dt
    return q / np.linalg.norm(q)


def _rot(q: F64) -> F64:
    """Body -> world rotation matrix of the unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _field_gradient(q: F64, d: F64, m: F64) -> F64:
    """``J^T f`` for ``f(q) = R(q)^T d - m`` (world direction ``d`` seen in the body minus
    the measured unit vector ``m``), ``J`` by central differences on the quaternion (the
    reference; ``R^T d`` is quadratic in ``q``, so the differences are exact)."""
    f = _rot(q).T @ d - m
    J = np.empty((3, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = 1e-3
        J[:, i] = (_rot(q + e).T @ d - _rot(q - e).T @ d) / 2e-3
    return J.T @ f


def marg_step(q: ArrayLike, gyro: ArrayLike, acc: ArrayLike, mag: ArrayLike, dt: float,
              beta: float, zeta: float = 0.0, world_frame: str = "enu",
              drift: ArrayLike | None = None) -> tuple[F64, F64]:
    """One MARG update (plain NumPy reference of imu_filter_madgwick's
    ``madgwickAHRSupdate``).  Returns the new quaternion and drift.

    Parameters
    ----------
    q : array (4,)
        The orientation quaternion ``(w, x, y, z)``, body in world.
    gyro : array (3,)
        Body rates, rad/s.
    acc : array (3,)
        Specific force, m/s^2.
    mag : array (3,)
        Magnetic field in the body frame, any unit (only its direction is used); a zero
        ``mag`` or ``acc`` falls back to :func:`madgwick_step`.
    dt : float
        Step, s.
    beta : float
        The filter gain.
    zeta : float
        The gyro drift gain, 1/s.
    world_frame : str
        ``"enu"`` (magnetic north along +y) or ``"nwu"`` (along +x).
    drift : array (3,), optional
        The gyro drift estimate, rad/s (zeta's integral); default zero.
    """
    q = np.asarray(q, dtype=np.float64)
    wb = np.zeros(3) if drift is None else np.asarray(drift, dtype=np.float64).copy()
    a = np.asarray(acc, dtype=np.float64)
    m = np.asarray(mag, dtype=np.float64)
    if not (np.linalg.norm(m) > 0 and np.linalg.norm(a) > 0):
        return madgwick_step(q, np.asarray(gyro, dtype=np.float64) - wb, a, dt, beta), wb
    a, m = a / np.linalg.norm(a), m / np.linalg.norm(m)
    h = _rot(q) @ m
    bh = math.hypot(h[0], h[1])
    b = np.array([bh, 0.0, h[2]]) if world_frame == "nwu" else np.array([0.0, bh, h[2]])
    s = _field_gradient(q, np.array([0.0, 0.0, 1.0]), a) + _field_gradient(q, b, m)
    sn = float(np.linalg.norm(s))
    if sn > 0:
        s = s / sn
    err = 2 * _q_mul(q * np.array([1.0, -1.0, -1.0, -1.0]), s)[1:]
    wb = wb + err * dt * zeta
    g = np.asarray(gyro, dtype=np.float64) - wb
    qdot = 0.5 * _q_mul(q, np.array([0.0, *g])) - beta * s
    q = q + qdot * dt
    return q / np.linalg.norm(q), wb


def madgwick_batch(q0: ArrayLike, gyro: ArrayLike, acc: ArrayLike, dt: ArrayLike,
                   beta: float) -> F64:
    """Compiled batch of :func:`madgwick_step` over (M, 3) samples; returns (M, 4).

    Parameters
    ----------
    q0 : array (4,)
        The start orientation ``(w, x, y, z)``.
    gyro : array (M, 3)
        Body rates, rad/s.
    acc : array (M, 3)
        Specific force, m/s^2.
    dt : float or array (M,)
        Step before each sample, s.
    beta : float
        The filter gain.

    Returns
    -------
    ndarray (M, 4)
        The orientation ``(w, x, y, z)`` after each sample.

    Raises
    ------
    InputError
        ``gyro`` and ``acc`` differ in shape, or a value is not finite.
    """
    from depthnav.localization._madgwick_kernels import (  # numba: compiled on first use
        madgwick_batch as kernel,  # numba: compiled on first use
    )

    g = np.ascontiguousarray(gyro, dtype=np.float64).reshape(-1, 3)
    a = np.ascontiguousarray(acc, dtype=np.float64).reshape(-1, 3)
    d = np.broadcast_to(np.asarray(dt, dtype=np.float64), (g.shape[0],)).copy()
    if a.shape != g.shape:
        raise InputError(f"gyro and accelerometer arrays differ: {g.shape} vs {a.shape}")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(a)) and np.all(np.isfinite(d))):
        raise InputError("IMU samples hold NaN or infinite values")
    out = np.empty((g.shape[0], 4))
    kernel(np.asarray(q0, dtype=np.float64).reshape(4), g, a, d, float(beta), out)
    return out


def orientation_from_accel(acc: ArrayLike) -> F64:
    """Quaternions ``(M, 4)`` (w, x, y, z) with the roll and pitch the accelerometer gives
    (yaw 0): the stateless estimate."""
    a = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
    roll = np.arctan2(a[:, 1], a[:, 2])
    pitch = np.arctan2(-a[:, 0], np.hypot(a[:, 1], a[:, 2]))
    cr, sr, cp, sp = np.cos(roll / 2), np.sin(roll / 2), np.cos(pitch / 2), np.sin(pitch / 2)
    return np.column_stack([cr * cp, sr * cp, cr * sp, -sr * sp])


def orientation_from_acc_mag(acc: ArrayLike, mag: ArrayLike, world_frame: str = "enu"
                             ) -> F64:
    """Quaternion ``(w, x, y, z)`` of a still body from one accelerometer and magnetometer
    sample: roll and pitch from gravity, yaw from the field's horizontal part (magnetic
    north +y in ``enu``, +x in ``nwu``); the stateless MARG estimate.

    Parameters
    ----------
    acc : array (3,)
        Specific force in the body frame, m/s^2.
    mag : array (3,)
        Magnetic field in the body frame, any unit.
    world_frame : str
        ``"enu"`` or ``"nwu"``.
    """
    from depthnav.localization._madgwick_kernels import (  # numba: compiled on first use
        orientation_from_acc_mag as kernel,
    )

    a = np.asarray(acc, dtype=np.float64).reshape(3)
    m = np.asarray(mag, dtype=np.float64).reshape(3)
    return np.array(kernel(float(a[0]), float(a[1]), float(a[2]), float(m[0]), float(m[1]),
                           float(m[2]), True, world_frame == "nwu"))


def _rotate(q: F64, v: F64) -> F64:
    """Rotate body vectors ``v`` (M, 3) by quaternions ``q`` (M, 4) (w, x, y, z)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return np.einsum("mij,mj->mi", R, v)


def remove_gravity(q: ArrayLike, acc: ArrayLike, g_mps2: float = GRAVITY_MPS2) -> F64:
    """Linear acceleration in the world frame ``(M, 3)``: the specific force rotated into
    the world minus gravity's reading ``(0, 0, g)``.

    Parameters
    ----------
    q : array (M, 4)
        Orientations ``(w, x, y, z)``, body in world.
    acc : array (M, 3)
        Specific force in the body frame, m/s^2.
    g_mps2 : float
        Gravity, m/s^2.
    """
    qq = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    a = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
    return _rotate(qq, a) - np.array([0.0, 0.0, g_mps2])


class MadgwickFilter:
    """Run the filter over stamped samples: :meth:`run` (batch) or :meth:`update` (one).

    The state is one float64 array (``_madgwick_kernels.S_*`` layout); ``q`` reads the
    orientation ``(w, x, y, z)``, ``gyro_bias`` the static bias (rad/s), ``gyro_drift`` the
    MARG update's zeta drift (rad/s).
    """

    def __init__(self, cfg: MadgwickConfig | None = None) -> None:
        from depthnav.localization import _madgwick_kernels as MK  # numba: compiled on first use

        self.cfg = cfg or MadgwickConfig()
        self._K = MK
        s = np.zeros(MK.S_SIZE)
        s[MK.S_Q + 3] = 1.0
        s[MK.S_BETA] = self.cfg.gain
        s[MK.S_ZETA] = self.cfg.zeta
        s[MK.S_STATELESS] = float(self.cfg.stateless)
        s[MK.S_MAG] = float(self.cfg.use_mag)
        s[MK.S_NWU] = float(self.cfg.world_frame == "nwu")
        self._s = s
        self._q_xyzw = s[:4]  # a view: update() returns its copy
        self._step = MK.filter_step

    @property
    def q(self) -> F64:
        """The orientation ``(w, x, y, z)``."""
        s = self._s
        return np.array([s[3], s[0], s[1], s[2]])

    @property
    def gyro_bias(self) -> F64:
        b = self._K.S_BIAS
        return self._s[b:b + 3].copy()

    @gyro_bias.setter
    def gyro_bias(self, value: ArrayLike) -> None:
        b = self._K.S_BIAS
        self._s[b:b + 3] = np.asarray(value, dtype=np.float64).reshape(3)

    @property
    def gyro_drift(self) -> F64:
        b = self._K.S_WB
        return self._s[b:b + 3].copy()

    def estimate_bias(self, stamps_s: F64, gyro: F64) -> F64:
        """Mean gyro rate over the first ``bias_calibration_s`` seconds (zero when it is 0
        or there are no samples) of ``gyro`` (M, 3) rad/s stamped ``stamps_s`` (M,) s."""
        c = self.cfg.bias_calibration_s
        if c <= 0 or len(stamps_s) == 0:
            return np.zeros(3)
        sel = stamps_s <= stamps_s[0] + c
        return np.asarray(gyro)[sel].mean(axis=0)

    def run(self, stamps_s: ArrayLike, gyro: ArrayLike, acc: ArrayLike,
            mag: ArrayLike | None = None) -> F64:
        """Orientations ``(M, 4)`` in ROS order ``(x, y, z, w)`` for samples (M, 3).

        Parameters
        ----------
        stamps_s : array (M,)
            Sample times, s, not decreasing.
        gyro : array (M, 3)
            Body rates, rad/s (the static bias is subtracted).
        acc : array (M, 3)
            Specific force, m/s^2.
        mag : array (M, 3), optional
            The magnetometer, any unit (required with ``use_mag``, ignored without).

        Raises
        ------
        InputError
            Lengths differ, stamps decrease, ``mag`` is missing with ``use_mag``, or a value
            is not finite.
        """
        K = self._K
        t = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
        g = np.asarray(gyro, dtype=np.float64).reshape(-1, 3)
        a = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
        use_mag = self.cfg.use_mag
        if use_mag and mag is None:
            raise InputError("use_mag is set but no magnetometer samples were given")
        m = np.asarray(mag, dtype=np.float64).reshape(-1, 3) if use_mag else np.zeros_like(a)
        if not (t.size == g.shape[0] == a.shape[0] == m.shape[0]):
            raise InputError("IMU stamps, gyro, accelerometer and magnetometer arrays differ "
                             "in length")
        if t.size == 0:
            return np.zeros((0, 4))
        if np.any(np.diff(t) < 0):
            raise InputError("IMU stamps must not decrease")
        if not (np.all(np.isfinite(m))):
            raise InputError("magnetometer samples hold NaN or infinite values")
        s = self._s
        nwu = bool(s[K.S_NWU])
        if self.cfg.stateless:
            if use_mag:
                q = np.array([K.orientation_from_acc_mag(*a[k], *m[k], True, nwu)
                              for k in range(t.size)])
            else:
                q = orientation_from_accel(a)
        else:
            if s[K.S_INIT] == 0.0:
                self.gyro_bias = self.estimate_bias(t, g)
                q0 = np.array(K.orientation_from_acc_mag(*a[0], *m[0], use_mag, nwu))
                dt = np.diff(t, prepend=t[0])
            else:
                q0 = self.q
                dt = np.diff(t, prepend=s[K.S_T])
            gb = g - self.gyro_bias
            if use_mag:
                if not (np.all(np.isfinite(gb)) and np.all(np.isfinite(a))):
                    raise InputError("IMU samples hold NaN or infinite values")
                q = np.empty((t.size, 4))
                wb = s[K.S_WB:K.S_WB + 3].copy()
                K.marg_batch(q0, gb, a, m, np.maximum(dt, 0.0), self.cfg.gain, self.cfg.zeta,
                             nwu, wb, q)
                s[K.S_WB:K.S_WB + 3] = wb
            else:
                q = madgwick_batch(q0, gb, a, dt, self.cfg.gain)
        s[K.S_Q:K.S_Q + 3], s[K.S_Q + 3] = q[-1, 1:4], q[-1, 0]
        s[K.S_T] = t[-1]
        s[K.S_INIT] = 1.0
        return q[:, [1, 2, 3, 0]]

    def update(self, t_s: float, gyro: Iterable[float], acc: Iterable[float],
               mag: Iterable[float] = (0.0, 0.0, 0.0)) -> F64:
        """One sample at ``t_s`` (s): ``gyro`` body rates (rad/s), ``acc`` specific force
        (m/s^2), ``mag`` the magnetometer (any unit, used with ``use_mag``); returns the
        orientation ``(x, y, z, w)`` (a new array)."""
        gx, gy, gz = gyro
        ax, ay, az = acc
        mx, my, mz = mag
        self._step(self._s, t_s, gx, gy, gz, ax, ay, az, mx, my, mz)
        return self._q_xyzw.copy()

    def step(self, t_s: float, gx: float, gy: float, gz: float, ax: float, ay: float,
             az: float, mx: float = 0.0, my: float = 0.0, mz: float = 0.0) -> None:
        """:meth:`update` on scalars, without returning the orientation (read ``q``):
        time ``t_s`` (s), body rates ``gx``, ``gy``, ``gz`` (rad/s), specific force ``ax``,
        ``ay``, ``az`` (m/s^2), magnetometer ``mx``, ``my``, ``mz`` (any unit)."""
        self._step(self._s, t_s, gx, gy, gz, ax, ay, az, mx, my, mz)
