"""Wheel odometry against closed-form motion; calibration recovers known factors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError, InputError
from depthnav.localization.calibration import calibrate_odometry
from depthnav.localization.odometry import (
    OdometryConfig,
    WheelOdometry,
    integrate_wheel_travel,
    ticks_to_travel,
    wheel_speeds_to_travel,
)


def test_circle_of_known_radius_exact_arc():
    # b = 0.5 m, wheels travel 0.11 / 0.09 m per step -> R = b/2 (dr+dl)/(dr-dl) = 2.5 m
    cfg = OdometryConfig(track_width_m=0.5, exact_arc=True)
    dl, dr = np.full(400, 0.09), np.full(400, 0.11)
    poses = integrate_wheel_travel(dl, dr, cfg)
    R = 0.25 * (0.2 / 0.02)
    theta = np.arange(401) * 0.02 / 0.5
    np.testing.assert_allclose(poses[:, 0], R * np.sin(theta), atol=1e-9)
    np.testing.assert_allclose(poses[:, 1], R * (1 - np.cos(theta)), atol=1e-9)
    np.testing.assert_allclose(poses[:, 2], theta, atol=1e-12)


def test_circle_midpoint_error_is_third_order():
    cfg = OdometryConfig(track_width_m=0.5)
    n = 157  # a full turn is 2 pi / 0.04 = 157.08 steps
    poses = integrate_wheel_travel(np.full(n, 0.09), np.full(n, 0.11), cfg)
    th = n * 0.04
    R = 2.5
    # midpoint chord = ds instead of 2R sin(dth/2): relative error dth^2/24 per step
    expected_scale = 1 / (np.sinc(0.04 / (2 * np.pi)))
    np.testing.assert_allclose(poses[-1, 0], R * np.sin(th) * expected_scale, atol=1e-9)
    np.testing.assert_allclose(poses[-1, 1], R * (1 - np.cos(th)) * expected_scale, atol=1e-9)


def test_ticks_and_wheel_speeds():
    cfg = OdometryConfig(wheel_radius_m=0.06, ticks_per_rev=5760)
    dl, dr = ticks_to_travel([0, 5760, 11520], [0, 2880, 2880], cfg)
    np.testing.assert_allclose(dl, [2 * math.pi * 0.06] * 2)
    np.testing.assert_allclose(dr, [math.pi * 0.06, 0.0])
    dl, dr = wheel_speeds_to_travel([0.0, 1.0, 3.0], [1.0, 1.0, 3.0], [0.0, 2.0, 2.0], cfg)
    np.testing.assert_allclose(dl, [0.06, 0.06 * 4.0])
    np.testing.assert_allclose(dr, [0.06, 0.06 * 4.0])


def test_covariance_growth_straight_line_closed_form():
    k = 1e-3
    cfg = OdometryConfig(track_width_m=0.4, k_left_m=k, k_right_m=k)
    n, ds = 50, 0.02
    _, cov = integrate_wheel_travel(np.full(n, ds), np.full(n, ds), cfg, with_covariance=True)
    # yaw: each step adds (k ds + k ds) / b^2; x: each step adds (k ds + k ds) / 4
    np.testing.assert_allclose(cov[-1, 2, 2], n * 2 * k * ds / 0.16, rtol=1e-12)
    np.testing.assert_allclose(cov[-1, 0, 0], n * 2 * k * ds / 4, rtol=1e-12)
    # lateral variance: sum over steps of (distance still to go)^2 * var(dth) + per-step term
    var_dth = 2 * k * ds / 0.16
    lateral = sum(((n - i - 1) * ds + ds / 2) ** 2 * var_dth for i in range(n))
    np.testing.assert_allclose(cov[-1, 1, 1], lateral, rtol=1e-9)
    assert np.all(np.linalg.eigvalsh(cov[-1]) > 0)


def test_incremental_matches_batch():
    cfg = OdometryConfig(wheel_radius_m=0.1, ticks_per_rev=1000)
    rng = np.random.default_rng(1)
    tl = np.cumsum(rng.integers(0, 30, 100))
    tr = np.cumsum(rng.integers(0, 30, 100))
    odo = WheelOdometry(cfg)
    for i in range(100):
        odo.update_ticks(0.1 * i, int(tl[i]), int(tr[i]))
    dl, dr = ticks_to_travel(tl, tr, cfg)
    poses, cov = integrate_wheel_travel(dl, dr, cfg, with_covariance=True)
    np.testing.assert_allclose(odo.pose(), poses[-1], atol=1e-12)
    np.testing.assert_allclose(odo.covariance, cov[-1], rtol=1e-9, atol=1e-15)


def test_config_errors():
    with pytest.raises(ConfigError, match="track_width_m"):
        OdometryConfig(track_width_m=0.0)
    with pytest.raises(ConfigError, match="drive"):
        OdometryConfig(drive="tank")
    with pytest.raises(InputError, match="differ"):
        integrate_wheel_travel([0.1], [0.1, 0.2], OdometryConfig())


def _umbmark_run(sl: float, sr: float, tscale: float, b: float = 0.5):
    """Travels of two 4 m squares (CW and CCW) with a true track b * tscale; the nominal
    odometry sees the travels divided by the wheel scales."""
    bt = b * tscale
    seg: list[tuple[float, float]] = []
    for sign in (1, -1):
        for _ in range(4):
            seg += [(0.01, 0.01)] * 400
            dth = sign * (math.pi / 2) / 100
            seg += [(-dth * bt / 2, dth * bt / 2)] * 100
    tv = np.array(seg)
    truth = integrate_wheel_travel(tv[:, 0], tv[:, 1], OdometryConfig(track_width_m=bt))
    odom = integrate_wheel_travel(tv[:, 0] / sl, tv[:, 1] / sr, OdometryConfig(track_width_m=b))
    t = np.arange(len(truth)) * 0.1
    return t, odom, truth


def test_calibration_recovers_known_factors():
    t, odom, truth = _umbmark_run(1.01, 0.985, 1.04)
    cal = calibrate_odometry(t, odom, t, truth, track_width_m=0.5, segment_s=20.0)
    assert cal.left_scale == pytest.approx(1.01, abs=1e-4)
    assert cal.right_scale == pytest.approx(0.985, abs=1e-4)
    assert cal.track_scale == pytest.approx(1.04, abs=1e-4)
    assert cal.rms_after_m < 1e-3 < cal.rms_before_m


def test_calibration_refuses_a_straight_run():
    t = np.arange(100) * 0.1
    p = np.column_stack([t, np.zeros(100), np.zeros(100)])
    with pytest.raises(InputError, match="turns less"):
        calibrate_odometry(t, p, t, p, track_width_m=0.5)
