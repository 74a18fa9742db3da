"""Navigation configuration in the ROS files' own names and layout (thesis appendix C).

A configuration is the parameter tree of the ``move_base`` node, as the thesis' launch file
builds it (listings C.3-C.8):

* top level: move_base's own parameters (``controller_frequency``, ``planner_patience`` ...,
  ``base_global_planner``, ``base_local_planner``);
* ``DWAPlannerROS:`` the local planner (listing C.3), ``GlobalPlanner:`` / ``NavfnROS:`` the
  global planner (C.4);
* ``global_costmap:`` / ``local_costmap:`` the two costmaps (C.7, C.8);
* ``costmap_common:`` parameters loaded into *both* costmaps, as the launch file does with
  ``costmap_common_params.yaml`` (C.6); a file whose name starts with ``costmap_common`` is
  read the same way by :func:`load_nav_config`;
* optional ``velocity_smoother:`` (yocs_velocity_smoother limits) and the recovery
  behaviours' namespaces (``conservative_reset:``, ``aggressive_reset:``,
  ``rotate_recovery:``).

Values keep ROS units (m, s, rad, Hz); the returned dataclasses carry them in unit-suffixed
fields.  Old ROS names are accepted as aliases (``max_trans_vel`` -> ``max_vel_trans``,
``max_rot_vel`` -> ``max_vel_theta``, ``acc_lim_th`` -> ``acc_lim_theta``, ``vtheta_samples``
-> ``vth_samples``, ``rot_stopped_vel`` -> ``theta_stopped_vel`` ...).

The keys are data: one key table per namespace (:data:`MOVE_BASE_KEYS`, :data:`DWA_KEYS`,
:data:`COSTMAP_KEYS`, :data:`SOURCE_KEYS` ...; ROS name, type, unit, allowed range, target
field), read by the one ROS-parameter reader, :func:`depthnav.io.params.read_ros_params`.
ROS files carry keys of other nodes, so an unknown key, and a key ROS reads but depthnav does
not use (``*_NO_EFFECT``), is a warning naming the file and the key (collected in
``NavConfig.warnings`` and logged); a known key with a wrong type or a value outside its
range, an unknown planner name or a footprint of fewer than 3 points is a
:class:`ConfigError` naming the file, the key and the value.

Costmap keys written at the costmap's top level (``inflation_radius``, ``obstacle_range`` ...)
are defaults for the plugin namespaces (``inflater:``, ``obstacles:``), which override them,
and an observation source's own keys override both.
"""

from __future__ import annotations

import copy
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_positive
from depthnav.io.params import ParamKey, key_table, read_ros_params, read_yaml_mapping
from depthnav.nav.controllers.dwa import DWAConfig
from depthnav.nav.costmap.layered import LAYER_TYPES, CostmapConfig, PluginSpec
from depthnav.nav.costmap.obstacle_layer import DATA_TYPES, ObservationSource
from depthnav.nav.footprint import parse_footprint
from depthnav.nav.velocity import VelocityFilterConfig

__all__ = [
    "COSTMAP_KEYS",
    "DWA_KEYS",
    "MOVE_BASE_KEYS",
    "OBSTACLE_KEYS",
    "PLANNER_KEYS",
    "SOURCE_KEYS",
    "CostmapParams",
    "GLOBAL_PLANNERS",
    "LOCAL_PLANNERS",
    "MoveBaseParams",
    "NavConfig",
    "ObservationSourceParams",
    "PluginSpec",
    "RecoverySpec",
    "list_presets",
    "load_nav_config",
    "load_preset",
    "nav_config_from_mapping",
]

log = logging.getLogger(__name__)
T = TypeVar("T")

#: move_base ``base_global_planner`` names -> the parameter namespace they read
GLOBAL_PLANNERS: dict[str, str] = {
    "global_planner/GlobalPlanner": "GlobalPlanner",
    "navfn/NavfnROS": "NavfnROS",
}
#: move_base ``base_local_planner`` names -> namespace
LOCAL_PLANNERS: dict[str, str] = {"dwa_local_planner/DWAPlannerROS": "DWAPlannerROS"}

RECOVERY_TYPES = {
    "clear_costmap_recovery/ClearCostmapRecovery": "clear",
    "rotate_recovery/RotateRecovery": "rotate",
}

# ----------------------------------------------------------------------------- the one reader


class _Ctx:
    """Where a configuration comes from and what was said about it.

    ``source`` names the files (all of them); ``origin`` maps a key path
    (``("local_costmap", "width")``) to the file that set it, so that a warning or an error
    about a key names that key's file.  ``warnings`` collects the warnings.
    """

    def __init__(self, source: str, origin: Mapping[tuple[str, ...], str] | None = None
                 ) -> None:
        self.source = source
        self.origin = dict(origin or {})
        self.warnings: list[str] = []

    def file(self, path: tuple[str, ...] = ()) -> str:
        """The file that set ``path`` (``source`` when not known)."""
        for p in (path, ("costmap_common", *path[1:]) if path[:1] in (
                ("global_costmap",), ("local_costmap",)) else None):
            if p and p in self.origin:
                return self.origin[p]
        return self.source

    def warn(self, msg: str, path: tuple[str, ...] = ()) -> None:
        f = self.file(path)
        self.warnings.append(f"{f}: {msg}" if f else msg)

    def error(self, msg: str, path: tuple[str, ...] = ()) -> ConfigError:
        f = self.file(path)
        return ConfigError(f"{f}: {msg}" if f else msg)


