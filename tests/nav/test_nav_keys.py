"""The navigation reader's key tables (issue 9: one ROS-parameter reader, key tables as data).

One case per ROS parameter: the key set in a move_base tree lands, with its value, in the
field a hand-written accessor names (independent of the tables); a check that every row of
every table has its case; one bad value per type, each error naming the file, the key, the
value and the range; unknown and no-effect keys warn with the file and the key.
"""

from __future__ import annotations

import copy
import math

import pytest
import yaml

from depthnav.core.errors import ConfigError
from depthnav.nav import config as nc
from depthnav.nav.config import load_nav_config, nav_config_from_mapping

_LOCAL_PLUGINS = [{"name": "static_layer", "type": "costmap_2d::StaticLayer"},
                  {"name": "obstacles", "type": "costmap_2d::ObstacleLayer"},
                  {"name": "inflater", "type": "costmap_2d::InflationLayer"}]


def _base() -> dict:
    # local costmap: hydro layout (plugins, one source); global: pre-hydro (no plugins)
    return {
        "base_global_planner": "global_planner/GlobalPlanner",
        "DWAPlannerROS": {},
        "local_costmap": {"plugins": copy.deepcopy(_LOCAL_PLUGINS),
                          "obstacles": {"observation_sources": "scan",
                                        "scan": {"data_type": "LaserScan"}}},
        "global_costmap": {},
    }


def _at(path):
    """``cfg -> cfg.a.b[0].c`` for the path "a.b.0.c" (written by hand per case)."""
    def get(cfg):
        obj = cfg
        for part in path.split("."):
            obj = obj[int(part)] if part.isdigit() else (
                obj[part] if isinstance(obj, dict) else getattr(obj, part))
        return obj
    return get


def _no_warning_about(key):
    return lambda cfg: any(f"/{key}" in w or f" {key} " in w for w in cfg.warnings)


LP, LC, GC, MB = "local_planner.", "local_costmap.", "global_costmap.", "move_base."
S0 = "local_costmap.sources.0."
DWA, LCM, OBS, SRC = ("DWAPlannerROS",), ("local_costmap",), ("local_costmap", "obstacles"), \
    ("local_costmap", "obstacles", "scan")

