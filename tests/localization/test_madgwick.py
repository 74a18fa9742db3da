"""Madgwick converges to a known static orientation; kernel vs reference; gravity removal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.localization.fusion import rpy_from_quaternion
from depthnav.localization.madgwick import (
    MadgwickConfig,
    MadgwickFilter,
    madgwick_batch,
    madgwick_step,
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
        MadgwickConfig(use_mag=True)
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
