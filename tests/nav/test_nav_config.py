"""Navigation configuration: the thesis' ROS files, presets, and bad configs."""

from __future__ import annotations

import logging
import math

import pytest
import yaml

from depthnav.core.errors import ConfigError
from depthnav.nav.config import (
    list_presets,
    load_nav_config,
    load_preset,
    nav_config_from_mapping,
)

COMMON = """
obstacle_range: 2.5
raytrace_range: 3.0
footprint: [[0.28, 0.28], [0.28, -0.28], [-0.28, -0.28], [-0.28, 0.28]]
robot_radius: 0.5
inflation_radius: 0.8

obstacles:
  observation_sources: laser_scan_sensor kinect_scan
  laser_scan_sensor: {sensor_frame: laser, data_type: LaserScan, topic: scan, marking: true, clearing: true, inf_is_valid: true}
  kinect_scan: {sensor_frame: camera_link, data_type: LaserScan, topic: scan2, marking: true, clearing: true, inf_is_valid: true}
"""  # noqa: E501
GLOBAL = """
global_costmap:
  global_frame: /map_planner
  robot_base_frame: wheels_base_link
  update_frequency: 5.0
  static_map: true
  map_type: costmap
  plugins:
    - {name: static_map, type: "costmap_2d::StaticLayer"}
    - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: inflater, type: "costmap_2d::InflationLayer"}
"""
LOCAL = """
local_costmap:
  global_frame: wheels_odom
  robot_base_frame: wheels_base_link
  update_frequency: 4.0
  publish_frequency: 2.0
  static_map: false
  rolling_window: true
  width: 6.0
  height: 6.0
  resolution: 0.05
  plugins:
    - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: inflater, type: "costmap_2d::InflationLayer"}
"""
DWA = """
DWAPlannerROS:
  acc_lim_th: 0.4
  acc_lim_x: 0.1
  acc_lim_y: 0.1
  max_vel_x: 0.25
  max_vel_y: 0.1
  min_vel_y: -0.1
  min_vel_x: 0.05
  max_trans_vel: 0.25
  min_trans_vel: 0.1
  max_rot_vel: 0.5
  min_rot_vel: 0.2
  sim_time: 1.7
  sim_granularity: 0.025
  sim_period: 0.1
  goal_distance_bias: 20.0
  path_distance_bias: 40.0
  occdist_scale: 0.01
  stop_time_buffer: 0.2
  oscillation_reset_dist: 0.05
  forward_point_distance: 0.325
  scaling_speed: 0.25
  max_scaling_factor: 0.2
  vx_samples: 3
  vy_samples: 10
  vtheta_samples: 20
  xy_goal_tolerance: 0.2
  yaw_goal_tolerance: 0.17
  rot_stopped_vel: 0.01
  trans_stopped_vel: 0.01
"""
MOVE_BASE = """
base_local_planner: "dwa_local_planner/DWAPlannerROS"
base_global_planner: "global_planner/GlobalPlanner"
controller_frequency: 8.0
planner_patience: 3.0
controller_patience: 4.0
conservative_reset_dist: 2.5
recovery_behavior_enabled: true
clearing_rotation_allowed: true
planner_frequency: 1.0
GlobalPlanner: {use_dijkstra: true, lethal_cost: 253, neutral_cost: 50, cost_factor: 3.0,
                allow_unknown: true}
"""


@pytest.fixture()
def thesis_files(tmp_path):
    paths = []
    for name, text in (("move_base_params.yaml", MOVE_BASE), ("costmap_common_params.yaml",
                       COMMON), ("global_costmap_params.yaml", GLOBAL),
                       ("local_costmap_params.yaml", LOCAL),
                       ("dwa_local_planner_params.yaml", DWA)):
        p = tmp_path / name
        p.write_text(text)
        paths.append(p)
    return paths


