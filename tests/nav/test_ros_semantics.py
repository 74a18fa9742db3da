"""ROS parameters whose meaning must not change silently (issue 10, item 12): the
clear-costmap recovery's ``layer_names`` default and the rotate recovery's limits, read
from ``TrajectoryPlannerROS/`` as rotate_recovery.cpp does."""

from __future__ import annotations

import pytest

from depthnav.core.errors import ConfigError
from depthnav.nav.config import RecoverySpec, load_preset, nav_config_from_mapping

_DWA = {"max_vel_theta": 0.5, "acc_lim_theta": 0.4, "min_vel_theta": 0.2, "max_vel_x": 0.3}
_PLUGINS = [{"name": "static_map", "type": "costmap_2d::StaticLayer"},
            {"name": "obstacles", "type": "costmap_2d::ObstacleLayer"},
            {"name": "inflater", "type": "costmap_2d::InflationLayer"}]


def _tree(**extra):
    t = {"base_global_planner": "global_planner/GlobalPlanner", "DWAPlannerROS": dict(_DWA),
         "global_costmap": {"plugins": _PLUGINS}, "local_costmap": {"plugins": _PLUGINS[1:]}}
    t.update(extra)
    return t


def test_layer_names_default_is_ros_obstacles():
    # clear_costmap_recovery.cpp: layer_names defaults to ["obstacles"]
    assert RecoverySpec("r", "clear_costmap_recovery/ClearCostmapRecovery").layer_names == (
        "obstacles",)
    cfg = nav_config_from_mapping(_tree())
    clears = [r for r in cfg.move_base.recovery_behaviors if r.kind == "clear"]
    assert [r.layer_names for r in clears] == [("obstacles",), ("obstacles",)]
    assert not any("layer_names" in w for w in cfg.warnings)


def test_layer_names_naming_no_obstacle_plugin_warns():
    cfg = nav_config_from_mapping(_tree(conservative_reset={"layer_names": ["obstacle_layer"]},
                                        aggressive_reset={"layer_names": ["ns/inflater"]}))
    w = "\n".join(cfg.warnings)
    assert "conservative_reset/layer_names" in w and "'obstacle_layer'" in w
    assert "clears nothing" in w
    # the plugin name's last segment is matched, as ROS does; inflater is no obstacle layer
    assert "aggressive_reset/layer_names: 'inflater' is not an obstacle layer" in w
    with pytest.raises(ConfigError, match="layer_names"):
        nav_config_from_mapping(_tree(conservative_reset={"layer_names": "obstacles"}))


def test_rotate_limits_read_from_trajectory_planner_ros():
    # set there: used as is (rotate_recovery.cpp), even above DWA's limits
    tp = {"max_vel_theta": 0.9, "acc_lim_theta": 1.5, "min_in_place_vel_theta": 0.3}
    mb = nav_config_from_mapping(_tree(TrajectoryPlannerROS=tp)).move_base
    assert (mb.rotate_max_vel_radps, mb.rotate_acc_lim_radps2, mb.rotate_min_vel_radps) == (
        0.9, 1.5, 0.3)
    # the deprecated names (loadParameterWithDeprecation) are read too
    old = {"max_rotational_vel": 0.8, "acc_lim_th": 2.0, "min_in_place_rotational_vel": 0.25}
    mb = nav_config_from_mapping(_tree(TrajectoryPlannerROS=old)).move_base
    assert (mb.rotate_max_vel_radps, mb.rotate_acc_lim_radps2, mb.rotate_min_vel_radps) == (
        0.8, 2.0, 0.25)


def test_rotate_limits_fallback_warns_naming_the_key():
    cfg = nav_config_from_mapping(_tree())
    mb = cfg.move_base
    # ROS' defaults 1.0 / 3.2 / 0.4 capped by DWAPlannerROS' 0.5 / 0.4, its min_vel_theta 0.2
    assert (mb.rotate_max_vel_radps, mb.rotate_acc_lim_radps2, mb.rotate_min_vel_radps) == (
        0.5, 0.4, 0.2)
    w = "\n".join(cfg.warnings)
    for key in ("max_vel_theta", "acc_lim_theta", "min_in_place_vel_theta"):
        assert f"TrajectoryPlannerROS/{key} not set" in w
    # no rotate recovery: nothing to warn about
    quiet = nav_config_from_mapping(_tree(clearing_rotation_allowed=False))
    assert not any("TrajectoryPlannerROS" in w for w in quiet.warnings)


def test_remedi_preset_keeps_its_rotate_limits():
    # the thesis' DWA limits (max_rot_vel 0.5, acc_lim_th 0.4, min_rot_vel 0.2)
    mb = load_preset("remedi").move_base
    assert (mb.rotate_max_vel_radps, mb.rotate_acc_lim_radps2, mb.rotate_min_vel_radps) == (
        0.5, 0.4, 0.2)


def test_remedi_layers_preset_clears_both_obstacle_layers():
    # the preset has the Kinect in its own layer: its recoveries name both (ROS' default
    # ["obstacles"] alone would leave the Kinect's marks)
    mb = load_preset("remedi_layers").move_base
    assert {r.layer_names for r in mb.recovery_behaviors if r.kind == "clear"} == {
        ("obstacles", "kinect_obstacles")}


def test_unimplemented_clear_keys_with_a_meaning_warn():
    cfg = nav_config_from_mapping(_tree(conservative_reset={"invert_area_to_clear": True,
                                                            "affected_maps": "local",
                                                            "force_updating": False}))
    w = [x for x in cfg.warnings if "not implemented" in x]
    assert [x.split(" = ")[0] for x in w] == ["parameter conservative_reset/affected_maps",
                                              "parameter conservative_reset/invert_area_to_clear"]