# (table, {path: value, ...} (the first key is the one under test), accessor, expected)
CASES = [
    # move_base (listing C.5)
    ("MOVE_BASE_KEYS", {("base_global_planner",): "navfn/NavfnROS"},
     _at(MB + "base_global_planner"), "navfn/NavfnROS"),
    ("MOVE_BASE_KEYS", {("base_local_planner",): "dwa_local_planner/DWAPlannerROS"},
     _at(MB + "base_local_planner"), "dwa_local_planner/DWAPlannerROS"),
    ("MOVE_BASE_KEYS", {("recovery_behavior_enabled",): False},
     _at(MB + "recovery_behavior_enabled"), False),
    ("MOVE_BASE_KEYS", {("clearing_rotation_allowed",): False},
     lambda c: [r.name for r in c.move_base.recovery_behaviors],
     ["conservative_reset", "aggressive_reset"]),
    ("MOVE_BASE_KEYS", {("max_planning_retries",): 3}, _at(MB + "max_planning_retries"), 3),
    ("MOVE_BASE_KEYS", {("controller_frequency",): 10}, _at(LP + "sim_period_s"), 0.1),
    ("MOVE_BASE_KEYS", {("planner_frequency",): 2.0}, _at(MB + "planner_frequency_hz"), 2.0),
    ("MOVE_BASE_KEYS", {("planner_patience",): 6.0}, _at(MB + "planner_patience_s"), 6.0),
    ("MOVE_BASE_KEYS", {("controller_patience",): 7.0}, _at(MB + "controller_patience_s"), 7.0),
    ("MOVE_BASE_KEYS", {("conservative_reset_dist",): 1.5},
     _at(MB + "recovery_behaviors.0.reset_distance_m"), 1.5),
    ("MOVE_BASE_KEYS", {("oscillation_timeout",): 9.0}, _at(MB + "oscillation_timeout_s"), 9.0),
    ("MOVE_BASE_KEYS", {("oscillation_distance",): 0.7},
     _at(MB + "oscillation_distance_m"), 0.7),
    # DWAPlannerROS (listing C.3); old names beside the current ones
    ("DWA_KEYS", {(*DWA, "max_vel_x"): 0.4}, _at(LP + "max_vel_x_mps"), 0.4),
    ("DWA_KEYS", {(*DWA, "min_vel_x"): 0.02}, _at(LP + "min_vel_x_mps"), 0.02),
    ("DWA_KEYS", {(*DWA, "max_vel_y"): 0.2}, _at(LP + "max_vel_y_mps"), 0.2),
    ("DWA_KEYS", {(*DWA, "min_vel_y"): -0.2}, _at(LP + "min_vel_y_mps"), -0.2),
    ("DWA_KEYS", {(*DWA, "max_vel_trans"): 0.45, (*DWA, "max_trans_vel"): 0.44},
     _at(LP + "max_vel_trans_mps"), 0.45),
    ("DWA_KEYS", {(*DWA, "max_trans_vel"): 0.44}, _at(LP + "max_vel_trans_mps"), 0.44),
    ("DWA_KEYS", {(*DWA, "min_vel_trans"): 0.05}, _at(LP + "min_vel_trans_mps"), 0.05),
    ("DWA_KEYS", {(*DWA, "min_trans_vel"): 0.06}, _at(LP + "min_vel_trans_mps"), 0.06),
    ("DWA_KEYS", {(*DWA, "max_vel_theta"): 0.8}, _at(LP + "max_vel_theta_radps"), 0.8),
    ("DWA_KEYS", {(*DWA, "max_rot_vel"): 0.7, (*DWA, "max_vel_theta"): 0.8},
     _at(LP + "max_vel_theta_radps"), 0.8),
    ("DWA_KEYS", {(*DWA, "min_vel_theta"): 0.3}, _at(LP + "min_vel_theta_radps"), 0.3),
    ("DWA_KEYS", {(*DWA, "min_rot_vel"): 0.25}, _at(LP + "min_vel_theta_radps"), 0.25),
    ("DWA_KEYS", {(*DWA, "acc_lim_x"): 1.1}, _at(LP + "acc_lim_x_mps2"), 1.1),
    ("DWA_KEYS", {(*DWA, "acc_lim_y"): 1.2}, _at(LP + "acc_lim_y_mps2"), 1.2),
    ("DWA_KEYS", {(*DWA, "acc_lim_theta"): 1.3}, _at(LP + "acc_lim_theta_radps2"), 1.3),
    ("DWA_KEYS", {(*DWA, "acc_lim_th"): 1.4}, _at(LP + "acc_lim_theta_radps2"), 1.4),
    ("DWA_KEYS", {(*DWA, "sim_time"): 2.0}, _at(LP + "sim_time_s"), 2.0),
    ("DWA_KEYS", {(*DWA, "sim_granularity"): 0.03}, _at(LP + "sim_granularity_m"), 0.03),
    ("DWA_KEYS", {(*DWA, "angular_sim_granularity"): 0.15},
     _at(LP + "angular_sim_granularity_rad"), 0.15),
    ("DWA_KEYS", {(*DWA, "vx_samples"): 5}, _at(LP + "vx_samples"), 5),
    ("DWA_KEYS", {(*DWA, "vy_samples"): 6.0}, _at(LP + "vy_samples"), 6),  # 6.0: an int
    ("DWA_KEYS", {(*DWA, "vth_samples"): 7}, _at(LP + "vth_samples"), 7),
    ("DWA_KEYS", {(*DWA, "vtheta_samples"): 8}, _at(LP + "vth_samples"), 8),
    ("DWA_KEYS", {(*DWA, "path_distance_bias"): 33.0}, _at(LP + "path_distance_bias"), 33.0),
    ("DWA_KEYS", {(*DWA, "goal_distance_bias"): 25.0}, _at(LP + "goal_distance_bias"), 25.0),
    ("DWA_KEYS", {(*DWA, "occdist_scale"): 0.02}, _at(LP + "occdist_scale"), 0.02),
    ("DWA_KEYS", {(*DWA, "twirling_scale"): 0.5}, _at(LP + "twirling_scale"), 0.5),
    ("DWA_KEYS", {(*DWA, "forward_point_distance"): 0.4},
     _at(LP + "forward_point_distance_m"), 0.4),
    ("DWA_KEYS", {(*DWA, "stop_time_buffer"): 0.3}, _at(LP + "stop_time_buffer_s"), 0.3),
    ("DWA_KEYS", {(*DWA, "scaling_speed"): 0.3}, _at(LP + "scaling_speed_mps"), 0.3),
    ("DWA_KEYS", {(*DWA, "max_scaling_factor"): 0.3}, _at(LP + "max_scaling_factor"), 0.3),
    ("DWA_KEYS", {(*DWA, "oscillation_reset_dist"): 0.06},
     _at(LP + "oscillation_reset_dist_m"), 0.06),
    ("DWA_KEYS", {(*DWA, "oscillation_reset_angle"): 0.25},
     _at(LP + "oscillation_reset_angle_rad"), 0.25),
    ("DWA_KEYS", {(*DWA, "xy_goal_tolerance"): 0.15}, _at(LP + "xy_goal_tolerance_m"), 0.15),
    ("DWA_KEYS", {(*DWA, "yaw_goal_tolerance"): 0.1}, _at(LP + "yaw_goal_tolerance_rad"), 0.1),
    ("DWA_KEYS", {(*DWA, "latch_xy_goal_tolerance"): True},
     _at(LP + "latch_xy_goal_tolerance"), True),
    ("DWA_KEYS", {(*DWA, "trans_stopped_vel"): 0.02}, _at(LP + "trans_stopped_vel_mps"), 0.02),
    ("DWA_KEYS", {(*DWA, "theta_stopped_vel"): 0.03},
     _at(LP + "theta_stopped_vel_radps"), 0.03),
    ("DWA_KEYS", {(*DWA, "rot_stopped_vel"): 0.04}, _at(LP + "theta_stopped_vel_radps"), 0.04),
    ("DWA_KEYS", {(*DWA, "prune_plan"): False}, _at(LP + "prune_plan"), False),
    ("DWA_KEYS", {(*DWA, "discretize_by_time"): True}, _at(LP + "discretize_by_time"), True),
    ("DWA_KEYS", {(*DWA, "holonomic_robot"): True}, _at(LP + "holonomic"), True),
    # sim_period is derived from controller_frequency (default 20 Hz), as DWAPlannerROS does
    ("DWA_KEYS", {(*DWA, "sim_period"): 0.2}, _at(LP + "sim_period_s"), 0.05),
    ("DWA_KEYS", {(*DWA, "use_dwa"): True}, _no_warning_about("use_dwa"), False),
    # costmap top level (C.6-C.8)
    ("COSTMAP_KEYS", {(*LCM, "global_frame"): "/odom"}, _at(LC + "global_frame"), "odom"),
    ("COSTMAP_KEYS", {(*LCM, "robot_base_frame"): "base_footprint"},
     _at(LC + "robot_base_frame"), "base_footprint"),
    ("COSTMAP_KEYS", {(*LCM, "update_frequency"): 3}, _at(LC + "update_frequency_hz"), 3.0),
    ("COSTMAP_KEYS", {(*LCM, "publish_frequency"): 1.0}, _at(LC + "publish_frequency_hz"), 1.0),
    ("COSTMAP_KEYS", {(*LCM, "rolling_window"): True}, _at(LC + "rolling_window"), True),
    ("COSTMAP_KEYS", {(*LCM, "width"): 4.0}, _at(LC + "width_m"), 4.0),
    ("COSTMAP_KEYS", {(*LCM, "height"): 5.0}, _at(LC + "height_m"), 5.0),
    ("COSTMAP_KEYS", {(*LCM, "resolution"): 0.1}, _at(LC + "resolution_m"), 0.1),
    ("COSTMAP_KEYS", {(*LCM, "origin_x"): -1.0}, _at(LC + "origin_x_m"), -1.0),
    ("COSTMAP_KEYS", {(*LCM, "origin_y"): 2.0}, _at(LC + "origin_y_m"), 2.0),
    ("COSTMAP_KEYS", {(*LCM, "robot_radius"): 0.3}, _at(LC + "robot_radius_m"), 0.3),
    ("COSTMAP_KEYS", {(*LCM, "footprint_padding"): 0.02}, _at(LC + "footprint_padding_m"), 0.02),
    ("COSTMAP_KEYS", {(*LCM, "transform_tolerance"): 0.5},
     _at(LC + "transform_tolerance_s"), 0.5),
    ("COSTMAP_KEYS", {(*LCM, "inflation_radius"): 0.9}, _at(LC + "inflation_radius_m"), 0.9),
    ("COSTMAP_KEYS", {(*LCM, "cost_scaling_factor"): 5.0}, _at(LC + "cost_scaling_factor"), 5.0),
    ("COSTMAP_KEYS", {(*LCM, "obstacle_range"): 2.0}, _at(S0 + "obstacle_range_m"), 2.0),
    ("COSTMAP_KEYS", {(*LCM, "raytrace_range"): 2.8}, _at(S0 + "raytrace_range_m"), 2.8),
    ("COSTMAP_KEYS", {(*LCM, "max_obstacle_height"): 1.5},
     _at(S0 + "max_obstacle_height_m"), 1.5),
    ("COSTMAP_KEYS", {(*LCM, "min_obstacle_height"): 0.1},
     _at(S0 + "min_obstacle_height_m"), 0.1),
    ("COSTMAP_KEYS", {(*LCM, "track_unknown_space"): True}, _at(LC + "track_unknown_space"), True),
    # pre-hydro layout (no plugins): sources named at the costmap level, static_map, map_type
    ("COSTMAP_KEYS", {("global_costmap", "observation_sources"): "laser",
                      ("global_costmap", "laser"): {"topic": "base_scan"}},
     _at(GC + "sources.0.topic"), "base_scan"),
    ("COSTMAP_KEYS", {("global_costmap", "static_map"): True},
     lambda c: [p.kind for p in c.global_costmap.plugins], ["static", "obstacle", "inflation"]),
    ("COSTMAP_KEYS", {("global_costmap", "map_type"): "voxel"},
     lambda c: any("global_costmap/map_type: voxel has no effect" in w for w in c.warnings),
     True),
    # plugin namespaces
    ("PLUGIN_KEYS", {(*LCM, "inflater", "enabled"): True}, _no_warning_about("enabled"), False),
    ("INFLATION_KEYS", {(*LCM, "inflater", "enabled"): True}, _no_warning_about("enabled"),
     False),
    ("INFLATION_KEYS", {(*LCM, "inflater", "inflation_radius"): 0.7},
     _at(LC + "inflation_radius_m"), 0.7),
    ("INFLATION_KEYS", {(*LCM, "inflater", "cost_scaling_factor"): 3.0},
     _at(LC + "cost_scaling_factor"), 3.0),
    ("INFLATION_KEYS", {(*LCM, "inflater", "inflate_unknown"): True},
     _at(LC + "inflate_unknown"), True),
    ("STATIC_KEYS", {(*LCM, "static_layer", "enabled"): True}, _no_warning_about("enabled"),
     False),
    ("STATIC_KEYS", {(*LCM, "static_layer", "lethal_cost_threshold"): 90},
     _at(LC + "lethal_cost_threshold"), 90),
    ("STATIC_KEYS", {(*LCM, "static_layer", "unknown_cost_value"): 255},
     _at(LC + "unknown_cost_value"), 255),
    ("STATIC_KEYS", {(*LCM, "static_layer", "trinary_costmap"): False},
     _at(LC + "trinary_costmap"), False),
    ("STATIC_KEYS", {(*LCM, "static_layer", "track_unknown_space"): False},
     _at(LC + "track_unknown_static"), False),
    ("OBSTACLE_KEYS", {(*OBS, "enabled"): True}, _no_warning_about("enabled"), False),
    ("OBSTACLE_KEYS", {(*OBS, "track_unknown_space"): True},
     _at(LC + "track_unknown_space"), True),
    ("OBSTACLE_KEYS", {(*OBS, "observation_sources"): "scan"}, _at(S0 + "name"), "scan"),
    # the layer's ranges override the costmap's for its sources
    ("OBSTACLE_KEYS", {(*OBS, "obstacle_range"): 1.8, (*LCM, "obstacle_range"): 2.0},
     _at(S0 + "obstacle_range_m"), 1.8),
    ("OBSTACLE_KEYS", {(*OBS, "raytrace_range"): 2.2}, _at(S0 + "raytrace_range_m"), 2.2),
    ("OBSTACLE_KEYS", {(*OBS, "max_obstacle_height"): 1.2},
     _at(S0 + "max_obstacle_height_m"), 1.2),
    # an observation source
    ("SOURCE_KEYS", {(*SRC, "data_type"): "PointCloud2"}, _at(S0 + "data_type"), "PointCloud2"),
    ("SOURCE_KEYS", {(*SRC, "topic"): "points"}, _at(S0 + "topic"), "points"),
    ("SOURCE_KEYS", {(*SRC, "sensor_frame"): "cam"}, _at(S0 + "sensor_frame"), "cam"),
    ("SOURCE_KEYS", {(*SRC, "marking"): False}, _at(S0 + "marking"), False),
    ("SOURCE_KEYS", {(*SRC, "clearing"): True}, _at(S0 + "clearing"), True),
    ("SOURCE_KEYS", {(*SRC, "inf_is_valid"): True}, _at(S0 + "inf_is_valid"), True),
    ("SOURCE_KEYS", {(*SRC, "obstacle_range"): 1.7, (*OBS, "obstacle_range"): 1.8},
     _at(S0 + "obstacle_range_m"), 1.7),
    ("SOURCE_KEYS", {(*SRC, "raytrace_range"): 2.1}, _at(S0 + "raytrace_range_m"), 2.1),
    ("SOURCE_KEYS", {(*SRC, "min_obstacle_height"): 0.05},
     _at(S0 + "min_obstacle_height_m"), 0.05),
    ("SOURCE_KEYS", {(*SRC, "max_obstacle_height"): 1.1}, _at(S0 + "max_obstacle_height_m"), 1.1),
    ("SOURCE_KEYS", {(*SRC, "expected_update_rate"): 0.4},
     _at(S0 + "expected_update_rate_s"), 0.4),
    ("SOURCE_KEYS", {(*SRC, "observation_persistence"): 0.6},
     _at(S0 + "observation_persistence_s"), 0.6),
    # global planners (the dict keeps the ROS names)
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "use_quadratic"): False},
     _at("global_planner.use_quadratic"), False),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "use_dijkstra"): False},
     _at("global_planner.use_dijkstra"), False),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "use_grid_path"): True},
     _at("global_planner.use_grid_path"), True),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "allow_unknown"): False},
     _at("global_planner.allow_unknown"), False),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "default_tolerance"): 0.5},
     _at("global_planner.default_tolerance"), 0.5),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "lethal_cost"): 200},
     _at("global_planner.lethal_cost"), 200),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "neutral_cost"): 40},
     _at("global_planner.neutral_cost"), 40),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "cost_factor"): 2.0},
     _at("global_planner.cost_factor"), 2.0),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "orientation_mode"): 1},
     _at("global_planner.orientation_mode"), 1),
    ("PLANNER_KEYS.GlobalPlanner", {("GlobalPlanner", "orientation_window_size"): 2},
     _at("global_planner.orientation_window_size"), 2),
    ("PLANNER_KEYS.NavfnROS", {("NavfnROS", "allow_unknown"): False,
                               ("base_global_planner",): "navfn/NavfnROS"},
     _at("global_planner.allow_unknown"), False),
    ("PLANNER_KEYS.NavfnROS", {("NavfnROS", "default_tolerance"): 0.3,
                               ("base_global_planner",): "navfn/NavfnROS"},
     _at("global_planner.default_tolerance"), 0.3),
    # recovery behaviours; ROS' own values of the unimplemented keys are no warning
    ("RECOVERY_KEYS", {("conservative_reset", "reset_distance"): 1.2},
     _at(MB + "recovery_behaviors.0.reset_distance_m"), 1.2),
    ("RECOVERY_KEYS", {("conservative_reset", "affected_maps"): "both"},
     _no_warning_about("affected_maps"), False),
    ("RECOVERY_KEYS", {("conservative_reset", "invert_area_to_clear"): False},
     _no_warning_about("invert_area_to_clear"), False),
    ("RECOVERY_KEYS", {("conservative_reset", "force_updating"): False},
     _no_warning_about("force_updating"), False),
    # the rotate recovery's limits (rotate_recovery.cpp reads TrajectoryPlannerROS/)
    ("TRAJECTORY_PLANNER_KEYS", {("TrajectoryPlannerROS", "max_vel_theta"): 0.9},
     _at(MB + "rotate_max_vel_radps"), 0.9),
    ("TRAJECTORY_PLANNER_KEYS", {("TrajectoryPlannerROS", "max_rotational_vel"): 0.8},
     _at(MB + "rotate_max_vel_radps"), 0.8),
    ("TRAJECTORY_PLANNER_KEYS", {("TrajectoryPlannerROS", "acc_lim_theta"): 1.5},
     _at(MB + "rotate_acc_lim_radps2"), 1.5),
    ("TRAJECTORY_PLANNER_KEYS", {("TrajectoryPlannerROS", "acc_lim_th"): 2.0},
     _at(MB + "rotate_acc_lim_radps2"), 2.0),
    ("TRAJECTORY_PLANNER_KEYS", {("TrajectoryPlannerROS", "min_in_place_vel_theta"): 0.3},
     _at(MB + "rotate_min_vel_radps"), 0.3),
    ("TRAJECTORY_PLANNER_KEYS",
     {("TrajectoryPlannerROS", "min_in_place_rotational_vel"): 0.25},
     _at(MB + "rotate_min_vel_radps"), 0.25),
    # yocs_velocity_smoother
    ("VELOCITY_SMOOTHER_KEYS", {("velocity_smoother", "speed_lim_v"): 0.2},
     _at("velocity_filter.speed_lim_v_mps"), 0.2),
    ("VELOCITY_SMOOTHER_KEYS", {("velocity_smoother", "speed_lim_w"): 0.4},
     _at("velocity_filter.speed_lim_w_radps"), 0.4),
    ("VELOCITY_SMOOTHER_KEYS", {("velocity_smoother", "accel_lim_v"): 0.05},
     _at("velocity_filter.accel_lim_v_mps2"), 0.05),
    ("VELOCITY_SMOOTHER_KEYS", {("velocity_smoother", "accel_lim_w"): 0.3},
     _at("velocity_filter.accel_lim_w_radps2"), 0.3),
    ("VELOCITY_SMOOTHER_KEYS", {("velocity_smoother", "decel_factor"): 2.0},
     _at("velocity_filter.decel_factor"), 2.0),
]


