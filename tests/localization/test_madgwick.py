"""Madgwick converges to a known static orientation; kernel vs reference; gravity removal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError, InputError
from depthnav.localization.fusion import rpy_from_quaternion
from depthnav.localization.madgwick import (
    MadgwickConfig,
    MadgwickFilter,
    madgwick_batch,
    madgwick_step,
    marg_step,
    orientation_from_acc_mag,
    remove_gravity,
)

G = 9.80665


def _static_acc(roll: float, pitch: float) -> np.ndarray:
    """Accelerometer reading of a still body with this roll / pitch: R^T (0, 0, g)."""
    return G * np.array([-math.sin(pitch), math.cos(pitch) * math.sin(roll),
                         math.cos(pitch) * math.cos(roll)])


def test_converges_to_static_orientation_from_identity():
    roll, pitch = math.radians(20), math.radians(-10)
    m = 3000
    acc = np.tile(_static_acc(roll, pitch), (m, 1))
    q = madgwick_batch([1, 0, 0, 0], np.zeros((m, 3)), acc, 0.01, 0.1)
    rpy = rpy_from_quaternion(q[-1, [1, 2, 3, 0]])
    # normalised gradient steps of beta dt: it settles within ~2 beta dt (rad) of the truth
    np.testing.assert_allclose(rpy, [roll, pitch, rpy[2]], atol=2 * 0.1 * 0.01)
    assert abs(rpy[2]) < 0.05  # gravity says nothing about yaw; it barely moves


def test_kernel_matches_reference():
    rng = np.random.default_rng(0)
    g = rng.normal(0, 0.5, (200, 3))
    a = rng.normal(0, 1, (200, 3)) + np.array([0.0, 0.0, G])
    dt = rng.uniform(0.005, 0.02, 200)
    q = np.array([1.0, 0, 0, 0])
    ref = []
    for k in range(200):
        q = madgwick_step(q, g[k], a[k], dt[k], 0.1)
        ref.append(q)
    np.testing.assert_allclose(madgwick_batch([1, 0, 0, 0], g, a, dt, 0.1), ref, atol=1e-12)


def test_gyro_integration_and_bias():
    # yaw rate 0.5 rad/s for 2 s with a 0.01 rad/s bias estimated over the first still second
    t = np.arange(0, 3.0, 0.01)
    gz = np.where(t < 1.0, 0.0, 0.5) + 0.01
    g = np.column_stack([np.zeros_like(t), np.zeros_like(t), gz])
    a = np.tile([0.0, 0.0, G], (t.size, 1))
    f = MadgwickFilter(MadgwickConfig(bias_calibration_s=0.99))
    q = f.run(t, g, a)
    assert f.gyro_bias[2] == pytest.approx(0.01)
    assert rpy_from_quaternion(q[-1])[2] == pytest.approx(0.5 * 1.99, abs=0.01)


def test_gravity_removal():
    roll = math.radians(30)
    acc = _static_acc(roll, 0.0) + np.array([0.0, 0.0, 0.0])
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    lin = remove_gravity(np.array([[cr, sr, 0, 0]]), acc[None, :])
    np.testing.assert_allclose(lin, [[0, 0, 0]], atol=1e-12)


def test_config():
    with pytest.raises(ConfigError, match="use_mag"):
        MadgwickConfig(use_mag=1)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="magnetometer"):
        MadgwickFilter(MadgwickConfig(use_mag=True)).run([0.0], np.zeros((1, 3)),
                                                         [_static_acc(0, 0)])
    with pytest.raises(ConfigError, match="world_frame"):
        MadgwickConfig(world_frame="ned")
    f = MadgwickFilter(MadgwickConfig(stateless=True))
    q = f.run([0.0, 0.1], np.zeros((2, 3)), [_static_acc(0.2, 0.1)] * 2)
    np.testing.assert_allclose(rpy_from_quaternion(q[0]), [0.2, 0.1, 0.0], atol=1e-12)


def test_sample_update_matches_batch():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.005, 0.02, 100))
    g = rng.normal(0, 0.3, (100, 3))
    a = rng.normal(0, 0.5, (100, 3)) + np.array([0.0, 0.0, G])
    batch = MadgwickFilter().run(t, g, a)
    f = MadgwickFilter()
    one = np.array([f.update(t[k], g[k], a[k]) for k in range(100)])
    np.testing.assert_allclose(one, batch, atol=1e-12)


# ---------------------------------------------------------------- MARG (use_mag)
#: a field pointing north and down (inclination ~62 deg), any unit
FIELD_ENU = np.array([0.0, 22.0, -42.0])


def _quat_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll), written out by hand."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _R_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def _same_rotation(q: np.ndarray, q_ref: np.ndarray, atol: float) -> None:
    assert min(np.abs(q - q_ref).max(), np.abs(q + q_ref).max()) < atol, (q, q_ref)


@pytest.mark.parametrize("rpy_deg", [(0, 0, 0), (20, -10, 35), (-5, 15, -120), (0, 0, 180)])
def test_orientation_from_acc_mag_closed_form(rpy_deg):
    roll, pitch, yaw = np.radians(rpy_deg)
    R = _R_rpy(roll, pitch, yaw)
    acc, mag = R.T @ [0.0, 0.0, G], R.T @ FIELD_ENU
    _same_rotation(orientation_from_acc_mag(acc, mag, "enu"), _quat_rpy(roll, pitch, yaw), 1e-9)
    # NWU: x is north, 90 deg clockwise of ENU's x (east): yaw_nwu = yaw_enu - 90 deg
    _same_rotation(orientation_from_acc_mag(acc, mag, "nwu"),
                   _quat_rpy(roll, pitch, yaw - math.pi / 2), 1e-9)


def test_marg_kernel_matches_reference():
    from depthnav.localization._madgwick_kernels import marg_batch

    rng = np.random.default_rng(7)
    g = rng.normal(0, 0.4, (60, 3))
    a = rng.normal(0, 1.0, (60, 3)) + np.array([0.0, 0.0, G])
    m = rng.normal(0, 5.0, (60, 3)) + FIELD_ENU
    dt = rng.uniform(0.005, 0.02, 60)
    for frame in ("enu", "nwu"):
        q, wb = np.array([0.9, 0.1, -0.2, 0.3]), np.zeros(3)
        q /= np.linalg.norm(q)
        out, wbk = np.empty((60, 4)), np.zeros(3)
        marg_batch(q.copy(), g, a, m, dt, 0.1, 0.02, frame == "nwu", wbk, out)
        for k in range(60):
            q, wb = marg_step(q, g[k], a[k], m[k], dt[k], 0.1, 0.02, frame, wb)
            np.testing.assert_allclose(out[k], q, atol=1e-9)
        np.testing.assert_allclose(wbk, wb, atol=1e-12)


@pytest.mark.parametrize("frame, yaw_offset", [("enu", 0.0), ("nwu", -math.pi / 2)])
def test_marg_converges_to_static_orientation_from_identity(frame, yaw_offset):
    from depthnav.localization._madgwick_kernels import marg_batch

    roll, pitch, yaw = math.radians(15), math.radians(-20), math.radians(60)
    R = _R_rpy(roll, pitch, yaw)
    n = 3000
    a = np.tile(R.T @ [0.0, 0.0, G], (n, 1))
    m = np.tile(R.T @ FIELD_ENU, (n, 1))
    out = np.empty((n, 4))
    marg_batch(np.array([1.0, 0, 0, 0]), np.zeros((n, 3)), a, m, np.full(n, 0.01), 0.1, 0.0,
               frame == "nwu", np.zeros(3), out)
    # the normalised gradient step never vanishes: the estimate chatters by ~beta * dt
    _same_rotation(out[-1], _quat_rpy(roll, pitch, yaw + yaw_offset), 1e-3)
    assert np.abs(out[0] - out[-1]).max() > 0.1  # it did start far away


def test_marg_zeta_learns_a_constant_gyro_bias():
    # a still body, gyro biased by (0.01, -0.02, 0.03) rad/s: the drift integral takes it up
    roll, pitch, yaw = math.radians(5), math.radians(-8), math.radians(30)
    R = _R_rpy(roll, pitch, yaw)
    n = 60000
    t = np.arange(n) * 0.01
    bias = np.array([0.01, -0.02, 0.03])
    f = MadgwickFilter(MadgwickConfig(use_mag=True, zeta=0.05))
    q = f.run(t, np.tile(bias, (n, 1)), np.tile(R.T @ [0.0, 0.0, G], (n, 1)),
              np.tile(R.T @ FIELD_ENU, (n, 1)))
    np.testing.assert_allclose(f.gyro_drift, bias, atol=1e-3)  # from 0, chattering by ~beta*dt
    _same_rotation(q[-1, [3, 0, 1, 2]], _quat_rpy(roll, pitch, yaw), 1e-3)


def test_marg_update_matches_run_and_stateless_is_closed_form():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.005, 0.02, 80))
    g = rng.normal(0, 0.3, (80, 3))
    a = rng.normal(0, 0.5, (80, 3)) + np.array([0.0, 0.0, G])
    m = rng.normal(0, 3.0, (80, 3)) + FIELD_ENU
    cfg = MadgwickConfig(use_mag=True, zeta=0.01, world_frame="nwu")
    batch = MadgwickFilter(cfg).run(t, g, a, m)
    f = MadgwickFilter(cfg)
    one = np.array([f.update(t[k], g[k], a[k], m[k]) for k in range(80)])
    np.testing.assert_allclose(one, batch, atol=1e-12)
    R = _R_rpy(0.1, 0.2, -0.7)
    s = MadgwickFilter(MadgwickConfig(use_mag=True, stateless=True))
    q = s.update(0.0, (0.0, 0.0, 0.5), R.T @ [0, 0, G], R.T @ FIELD_ENU)
    _same_rotation(q[[3, 0, 1, 2]], _quat_rpy(0.1, 0.2, -0.7), 1e-9)
