"""The in-loop pose sources over a simulated drive in the table room."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.localization.amcl import AmclConfig
from depthnav.localization.sim_localizers import (
    AmclLocalizer,
    FusionLocalizer,
    WheelOdometryLocalizer,
)
from depthnav.sim import RobotSim, load_scene, rasterize_scene, robot_preset


def _drive(locs, sim, seconds=12.0, dt=0.02):
    errs = {k: [] for k in locs}
    for k in range(int(seconds / dt)):
        t = sim.t_s + dt
        sim.step(0.3, 0.25 * math.sin(0.4 * t), dt)
        t = sim.t_s
        if k % 5 == 0:
            for name, loc in locs.items():
                p = loc.pose(t)
                errs[name].append((math.hypot(p[0] - sim.pose[0], p[1] - sim.pose[1]),
                                   abs(math.remainder(p[2] - sim.pose[2], 2 * math.pi))))
    return {k: np.array(v) for k, v in errs.items()}


def test_localizers_follow_the_robot():
    scene = load_scene("table_room")
    spec = robot_preset("remedi")
    start = tuple(scene.start)
    sim = RobotSim(spec, scene, start, seed=3)
    grid = rasterize_scene(scene, 0.05, spec.laser.z_m - 0.05, spec.laser.z_m + 0.05)
    locs = {
        "odom": WheelOdometryLocalizer(sim, start),
        "ukf": FusionLocalizer(sim, start, "ukf"),
        "amcl": AmclLocalizer(sim, start, grid, AmclConfig(max_particles=800,
                                                           min_particles=200)),
    }
    e = _drive(locs, sim)
    # same ticks and formula as the simulator's odometry, integrated every 5th step instead
    # of every step: equal within the mid-point rule's error (< 1 mm over the drive)
    odo = np.asarray(sim.odom_pose)
    p = locs["odom"].pose(sim.t_s)
    c, s = math.cos(start[2]), math.sin(start[2])
    np.testing.assert_allclose(p[:2], [start[0] + c * odo[0] - s * odo[1],
                                       start[1] + s * odo[0] + c * odo[1]], atol=1e-3)
    assert e["ukf"][:, 0].max() < 0.3 and e["ukf"][:, 1].max() < math.radians(5)
    assert e["amcl"][:, 0].mean() < 0.15 and not locs["amcl"].jumps


def test_factory_plugs_into_run_navigation_shape():
    import pytest

    from depthnav.core.errors import ConfigError
    from depthnav.localization.sim_localizers import localizer_factory

    scene = load_scene("table_room")
    sim = RobotSim(robot_preset("remedi"), scene, tuple(scene.start), seed=1)
    loc = localizer_factory("amcl")(sim, tuple(scene.start))
    for k in range(100):
        sim.step(0.2, 0.1, 0.02)
        p = loc.pose((k + 1) * 0.02)
    assert math.hypot(p[0] - sim.pose[0], p[1] - sim.pose[1]) < 0.15
    # ukf_dn taps sim.step: the IMU reaches it without the caller feeding it (without the
    # gyro, odometry alone cannot tell w from k_w w and the 8-state filter diverges)
    sim = RobotSim(robot_preset("remedi"), None, (0.0, 0.0, 0.0), seed=1, noise=False)
    loc = localizer_factory("ukf_dn")(sim, (0.0, 0.0, 0.0))
    for _ in range(200):
        sim.step(0.3, 0.3, 0.02)
        p = loc.pose(sim.t_s)
    assert math.hypot(p[0] - sim.pose[0], p[1] - sim.pose[1]) < 0.03
    with pytest.raises(ConfigError, match="localizer must be one of"):
        localizer_factory("gps")


def test_depthnav_fusion_with_perfect_sensors_is_exact_and_learns_a_gyro_bias():
    from dataclasses import replace

    from depthnav.sim.robots import ImuSpec

    # noise-free simulator (open floor): exact encoders (quantised), gyro = true rate: the
    # fusion follows the true pose; then a gyro with a constant 0.02 rad/s bias and nothing
    # else: the bias state takes it up and the heading stays right
    scene = None
    start = (1.0, 2.0, 0.5)
    sim = RobotSim(robot_preset("remedi"), scene, start, seed=1, noise=False)
    locs = {"dn": FusionLocalizer(sim, start, model="depthnav"),
            "acc": FusionLocalizer(sim, start, model="depthnav", lateral_acceleration=True)}
    e = _drive(locs, sim, seconds=10.0)
    for k in locs:
        # not zero: the odometry twist is the mean over its 33 ms period (half a period
        # late) and v, w are held over each 20 ms prediction; while the robot accelerates
        # that costs millimetres and milliradians
        assert e[k][:, 0].max() < 0.03 and e[k][:, 1].max() < math.radians(0.5)
    spec = replace(robot_preset("remedi"), imu=ImuSpec(gyro_noise_density_radps_sqrt_hz=0.0,
                                                       gyro_bias_radps=0.02,
                                                       gyro_bias_walk_radps_sqrt_s=0.0),
                   odometry=replace(robot_preset("remedi").odometry, slip_per_m=0.0,
                                    slip_per_rad=0.0, wheel_radius_left_frac=0.0,
                                    wheel_radius_right_frac=0.0, track_frac=0.0))
    sim = RobotSim(spec, scene, start, seed=1, noise=True)
    loc = FusionLocalizer(sim, start, model="depthnav")
    for _ in range(100):  # 2 s at rest: odometry says "not turning", the gyro reads 0.02
        sim.step(0.0, 0.0, 0.02)
        loc.pose(sim.t_s)
    assert loc.planar is not None
    assert loc.planar.x[5] == pytest.approx(0.02, abs=2e-4)
    e = _drive({"dn": loc}, sim, seconds=10.0)
    assert e["dn"][:, 1].max() < math.radians(0.5)
    # integrating that gyro alone would be 0.2 rad off after the 10 s drive


def test_planar_noise_model_from_the_imu_spec_and_the_bias_kd_split():
    # the gyro bias's prior is the spec's start-up calibration residual (1 sigma), the gyro
    # variance the noise density at the sample interval; at a constant speed straight ahead
    # the odometry's k_d v error and the gyro bias meet in one constraint, k_d v - b = c, and
    # the filter splits c by its priors: b = -c Pb / (Pb + v^2 Pkd) (the linear-Gaussian
    # minimum of b^2 / Pb + k_d^2 / Pkd) - the bias stays put, k_d takes the error
    from dataclasses import replace

    from depthnav.sim.robots import ImuSpec

    base = robot_preset("remedi")
    imu = replace(ImuSpec(), gyro_bias_walk_radps_sqrt_s=0.0)
    e = base.odometry
    spec = replace(base, imu=imu, odometry=replace(e, slip_per_m=0.0, slip_per_rad=0.0,
                                                   track_frac=0.0))
    sim = RobotSim(spec, None, (0.0, 0.0, 0.0), seed=4)
    v, dt = 0.4, 0.02
    for _ in range(100):  # up to speed first: no speed change for the filter to see
        sim.step(v, 0.0, dt)
    loc = FusionLocalizer(sim, sim.pose, model="depthnav")
    assert loc.planar is not None
    Pb, Pkd = float(loc.planar.P[5, 5]), float(loc.planar.P[7, 7])
    assert Pb == pytest.approx(imu.gyro_bias_radps ** 2, rel=1e-9)
    for _ in range(3000):  # 60 s
        sim.step(v, 0.0, dt)
        loc.pose(sim.t_s)
    assert loc._gyro_var == pytest.approx(imu.gyro_noise_density_radps_sqrt_hz ** 2 / dt,
                                          rel=1e-6)
    # the odometry's yaw rate per m/s from the wheel radii (left +0.2 %, right -0.1 %)
    kd = (1 / (1 + e.wheel_radius_right_frac) - 1 / (1 + e.wheel_radius_left_frac)) \
        / spec.odom_track_width_m
    c = kd * v - imu.gyro_bias_radps
    b_cf = -c * Pb / (Pb + v * v * Pkd)
    x = loc.planar.x
    assert abs(x[5] - b_cf) < 5e-6  # b_cf = -1.5e-7: the prior holds (with a 1e-3 prior: -3.6e-5)
    assert x[7] == pytest.approx((c + b_cf) / v, rel=0.02)