def _put(tree, path, value):
    node = tree
    for part in path[:-1]:
        node = node.setdefault(part, {})
    node[path[-1]] = value


def _table(name):
    obj = getattr(nc, name.split(".")[0])
    return obj[name.split(".")[1]] if "." in name else obj


@pytest.mark.parametrize(("table", "updates", "get", "expected"), CASES,
                         ids=[f"{c[0]}:{'/'.join(next(iter(c[1])))}" for c in CASES])
def test_each_key_lands_in_its_field(table, updates, get, expected):
    tree = _base()
    for path, value in updates.items():
        _put(tree, path, value)
    cfg = nav_config_from_mapping(tree, source="nav.yaml")
    got = get(cfg)
    if isinstance(expected, float):
        assert got == pytest.approx(expected, rel=1e-12)
    else:
        assert got == expected
    key = next(iter(updates))[-1]
    assert not any(f"unknown parameter {'/'.join(next(iter(updates)))}" in w
                   for w in cfg.warnings), key


def test_every_table_row_has_its_case():
    covered: dict[str, set[str]] = {}
    for table, updates, _, _ in CASES:
        covered.setdefault(table, set()).add(next(iter(updates))[-1])
    names = ["MOVE_BASE_KEYS", "DWA_KEYS", "COSTMAP_KEYS", "PLUGIN_KEYS", "INFLATION_KEYS",
             "STATIC_KEYS", "OBSTACLE_KEYS", "SOURCE_KEYS", "PLANNER_KEYS.GlobalPlanner",
             "PLANNER_KEYS.NavfnROS", "RECOVERY_KEYS", "TRAJECTORY_PLANNER_KEYS",
             "VELOCITY_SMOOTHER_KEYS"]
    for name in names:
        assert set(_table(name)) == covered.get(name, set()), name


