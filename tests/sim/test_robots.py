"""Robot kinematics, encoders, odometry drift, IMU and collisions."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.sim import RobotSim, footprint_collisions, load_scene, parse_scene, robot_preset


def test_presets_match_the_thesis_figures():
    r = robot_preset("remedi")
    assert r.drive == "differential" and r.height_m == 1.5
    assert r.camera.mount.height_m == 1.25 and r.laser.z_m == 0.25
    fp = r.footprint_array
    assert np.ptp(fp[:, 0]) < 0.7 and np.ptp(fp[:, 1]) < 0.7 and len(fp) == 8
    s = robot_preset("skid_steer")
    assert s.drive == "skid_steer" and s.height_m == 0.5
    assert s.camera.mount.height_m == 0.45 and s.ticks_per_rev == 5760
    assert s.wheel_radius_m * 2 == pytest.approx(0.12)
    assert np.ptp(s.footprint_array, axis=0) == pytest.approx([0.35, 0.35])
    with pytest.raises(ConfigError, match="unknown robot 'tank'"):
        robot_preset("tank")


def test_acceleration_and_speed_limits():
    sim = RobotSim(robot_preset("remedi"), noise=False, pose=(0, 0, 0))
    r = sim.step(5.0, 0.0, 0.1)
    assert r.v_mps == pytest.approx(0.05)  # 0.5 m/s^2 for 0.1 s
    for _ in range(30):
        r = sim.step(5.0, 9.0, 0.1)
    assert r.v_mps == pytest.approx(0.5) and r.w_radps == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="dt"):
        sim.step(0.1, 0.0, 0.0)


def test_straight_line_closed_form_and_exact_odometry_without_noise():
    sim = RobotSim(robot_preset("remedi"), noise=False, pose=(1.0, 2.0, math.pi / 2))
    for _ in range(100):
        r = sim.step(0.5, 0.0, 0.01)
    # constant acceleration 0.5 m/s^2 for 1 s: 0.25 m along +y
    assert r.pose == pytest.approx((1.0, 2.25, math.pi / 2), abs=1e-12)
    # ticks: 0.25 m on a 0.1 m wheel = 0.3979 turns of 4096 ticks
    assert r.ticks == (math.floor(0.25 / (2 * math.pi * 0.1) * 4096),) * 2
    # odometry in the odom frame (starts at 0, 0, 0), quantised to one tick
    assert r.odom_pose[0] == pytest.approx(0.25, abs=2 * math.pi * 0.1 / 4096)
    assert r.odom_pose[1] == 0.0 and r.odom_pose[2] == 0.0


def test_circle_closed_form():
    sim = RobotSim(robot_preset("remedi"), noise=False, pose=(0, 0, 0))
    sim.v, sim.w = 0.2, 0.4  # already moving: constant radius 0.5 m
    n = 785
    for _ in range(n):  # half a turn
        r = sim.step(0.2, 0.4, math.pi / 0.4 / n)
    assert r.pose[0] == pytest.approx(0.0, abs=1e-9)
    assert r.pose[1] == pytest.approx(1.0, abs=1e-9)
    assert r.imu.gyro_z == pytest.approx(0.4) and r.imu.acc_y == pytest.approx(0.08)
    assert r.imu.acc_z == pytest.approx(9.80665)


def _square_error(name: str, seed: int) -> float:
    """Drive a 2 m square (4 sides, 4 left turns); final odometry position error, m."""
    spec = robot_preset(name)
    sim = RobotSim(spec, None, pose=(0.0, 0.0, 0.0), seed=seed)
    dt = 0.01
    for _ in range(4):
        for _ in range(int(2.0 / 0.25 / dt)):
            sim.step(0.25, 0.0, dt)
        for _ in range(int((math.pi / 2) / 0.5 / dt)):
            sim.step(0.0, 0.5, dt)
        for _ in range(50):
            sim.step(0.0, 0.0, dt)
    (x, y, _), (ox, oy, _) = sim.pose, sim.odom_pose
    return math.hypot(x - ox, y - oy)


def test_skid_steer_odometry_drifts_more_than_differential_on_a_square():
    """The thesis' finding: the four-wheel skid steer's odometry drifts faster."""
    diff = [_square_error("remedi", s) for s in range(4)]
    skid = [_square_error("skid_steer", s) for s in range(4)]
    assert min(skid) > 2 * max(diff)
    assert max(diff) < 0.25  # ~2 % of the 8 m driven


def test_encoder_noise_and_systematic_errors_are_seeded():
    a = _square_error("remedi", 1)
    b = _square_error("remedi", 1)
    c = _square_error("remedi", 2)
    assert a == b and a != c


def test_gyro_bias_drift_and_noise():
    spec = robot_preset("remedi")
    sim = RobotSim(spec, seed=3, pose=(0, 0, 0))
    g = np.array([sim.step(0.0, 0.0, 0.01).imu.gyro_z for _ in range(3000)])
    assert abs(g.mean() - spec.imu.gyro_bias_radps) < 5e-4  # bias random walk over 30 s
    hi = np.diff(g)  # white part dominates the sample-to-sample difference
    assert np.std(hi) / math.sqrt(2) == pytest.approx(spec.imu.gyro_sample_sigma_radps(0.01),
                                                       rel=0.1)


def test_collision_with_a_wall_stops_the_robot():
    scene = load_scene("table_room")
    sim = RobotSim(robot_preset("remedi"), scene, pose=(4.0, 0.0, 0.0), noise=False)
    hit = None
    for _ in range(400):
        r = sim.step(0.5, 0.0, 0.01)
        if r.collision:
            hit = r
            break
    assert hit is not None and hit.collision.parts == ("walls/wall_east",)
    # the octagon's front flat (0.33 m) touches the wall's inner face at x = 4.95
    assert 4.95 - 0.33 - 0.006 < sim.pose[0] < 4.95 - 0.33
    assert hit.v_mps == 0.0 and hit.pose == sim.pose


def test_table_top_collides_for_remedi_but_not_under_it_for_the_skid_steer():
    scene = load_scene("table_room")
    under = (2.0, 0.3, 0.0)  # table centre: between the legs, below the 0.71 m top
    assert footprint_collisions(scene, robot_preset("remedi"), under) == ("table/top",)
    assert footprint_collisions(scene, robot_preset("skid_steer"), under) == ()
    leg = scene.primitives[scene.part_names.index("table/leg_br")]
    near_leg = (leg.cx_m - 0.025 - 0.175 + 0.005, leg.cy_m, 0.0)  # 5 mm into the leg
    assert footprint_collisions(scene, robot_preset("skid_steer"), near_leg) == ("table/leg_br",)
    clear = (leg.cx_m - 0.025 - 0.175 - 0.005, leg.cy_m, 0.0)
    assert footprint_collisions(scene, robot_preset("skid_steer"), clear) == ()


def test_threshold_passable_cable_bridge_not_and_stairs_are_a_drop():
    scene = load_scene("threshold")
    spec = robot_preset("remedi")
    sim = RobotSim(spec, scene, noise=False)
    for _ in range(2000):
        r = sim.step(0.4, 0.0, 0.01)
        if r.collision:
            break
    assert r.collision is not None and r.collision.objects == ("cable_bridge",)
    assert sim.pose[0] > 3.5  # went over the 2 cm threshold
    stairs = load_scene("stairs_down")
    assert footprint_collisions(stairs, spec, (3.5, 0.0, 0.0))[-1] == "stairs/well"
    low = replace(spec, ground_clearance_m=0.0)
    assert "threshold/bump" in footprint_collisions(scene, low, (3.0, 0.0, 0.0))


def test_collision_of_a_rotated_footprint_with_a_yawed_box():
    scene = parse_scene({"objects": [{"kind": "box", "name": "b", "center": [1.0, 0.0],
                                      "size": [0.2, 0.2, 1.0], "yaw_deg": 45}]})
    spec = robot_preset("skid_steer")
    # the box's corner points at -x: reaches x = 1 - 0.1414; square rotated 45 deg reaches
    # 0.2475 ahead of its centre
    reach = 0.175 * math.sqrt(2)
    assert footprint_collisions(scene, spec, (1 - 0.1414 - reach + 0.005, 0, math.pi / 4))
    assert not footprint_collisions(scene, spec, (1 - 0.1414 - reach - 0.005, 0, math.pi / 4))
