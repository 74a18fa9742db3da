"""Madgwick orientation filter for an IMU (gyro + accelerometer), imu_filter_madgwick's
parameters, with gyro-bias estimation and gravity removal.

Frames: the IMU sample is in its body frame (REP 103: x forward, y left, z up; the
accelerometer reads about ``+9.81`` on z when level and still, as sensor_msgs/Imu does); the
orientation is the body's in the world frame, ``world_frame`` ``enu`` (REP 103/105) or
``nwu``.  Without a magnetometer the yaw reference is the start heading, so the two world
frames coincide; ``use_mag`` (the MARG update) is not implemented and refused.

The update is Madgwick's gradient-descent step (Madgwick 2010) with ``gain`` (beta).
``zeta`` (gyro drift gain) acts only in imu_filter_madgwick's magnetometer update and has no
effect here, as there.  ``stateless``: every sample's orientation comes from the
accelerometer alone (roll and pitch; yaw 0).  The gyro bias is the mean rate over the first
``bias_calibration_s`` seconds (the robot must stand still then; 0 disables it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError

__all__ = [
    "MadgwickConfig",
    "MadgwickFilter",
    "madgwick_batch",
    "madgwick_step",
    "orientation_from_accel",
    "remove_gravity",
]

F64 = NDArray[np.float64]
GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class MadgwickConfig:
    """imu_filter_madgwick's parameters (``gain`` 0.1, ``zeta`` 0, ``world_frame`` enu,
    ``use_mag`` false here, ``stateless`` false) plus the gyro-bias window."""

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
        if self.use_mag:
            raise ConfigError("use_mag: the magnetometer (MARG) update is not implemented; "
                              "set use_mag false")


def _q_mul(a: F64, b: F64) -> F64:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def madgwick_step(q: ArrayLike, gyro: ArrayLike, acc: ArrayLike, dt: float,
                  beta: float) -> F64:
    """One Madgwick IMU update (plain NumPy reference): quaternion ``(w, x, y, z)``, body
    rates (rad/s), specific force (m/s^2), step (s)."""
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


def madgwick_batch(q0: ArrayLike, gyro: ArrayLike, acc: ArrayLike, dt: ArrayLike,
                   beta: float) -> F64:
    """Compiled batch of :func:`madgwick_step` over (M, 3) samples; returns (M, 4)."""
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
    the world minus gravity's reading ``(0, 0, g)``."""
    qq = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    a = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
    return _rotate(qq, a) - np.array([0.0, 0.0, g_mps2])


class MadgwickFilter:
    """Run the filter over stamped samples: :meth:`run` (batch) or :meth:`update` (one)."""

    def __init__(self, cfg: MadgwickConfig | None = None) -> None:
        self.cfg = cfg or MadgwickConfig()
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.gyro_bias = np.zeros(3)
        self._t: float | None = None

    def estimate_bias(self, stamps_s: F64, gyro: F64) -> F64:
        """Mean gyro rate over the first ``bias_calibration_s`` seconds."""
        c = self.cfg.bias_calibration_s
        if c <= 0 or len(stamps_s) == 0:
            return np.zeros(3)
        sel = stamps_s <= stamps_s[0] + c
        return np.asarray(gyro)[sel].mean(axis=0)

    def run(self, stamps_s: ArrayLike, gyro: ArrayLike, acc: ArrayLike) -> F64:
        """Orientations ``(M, 4)`` in ROS order ``(x, y, z, w)`` for samples (M, 3)."""
        t = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
        g = np.asarray(gyro, dtype=np.float64).reshape(-1, 3)
        a = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
        if not (t.size == g.shape[0] == a.shape[0]):
            raise InputError("IMU stamps, gyro and accelerometer arrays differ in length")
        if t.size == 0:
            return np.zeros((0, 4))
        if np.any(np.diff(t) < 0):
            raise InputError("IMU stamps must not decrease")
        if self.cfg.stateless:
            q = orientation_from_accel(a)
        else:
            self.gyro_bias = self.estimate_bias(t, g)
            dt = np.diff(t, prepend=t[0])
            q0 = orientation_from_accel(a[:1])[0] if self._t is None else self.q
            q = madgwick_batch(q0, g - self.gyro_bias, a, dt, self.cfg.gain)
        self.q = q[-1].copy()
        self._t = float(t[-1])
        return q[:, [1, 2, 3, 0]]

    def update(self, t_s: float, gyro: ArrayLike, acc: ArrayLike) -> F64:
        """One sample; returns the orientation ``(x, y, z, w)``."""
        if self._t is None:
            self.q = orientation_from_accel(np.asarray(acc, dtype=np.float64))[0]
            self._t = float(t_s)
        elif self.cfg.stateless:
            self.q = orientation_from_accel(np.asarray(acc, dtype=np.float64))[0]
        else:
            from depthnav.localization._madgwick_kernels import (  # numba: compiled on first use
                madgwick_one,  # numba: compiled on first use
            )

            dt = max(0.0, float(t_s) - self._t)
            b = self.gyro_bias
            gx, gy, gz = np.asarray(gyro, dtype=np.float64)
            ax, ay, az = np.asarray(acc, dtype=np.float64)
            w, x, y, z = madgwick_one(self.q[0], self.q[1], self.q[2], self.q[3],
                                      gx - b[0], gy - b[1], gz - b[2], float(ax), float(ay),
                                      float(az), dt, self.cfg.gain)
            self.q = np.array([w, x, y, z])
            self._t = float(t_s)
            return np.array([x, y, z, w])
        return self.q[[1, 2, 3, 0]].copy()