def test_table_rows_carry_units_that_match_their_fields():
    """A row's unit agrees with its target field's suffix (the data is consistent)."""
    suffix_unit = {"_mps2": "m/s^2", "_radps2": "rad/s^2", "_mps": "m/s", "_radps": "rad/s",
                   "_hz": "Hz", "_rad": "rad", "_m": "m", "_s": "s"}
    for name in dir(nc):
        tables = getattr(nc, name)
        if not (name.endswith("_KEYS") and isinstance(tables, dict)):
            continue
        for table in (tables.values() if name == "PLANNER_KEYS" else [tables]):
            for row in table.values():
                unit = next((u for s, u in suffix_unit.items() if row.field.endswith(s)), None)
                if unit is not None:
                    assert row.unit == unit, (name, row)


_MB = {"base_global_planner": "global_planner/GlobalPlanner"}


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("DWAPlannerROS", "prune_plan"), "yes",
         r"parameter DWAPlannerROS/prune_plan in nav.yaml must be true or false, got 'yes'"),
        (("DWAPlannerROS", "vx_samples"), 2.5,
         r"parameter DWAPlannerROS/vx_samples in nav.yaml must be an integer, got 2.5"),
        (("local_costmap", "width"), "wide",
         r"parameter local_costmap/width in nav.yaml must be a number, got 'wide'"),
        (("local_costmap", "global_frame"), 3,
         r"parameter local_costmap/global_frame in nav.yaml must be a string, got 3"),
        (("local_costmap", "origin_x"), float("nan"),
         r"parameter local_costmap/origin_x in nav.yaml must be finite, got nan"),
        (("velocity_smoother", "speed_lim_v"), float("inf"),
         r"parameter velocity_smoother/speed_lim_v in nav.yaml must be finite, got inf"),
        (("local_costmap", "transform_tolerance"), -0.1,
         r"parameter local_costmap/transform_tolerance in nav.yaml must be in \[0, inf\] s, "
         r"got -0.1"),
        (("GlobalPlanner", "orientation_mode"), 7,
         r"parameter GlobalPlanner/orientation_mode in nav.yaml must be in \[0, 6\], got 7"),
        (("local_costmap", "resolution"), 0.0,
         r"nav.yaml: parameter local_costmap/resolution must be > 0, got 0.0"),
        # a value the reader passes and the config's own validation refuses: the file named
        (("DWAPlannerROS", "min_vel_x"), 0.9, r"^nav.yaml: min_vel_x \(0.9\) must be <= max_vel_x"),
    ],
)
def test_one_bad_value_per_type_names_file_key_value_and_range(path, value, match):
    tree = dict(_MB)
    _put(tree, path, value)
    with pytest.raises(ConfigError, match=match):
        nav_config_from_mapping(tree, source="nav.yaml")


