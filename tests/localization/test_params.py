"""robot_localization and amcl parameter files in both layouts."""

from __future__ import annotations

import math

import pytest

from depthnav.core.errors import ConfigError
from depthnav.localization.params import load_amcl_params, load_filter_params

ROS1_EKF = """
frequency: 50
sensor_timeout: 0.1
two_d_mode: true
map_frame: map
odom_frame: odom
base_link_frame: base_link
world_frame: odom
publish_tf: true
odom0: /wheel/odometry
odom0_config: [false, false, false, false, false, false,
               true,  true,  false, false, false, true,
               false, false, false]
odom0_differential: false
odom0_queue_size: 10
odom0_twist_rejection_threshold: 4.5
imu0: /imu/data
imu0_config: [false, false, false, false, false, true,
              false, false, false, false, false, true,
              true,  false, false]
imu0_relative: true
imu0_remove_gravitational_acceleration: true
imu0_angular_velocity_rejection_threshold: 0.8
imu0_linear_acceleration_rejection_threshold: 0.5
alpha: 0.001
kappa: 0
beta: 2
mystery_key: 3
"""

ROS2_TWO_NODES = """
ekf_filter_node_odom:
  ros__parameters:
    frequency: 30.0
    two_d_mode: true
    odom0: odometry/wheel
    odom0_config: [true, true, false, false, false, true, false, false, false,
                   false, false, false, false, false, false]
    process_noise_covariance: [{}]
ekf_filter_node_map:
  ros__parameters:
    frequency: 15.0
    odom1: odometry/gps
    odom1_config: [true, true, false, false, false, false, false, false, false,
                   false, false, false, false, false, false]
navsat_transform:
  ros__parameters:
    magnetic_declination_radians: 0.0
""".format(", ".join("0.1" if i % 16 == 0 else "0.0" for i in range(225)))


def test_ros1_flat(tmp_path):
    p = tmp_path / "ekf.yaml"
    p.write_text(ROS1_EKF)
    lp = load_filter_params(p, "ukf")
    c = lp.config
    assert c.filter_type == "ukf" and c.frequency_hz == 50 and c.two_d_mode
    assert c.timeout_s == 0.1
    odom, imu = c.sensors
    assert odom.name == "odom0" and odom.topic == "/wheel/odometry"
    assert [i for i, b in enumerate(odom.config) if b] == [6, 7, 11]
    assert odom.twist_rejection_threshold == 4.5
    assert imu.relative and imu.remove_gravitational_acceleration
    assert imu.twist_rejection_threshold == 0.5  # the stricter of the two
    assert lp.warnings == ["unknown parameter mystery_key ignored"]


def test_ros2_several_nodes(tmp_path):
    p = tmp_path / "dual.yaml"
    p.write_text(ROS2_TWO_NODES)
    with pytest.raises(ConfigError, match="several robot_localization nodes.*--node"):
        load_filter_params(p)
    lp = load_filter_params(p, node="ekf_filter_node_odom")
    assert lp.config.frequency_hz == 30.0 and lp.config.process_noise_covariance[16] == 0.1
    assert lp.config.sensors[0].topic == "odometry/wheel"
    with pytest.raises(ConfigError, match="node 'nope' not in"):
        load_filter_params(p, node="nope")