class _Ns:
    """One parameter namespace read through its key table by the one reader,
    :func:`depthnav.io.params.read_ros_params` (types, ranges, units and unknown / no-effect
    keys are all handled there, and every message names the file and the key).

    Scalar keys go to the reader; ``lists`` (footprints, plugin lists ...) and mappings
    (sub-namespaces) are left to the code, which takes them with :meth:`take`; a
    sub-namespace nobody takes is warned about by :meth:`finish`.
    """

    def __init__(self, ctx: _Ctx, data: Any, ns: str, table: Mapping[str, ParamKey], *,
                 no_effect: frozenset[str] = frozenset(), lists: tuple[str, ...] = (),
                 quiet: bool = False) -> None:
        if not isinstance(data, Mapping):
            raise ctx.error(f"{ns or 'parameters'} must be a mapping, got {data!r}",
                            tuple(ns.split("/")) if ns else ())
        self.ctx, self.ns, self.quiet = ctx, ns, quiet
        self.path = tuple(ns.split("/")) if ns else ()
        by_file: dict[str, dict[str, Any]] = {}  # key -> value, by the file that set it
        self.rest: dict[str, Any] = {}
        for key, value in data.items():
            row = table.get(str(key))
            if row is None and (str(key) in lists or isinstance(value, Mapping)):
                self.rest[str(key)] = value
                continue
            if row is not None and row.type is int and isinstance(value, float) \
                    and value.is_integer():
                value = int(value)  # ROS files write 2.0 for ints at times
            by_file.setdefault(ctx.file((*self.path, str(key))), {})[self.name(key)] = value
        self.values: dict[str, dict[str, Any]] = {}
        for source, scalars in by_file.items():
            read = read_ros_params(scalars, table, source=source, no_effect=no_effect,
                                   flat=True)
            for target, vals in read.values.items():
                self.values.setdefault(target, {}).update(vals)
            if not quiet:
                ctx.warnings.extend(read.warnings)
        self.taken: set[str] = set()

    def name(self, key: Any) -> str:
        return f"{self.ns}/{key}" if self.ns else str(key)

    def get(self, fname: str, default: Any = None, target: str = "config") -> Any:
        return self.values.get(target, {}).get(fname, default)

    def has(self, fname: str, target: str = "config") -> bool:
        return fname in self.values.get(target, {})

    def take(self, key: str) -> Any:
        """A list value or sub-namespace by its key (None when absent)."""
        self.taken.add(key)
        return self.rest.get(key)

    def finish(self) -> None:
        if self.quiet:
            return
        for k in self.rest:
            if k not in self.taken:
                self.ctx.warn(f"unknown parameter {self.name(k)} ignored", (*self.path, k))


def _make(ctx: _Ctx, path: tuple[str, ...], cls: Callable[..., T], *args: Any,
          **kw: Any) -> T:
    """``cls(*args, **kw)``; its validation error names the file of ``path``."""
    try:
        return cls(*args, **kw)
    except ConfigError as err:
        raise ctx.error(str(err), path) from None


def _rows(*rows: ParamKey) -> dict[str, ParamKey]:
    return key_table(rows)


def _num(name: str, fname: str, unit: str = "", lo: float | None = 0.0, *,
         deprecated: bool = False, target: str = "config") -> ParamKey:
    """A finite number (>= ``lo`` unless None)."""
    return ParamKey(name, fname, float, unit, lo=lo, finite=True, deprecated=deprecated,
                    target=target)


def _int(name: str, fname: str, lo: int | None = None, hi: int | None = None, *,
         deprecated: bool = False) -> ParamKey:
    return ParamKey(name, fname, int, lo=lo, hi=hi, deprecated=deprecated)


def _bool(name: str, fname: str, target: str = "config") -> ParamKey:
    return ParamKey(name, fname, bool, target=target)


def _str(name: str, fname: str, target: str = "config") -> ParamKey:
    return ParamKey(name, fname, str, target=target)


# ----------------------------------------------------------------------------- dataclasses


#: Deprecated alias (one release): the observation source is one validated class,
#: :class:`depthnav.nav.costmap.ObservationSource`.
ObservationSourceParams = ObservationSource


#: Deprecated alias (one release): a costmap's parameters are one validated class,
#: :class:`depthnav.nav.costmap.CostmapConfig` (same unit-suffixed field names).
CostmapParams = CostmapConfig


@dataclass(frozen=True)
class RecoverySpec:
    """A recovery behaviour: ``kind`` "clear" (reset_distance_m, layer_names) or "rotate".

    ``layer_names`` defaults to ``("obstacles",)``, as ROS clear_costmap_recovery
    (clear_costmap_recovery.cpp: ``layer_names`` default ``["obstacles"]``); a plugin is
    cleared when its name (the part after the last ``/``) is listed.  An empty tuple (only
    from Python, not a ROS key) clears every obstacle-type layer.  A name that matches no
    obstacle plugin of either costmap is warned about at load time (ROS clears nothing,
    silently).
    """

    name: str
    type: str
    reset_distance_m: float = 3.0
    layer_names: tuple[str, ...] = ("obstacles",)

    def __post_init__(self) -> None:
        if self.type not in RECOVERY_TYPES:
            raise ConfigError(f"recovery {self.name!r}: unknown type {self.type!r}; "
                              f"known: {', '.join(RECOVERY_TYPES)}")
        require_positive(f"{self.name}/reset_distance", self.reset_distance_m, allow_zero=True)

    @property
    def kind(self) -> str:
        return RECOVERY_TYPES[self.type]


@dataclass(frozen=True)
class MoveBaseParams:
    """move_base's parameters (listing C.5); see the ROS wiki for their meaning."""

    base_global_planner: str = "navfn/NavfnROS"
    base_local_planner: str = "dwa_local_planner/DWAPlannerROS"
    controller_frequency_hz: float = 20.0
    planner_frequency_hz: float = 0.0
    planner_patience_s: float = 5.0
    controller_patience_s: float = 15.0
    conservative_reset_dist_m: float = 3.0
    recovery_behavior_enabled: bool = True
    clearing_rotation_allowed: bool = True
    shutdown_costmaps: bool = False
    oscillation_timeout_s: float = 0.0
    oscillation_distance_m: float = 0.5
    max_planning_retries: int = -1
    recovery_behaviors: tuple[RecoverySpec, ...] = ()
    rotate_max_vel_radps: float = 1.0
    rotate_acc_lim_radps2: float = 3.2
    rotate_min_vel_radps: float = 0.4

    def __post_init__(self) -> None:
        if self.base_global_planner not in GLOBAL_PLANNERS:
            raise ConfigError(
                f"unknown base_global_planner {self.base_global_planner!r}; "
                f"known: {', '.join(GLOBAL_PLANNERS)}"
            )
        if self.base_local_planner not in LOCAL_PLANNERS:
            raise ConfigError(
                f"unknown base_local_planner {self.base_local_planner!r}; "
                f"known: {', '.join(LOCAL_PLANNERS)}"
            )
        if not self.controller_frequency_hz > 0:
            raise ConfigError(
                f"controller_frequency must be > 0, got {self.controller_frequency_hz!r}")
        for name in ("planner_frequency_hz", "planner_patience_s", "controller_patience_s",
                     "conservative_reset_dist_m", "oscillation_timeout_s",
                     "oscillation_distance_m"):
            require_positive(name, getattr(self, name), allow_zero=True)
        require_positive("rotate_max_vel_radps", self.rotate_max_vel_radps)
        require_positive("rotate_acc_lim_radps2", self.rotate_acc_lim_radps2)
        require_positive("rotate_min_vel_radps", self.rotate_min_vel_radps, allow_zero=True)