def test_thesis_ros_files_in_their_layout(thesis_files):
    cfg = load_nav_config(*thesis_files)
    # the only warnings: the rotate recovery's TrajectoryPlannerROS limits are not set in the
    # thesis' files, so depthnav falls back to the DWA limits (ROS would use 1.0/3.2/0.4)
    src = ", ".join(str(p) for p in thesis_files)
    assert all(w.startswith(f"{src}: ") for w in cfg.warnings)  # not set in any one file
    assert [w[len(src) + 2:].split(" not set")[0] for w in cfg.warnings] == [
        "parameter TrajectoryPlannerROS/max_vel_theta",
        "parameter TrajectoryPlannerROS/acc_lim_theta",
        "parameter TrajectoryPlannerROS/min_in_place_vel_theta"]
    mb = cfg.move_base
    assert (mb.controller_frequency_hz, mb.planner_frequency_hz) == (8.0, 1.0)
    assert (mb.planner_patience_s, mb.controller_patience_s) == (3.0, 4.0)
    assert [r.name for r in mb.recovery_behaviors] == [
        "conservative_reset", "rotate_recovery", "aggressive_reset", "rotate_recovery"]
    assert mb.recovery_behaviors[0].reset_distance_m == 2.5
    # aggressive reset: 4 x circumscribed radius of the padded (0.01 m) footprint
    assert mb.recovery_behaviors[2].reset_distance_m == pytest.approx(4 * math.hypot(0.29, 0.29))
    d = cfg.local_planner
    assert (d.max_vel_trans_mps, d.min_vel_trans_mps) == (0.25, 0.1)   # old names
    assert (d.max_vel_theta_radps, d.min_vel_theta_radps) == (0.5, 0.2)
    assert d.acc_lim_theta_radps2 == 0.4 and d.vth_samples == 20 and d.vx_samples == 3
    assert d.sim_period_s == pytest.approx(1 / 8.0)  # from controller_frequency, not sim_period
    assert d.theta_stopped_vel_radps == 0.01
    assert not d.holonomic
    for cm in (cfg.global_costmap, cfg.local_costmap):
        assert cm.inflation_radius_m == 0.8
        assert [s.topic for s in cm.sources] == ["scan", "scan2"]
        assert all(s.inf_is_valid and s.clearing and s.marking for s in cm.sources)
        assert cm.sources[0].obstacle_range_m == 2.5 and cm.sources[0].raytrace_range_m == 3.0
        assert cm.footprint == ((0.28, 0.28), (0.28, -0.28), (-0.28, -0.28), (-0.28, 0.28))
    assert [p.kind for p in cfg.global_costmap.plugins] == ["static", "obstacle", "inflation"]
    assert cfg.global_costmap.global_frame == "map_planner"
    lc = cfg.local_costmap
    assert lc.rolling_window and (lc.width_m, lc.height_m, lc.resolution_m) == (6.0, 6.0, 0.05)
    assert lc.update_frequency_hz == 4.0
    assert cfg.global_planner == {"use_dijkstra": True, "lethal_cost": 253,
                                  "neutral_cost": 50, "cost_factor": 3.0,
                                  "allow_unknown": True}


def test_remedi_preset_equals_the_thesis_files(thesis_files):
    assert set(list_presets()) >= {"remedi", "skid_steer"}
    pre = load_preset("remedi")
    files = load_nav_config(*thesis_files)
    assert pre.local_planner == files.local_planner
    assert pre.move_base == files.move_base
    assert pre.local_costmap.sources == files.local_costmap.sources
    assert pre.global_planner["lethal_cost"] == 253
    sk = load_preset("skid_steer")
    assert [s.topic for s in sk.local_costmap.sources] == ["scan2"]
    assert sk.local_costmap.width_m == 4.0


