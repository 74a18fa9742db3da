"""Compiled Madgwick IMU / MARG updates (private; the references are
:func:`depthnav.localization.madgwick.madgwick_step` and
:func:`depthnav.localization.madgwick.marg_step`).

``filter_step`` is the stateful one-sample step behind :meth:`MadgwickFilter.update`: the
whole filter state lives in one float64 array (layout ``S_*`` below) and the step takes
scalars, so one Python call costs one compiled dispatch and no array allocation.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["S_BETA", "S_BIAS", "S_INIT", "S_MAG", "S_NWU", "S_Q", "S_SIZE",
           "S_STATELESS", "S_T", "S_WB", "S_ZETA", "filter_step", "madgwick_batch",
           "madgwick_one", "marg_batch", "marg_one", "orientation_from_acc_mag"]

#: state layout: q (x, y, z, w: ROS order), time of the last sample, static gyro bias (3),
#: gain (beta), zeta, flags (stateless, use_mag, world_frame nwu, initialised), drift (3)
S_Q, S_T, S_BIAS, S_BETA, S_ZETA = 0, 4, 5, 8, 9
S_STATELESS, S_MAG, S_NWU, S_INIT, S_WB = 10, 11, 12, 13, 14
S_SIZE = 17


@njit(cache=True)
def madgwick_one(w, x, y, z, gx, gy, gz, ax, ay, az, dt, beta):
    """One IMU sample on scalars; returns the new (w, x, y, z)."""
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
def _grad(w, x, y, z, dx_, dy_, dz_, mx, my, mz):
    """``J^T f`` (4 scalars) of ``f(q) = R(q)^T d - m``: the world direction ``d`` seen in
    the body minus the measured unit vector ``m``; ``J`` its Jacobian in (w, x, y, z)."""
    f1 = dx_ * (1 - 2 * (y * y + z * z)) + dy_ * 2 * (x * y + w * z) \
        + dz_ * 2 * (x * z - w * y) - mx
    f2 = dx_ * 2 * (x * y - w * z) + dy_ * (1 - 2 * (x * x + z * z)) \
        + dz_ * 2 * (y * z + w * x) - my
    f3 = dx_ * 2 * (x * z + w * y) + dy_ * 2 * (y * z - w * x) \
        + dz_ * (1 - 2 * (x * x + y * y)) - mz
    s0 = f1 * (2 * dy_ * z - 2 * dz_ * y) + f2 * (-2 * dx_ * z + 2 * dz_ * x) \
        + f3 * (2 * dx_ * y - 2 * dy_ * x)
    s1 = f1 * (2 * dy_ * y + 2 * dz_ * z) + f2 * (2 * dx_ * y - 4 * dy_ * x + 2 * dz_ * w) \
        + f3 * (2 * dx_ * z - 2 * dy_ * w - 4 * dz_ * x)
    s2 = f1 * (-4 * dx_ * y + 2 * dy_ * x - 2 * dz_ * w) + f2 * (2 * dx_ * x + 2 * dz_ * z) \
        + f3 * (2 * dx_ * w + 2 * dy_ * z - 4 * dz_ * y)
    s3 = f1 * (-4 * dx_ * z + 2 * dy_ * w + 2 * dz_ * x) \
        + f2 * (-2 * dx_ * w - 4 * dy_ * z + 2 * dz_ * y) + f3 * (2 * dx_ * x + 2 * dy_ * y)
    return s0, s1, s2, s3


@njit(cache=True)
def marg_one(w, x, y, z, gx, gy, gz, ax, ay, az, mx, my, mz, dt, beta, zeta, nwu, wb):
    """One MARG sample (gyro, accelerometer, magnetometer) on scalars, imu_filter_madgwick's
    ``madgwickAHRSupdate``: gradient step on gravity and the magnetic field (reference
    direction from the current estimate: north along +y in ENU, +x in NWU), gyro drift
    ``wb`` (3,) integrated with ``zeta``.  Falls back to the IMU step when the magnetometer
    reads zero.  Returns the new (w, x, y, z); updates ``wb`` in place."""
    mn = math.sqrt(mx * mx + my * my + mz * mz)
    an = math.sqrt(ax * ax + ay * ay + az * az)
    if mn == 0.0 or an == 0.0:
        return madgwick_one(w, x, y, z, gx - wb[0], gy - wb[1], gz - wb[2], ax, ay, az, dt,
                            beta)
    ax, ay, az = ax / an, ay / an, az / an
    mx, my, mz = mx / mn, my / mn, mz / mn
    # the measured field in the world: h = R(q) m
    hx = (1 - 2 * (y * y + z * z)) * mx + 2 * (x * y - w * z) * my + 2 * (x * z + w * y) * mz
    hy = 2 * (x * y + w * z) * mx + (1 - 2 * (x * x + z * z)) * my + 2 * (y * z - w * x) * mz
    hz = 2 * (x * z - w * y) * mx + 2 * (y * z + w * x) * my + (1 - 2 * (x * x + y * y)) * mz
    bh = math.sqrt(hx * hx + hy * hy)
    g0, g1, g2, g3 = _grad(w, x, y, z, 0.0, 0.0, 1.0, ax, ay, az)
    if nwu:
        m0, m1, m2, m3 = _grad(w, x, y, z, bh, 0.0, hz, mx, my, mz)
    else:
        m0, m1, m2, m3 = _grad(w, x, y, z, 0.0, bh, hz, mx, my, mz)
    s0, s1, s2, s3 = g0 + m0, g1 + m1, g2 + m2, g3 + m3
    sn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3)
    if sn > 0.0:
        s0, s1, s2, s3 = s0 / sn, s1 / sn, s2 / sn, s3 / sn
    # gyro drift: the angular error 2 q* (x) s, integrated with zeta
    ex = 2 * (w * s1 - x * s0 - y * s3 + z * s2)
    ey = 2 * (w * s2 + x * s3 - y * s0 - z * s1)
    ez = 2 * (w * s3 - x * s2 + y * s1 - z * s0)
    wb[0] += ex * dt * zeta
    wb[1] += ey * dt * zeta
    wb[2] += ez * dt * zeta
    gx, gy, gz = gx - wb[0], gy - wb[1], gz - wb[2]
    dw = 0.5 * (-x * gx - y * gy - z * gz) - beta * s0
    dx = 0.5 * (w * gx + y * gz - z * gy) - beta * s1
    dy = 0.5 * (w * gy - x * gz + z * gx) - beta * s2
    dz = 0.5 * (w * gz + x * gy - y * gx) - beta * s3
    w, x, y, z = w + dw * dt, x + dx * dt, y + dy * dt, z + dz * dt
    qn = math.sqrt(w * w + x * x + y * y + z * z)
    return w / qn, x / qn, y / qn, z / qn


@njit(cache=True)
def _quat_from_matrix(c00, c01, c02, c10, c11, c12, c20, c21, c22):
    """Unit quaternion (w, x, y, z), ``w >= 0``, of the rotation matrix ``c`` given row by
    row (Shepperd's method)."""
    tr = c00 + c11 + c22
    if tr > 0:
        r = math.sqrt(1.0 + tr) * 2
        w, x, y, z = 0.25 * r, (c21 - c12) / r, (c02 - c20) / r, (c10 - c01) / r
    elif c00 > c11 and c00 > c22:
        r = math.sqrt(1.0 + c00 - c11 - c22) * 2
        w, x, y, z = (c21 - c12) / r, 0.25 * r, (c01 + c10) / r, (c02 + c20) / r
    elif c11 > c22:
        r = math.sqrt(1.0 + c11 - c00 - c22) * 2
        w, x, y, z = (c02 - c20) / r, (c01 + c10) / r, 0.25 * r, (c12 + c21) / r
    else:
        r = math.sqrt(1.0 + c22 - c00 - c11) * 2
        w, x, y, z = (c10 - c01) / r, (c02 + c20) / r, (c12 + c21) / r, 0.25 * r
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return w / n, x / n, y / n, z / n


@njit(cache=True)
def orientation_from_acc_mag(ax, ay, az, mx, my, mz, use_mag, nwu):
    """The stateless orientation (w, x, y, z): roll and pitch from the accelerometer, yaw
    from the magnetometer (``use_mag``; else 0), as imu_filter_madgwick's
    ``computeOrientation``."""
    an = math.sqrt(ax * ax + ay * ay + az * az)
    if an == 0.0:
        return 1.0, 0.0, 0.0, 0.0
    ux, uy, uz = ax / an, ay / an, az / an  # world up in the body frame
    if use_mag:
        # east = m x up, north = up x east (body coordinates)
        ex, ey, ez = my * uz - mz * uy, mz * ux - mx * uz, mx * uy - my * ux
        en = math.sqrt(ex * ex + ey * ey + ez * ez)
        if en > 0.0:
            ex, ey, ez = ex / en, ey / en, ez / en
            nx, ny, nz = uy * ez - uz * ey, uz * ex - ux * ez, ux * ey - uy * ex
            if nwu:  # world x north, y west (= -east), z up; rows of R are the world axes
                return _quat_from_matrix(nx, ny, nz, -ex, -ey, -ez, ux, uy, uz)
            return _quat_from_matrix(ex, ey, ez, nx, ny, nz, ux, uy, uz)
    roll = math.atan2(uy, uz)
    pitch = math.atan2(-ux, math.sqrt(uy * uy + uz * uz))
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    return cr * cp, sr * cp, cr * sp, -sr * sp


@njit(cache=True)
def filter_step(s, t, gx, gy, gz, ax, ay, az, mx, my, mz):
    """One sample of the stateful filter held in ``s`` (layout ``S_*``), in place."""
    if s[S_INIT] == 0.0 or s[S_STATELESS] != 0.0:
        w, x, y, z = orientation_from_acc_mag(ax, ay, az, mx, my, mz, s[S_MAG] != 0.0,
                                              s[S_NWU] != 0.0)
        s[S_INIT] = 1.0
    else:
        dt = t - s[S_T]
        if not dt > 0.0:
            dt = 0.0
        gx, gy, gz = gx - s[S_BIAS], gy - s[S_BIAS + 1], gz - s[S_BIAS + 2]
        w, x, y, z = s[S_Q + 3], s[S_Q], s[S_Q + 1], s[S_Q + 2]
        if s[S_MAG] != 0.0:
            w, x, y, z = marg_one(w, x, y, z, gx, gy, gz, ax, ay, az, mx, my, mz, dt,
                                  s[S_BETA], s[S_ZETA], s[S_NWU] != 0.0,
                                  s[S_WB:S_WB + 3])
        else:
            w, x, y, z = madgwick_one(w, x, y, z, gx, gy, gz, ax, ay, az, dt, s[S_BETA])
    s[S_Q], s[S_Q + 1], s[S_Q + 2], s[S_Q + 3] = x, y, z, w
    s[S_T] = t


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


@njit(cache=True)
def marg_batch(q0, gyro, acc, mag, dt, beta, zeta, nwu, wb, out):
    """:func:`marg_one` over (M, 3) samples from ``q0`` (w, x, y, z); writes (M, 4) into
    ``out``; the drift ``wb`` (3,) is updated in place."""
    w, x, y, z = q0[0], q0[1], q0[2], q0[3]
    for k in range(gyro.shape[0]):
        w, x, y, z = marg_one(w, x, y, z, gyro[k, 0], gyro[k, 1], gyro[k, 2],
                              acc[k, 0], acc[k, 1], acc[k, 2], mag[k, 0], mag[k, 1],
                              mag[k, 2], dt[k], beta, zeta, nwu, wb)
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = w, x, y, z