@dataclass(frozen=True)
class NavConfig:
    """The whole navigation configuration of one robot."""

    move_base: MoveBaseParams
    local_planner: DWAConfig
    global_planner: dict[str, Any]
    global_costmap: CostmapConfig
    local_costmap: CostmapConfig
    velocity_filter: VelocityFilterConfig
    warnings: tuple[str, ...] = ()
    source: str = ""

    @property
    def global_planner_name(self) -> str:
        return self.move_base.base_global_planner

    @property
    def footprint(self) -> tuple[tuple[float, float], ...]:
        return self.local_planner.footprint


# ----------------------------------------------------------------------------- key tables
# Each node's keys as data: ROS name -> field, type, unit, allowed range (read by
# depthnav.io.params.read_ros_params).  ``deprecated`` rows are old ROS names of the same
# field (the current name wins when a file has both).  ``*_NO_EFFECT``: keys ROS reads and
# depthnav does not (visualisation, topics, dynamic_reconfigure ...): a warning naming them.

#: move_base's own keys (listing C.5)
MOVE_BASE_KEYS: dict[str, ParamKey] = _rows(
    _str("base_global_planner", "base_global_planner"),
    _str("base_local_planner", "base_local_planner"),
    _bool("recovery_behavior_enabled", "recovery_behavior_enabled"),
    _bool("clearing_rotation_allowed", "clearing_rotation_allowed"),
    _int("max_planning_retries", "max_planning_retries"),
    _num("controller_frequency", "controller_frequency_hz", "Hz"),
    _num("planner_frequency", "planner_frequency_hz", "Hz"),
    _num("planner_patience", "planner_patience_s", "s"),
    _num("controller_patience", "controller_patience_s", "s"),
    _num("conservative_reset_dist", "conservative_reset_dist_m", "m"),
    _num("oscillation_timeout", "oscillation_timeout_s", "s"),
    _num("oscillation_distance", "oscillation_distance_m", "m"),
)
MOVE_BASE_NO_EFFECT = frozenset({
    "shutdown_costmaps", "make_plan_clear_costmap", "make_plan_add_unreachable_goal",
    "restore_defaults", "use_sim_time"})

#: DWAPlannerROS (listing C.3); old names (``max_trans_vel`` ...) are deprecated rows
DWA_KEYS: dict[str, ParamKey] = _rows(
    _num("max_vel_x", "max_vel_x_mps", "m/s", None),
    _num("min_vel_x", "min_vel_x_mps", "m/s", None),
    _num("max_vel_y", "max_vel_y_mps", "m/s", None),
    _num("min_vel_y", "min_vel_y_mps", "m/s", None),
    _num("max_vel_trans", "max_vel_trans_mps", "m/s"),
    _num("max_trans_vel", "max_vel_trans_mps", "m/s", deprecated=True),
    _num("min_vel_trans", "min_vel_trans_mps", "m/s"),
    _num("min_trans_vel", "min_vel_trans_mps", "m/s", deprecated=True),
    _num("max_vel_theta", "max_vel_theta_radps", "rad/s"),
    _num("max_rot_vel", "max_vel_theta_radps", "rad/s", deprecated=True),
    _num("min_vel_theta", "min_vel_theta_radps", "rad/s"),
    _num("min_rot_vel", "min_vel_theta_radps", "rad/s", deprecated=True),
    _num("acc_lim_x", "acc_lim_x_mps2", "m/s^2"),
    _num("acc_lim_y", "acc_lim_y_mps2", "m/s^2"),
    _num("acc_lim_theta", "acc_lim_theta_radps2", "rad/s^2"),
    _num("acc_lim_th", "acc_lim_theta_radps2", "rad/s^2", deprecated=True),
    _num("sim_time", "sim_time_s", "s"),
    _num("sim_granularity", "sim_granularity_m", "m"),
    _num("angular_sim_granularity", "angular_sim_granularity_rad", "rad"),
    _int("vx_samples", "vx_samples", 1),
    _int("vy_samples", "vy_samples", 1),
    _int("vth_samples", "vth_samples", 1),
    _int("vtheta_samples", "vth_samples", 1, deprecated=True),
    _num("path_distance_bias", "path_distance_bias"),
    _num("goal_distance_bias", "goal_distance_bias"),
    _num("occdist_scale", "occdist_scale"),
    _num("twirling_scale", "twirling_scale"),
    _num("forward_point_distance", "forward_point_distance_m", "m"),
    _num("stop_time_buffer", "stop_time_buffer_s", "s"),
    _num("scaling_speed", "scaling_speed_mps", "m/s"),
    _num("max_scaling_factor", "max_scaling_factor"),
    _num("oscillation_reset_dist", "oscillation_reset_dist_m", "m"),
    _num("oscillation_reset_angle", "oscillation_reset_angle_rad", "rad"),
    _num("xy_goal_tolerance", "xy_goal_tolerance_m", "m"),
    _num("yaw_goal_tolerance", "yaw_goal_tolerance_rad", "rad"),
    _bool("latch_xy_goal_tolerance", "latch_xy_goal_tolerance"),
    _num("trans_stopped_vel", "trans_stopped_vel_mps", "m/s"),
    _num("theta_stopped_vel", "theta_stopped_vel_radps", "rad/s"),
    _num("rot_stopped_vel", "theta_stopped_vel_radps", "rad/s", deprecated=True),
    _bool("prune_plan", "prune_plan"),
    _bool("discretize_by_time", "discretize_by_time"),
    _bool("holonomic_robot", "holonomic"),
    # read, not DWAConfig fields: sim_period is derived from controller_frequency (as
    # DWAPlannerROS does), use_dwa: false is refused
    _num("sim_period", "sim_period", "s", target="derived"),
    _bool("use_dwa", "use_dwa", target="derived"),
)
DWA_NO_EFFECT = frozenset({
    "publish_traj_pc", "publish_cost_grid_pc", "publish_cost_grid", "global_frame_id",
    "restore_defaults", "meter_scoring", "acc_lim_trans", "odom_topic"})
#: DWAPlannerROS defaults where the ROS default differs from DWAConfig's thesis defaults
_DWA_ROS_DEFAULTS = {
    "max_vel_x_mps": 0.55, "min_vel_x_mps": 0.0, "max_vel_trans_mps": 0.55,
    "min_vel_trans_mps": 0.1, "max_vel_theta_radps": 1.0, "min_vel_theta_radps": 0.4,
    "acc_lim_x_mps2": 2.5, "acc_lim_y_mps2": 2.5, "acc_lim_theta_radps2": 3.2,
    "sim_time_s": 1.7, "sim_granularity_m": 0.025, "vx_samples": 3, "vy_samples": 10,
    "vth_samples": 20, "path_distance_bias": 32.0, "goal_distance_bias": 24.0,
    "occdist_scale": 0.01, "forward_point_distance_m": 0.325, "stop_time_buffer_s": 0.2,
    "scaling_speed_mps": 0.25, "max_scaling_factor": 0.2, "oscillation_reset_dist_m": 0.05,
    "xy_goal_tolerance_m": 0.1, "yaw_goal_tolerance_rad": 0.05,
}

