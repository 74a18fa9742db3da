"""Planar UKF: a hand-written linear Kalman filter, closed-form motion, the compiled steps
against the NumPy reference, the calibration states converging to known sensor errors,
and covariance staying symmetric positive definite."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import ConfigError, InputError
from depthnav.localization.planar import PlanarUKF, planar_transfer


def _kf_yaw_rate(zs, dt, q_yaw, q_w, r, p0):
    """Textbook KF on (yaw, w): yaw += w dt, w a random walk, the gyro measures w."""
    F = np.array([[1.0, dt], [0.0, 1.0]])
    H = np.array([[0.0, 1.0]])
    x, P = np.zeros(2), np.diag(p0)
    for z in zs:
        x = F @ x
        P = F @ P @ F.T + np.diag([q_yaw, q_w]) * dt
        S = H @ P @ H.T + r
        K = P @ H.T / S
        x = x + (K * (z - H @ x)).ravel()
        P = (np.eye(2) - K @ H) @ P
    return x, P


@pytest.mark.parametrize("compiled", [True, False])
def test_linear_subsystem_matches_hand_written_kalman(compiled):
    # standing still (v = 0, held there): yaw and w are a linear system, where the unscented
    # transform is exact
    Q = np.diag([1e-14, 1e-14, 0.01, 1e-14, 0.05])
    P0 = np.diag([1e-12, 1e-12, 0.2, 1e-12, 0.5])
    f = PlanarUKF(Q, P0, compiled=compiled)
    rng = np.random.default_rng(2)
    dt, r = 0.05, 0.01
    zs = 0.3 + rng.normal(0, 0.1, 60)
    for z in zs:
        f.predict(dt)
        f.update_gyro(z, r)
    x, P = _kf_yaw_rate(zs, dt, 0.01, 0.05, r, [0.2, 0.5])
    np.testing.assert_allclose(f.x[[2, 4]], x, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(f.P[np.ix_([2, 4], [2, 4])], P, rtol=1e-5, atol=1e-10)


def test_transfer_closed_form():
    # straight at yaw 90 deg: +y; a quarter turn at w = pi/2 over 1 s in 1000 steps ends on
    # the circle of radius v / w
    y = planar_transfer([0.0, 0.0, math.pi / 2, 1.0, 0.0], 0.5)[0]
    np.testing.assert_allclose(y[:3], [0.0, 0.5, math.pi / 2], atol=1e-12)
    x = np.array([0.0, 0.0, 0.0, 1.0, math.pi / 2])
    for _ in range(1000):
        x = planar_transfer(x, 1e-3)[0]
    r = 1.0 / (math.pi / 2)
    np.testing.assert_allclose(x[:3], [r, r, math.pi / 2], atol=1e-6)


@pytest.mark.parametrize("compiled", [True, False])
def test_tracks_a_circle_from_exact_odometry(compiled):
    v, w, dt = 0.5, 0.4, 0.02
    f = PlanarUKF(np.diag([1e-8, 1e-8, 1e-8, 0.01, 0.01]), np.eye(5) * 1e-6,
                  initial_state=[0, 0, 0, v, w], compiled=compiled)
    T = 10.0
    for _ in range(int(round(T / dt))):
        f.predict(dt)
        f.update_odometry(v, w, np.diag([1e-6, 1e-6]))
    th = w * T
    truth = [v / w * math.sin(th), v / w * (1 - math.cos(th)), math.remainder(th, 2 * math.pi)]
    np.testing.assert_allclose(f.x[:3], truth, atol=1e-3)


@pytest.mark.parametrize("n", [5, 8])
def test_compiled_steps_match_numpy_reference(n):
    rng = np.random.default_rng(11)
    Q = np.diag(rng.uniform(1e-4, 0.1, n))
    P0 = np.diag(rng.uniform(1e-3, 1.0, n))
    a, b = PlanarUKF(Q, P0), PlanarUKF(Q, P0, compiled=False)
    for _ in range(150):
        dt = float(rng.uniform(1e-3, 0.2))
        g, v, w = rng.normal(size=3)
        R = np.diag(rng.uniform(1e-4, 0.1, 2))
        for f in (a, b):
            f.predict(dt)
            f.update_gyro(g, 1e-3)
            f.update_odometry(v, w, R)
            f.update_lateral_acceleration(v * w, 4e-4)
            f.update([0, 2], [0.1, 3.0], np.eye(2) * 0.1)
        np.testing.assert_allclose(a.x, b.x, atol=1e-8)
        np.testing.assert_allclose(a.P, b.P, atol=1e-9, rtol=1e-7)


def _calibrating_filter() -> PlanarUKF:
    Q = np.diag([1e-8, 1e-8, 1e-8, 1.0, 4.0, 1e-10, 1e-12, 1e-12])
    P0 = np.diag([1e-9, 1e-9, 1e-9, 1e-4, 1e-4, 0.02 ** 2, 0.1 ** 2, 0.02 ** 2])
    return PlanarUKF(Q, P0)


def test_gyro_bias_and_odometry_scales_converge_to_the_true_errors():
    # noise-free sensors with known errors: gyro = w + 0.012, odometry yaw rate
    # = 1.06 w + 0.008 v; the robot stands, then drives with varying speed and turn rate
    b_g, k_w, k_d = 0.012, 1.06, 0.008
    f = _calibrating_filter()
    dt = 0.02
    for k in range(int(120 / dt)):
        t = k * dt
        v = 0.0 if t < 5 else 0.3 + 0.2 * math.sin(0.5 * t)
        w = 0.0 if t < 5 else 0.6 * math.sin(0.21 * t)
        f.predict(dt)
        f.update_gyro(w + b_g, 1e-6)
        f.update_odometry(v, k_w * w + k_d * v, np.diag([1e-6, 1e-6]))
    assert f.x[5] == pytest.approx(b_g, abs=2e-4)
    assert f.x[6] == pytest.approx(k_w, abs=2e-3)
    assert f.x[7] == pytest.approx(k_d, abs=5e-4)


def test_bias_is_seen_at_standstill_and_lateral_acceleration_gives_the_rate():
    f = _calibrating_filter()
    for _ in range(200):  # 4 s still: odometry says w = 0, the gyro reads its bias
        f.predict(0.02)
        f.update_gyro(-0.02, 1e-6)
        f.update_odometry(0.0, 0.0, np.diag([1e-8, 1e-8]))
    assert f.x[5] == pytest.approx(-0.02, abs=1e-4)
    # no odometry, no gyro: v w from the accelerometer with v known gives w
    g = PlanarUKF(np.diag([1e-8, 1e-8, 1e-8, 1e-6, 0.1]), np.eye(5) * 1e-2,
                  initial_state=[0, 0, 0, 0.5, 0.0])
    for _ in range(100):
        g.predict(0.02)
        g.update([3], [0.5], [[1e-6]])
        g.update_lateral_acceleration(0.5 * 0.3, 1e-4)
    assert g.x[4] == pytest.approx(0.3, abs=1e-3)


def _random_steps(f: PlanarUKF, rng: np.random.Generator, steps: int) -> None:
    for _ in range(steps):
        f.predict(float(rng.uniform(1e-4, 1.0)))
        kind = rng.integers(4)
        scale = 10.0 ** rng.uniform(-6, 2)
        if kind == 0:
            f.update_gyro(float(rng.normal(0, 3)), scale)
        elif kind == 1:
            f.update_odometry(float(rng.normal(0, 3)), float(rng.normal(0, 3)),
                              np.diag(10.0 ** rng.uniform(-6, 2, 2)))
        elif kind == 2:
            f.update_lateral_acceleration(float(rng.normal(0, 3)), scale)
        else:
            f.update([0, 1, 2], rng.normal(0, 50, 3), np.eye(3) * scale)
        assert np.all(np.isfinite(f.x)) and np.all(np.isfinite(f.P))
        np.testing.assert_array_equal(f.P, f.P.T)
        np.linalg.cholesky(f.P)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.sampled_from([5, 8]),
       alpha=st.sampled_from([1e-3, 0.1, 1.0]))
def test_covariance_stays_symmetric_pd(seed, n, alpha):
    rng = np.random.default_rng(seed)
    f = PlanarUKF(np.diag(10.0 ** rng.uniform(-8, 0, n)), np.diag(10.0 ** rng.uniform(-9, 1, n)),
                  alpha=alpha)
    _random_steps(f, rng, 200)


def test_many_steps_default_alpha():
    f = PlanarUKF(np.diag([1e-3, 1e-3, 1e-3, 0.5, 1.0, 1e-7, 1e-10, 1e-10]),
                  np.eye(8) * 1e-3)
    _random_steps(f, np.random.default_rng(0), 3000)


def test_rejection_and_bad_inputs():
    f = PlanarUKF(np.eye(5) * 0.01, np.eye(5) * 0.01)
    x = f.x.copy()
    assert not f.update([0], [10.0], [[0.01]], rejection_threshold=3.0)
    np.testing.assert_array_equal(f.x, x)
    assert f.rejected == 1
    assert f.update([0], [0.1], [[0.01]], rejection_threshold=3.0)
    with pytest.raises(InputError, match="NaN"):
        f.update_gyro(math.nan, 1e-3)
    with pytest.raises(InputError, match="indices"):
        f.update([7], [0.0], [[1.0]])
    with pytest.raises(ConfigError, match="process_noise"):
        PlanarUKF(np.eye(6), np.eye(6))
    with pytest.raises(ConfigError, match="alpha"):
        PlanarUKF(np.eye(5), np.eye(5), alpha=0.0)
    with pytest.raises(ConfigError, match="initial_covariance"):
        PlanarUKF(np.eye(5), np.eye(4))