def test_messages_name_the_file_that_set_the_key(tmp_path):
    """Several files make one tree: a warning or an error names the key's own file (a
    costmap_common file for the keys it gives both costmaps)."""
    mb = tmp_path / "move_base_params.yaml"
    mb.write_text("base_global_planner: global_planner/GlobalPlanner\n"
                  "DWAPlannerROS: {publish_traj_pc: true}\n")
    common = tmp_path / "costmap_common_params.yaml"
    common.write_text("inflation_radius: 0.5\nfancy: 1\n")
    local = tmp_path / "local_costmap_params.yaml"
    local.write_text("local_costmap: {width: 4.0, mystery: 2}\n")
    cfg = load_nav_config(mb, common, local)
    assert f"{mb}: parameter DWAPlannerROS/publish_traj_pc has no effect in depthnav; ignored" \
        in cfg.warnings
    assert f"{local}: unknown parameter local_costmap/mystery ignored" in cfg.warnings
    for ns in ("global_costmap", "local_costmap"):
        assert f"{common}: unknown parameter {ns}/fancy ignored" in cfg.warnings
    local.write_text("local_costmap: {width: -4.0}\n")
    with pytest.raises(ConfigError, match=rf"local_costmap/width in {local} must be in"):
        load_nav_config(mb, common, local)
    common.write_text("robot_radius: [1]\n")
    with pytest.raises(ConfigError, match=rf"global_costmap/robot_radius in {common} must be"):
        load_nav_config(mb, common, local)