def test_bad_config_length(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("frequency: 30\nodom0: /odom\nodom0_config: [true, false]\n")
    with pytest.raises(ConfigError, match="odom0_config .* 15 booleans"):
        load_filter_params(p)


def test_amcl_ros1_and_nav2(tmp_path):
    r1 = tmp_path / "amcl.yaml"
    r1.write_text("""amcl:
  min_particles: 500
  max_particles: 5000
  kld_err: 0.05
  kld_z: 0.99
  odom_model_type: diff-corrected
  odom_alpha1: 2.5
  laser_model_type: likelihood_field
  laser_max_beams: 30
  laser_z_hit: 0.5
  laser_z_rand: 0.5
  laser_sigma_hit: 0.2
  laser_likelihood_max_dist: 2.0
  update_min_d: 0.2
  update_min_a: 0.05
  recovery_alpha_slow: 0.01
  recovery_alpha_fast: 0.1
  initial_pose_x: 1.0
  initial_pose_a: 0.5
  initial_cov_xx: 0.1
  odom_frame_id: odom
""")
    c = load_amcl_params(r1).config
    assert (c.max_particles, c.max_beams, c.alpha1, c.robot_model_type) == \
        (5000, 30, 2.5, "diff-corrected")
    assert c.initial_pose == (1.0, 0.0, 0.5) and c.initial_cov[0] == 0.1 and c.set_initial_pose
    n2 = tmp_path / "nav2.yaml"
    n2.write_text("""amcl:
  ros__parameters:
    alpha1: 0.2
    robot_model_type: "nav2_amcl::OmniMotionModel"
    max_beams: 60
    z_hit: 0.5
    sigma_hit: 0.2
    set_initial_pose: true
    initial_pose: {x: 2.0, y: -1.0, z: 0.0, yaw: 1.5}
bt_navigator:
  ros__parameters:
    global_frame: map
""")
    lp = load_amcl_params(n2)
    assert lp.node == "amcl" and lp.config.robot_model_type == "nav2_amcl::OmniMotionModel"
    assert lp.config.initial_pose == (2.0, -1.0, 1.5)
    n2.write_text("amcl:\n  ros__parameters:\n    max_particles: -3\n")
    with pytest.raises(ConfigError, match="max_particles"):
        load_amcl_params(n2)
    assert math.isfinite(lp.config.sigma_hit_m)


def test_robot_localization_test_layout(tmp_path):
    """The layout of robot_localization's own test files: a filter node with filter_type,
    clear_params, several odom / pose / twist / imu inputs, beside a checker node."""
    bits = ", ".join(["false"] * 6 + ["true"] * 6 + ["false"] * 3)
    p = tmp_path / "bag1.yaml"
    p.write_text(f"""# test configuration
my_test_ukf:
    ros__parameters:
        use_sim_time: true
        clear_params: true
        filter_type: "ukf"
        frequency: 30.0
        sensor_timeout: 0.1
        debug_out_file: debug.txt
        odom0: /odom_input0
        odom1: /odom_input1
        pose0: /pose_input0
        twist0: /twist_input0
        imu0: /imu_input0
        odom0_config: [{bits}]
        odom1_config: [{bits}]
        pose0_config: [true, true, true, true, true, true, false, false, false,
                       false, false, false, false, false, false]
        twist0_config: [{bits}]
        imu0_config: [{bits}]
        odom1_differential: true
        imu0_differential: true
        odom0_queue_size: 10
        alpha: 0.001
        kappa: 0.0
        beta: 2.0
my_test_pose_checker:
    ros__parameters:
        clear_params: true
        final_x: -39.7
        tolerance: "1.29"
""")
    lp = load_filter_params(p, "ukf")
    assert lp.node == "my_test_ukf" and lp.warnings == []
    names = [s.name for s in lp.config.sensors]
    assert names == ["odom0", "odom1", "pose0", "twist0", "imu0"]
    assert lp.config.sensors[1].differential and not lp.config.sensors[0].differential
    assert load_filter_params(p, "ekf").warnings == ["filter_type 'ukf' in the file; running 'ekf'"]


def test_pose_and_twist_rejection_threshold_names(tmp_path):
    bits = ", ".join(["true"] * 6 + ["false"] * 9)
    p = tmp_path / "t.yaml"
    p.write_text(f"frequency: 10\npose0: /p\npose0_config: [{bits}]\n"
                 "pose0_rejection_threshold: 2.5\ntwist0: /t\n"
                 f"twist0_config: [{bits}]\ntwist0_rejection_threshold: 1.5\n")
    pose, twist = load_filter_params(p).config.sensors
    assert pose.pose_rejection_threshold == 2.5 and twist.twist_rejection_threshold == 1.5


def test_amcl_resampling_and_tempering_keys(tmp_path):
    f = tmp_path / "amcl.yaml"
    f.write_text("""amcl:
  ros__parameters:
    max_particles: 2000
    selective_resampling: true
    resample_method: systematic
    global_temperature: 50.0
    temperature_decay: 0.9
    divergence_reset: 0.1
""")
    c = load_amcl_params(f).config
    assert (c.selective_resampling, c.resample_method, c.global_temperature,
            c.temperature_decay, c.divergence_reset) == (True, "systematic", 50.0, 0.9, 0.1)
    f.write_text("amcl:\n  max_particles: 2000\n  resample_method: stratified\n")
    with pytest.raises(ConfigError, match="resample_method"):
        load_amcl_params(f)