def test_unknown_keys_are_warnings_naming_them(caplog):
    tree = yaml.safe_load(MOVE_BASE + DWA)
    tree["DWAPlannerROS"]["max_vel_z"] = 1.0
    tree["local_costmap"] = {"rolling_window": True, "fancy_option": 3}
    with caplog.at_level(logging.WARNING):
        cfg = nav_config_from_mapping(tree, source="nav.yaml")
    assert "nav.yaml: unknown parameter DWAPlannerROS/max_vel_z ignored" in cfg.warnings
    assert "nav.yaml: unknown parameter local_costmap/fancy_option ignored" in cfg.warnings
    assert "nav.yaml: unknown parameter DWAPlannerROS/max_vel_z ignored" in caplog.text


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"base_global_planner": "carrot_planner/CarrotPlanner"},
         "unknown base_global_planner 'carrot_planner/CarrotPlanner'"),
        ({"base_local_planner": "teb_local_planner/TebLocalPlannerROS"},
         "unknown base_local_planner"),
        ({"costmap_common": {"inflation_radius": -0.5}},
         r"global_costmap/inflation_radius in nav.yaml must be in \[0, inf\] m, got -0.5"),
        ({"costmap_common": {"footprint": [[0.2, 0.2], [0.2, -0.2]]}},
         "footprint must have at least 3 points"),
        ({"costmap_common": {"footprint": [], "robot_radius": 0.0}},
         "robot_radius must be > 0"),
        ({"controller_frequency": "fast"},
         "controller_frequency in nav.yaml must be a number"),
        ({"DWAPlannerROS": {"vx_samples": 2.5}},
         "DWAPlannerROS/vx_samples in nav.yaml must be an integer"),
        ({"DWAPlannerROS": {"vtheta_samples": 0}},
         r"DWAPlannerROS/vtheta_samples in nav.yaml must be in \[1, inf\], got 0"),
        ({"DWAPlannerROS": {"latch_xy_goal_tolerance": "yes"}}, "must be true or false"),
        ({"DWAPlannerROS": {"use_dwa": False}}, "use_dwa: false"),
        ({"DWAPlannerROS": {"sim_time": -1.0}},
         r"DWAPlannerROS/sim_time in nav.yaml must be in \[0, inf\] s, got -1.0"),
        ({"GlobalPlanner": {"lethal_cost": 300}},
         r"lethal_cost in nav.yaml must be in \[1, 255\], got 300"),
        ({"local_costmap": {"plugins": [{"name": "x", "type": "costmap_2d::Nope"}]}},
         "unknown layer type 'costmap_2d::Nope'"),
        ({"recovery_behaviors": [{"name": "r", "type": "foo/Bar"}]}, "unknown type 'foo/Bar'"),
    ],
)
def test_bad_configs_are_config_errors(patch, match):
    tree = yaml.safe_load(MOVE_BASE)
    tree.update(patch)
    with pytest.raises(ConfigError, match=match) as err:
        nav_config_from_mapping(tree, source="nav.yaml")
    assert "nav.yaml" in str(err.value)  # every error names the file


def test_unknown_preset_lists_known():
    with pytest.raises(ConfigError, match="known: remedi"):
        load_preset("r2d2")


def test_direct_construction_is_validated():
    from depthnav.nav.config import MoveBaseParams, RecoverySpec

    with pytest.raises(ConfigError, match="controller_patience_s must be >= 0"):
        MoveBaseParams(controller_patience_s=-1.0)
    with pytest.raises(ConfigError, match="controller_frequency must be > 0"):
        MoveBaseParams(controller_frequency_hz=0.0)
    with pytest.raises(ConfigError, match="unknown type 'x/Y'"):
        RecoverySpec("r", "x/Y")
    with pytest.raises(ConfigError, match="reset_distance must be >= 0"):
        RecoverySpec("r", "clear_costmap_recovery/ClearCostmapRecovery", -1.0)


def test_planner_keys_without_effect_warn_naming_them():
    """issue 9: global_planner keys depthnav does not use were dropped silently."""
    cfg = nav_config_from_mapping({
        "base_global_planner": "global_planner/GlobalPlanner",
        "GlobalPlanner": {"planner_window_x": 1.0, "outline_map": True,
                          "visualize_potential": False, "use_dijkstra": True}}, source="nav.yaml")
    for key in ("planner_window_x", "outline_map", "visualize_potential"):
        assert (f"nav.yaml: parameter GlobalPlanner/{key} has no effect in depthnav; ignored"
                in cfg.warnings)
    assert not any("use_dijkstra" in w for w in cfg.warnings)
