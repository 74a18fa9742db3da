"""EKF / UKF: a linear case against a hand-written Kalman filter; covariance stays PD."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import ConfigError, InputError
from depthnav.localization.fusion import FilterConfig, FusionFilter, Measurement, SensorConfig
from depthnav.localization.kalman import EKF, STATE_SIZE, UKF, transfer


def _kf_reference(zs, dt, q, r, p0):
    """Textbook linear KF for (x, vx, ax) with constant acceleration."""
    F = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
    H = np.array([[1.0, 0.0, 0.0]])
    x, P = np.zeros(3), np.diag(p0)
    for z in zs:
        x = F @ x
        P = F @ P @ F.T + np.diag(q) * dt
        S = H @ P @ H.T + r
        K = P @ H.T / S
        x = x + (K * (z - H @ x)).ravel()
        P = (np.eye(3) - K @ H) @ P
    return x, P


@pytest.mark.parametrize("cls", [EKF, UKF])
def test_linear_case_matches_closed_form_kalman(cls):
    q = np.full(STATE_SIZE, 1e-14)
    q[[0, 6, 12]] = [0.01, 0.02, 0.05]
    p0 = np.full(STATE_SIZE, 1e-12)
    p0[[0, 6, 12]] = [1.0, 0.5, 0.1]
    f = cls(np.diag(q), np.diag(p0), two_d_mode=True)
    rng = np.random.default_rng(3)
    dt, r = 0.1, 0.04
    zs = 0.5 * np.arange(1, 80) * dt + rng.normal(0, 0.2, 79)
    for z in zs:
        f.predict(dt)
        f.update([0], [z], [[r]])
    x, P = _kf_reference(zs, dt, q[[0, 6, 12]], r, p0[[0, 6, 12]])
    np.testing.assert_allclose(f.x[[0, 6, 12]], x, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(f.P[np.ix_([0, 6, 12], [0, 6, 12])], P, rtol=1e-5, atol=1e-10)


def test_transfer_closed_form_turn():
    # body velocity 1 m/s forward, yaw 90 deg: moves +y in the world
    x = np.zeros(STATE_SIZE)
    x[5], x[6], x[11] = math.pi / 2, 1.0, 0.2
    y = transfer(x, 0.5)[0]
    np.testing.assert_allclose(y[[0, 1, 5]], [0.0, 0.5, math.pi / 2 + 0.1], atol=1e-12)


def _random_walk(f, rng, steps):
    for _ in range(steps):
        f.predict(float(rng.uniform(1e-4, 1.0)))
        k = int(rng.integers(1, 7))
        idx = np.sort(rng.choice(STATE_SIZE, size=k, replace=False))
        z = rng.normal(0, 10.0 ** rng.uniform(-3, 3), k)
        A = rng.normal(0, 1, (k, k))
        R = (A @ A.T) * 10.0 ** rng.uniform(-12, 2)
        f.update(idx, z, R, rejection_threshold=math.inf if rng.random() < 0.7 else 3.0)
        assert np.all(np.isfinite(f.x)) and np.all(np.isfinite(f.P))
        np.testing.assert_array_equal(f.P, f.P.T)
        np.linalg.cholesky(f.P)  # raises if not positive definite


@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1), ukf=st.booleans(), two_d=st.booleans())
def test_covariance_stays_symmetric_pd(seed, ukf, two_d):
    f = UKF(two_d_mode=two_d) if ukf else EKF(two_d_mode=two_d)  # alpha 1e-3 (defaults)
    _random_walk(f, np.random.default_rng(seed), 80)


def test_many_steps_ukf_default_alpha():
    f = UKF()
    _random_walk(f, np.random.default_rng(11), 3000)


def test_rejection_threshold_mahalanobis():
    f = EKF(initial_covariance=np.eye(STATE_SIZE))
    # innovation 3, S = 1 + 1 = 2 -> d^2 = 4.5; threshold 2 (d^2 4) rejects, 2.2 accepts
    assert not f.update([0], [3.0], [[1.0]], rejection_threshold=2.0)
    assert f.x[0] == 0.0
    assert f.update([0], [3.0], [[1.0]], rejection_threshold=2.2)
    assert f.x[0] == pytest.approx(1.5)


def test_bad_inputs():
    with pytest.raises(InputError, match="NaN"):
        EKF().update([0], [float("nan")], [[1.0]])
    with pytest.raises(ConfigError, match="alpha"):
        UKF(alpha=0.0)
    with pytest.raises(ConfigError, match="15 booleans"):
        SensorConfig("odom0", "/odom", (True,) * 3)


def test_fusion_differential_odometry_gives_velocity():
    cfg_bits = tuple(i in (0, 1, 5) for i in range(15))
    cfg = FilterConfig(filter_type="ukf", frequency_hz=10.0, two_d_mode=True,
                       sensors=(SensorConfig("odom0", "/odom", cfg_bits, differential=True),))
    ff = FusionFilter(cfg)
    cov = np.eye(6) * 1e-4
    outs = []
    ms = [Measurement.from_odometry(0.1 * i, "odom0", [0.05 * i, 0, 0], [0, 0, 0, 1],
                                    [0, 0, 0], [0, 0, 0], cov, cov) for i in range(60)]
    outs = list(ff.run(ms))
    # 0.5 m/s forward: the filter's body velocity converges there and x follows
    assert outs[-1].state[6] == pytest.approx(0.5, abs=0.02)
    # x lags the truth (the velocity starts at 0 with initial covariance 1e-9) but follows
    assert 0.7 * 2.95 < outs[-1].state[0] < 2.95


@pytest.mark.parametrize("cls", [EKF, UKF])
@pytest.mark.parametrize("two_d", [False, True])
def test_compiled_steps_match_numpy_reference(cls, two_d):
    """A well-observed run (pose and twist fused every step, random extra entries): the
    compiled steps equal the NumPy reference."""
    a, b = cls(two_d_mode=two_d), cls(two_d_mode=two_d, compiled=False)
    rng = np.random.default_rng(17)
    truth = np.zeros(STATE_SIZE)
    for _ in range(300):
        dt = float(rng.uniform(1e-3, 0.1))
        a.predict(dt)
        b.predict(dt)
        extra = rng.choice(np.arange(12, 15), size=int(rng.integers(0, 3)), replace=False)
        idx = np.sort(np.concatenate([np.arange(12), extra]))
        z = truth[idx] + rng.normal(0, 0.1, idx.size)
        A = rng.normal(0, 1, (idx.size, idx.size))
        R = A @ A.T * 1e-3 + np.eye(idx.size) * 1e-2
        thr = 3.0 if rng.random() < 0.3 else math.inf
        assert a.update(idx, z, R, thr) == b.update(idx, z, R, thr)
        np.testing.assert_allclose(a.x, b.x, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(a.P, b.P, rtol=1e-6, atol=1e-9)


def test_reference_path_stays_pd():
    f = UKF(compiled=False)
    _random_walk(f, np.random.default_rng(5), 500)
