"""The simulated IMU's statistics against its spec (Kalibr's noise model), fixed seeds.

Tolerances come from the spec and the sample counts: the standard error of a variance
estimated from ``M`` independent Gaussian terms is ``sqrt(2 / M)`` of it; the tests allow
four to five of those.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.sim import IMU_PRESETS, ImuSpec, RobotSim, imu_preset, robot_preset
from depthnav.sim.robots import STARTUP_CALIBRATION_S


def _gyro_at_rest(imu: ImuSpec, dt_s: float, n: int, seed: int) -> np.ndarray:
    spec = replace(robot_preset("remedi"), imu=imu)
    sim = RobotSim(spec, pose=(0.0, 0.0, 0.0), seed=seed)
    return np.array([sim.step(0.0, 0.0, dt_s).imu.gyro_z for _ in range(n)])


def _allan_variance(x: np.ndarray, m: int) -> tuple[float, int]:
    """Non-overlapping Allan variance of the rate samples ``x`` for clusters of ``m``
    samples, and the number of cluster differences it averages."""
    k = len(x) // m
    means = x[: k * m].reshape(k, m).mean(axis=1)
    d = np.diff(means)
    return float(0.5 * np.mean(d * d)), len(d)


def test_default_is_the_adis16448_of_euroc_start_up_calibrated():
    imu = ImuSpec()
    assert imu == imu_preset("adis16448") == robot_preset("remedi").imu
    assert imu.gyro_noise_density_radps_sqrt_hz == 1.6968e-04  # EuRoC imu0/sensor.yaml
    assert imu.gyro_bias_walk_radps_sqrt_s == 1.9393e-05
    assert imu.acc_noise_density_mps2_sqrt_hz == 2.0e-3
    # residual of a 10 s start-up mean at rest: white nd / sqrt(T), walk rw sqrt(T / 3)
    t = STARTUP_CALIBRATION_S
    want = math.sqrt((1.6968e-04 / math.sqrt(t)) ** 2 + (1.9393e-05 * math.sqrt(t / 3)) ** 2)
    assert imu.gyro_bias_radps == pytest.approx(want, rel=1e-12)
    # the former default, per sample at the localization experiment's 50 Hz
    poor = IMU_PRESETS["poor_gyro"]
    assert poor.gyro_sample_sigma_radps(0.02) == pytest.approx(0.002, rel=1e-12)
    assert poor.acc_sample_sigma_mps2(0.02) == pytest.approx(0.02, rel=1e-12)
    assert poor.gyro_bias_walk_radps_sqrt_s / imu.gyro_bias_walk_radps_sqrt_s > 25
    with pytest.raises(ConfigError, match="unknown IMU 'mpu9250'"):
        imu_preset("mpu9250")
    with pytest.raises(ConfigError, match="gyro_bias_walk_radps_sqrt_s"):
        ImuSpec(gyro_bias_walk_radps_sqrt_s=-1e-5)
    with pytest.raises(ConfigError, match="gyro_bias_radps"):
        ImuSpec(gyro_bias_radps=math.nan)


@pytest.mark.parametrize("dt_s", [0.01, 0.05])
def test_white_noise_scales_with_the_sample_interval(dt_s):
    imu = replace(ImuSpec(), gyro_bias_walk_radps_sqrt_s=0.0, gyro_bias_radps=3e-4)
    n = 20000
    g = _gyro_at_rest(imu, dt_s, n, seed=11)
    sigma = imu.gyro_noise_density_radps_sqrt_hz / math.sqrt(dt_s)
    assert np.std(g) == pytest.approx(sigma, rel=5 / math.sqrt(2 * n))
    assert abs(np.mean(g) - 3e-4) < 5 * sigma / math.sqrt(n)  # the constant bias


def test_bias_walk_variance_grows_linearly_with_time():
    # white noise off: the gyro at rest reads the bias itself; its increments over disjoint
    # windows of L s are independent N(0, rw^2 L)
    imu = replace(ImuSpec(), gyro_noise_density_radps_sqrt_hz=0.0)
    rw = imu.gyro_bias_walk_radps_sqrt_s
    dt, n = 0.1, 100_000  # 10^4 s
    g = _gyro_at_rest(imu, dt, n, seed=5)
    assert g[0] == pytest.approx(imu.gyro_bias_radps, abs=5 * rw * math.sqrt(dt))
    for window_s in (1.0, 10.0, 100.0):
        step = int(round(window_s / dt))
        inc = np.diff(g[::step])
        var = float(np.mean(inc * inc))
        assert var == pytest.approx(rw * rw * window_s, rel=4 * math.sqrt(2 / len(inc)))


def test_allan_variance_matches_the_spec():
    # white noise N and rate random walk K: AVAR(tau) = N^2 / tau + K^2 tau / 3 (IEEE 952)
    imu = ImuSpec()
    nd, rw = imu.gyro_noise_density_radps_sqrt_hz, imu.gyro_bias_walk_radps_sqrt_s
    dt, n, seeds = 0.1, 12_000, 8
    runs = [_gyro_at_rest(imu, dt, n, seed=100 + s) for s in range(seeds)]
    for tau_s, dof_factor in ((1.0, 1.0), (100.0, 0.5)):
        # the walk's cluster differences are correlated: half the terms counted
        m = int(round(tau_s / dt))
        est = [_allan_variance(x, m) for x in runs]
        avar = float(np.mean([a for a, _ in est]))
        terms = sum(k for _, k in est) * dof_factor
        want = nd * nd / tau_s + rw * rw * tau_s / 3
        assert avar == pytest.approx(want, rel=4 * math.sqrt(2 / terms))
    # at 100 s the walk dominates: 40 times the white part
    assert rw * rw * 100 / 3 > 40 * nd * nd / 100