#: costmap_2d keys at a costmap's top level (C.6-C.8).  ``top`` rows are defaults for the
#: plugin namespaces and observation sources (pre-hydro layout); ``layout`` rows choose the
#: layers when there is no ``plugins`` list (ROS ignores them when there is one).
COSTMAP_KEYS: dict[str, ParamKey] = _rows(
    _str("global_frame", "global_frame"),
    _str("robot_base_frame", "robot_base_frame"),
    _num("update_frequency", "update_frequency_hz", "Hz"),
    _num("publish_frequency", "publish_frequency_hz", "Hz"),
    _bool("rolling_window", "rolling_window"),
    _num("width", "width_m", "m"),
    _num("height", "height_m", "m"),
    _num("resolution", "resolution_m", "m"),
    _num("origin_x", "origin_x_m", "m", None),
    _num("origin_y", "origin_y_m", "m", None),
    _num("robot_radius", "robot_radius_m", "m"),
    _num("footprint_padding", "footprint_padding_m", "m"),
    _num("transform_tolerance", "transform_tolerance_s", "s"),
    _num("inflation_radius", "inflation_radius", "m", target="top"),
    _num("cost_scaling_factor", "cost_scaling_factor", target="top"),
    _num("obstacle_range", "obstacle_range", "m", target="top"),
    _num("raytrace_range", "raytrace_range", "m", target="top"),
    _num("max_obstacle_height", "max_obstacle_height", "m", target="top"),
    _num("min_obstacle_height", "min_obstacle_height", "m", None, target="top"),
    _bool("track_unknown_space", "track_unknown_space", target="top"),
    _str("observation_sources", "observation_sources", target="top"),
    _bool("static_map", "static_map", target="layout"),
    _str("map_type", "map_type", target="layout"),
)
COSTMAP_NO_EFFECT = frozenset({
    "map_topic", "always_send_full_costmap", "publish_voxel_map", "footprint_topic",
    "use_maximum"})
#: every plugin namespace
PLUGIN_KEYS: dict[str, ParamKey] = _rows(_bool("enabled", "enabled", target="layout"))
INFLATION_KEYS: dict[str, ParamKey] = key_table(
    PLUGIN_KEYS.values(),
    [_num("inflation_radius", "inflation_radius_m", "m"),
     _num("cost_scaling_factor", "cost_scaling_factor"),
     _bool("inflate_unknown", "inflate_unknown")])
STATIC_KEYS: dict[str, ParamKey] = key_table(
    PLUGIN_KEYS.values(),
    [_int("lethal_cost_threshold", "lethal_cost_threshold", 0),
     _int("unknown_cost_value", "unknown_cost_value"),
     _bool("trinary_costmap", "trinary_costmap"),
     _bool("track_unknown_space", "track_unknown_static")])
STATIC_NO_EFFECT = frozenset({"map_topic", "first_map_only", "subscribe_to_updates",
                              "use_maximum"})
#: obstacle layer; its ranges are defaults for its observation sources
OBSTACLE_KEYS: dict[str, ParamKey] = key_table(
    PLUGIN_KEYS.values(),
    [_bool("track_unknown_space", "track_unknown_space"),
     _str("observation_sources", "observation_sources"),
     _num("obstacle_range", "obstacle_range", "m"),
     _num("raytrace_range", "raytrace_range", "m"),
     _num("max_obstacle_height", "max_obstacle_height", "m")])
OBSTACLE_NO_EFFECT = frozenset({
    "combination_method", "footprint_clearing_enabled", "z_voxels", "z_resolution",
    "origin_z", "unknown_threshold", "mark_threshold", "publish_voxel_map"})
#: an observation source of an obstacle layer
SOURCE_KEYS: dict[str, ParamKey] = _rows(
    _str("data_type", "data_type"),
    _str("topic", "topic"),
    _str("sensor_frame", "sensor_frame"),
    _bool("marking", "marking"),
    _bool("clearing", "clearing"),
    _bool("inf_is_valid", "inf_is_valid"),
    _num("obstacle_range", "obstacle_range_m", "m"),
    _num("raytrace_range", "raytrace_range_m", "m"),
    _num("min_obstacle_height", "min_obstacle_height_m", "m", None),
    _num("max_obstacle_height", "max_obstacle_height_m", "m"),
    _num("expected_update_rate", "expected_update_rate_s", "s"),
    _num("observation_persistence", "observation_persistence_s", "s"),
)

#: GlobalPlanner / NavfnROS keys depthnav's planner uses (``global_planner`` keeps the ROS
#: names; :data:`PLANNER_ROS_NAMES` maps them to GlobalPlannerConfig fields)
PLANNER_KEYS: dict[str, dict[str, ParamKey]] = {
    "GlobalPlanner": _rows(
        _bool("use_quadratic", "use_quadratic"), _bool("use_dijkstra", "use_dijkstra"),
        _bool("use_grid_path", "use_grid_path"), _bool("allow_unknown", "allow_unknown"),
        _num("default_tolerance", "default_tolerance", "m"),
        _int("lethal_cost", "lethal_cost", 1, 255), _int("neutral_cost", "neutral_cost", 0),
        _num("cost_factor", "cost_factor"), _int("orientation_mode", "orientation_mode", 0, 6),
        _int("orientation_window_size", "orientation_window_size")),
    "NavfnROS": _rows(_bool("allow_unknown", "allow_unknown"),
                      _num("default_tolerance", "default_tolerance", "m")),
}
PLANNER_NO_EFFECT: dict[str, frozenset[str]] = {
    "GlobalPlanner": frozenset({
        "old_navfn_behavior", "planner_window_x", "planner_window_y", "publish_scale",
        "planner_costmap_publish_frequency", "publish_potential", "outline_map",
        "visualize_potential"}),
    "NavfnROS": frozenset({"planner_window_x", "planner_window_y", "visualize_potential"}),
}

#: a recovery behaviour's namespace (clear_costmap_recovery); ``unimplemented`` rows are
#: warned about when set to anything but ROS' default (_UNIMPLEMENTED_DEFAULTS)
RECOVERY_KEYS: dict[str, ParamKey] = _rows(
    _num("reset_distance", "reset_distance_m", "m"),
    _str("affected_maps", "affected_maps", target="unimplemented"),
    _bool("invert_area_to_clear", "invert_area_to_clear", target="unimplemented"),
    _bool("force_updating", "force_updating", target="unimplemented"),
)
_UNIMPLEMENTED_DEFAULTS = {"affected_maps": "both", "invert_area_to_clear": False,
                           "force_updating": False}
