"""Compiled Madgwick IMU update over a batch of samples (private; the reference is
:func:`depthnav.localization.madgwick.madgwick_step`)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["madgwick_batch", "madgwick_one"]


@njit(cache=True)
def madgwick_one(w, x, y, z, gx, gy, gz, ax, ay, az, dt, beta):
    """One sample on scalars; returns the new (w, x, y, z)."""
    dw = 0.5 * (-x * gx - y * gy - z * gz)
    dx = 0.5 * (w * gx + y * gz - z * gy)
    dy = 0.5 * (w * gy - x * gz + z * gx)
    dz = 0.5 * (w * gz + x * gy - y * gx)
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n > 0.0:
        ax, ay, az = ax / n, ay / n, az / n
        s0 = 4 * w * y * y + 2 * y * ax + 4 * w * x * x - 2 * x * ay
        s1 = (4 * x * z * z - 2 * z * ax + 4 * w * w * x - 2 * w * ay - 4 * x
              + 8 * x * x * x + 8 * x * y * y + 4 * x * az)
        s2 = (4 * w * w * y + 2 * w * ax + 4 * y * z * z - 2 * z * ay - 4 * y
              + 8 * y * x * x + 8 * y * y * y + 4 * y * az)
        s3 = 4 * x * x * z - 2 * x * ax + 4 * y * y * z - 2 * y * ay
        sn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3)
        if sn > 0.0:
            dw -= beta * s0 / sn
            dx -= beta * s1 / sn
            dy -= beta * s2 / sn
            dz -= beta * s3 / sn
    w, x, y, z = w + dw * dt, x + dx * dt, y + dy * dt, z + dz * dt
    qn = math.sqrt(w * w + x * x + y * y + z * z)
    return w / qn, x / qn, y / qn, z / qn


@njit(cache=True)
def madgwick_batch(q0, gyro, acc, dt, beta, out):
    """Integrate samples ``gyro`` / ``acc`` (M, 3) with steps ``dt`` (M,) from the unit
    quaternion ``q0`` (w, x, y, z); writes (M, 4) into ``out`` (:func:`madgwick_one` per
    sample)."""
    w, x, y, z = q0[0], q0[1], q0[2], q0[3]
    for k in range(gyro.shape[0]):
        w, x, y, z = madgwick_one(w, x, y, z, gyro[k, 0], gyro[k, 1], gyro[k, 2],
                                  acc[k, 0], acc[k, 1], acc[k, 2], dt[k], beta)
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = w, x, y, z