@pytest.mark.parametrize(
    ("path", "key"),
    [(("DWAPlannerROS",), "publish_cost_grid_pc"), ((), "shutdown_costmaps"),
     (("local_costmap",), "always_send_full_costmap"),
     (("local_costmap", "static_layer"), "first_map_only"),
     (("local_costmap", "obstacles"), "combination_method"),
     (("GlobalPlanner",), "outline_map"), (("NavfnROS",), "visualize_potential"),
     (("velocity_smoother",), "robot_feedback"), (("rotate_recovery",), "frequency")],
)
def test_no_effect_keys_warn_with_file_and_key(path, key):
    tree = _base()
    if path == ("NavfnROS",):
        tree["base_global_planner"] = "navfn/NavfnROS"
    _put(tree, (*path, key), 1)
    cfg = nav_config_from_mapping(tree, source="nav.yaml")
    name = "/".join((*path, key))
    assert f"nav.yaml: parameter {name} has no effect in depthnav; ignored" in cfg.warnings


def test_an_unused_planner_namespace_is_not_warned_and_a_stray_one_is():
    tree = _base()
    tree["NavfnROS"] = {"allow_unknown": True}  # the other planner: ROS reads it when chosen
    tree["TebLocalPlannerROS"] = {"max_vel_x": 1.0}
    cfg = nav_config_from_mapping(tree, source="nav.yaml")
    assert not any("NavfnROS" in w for w in cfg.warnings)
    assert "nav.yaml: unknown parameter TebLocalPlannerROS ignored" in cfg.warnings


def test_presets_read_without_unknown_keys():
    for name in nc.list_presets():
        cfg = nc.load_preset(name)
        assert not [w for w in cfg.warnings if "unknown parameter" in w], name
    assert math.isfinite(cfg.local_planner.max_vel_x_mps)


def test_yaml_text_round_trip_of_a_case():
    # the same through YAML text (ints written as 2.0 are ints, as ROS files do)
    cfg = nav_config_from_mapping(yaml.safe_load(
        "DWAPlannerROS: {vx_samples: 4.0, max_rot_vel: 0.6, max_vel_theta: 0.7}\n"))
    assert cfg.local_planner.vx_samples == 4 and isinstance(cfg.local_planner.vx_samples, int)
    assert cfg.local_planner.max_vel_theta_radps == 0.7