#: rotate_recovery's own keys (depthnav turns at the local planner's rate)
ROTATE_NO_EFFECT = frozenset({"sim_granularity", "frequency"})

#: RotateRecovery's limits, read from ``TrajectoryPlannerROS/`` as rotate_recovery.cpp does
#: (current and deprecated names); the rest of that namespace is another planner's
TRAJECTORY_PLANNER_KEYS: dict[str, ParamKey] = _rows(
    _num("max_vel_theta", "rotate_max_vel_radps", "rad/s"),
    _num("max_rotational_vel", "rotate_max_vel_radps", "rad/s", deprecated=True),
    _num("acc_lim_theta", "rotate_acc_lim_radps2", "rad/s^2"),
    _num("acc_lim_th", "rotate_acc_lim_radps2", "rad/s^2", deprecated=True),
    _num("min_in_place_vel_theta", "rotate_min_vel_radps", "rad/s"),
    _num("min_in_place_rotational_vel", "rotate_min_vel_radps", "rad/s", deprecated=True),
)
#: MoveBaseParams field -> (current key, ROS default, DWAConfig field of depthnav's fallback)
_ROTATE_FALLBACK = {
    "rotate_max_vel_radps": ("max_vel_theta", 1.0, "max_vel_theta_radps"),
    "rotate_acc_lim_radps2": ("acc_lim_theta", 3.2, "acc_lim_theta_radps2"),
    "rotate_min_vel_radps": ("min_in_place_vel_theta", 0.4, "min_vel_theta_radps"),
}

#: yocs_velocity_smoother
VELOCITY_SMOOTHER_KEYS: dict[str, ParamKey] = _rows(
    _num("speed_lim_v", "speed_lim_v_mps", "m/s"),
    _num("speed_lim_w", "speed_lim_w_radps", "rad/s"),
    _num("accel_lim_v", "accel_lim_v_mps2", "m/s^2"),
    _num("accel_lim_w", "accel_lim_w_radps2", "rad/s^2"),
    _num("decel_factor", "decel_factor"),
)
VELOCITY_SMOOTHER_NO_EFFECT = frozenset({"frequency", "robot_feedback", "quiet"})


# ----------------------------------------------------------------------------- parsing


def _dwa_from(ctx: _Ctx, data: Any, ns: str, footprint: tuple[tuple[float, float], ...],
              controller_frequency_hz: float, holonomic: bool) -> DWAConfig:
    r = _Ns(ctx, data, ns, DWA_KEYS, no_effect=DWA_NO_EFFECT)
    kw: dict[str, Any] = {}
    for key in DWA_KEYS.values():
        if key.target == "config" and key.field not in kw:
            default = _DWA_ROS_DEFAULTS.get(key.field, getattr(DWAConfig, key.field))
            kw[key.field] = r.get(key.field, default)
    if r.get("use_dwa", True, "derived") is False:
        raise ctx.error(f"{ns}/use_dwa: false (trajectory rollout with continued "
                        "acceleration) is not implemented; use use_dwa: true", (ns, "use_dwa"))
    if r.has("sim_period", "derived"):
        log.info("%s/sim_period is derived from controller_frequency (as DWAPlannerROS does)",
                 ns)
    r.finish()
    kw["holonomic"] = bool(kw["holonomic"]) or holonomic
    if not kw["holonomic"] and (kw["max_vel_y_mps"] != 0 or kw["min_vel_y_mps"] != 0):
        log.info("%s: max_vel_y / min_vel_y / vy_samples ignored for a non-holonomic base", ns)
    kw["sim_period_s"] = 1.0 / controller_frequency_hz
    kw["footprint"] = footprint
    return _make(ctx, (ns,), DWAConfig, **kw)


def _footprint(ctx: _Ctx, value: Any, where: str) -> tuple[tuple[float, float], ...] | None:
    try:
        return parse_footprint(value)
    except ConfigError as err:
        raise ctx.error(f"{where}: {err}", tuple(where.split("/"))) from None


def _plugins(ctx: _Ctx, r: _Ns, ns: str) -> tuple[PluginSpec, ...]:
    raw = r.take("plugins")
    if raw is None:  # pre-hydro layout: static_map / map_type decide the layers
        out = []
        if r.get("static_map", False, "layout"):
            out.append(PluginSpec("static_layer", "costmap_2d::StaticLayer"))
        if r.get("map_type", "costmap", "layout") == "voxel":
            ctx.warn(f"parameter {ns}/map_type: voxel has no effect in depthnav (a 2D "
                     "obstacle layer is used)", (ns, "map_type"))
        out.append(PluginSpec("obstacle_layer", "costmap_2d::ObstacleLayer"))
        out.append(PluginSpec("inflation_layer", "costmap_2d::InflationLayer"))
        return tuple(out)
    if not isinstance(raw, list):
        raise ctx.error(f"{ns}/plugins must be a list of {{name, type}}, got {raw!r}",
                        (ns, "plugins"))
    out = []
    for i, p in enumerate(raw):
        if not isinstance(p, Mapping) or "name" not in p or "type" not in p:
            raise ctx.error(f"{ns}/plugins[{i}] must be {{name: ..., type: ...}}, got {p!r}",
                            (ns, "plugins"))
        if p["type"] not in LAYER_TYPES:
            raise ctx.error(f"{ns}/plugins[{i}]: unknown layer type {p['type']!r}; "
                            f"known: {', '.join(LAYER_TYPES)}", (ns, "plugins"))
        out.append(PluginSpec(str(p["name"]), str(p["type"])))
    return tuple(out)


def _costmap_from(ctx: _Ctx, data: Mapping[str, Any], ns: str) -> CostmapConfig:
    r = _Ns(ctx, data, ns, COSTMAP_KEYS, no_effect=COSTMAP_NO_EFFECT,
            lists=("plugins", "footprint"))
    plugins = _plugins(ctx, r, ns)
    fp = _footprint(ctx, r.take("footprint"), f"{ns}/footprint")
    robot_radius = r.get("robot_radius_m", 0.46)
    if fp is None and not robot_radius > 0:
        raise ctx.error(f"parameter {ns}/robot_radius must be > 0 without a footprint, "
                        f"got {robot_radius!r}", (ns, "robot_radius"))
    top = {
        "inflation_radius": 0.55, "cost_scaling_factor": 10.0, "obstacle_range": 2.5,
        "raytrace_range": 3.0, "max_obstacle_height": 2.0, "min_obstacle_height": 0.0,
        "track_unknown_space": False, "observation_sources": None,
    } | r.values.get("top", {})
    kw: dict[str, Any] = {f: r.get(f) for f in (k.field for k in COSTMAP_KEYS.values()
                                                 if k.target == "config") if r.has(f)}
    kw.update(name=ns, plugins=plugins, footprint=fp, robot_radius_m=robot_radius)
    for frame in ("global_frame", "robot_base_frame"):
        if frame in kw:
            kw[frame] = kw[frame].lstrip("/")
    if "resolution_m" in kw and not kw["resolution_m"] > 0:
        raise ctx.error(f"parameter {ns}/resolution must be > 0, got {kw['resolution_m']!r}",
                        (ns, "resolution"))
    sources: list[ObservationSource] = []
    for p in plugins:
        # the thesis names its static layer "static_map", which is also the old boolean
        # parameter: ROS' parameter server then has no namespace for it (defaults apply)
        sub = r.take(p.name)
        sub = sub if isinstance(sub, Mapping) else {}
        where = f"{ns}/{p.name}"
        if p.kind == "inflation":
            pr = _Ns(ctx, sub, where, INFLATION_KEYS)
            kw["inflation_radius_m"] = pr.get("inflation_radius_m", top["inflation_radius"])
            kw["cost_scaling_factor"] = pr.get("cost_scaling_factor",
                                               top["cost_scaling_factor"])
            kw["inflate_unknown"] = pr.get("inflate_unknown", False)
        elif p.kind == "static":
            pr = _Ns(ctx, sub, where, STATIC_KEYS, no_effect=STATIC_NO_EFFECT)
            kw["lethal_cost_threshold"] = pr.get("lethal_cost_threshold", 100)
            kw["unknown_cost_value"] = pr.get("unknown_cost_value", -1)
            kw["trinary_costmap"] = pr.get("trinary_costmap", True)
            kw["track_unknown_static"] = pr.get("track_unknown_static", True)
        elif p.kind == "obstacle":
            pr = _Ns(ctx, sub, where, OBSTACLE_KEYS, no_effect=OBSTACLE_NO_EFFECT)
            kw["track_unknown_space"] = pr.get("track_unknown_space",
                                               top["track_unknown_space"])
            names = pr.get("observation_sources", top["observation_sources"])
            # plugin-level ranges override the costmap's for this layer's sources
            layer_top = top | {k: pr.get(k, top[k]) for k in
                               ("obstacle_range", "raytrace_range", "max_obstacle_height")}
            for sname in (names.split() if names else []):
                spec = pr.take(sname)
                if spec is None:
                    spec = r.take(sname)  # pre-hydro: sources at the costmap level
                if spec is None:
                    raise ctx.error(f"{where}: observation source {sname!r} has no "
                                    "parameters", (ns, p.name))
                sources.append(replace(_source_from(ctx, spec, f"{where}/{sname}", sname,
                                                    layer_top), layer=p.name))
        else:
            pr = _Ns(ctx, sub, where, PLUGIN_KEYS)
        pr.finish()
    if not sources:
        # pre-hydro layout without a plugins list: sources named at the costmap level
        names = top["observation_sources"]
        for sname in (names.split() if names else []):
            spec = r.take(sname)
            if spec is not None:
                sources.append(_source_from(ctx, spec, f"{ns}/{sname}", sname, top))
    kw["sources"] = tuple(sources)
    kw.setdefault("inflation_radius_m", top["inflation_radius"])
    kw.setdefault("cost_scaling_factor", top["cost_scaling_factor"])
    kw.setdefault("track_unknown_space", top["track_unknown_space"])
    r.finish()
    return _make(ctx, (ns,), CostmapConfig, **kw)


def _source_from(ctx: _Ctx, spec: Any, where: str, name: str,
                 top: dict[str, Any]) -> ObservationSource:
    sr = _Ns(ctx, spec, where, SOURCE_KEYS)
    data_type = sr.get("data_type", "LaserScan")
    if data_type not in DATA_TYPES:
        raise ctx.error(f"{where}/data_type must be LaserScan, PointCloud or PointCloud2, "
                        f"got {data_type!r}", (*where.split("/"), "data_type"))
    out = _make(
        ctx, tuple(where.split("/")), ObservationSource,
        name=name,
        topic=sr.get("topic", name),
        sensor_frame=sr.get("sensor_frame", ""),
        data_type=data_type,
        marking=sr.get("marking", True),
        clearing=sr.get("clearing", False),
        inf_is_valid=sr.get("inf_is_valid", False),
        obstacle_range_m=sr.get("obstacle_range_m", top["obstacle_range"]),
        raytrace_range_m=sr.get("raytrace_range_m", top["raytrace_range"]),
        min_obstacle_height_m=sr.get("min_obstacle_height_m", top["min_obstacle_height"]),
        max_obstacle_height_m=sr.get("max_obstacle_height_m", top["max_obstacle_height"]),
        expected_update_rate_s=sr.get("expected_update_rate_s", 0.0),
        observation_persistence_s=sr.get("observation_persistence_s", 0.0),
    )
    sr.finish()
    return out


def _planner_from(ctx: _Ctx, data: Any, ns: str) -> dict[str, Any]:
    r = _Ns(ctx, data or {}, ns, PLANNER_KEYS[ns], no_effect=PLANNER_NO_EFFECT[ns])
    r.finish()
    return dict(r.values.get("config", {}))


_DEFAULT_RECOVERIES = ("conservative_reset", "rotate_recovery", "aggressive_reset")


def _recovery_specs(ctx: _Ctx, raw: Any, rotation: bool) -> list[tuple[str, str]]:
    if raw is None:
        specs = [("conservative_reset", "clear_costmap_recovery/ClearCostmapRecovery")]
        if rotation:
            specs.append(("rotate_recovery", "rotate_recovery/RotateRecovery"))
        specs.append(("aggressive_reset", "clear_costmap_recovery/ClearCostmapRecovery"))
        if rotation:
            specs.append(("rotate_recovery", "rotate_recovery/RotateRecovery"))
        return specs
    if not isinstance(raw, list):
        raise ctx.error(f"recovery_behaviors must be a list of {{name, type}}, got {raw!r}",
                        ("recovery_behaviors",))
    specs = []
    for i, p in enumerate(raw):
        if not isinstance(p, Mapping) or "name" not in p or "type" not in p:
            raise ctx.error(f"recovery_behaviors[{i}] must be {{name, type}}, got {p!r}",
                            ("recovery_behaviors",))
        if p["type"] not in RECOVERY_TYPES:
            raise ctx.error(f"recovery_behaviors[{i}]: unknown type {p['type']!r}; "
                            f"known: {', '.join(RECOVERY_TYPES)}", ("recovery_behaviors",))
        specs.append((str(p["name"]), str(p["type"])))
    return specs


def _recoveries(ctx: _Ctx, r: _Ns, specs: list[tuple[str, str]], conservative_m: float,
                circumscribed: float) -> tuple[RecoverySpec, ...]:
    out = []
    for name, typ in specs:
        sub = r.take(name) or {}
        sr = _Ns(ctx, sub, name, RECOVERY_KEYS,
                 no_effect=ROTATE_NO_EFFECT if RECOVERY_TYPES[typ] == "rotate" else frozenset(),
                 lists=("layer_names",))
        if name == "conservative_reset":
            default = conservative_m
        elif name == "aggressive_reset":
            default = 4.0 * circumscribed
        else:
            default = 3.0
        dist = sr.get("reset_distance_m", default)
        layers = sr.take("layer_names")
        if layers is None:
            layers_t: tuple[str, ...] = ("obstacles",)  # clear_costmap_recovery's default
        elif isinstance(layers, list) and all(isinstance(x, str) for x in layers):
            layers_t = tuple(x.rsplit("/", 1)[-1] for x in layers)
        else:
            raise ctx.error(f"parameter {name}/layer_names must be a list of layer names, "
                            f"got {layers!r}", (name, "layer_names"))
        # keys depthnav does not implement: a value that would change what ROS does is warned
        for key, ros_default in _UNIMPLEMENTED_DEFAULTS.items():
            v = sr.get(key, ros_default, "unimplemented")
            if v != ros_default:
                ctx.warn(f"parameter {name}/{key} = {v!r} is not implemented in depthnav"
                         f" (it behaves as {ros_default!r}: both costmaps, outside the "
                         "square, updated at their next cycle)", (name, key))
        sr.finish()
        out.append(_make(ctx, (name,), RecoverySpec, name, typ, dist, layers_t))
    return tuple(out)


def _rotate_limits(ctx: _Ctx, raw: Any, mb: MoveBaseParams,
                   dwa: DWAConfig) -> dict[str, float]:
    """The rotate recovery's limits.  ROS (rotate_recovery.cpp) reads them from the
    ``TrajectoryPlannerROS`` namespace whatever the local planner is; a key set there is
    used as is.  A key missing there would be ROS' default (1.0 rad/s, 3.2 rad/s^2,
    0.4 rad/s), which can exceed what a DWA robot allows: depthnav then falls back to the
    local planner's limit (min of ROS' default and DWA's max / acc; DWA's ``min_vel_theta``
    for the slowest turn) and says so (a warning naming the key, when the robot has a
    rotate recovery)."""
    # the rest of TrajectoryPlannerROS configures another local planner: not warned about
    tp = _Ns(ctx, raw or {}, "TrajectoryPlannerROS", TRAJECTORY_PLANNER_KEYS, quiet=True)
    rotates = any(s.kind == "rotate" for s in mb.recovery_behaviors)
    out: dict[str, float] = {}
    for fname, (key, ros_default, dwa_field) in _ROTATE_FALLBACK.items():
        if tp.has(fname):
            out[fname] = tp.get(fname)
            continue
        local = float(getattr(dwa, dwa_field))
        out[fname] = local if fname == "rotate_min_vel_radps" else min(ros_default, local)
        if rotates and out[fname] != ros_default:
            ctx.warn(f"parameter TrajectoryPlannerROS/{key} not set: the rotate recovery uses "
                     f"{out[fname]:g} from the local planner (ROS would use its default "
                     f"{ros_default:g}); set it to choose")
    return out


def _check_layer_names(ctx: _Ctx, mb: MoveBaseParams,
                       costmaps: Mapping[str, CostmapConfig]) -> None:
    """Warn when a clear recovery's ``layer_names`` names no obstacle plugin (ROS then
    clears nothing, silently) or names a non-obstacle plugin (ROS would clear it; depthnav
    clears obstacle layers only)."""
    obstacle = {p.name.rsplit("/", 1)[-1] for cm in costmaps.values() for p in cm.plugins
                if p.kind == "obstacle"}
    other = {p.name.rsplit("/", 1)[-1] for cm in costmaps.values() for p in cm.plugins
             if p.kind != "obstacle"}
    has_plugins = any(cm.plugins for cm in costmaps.values())
    for spec in mb.recovery_behaviors:
        if spec.kind != "clear" or not has_plugins:
            continue
        for name in spec.layer_names:
            if name in other:
                ctx.warn(f"parameter {spec.name}/layer_names: {name!r} is not an "
                         "obstacle layer; depthnav clears obstacle layers only (ROS "
                         "would reset it)", (spec.name, "layer_names"))
            elif name not in obstacle:
                ctx.warn(f"parameter {spec.name}/layer_names: no obstacle plugin named "
                         f"{name!r} (plugins: {', '.join(sorted(obstacle)) or 'none'});"
                         " this recovery clears nothing", (spec.name, "layer_names"))


def _merge(dst: dict[str, Any], src: Mapping[str, Any]) -> dict[str, Any]:
    for k, v in src.items():
        if isinstance(v, Mapping) and isinstance(dst.get(k), Mapping):
            dst[k] = _merge(dict(dst[k]), v)
        else:
            dst[k] = copy.deepcopy(v)
    return dst


def nav_config_from_mapping(tree: Mapping[str, Any], *, source: str = "",
                            holonomic: bool = False,
                            origin: Mapping[tuple[str, ...], str] | None = None) -> NavConfig:
    """Build a :class:`NavConfig` from a move_base parameter tree (see the module doc).

    Parameters
    ----------
    tree : mapping
        The move_base parameter tree (or ``{move_base: tree}``).
    source : str
        Where the tree comes from (file names); named in every warning and error.
    holonomic : bool
        Treat the base as holonomic whatever ``DWAPlannerROS/holonomic_robot`` says.
    origin : mapping, optional
        Key path (``("local_costmap", "width")``) -> the file that set it, so that messages
        name the key's own file (:func:`load_nav_config` fills it); ``source`` otherwise.

    Raises
    ------
    ConfigError
        Wrong types, negative distances / radii, unknown planner or layer names, a footprint
        of fewer than 3 points.
    """
    if not isinstance(tree, Mapping):
        raise ConfigError(f"{source + ': ' if source else ''}a navigation configuration must "
                          f"be a mapping, got {type(tree)}")
    tree = dict(tree)
    origin = dict(origin or {})
    if "move_base" in tree and isinstance(tree["move_base"], Mapping) and len(tree) == 1:
        tree = dict(tree["move_base"])
        origin = {k[1:]: v for k, v in origin.items() if k[:1] == ("move_base",)}
    ctx = _Ctx(source, origin)
    common = tree.pop("costmap_common", None) or {}
    if not isinstance(common, Mapping):
        raise ctx.error(f"costmap_common must be a mapping, got {common!r}", ("costmap_common",))
    r = _Ns(ctx, tree, "", MOVE_BASE_KEYS, no_effect=MOVE_BASE_NO_EFFECT,
            lists=("recovery_behaviors",))
    mb: dict[str, Any] = {f: r.get(f) for f in (k.field for k in MOVE_BASE_KEYS.values())
                          if r.has(f)}
    defaults: dict[str, Any] = {f.name: f.default for f in fields(MoveBaseParams)}
    costmaps = {}
    for ns in ("global_costmap", "local_costmap"):
        data = _merge(copy.deepcopy(dict(common)), r.take(ns) or {})
        costmaps[ns] = _costmap_from(ctx, data, ns)
    fp = costmaps["local_costmap"].footprint
    if fp is None:
        rr = costmaps["local_costmap"].robot_radius_m
        fp = tuple((rr * math.cos(a), rr * math.sin(a))
                   for a in (2 * math.pi * i / 16 for i in range(16)))
    pad = costmaps["local_costmap"].footprint_padding_m
    fp = tuple((x + math.copysign(pad, x), y + math.copysign(pad, y)) for x, y in fp)
    circ = max(math.hypot(x, y) for x, y in fp)
    specs = _recovery_specs(ctx, r.take("recovery_behaviors"),
                            mb.get("clearing_rotation_allowed", True))
    mb["recovery_behaviors"] = _recoveries(
        ctx, r, specs, mb.get("conservative_reset_dist_m",
                              defaults["conservative_reset_dist_m"]), circ)
    if "rotate_recovery" not in {name for name, _ in specs}:
        # move_base's own rotate_recovery namespace (read by ROS whether listed or not)
        _Ns(ctx, r.take("rotate_recovery") or {}, "rotate_recovery", {},
            no_effect=ROTATE_NO_EFFECT).finish()
    move_base = _make(ctx, (), MoveBaseParams, **mb)
    local_ns = LOCAL_PLANNERS[move_base.base_local_planner]
    dwa = _dwa_from(ctx, r.take(local_ns) or {}, local_ns, fp,
                    move_base.controller_frequency_hz, holonomic)
    rot_lim = _rotate_limits(ctx, r.take("TrajectoryPlannerROS"), move_base, dwa)
    move_base = _make(ctx, ("TrajectoryPlannerROS",), replace, move_base, **rot_lim)
    _check_layer_names(ctx, move_base, costmaps)
    planner_ns = GLOBAL_PLANNERS[move_base.base_global_planner]
    planner = _planner_from(ctx, r.take(planner_ns), planner_ns)
    r.take("NavfnROS" if planner_ns == "GlobalPlanner" else "GlobalPlanner")
    vs = _Ns(ctx, r.take("velocity_smoother") or {}, "velocity_smoother",
             VELOCITY_SMOOTHER_KEYS, no_effect=VELOCITY_SMOOTHER_NO_EFFECT)
    vf = _make(
        ctx, ("velocity_smoother",), VelocityFilterConfig,
        speed_lim_v_mps=vs.get("speed_lim_v_mps", dwa.max_vel_trans_mps),
        speed_lim_w_radps=vs.get("speed_lim_w_radps", dwa.max_vel_theta_radps),
        accel_lim_v_mps2=vs.get("accel_lim_v_mps2", dwa.acc_lim_x_mps2),
        accel_lim_w_radps2=vs.get("accel_lim_w_radps2", dwa.acc_lim_theta_radps2),
        decel_factor=vs.get("decel_factor", 1.0),
    )
    vs.finish()
    r.finish()
    warnings = tuple(dict.fromkeys(ctx.warnings))  # a namespace read twice warns once
    # a shipped preset lists the thesis' files as they were (keys without effect included):
    # said once at debug level, not on every run; a user's file is warned about
    level = logging.DEBUG if source.startswith("preset ") else logging.WARNING
    for w in warnings:
        log.log(level, "%s", w if source else f"navigation config: {w}")
    return NavConfig(move_base, dwa, planner, costmaps["global_costmap"],
                     costmaps["local_costmap"], vf, warnings, source)


def load_nav_config(*paths: str | Path, holonomic: bool = False) -> NavConfig:
    """Read ROS parameter files into one move_base tree and parse it.

    Files are merged in order (later values win).  A file whose name starts with
    ``costmap_common`` is loaded into both costmaps; every other file is read as the
    move_base namespace (``DWAPlannerROS:`` / ``global_costmap:`` ... inside it).
    """

    if not paths:
        raise ConfigError("load_nav_config needs at least one parameter file")
    tree: dict[str, Any] = {}
    origin: dict[tuple[str, ...], str] = {}
    for p in paths:
        data = read_yaml_mapping(p)
        if Path(p).name.startswith("costmap_common"):
            data = {"costmap_common": data}
        _merge(tree, data)
        _note_origin(origin, data, (), str(p))
    return nav_config_from_mapping(tree, source=", ".join(str(p) for p in paths),
                                   holonomic=holonomic, origin=origin)


def _note_origin(origin: dict[tuple[str, ...], str], data: Mapping[str, Any],
                 prefix: tuple[str, ...], source: str) -> None:
    """Record ``source`` as the file of every key path in ``data`` (later files win)."""
    for k, v in data.items():
        path = (*prefix, str(k))
        origin[path] = source
        if isinstance(v, Mapping):
            _note_origin(origin, v, path, source)


def _presets_dir() -> Any:
    return resources.files("depthnav.nav") / "presets"


def list_presets() -> list[str]:
    """Names of the shipped presets (``remedi``, ``skid_steer``)."""
    return sorted(p.name[:-5] for p in _presets_dir().iterdir() if p.name.endswith(".yaml"))


def load_preset(name: str, *, holonomic: bool = False) -> NavConfig:
    """Load the shipped preset ``name`` (ConfigError listing the presets when unknown);
    ``holonomic`` as for :func:`nav_config_from_mapping`.
    """
    import yaml

    f = _presets_dir() / f"{name}.yaml"
    if not f.is_file():
        raise ConfigError(f"unknown navigation preset {name!r}; known: {', '.join(list_presets())}")
    return nav_config_from_mapping(yaml.safe_load(f.read_text()), source=f"preset {name}",
                                   holonomic=holonomic)

