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
-> ``vth_samples``, ``rot_stopped_vel`` -> ``theta_stopped_vel`` ...).  ROS files carry keys
of other nodes, so an unknown key is a warning naming it (collected in
``NavConfig.warnings`` and logged); a known key with a wrong type, a negative radius, an
unknown planner name or a footprint of fewer than 3 points is a :class:`ConfigError`.

Costmap keys written at the costmap's top level (``inflation_radius``, ``obstacle_range`` ...)
are defaults for the plugin namespaces (``inflater:``, ``obstacles:``), which override them,
and an observation source's own keys override both.
"""

from __future__ import annotations

import copy
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, overload

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_positive
from depthnav.io.params import read_yaml_mapping, typed_param
from depthnav.nav.controllers.dwa import DWAConfig
from depthnav.nav.costmap.layered import LAYER_TYPES, CostmapConfig, PluginSpec
from depthnav.nav.costmap.obstacle_layer import DATA_TYPES, ObservationSource
from depthnav.nav.footprint import parse_footprint
from depthnav.nav.planners.base import PLANNER_ROS_NAMES, GlobalPlannerConfig
from depthnav.nav.velocity import VelocityFilterConfig

__all__ = [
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

# ----------------------------------------------------------------------------- typed reads


class _Reader:
    """Typed access to one parameter namespace (types checked by the one checker,
    :func:`depthnav.io.params.typed_param`); records which keys were used, so that every
    key left over is a warning naming it."""

    def __init__(self, data: Mapping[str, Any], ns: str, warnings: list[str]) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{ns or 'parameters'} must be a mapping, got {data!r}")
        self.data = dict(data)
        self.ns = ns
        self.used: set[str] = set()
        self.warnings = warnings

    def _name(self, key: str) -> str:
        return f"{self.ns}/{key}" if self.ns else key

    def has(self, *keys: str) -> bool:
        return any(k in self.data for k in keys)

    def raw(self, *keys: str) -> Any:
        for k in keys:
            if k in self.data:
                self.used.add(k)
                return self.data[k]
        return None

    @overload
    def num(self, keys: str | tuple[str, ...], default: float, *,
            lo: float | None = None, allow_inf: bool = False) -> float: ...

    @overload
    def num(self, keys: str | tuple[str, ...], default: None, *,
            lo: float | None = None, allow_inf: bool = False) -> float | None: ...

    def num(self, keys: str | tuple[str, ...], default: float | None, *,
            lo: float | None = None, allow_inf: bool = False) -> float | None:
        keys = (keys,) if isinstance(keys, str) else keys
        v = self.raw(*keys)
        if v is None:
            return default
        k = next(k for k in keys if k in self.data)
        v = typed_param(self._name(k), v, float)
        if math.isnan(v) or (math.isinf(v) and not allow_inf):
            raise ConfigError(f"parameter {self._name(k)} must be finite, got {v!r}")
        if lo is not None and v < lo:
            raise ConfigError(f"parameter {self._name(k)} must be >= {lo:g}, got {v!r}")
        return v

    def int_(self, keys: str | tuple[str, ...], default: int, *, lo: int | None = None) -> int:
        keys = (keys,) if isinstance(keys, str) else keys
        v = self.raw(*keys)
        if v is None:
            return default
        k = next(k for k in keys if k in self.data)
        if isinstance(v, float) and v.is_integer():
            v = int(v)  # ROS files write 2.0 for ints at times
        v = typed_param(self._name(k), v, int)
        if lo is not None and v < lo:
            raise ConfigError(f"parameter {self._name(k)} must be >= {lo}, got {v!r}")
        return int(v)

    def bool_(self, keys: str | tuple[str, ...], default: bool) -> bool:
        keys = (keys,) if isinstance(keys, str) else keys
        v = self.raw(*keys)
        if v is None:
            return default
        k = next(k for k in keys if k in self.data)
        return bool(typed_param(self._name(k), v, bool))

    def str_(self, keys: str | tuple[str, ...], default: str) -> str:
        keys = (keys,) if isinstance(keys, str) else keys
        v = self.raw(*keys)
        if v is None:
            return default
        k = next(k for k in keys if k in self.data)
        return str(typed_param(self._name(k), v, str))

    def ignore(self, *keys: str) -> None:
        self.used.update(k for k in keys if k in self.data)

    def finish(self, skip: set[str] = frozenset()) -> None:  # type: ignore[assignment]
        for k in self.data:
            if k not in self.used and k not in skip:
                msg = f"unknown parameter {self._name(k)} (ignored)"
                self.warnings.append(msg)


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


# ----------------------------------------------------------------------------- parsing

_DWA_KEYS: dict[str, tuple[tuple[str, ...], str, str]] = {
    # field: (ROS names, newest first), kind
    "max_vel_x_mps": (("max_vel_x",), "num", ""),
    "min_vel_x_mps": (("min_vel_x",), "num", ""),
    "max_vel_y_mps": (("max_vel_y",), "num", ""),
    "min_vel_y_mps": (("min_vel_y",), "num", ""),
    "max_vel_trans_mps": (("max_vel_trans", "max_trans_vel"), "num", "pos"),
    "min_vel_trans_mps": (("min_vel_trans", "min_trans_vel"), "num", "pos"),
    "max_vel_theta_radps": (("max_vel_theta", "max_rot_vel"), "num", "pos"),
    "min_vel_theta_radps": (("min_vel_theta", "min_rot_vel"), "num", "pos"),
    "acc_lim_x_mps2": (("acc_lim_x",), "num", "pos"),
    "acc_lim_y_mps2": (("acc_lim_y",), "num", "pos"),
    "acc_lim_theta_radps2": (("acc_lim_theta", "acc_lim_th"), "num", "pos"),
    "sim_time_s": (("sim_time",), "num", "pos"),
    "sim_granularity_m": (("sim_granularity",), "num", "pos"),
    "angular_sim_granularity_rad": (("angular_sim_granularity",), "num", "pos"),
    "vx_samples": (("vx_samples",), "int", ""),
    "vy_samples": (("vy_samples",), "int", ""),
    "vth_samples": (("vth_samples", "vtheta_samples"), "int", ""),
    "path_distance_bias": (("path_distance_bias",), "num", "pos"),
    "goal_distance_bias": (("goal_distance_bias",), "num", "pos"),
    "occdist_scale": (("occdist_scale",), "num", "pos"),
    "twirling_scale": (("twirling_scale",), "num", "pos"),
    "forward_point_distance_m": (("forward_point_distance",), "num", "pos"),
    "stop_time_buffer_s": (("stop_time_buffer",), "num", "pos"),
    "scaling_speed_mps": (("scaling_speed",), "num", "pos"),
    "max_scaling_factor": (("max_scaling_factor",), "num", "pos"),
    "oscillation_reset_dist_m": (("oscillation_reset_dist",), "num", "pos"),
    "oscillation_reset_angle_rad": (("oscillation_reset_angle",), "num", "pos"),
    "xy_goal_tolerance_m": (("xy_goal_tolerance",), "num", "pos"),
    "yaw_goal_tolerance_rad": (("yaw_goal_tolerance",), "num", "pos"),
    "latch_xy_goal_tolerance": (("latch_xy_goal_tolerance",), "bool", ""),
    "trans_stopped_vel_mps": (("trans_stopped_vel",), "num", "pos"),
    "theta_stopped_vel_radps": (("theta_stopped_vel", "rot_stopped_vel"), "num", "pos"),
    "prune_plan": (("prune_plan",), "bool", ""),
    "discretize_by_time": (("discretize_by_time",), "bool", ""),
    "holonomic": (("holonomic_robot",), "bool", ""),
}
#: DWAPlannerROS keys with no effect here (visualisation, or derived elsewhere)
_DWA_NO_EFFECT = {
    "sim_period", "publish_traj_pc", "publish_cost_grid_pc", "publish_cost_grid",
    "global_frame_id", "restore_defaults", "meter_scoring", "acc_lim_trans", "odom_topic",
    "use_dwa",
}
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


def _dwa_from(r: _Reader, footprint: tuple[tuple[float, float], ...],
              controller_frequency_hz: float, holonomic: bool) -> DWAConfig:
    kw: dict[str, Any] = {}
    for fname, (names, kind, rule) in _DWA_KEYS.items():
        default = getattr(DWAConfig, fname)
        default = _DWA_ROS_DEFAULTS.get(fname, default)
        if kind == "num":
            kw[fname] = r.num(names, default, lo=0.0 if rule == "pos" else None)
        elif kind == "int":
            kw[fname] = r.int_(names, default, lo=1)
        else:
            kw[fname] = r.bool_(names, default)
    if r.has("use_dwa") and r.data["use_dwa"] is False:
        raise ConfigError(f"{r.ns}/use_dwa: false (trajectory rollout with continued "
                          "acceleration) is not implemented; use use_dwa: true")
    if r.has("sim_period"):
        log.info("%s/sim_period is derived from controller_frequency (as DWAPlannerROS does)",
                 r.ns)
    r.ignore(*_DWA_NO_EFFECT)
    r.finish()
    kw["holonomic"] = bool(kw["holonomic"]) or holonomic
    if not kw["holonomic"] and (kw["max_vel_y_mps"] != 0 or kw["min_vel_y_mps"] != 0):
        log.info("%s: max_vel_y / min_vel_y / vy_samples ignored for a non-holonomic base",
                 r.ns)
    kw["sim_period_s"] = 1.0 / controller_frequency_hz
    kw["footprint"] = footprint
    return DWAConfig(**kw)


def _footprint(value: Any, where: str) -> tuple[tuple[float, float], ...] | None:

    try:
        return parse_footprint(value)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None


def _plugins(r: _Reader, ns: str, static_map: bool | None) -> tuple[PluginSpec, ...]:
    raw = r.raw("plugins")
    if raw is None:  # pre-hydro layout: static_map decides the static layer
        out = []
        if static_map:
            out.append(PluginSpec("static_layer", "costmap_2d::StaticLayer"))
        out.append(PluginSpec("obstacle_layer", "costmap_2d::ObstacleLayer"))
        out.append(PluginSpec("inflation_layer", "costmap_2d::InflationLayer"))
        return tuple(out)
    if not isinstance(raw, list):
        raise ConfigError(f"{ns}/plugins must be a list of {{name, type}}, got {raw!r}")
    out = []
    for i, p in enumerate(raw):
        if not isinstance(p, Mapping) or "name" not in p or "type" not in p:
            raise ConfigError(f"{ns}/plugins[{i}] must be {{name: ..., type: ...}}, got {p!r}")
        if p["type"] not in LAYER_TYPES:
            raise ConfigError(f"{ns}/plugins[{i}]: unknown layer type {p['type']!r}; "
                              f"known: {', '.join(LAYER_TYPES)}")
        out.append(PluginSpec(str(p["name"]), str(p["type"])))
    return tuple(out)


def _costmap_from(data: Mapping[str, Any], ns: str, warnings: list[str]) -> CostmapConfig:
    r = _Reader(data, ns, warnings)
    static_map = r.bool_("static_map", False) if r.has("static_map") else None
    plugins = _plugins(r, ns, static_map)
    fp = _footprint(r.raw("footprint"), f"{ns}/footprint")
    robot_radius = r.num("robot_radius", 0.46, lo=0.0)
    if fp is None and not robot_radius > 0:
        raise ConfigError(f"parameter {ns}/robot_radius must be > 0 without a footprint, "
                          f"got {robot_radius!r}")
    top = {
        "inflation_radius": r.num("inflation_radius", 0.55, lo=0.0),
        "cost_scaling_factor": r.num("cost_scaling_factor", 10.0, lo=0.0),
        "obstacle_range": r.num("obstacle_range", 2.5, lo=0.0),
        "raytrace_range": r.num("raytrace_range", 3.0, lo=0.0),
        "max_obstacle_height": r.num("max_obstacle_height", 2.0, lo=0.0),
        "min_obstacle_height": r.num("min_obstacle_height", 0.0),
        "track_unknown_space": r.bool_("track_unknown_space", False),
        "observation_sources": r.raw("observation_sources"),
    }
    kw: dict[str, Any] = dict(
        name=ns, plugins=plugins,
        global_frame=r.str_("global_frame", "map").lstrip("/"),
        robot_base_frame=r.str_("robot_base_frame", "base_link").lstrip("/"),
        update_frequency_hz=r.num("update_frequency", 5.0, lo=0.0),
        publish_frequency_hz=r.num("publish_frequency", 0.0, lo=0.0),
        rolling_window=r.bool_("rolling_window", False),
        width_m=r.num("width", 10.0, lo=0.0), height_m=r.num("height", 10.0, lo=0.0),
        resolution_m=r.num("resolution", 0.05, lo=0.0),
        origin_x_m=r.num("origin_x", 0.0), origin_y_m=r.num("origin_y", 0.0),
        footprint=fp, robot_radius_m=robot_radius,
        footprint_padding_m=r.num("footprint_padding", 0.01, lo=0.0),
        transform_tolerance_s=r.num("transform_tolerance", 0.3, lo=0.0),
    )
    if not kw["resolution_m"] > 0:
        raise ConfigError(f"parameter {ns}/resolution must be > 0, got {kw['resolution_m']!r}")
    r.ignore("map_type", "map_topic", "always_send_full_costmap", "publish_voxel_map",
             "footprint_topic", "use_maximum", "static_map")
    sources: list[ObservationSource] = []
    plugin_names = {p.name for p in plugins}
    for p in plugins:
        sub = r.raw(p.name)
        # the thesis names its static layer "static_map", which is also the old boolean
        # parameter: ROS' parameter server then has no namespace for it (defaults apply)
        sub = sub if isinstance(sub, Mapping) else {}
        pr = _Reader(sub, f"{ns}/{p.name}", warnings)
        pr.bool_("enabled", True)
        if p.kind == "inflation":
            kw["inflation_radius_m"] = pr.num("inflation_radius", top["inflation_radius"], lo=0.0)
            kw["cost_scaling_factor"] = pr.num("cost_scaling_factor",
                                               top["cost_scaling_factor"], lo=0.0)
            kw["inflate_unknown"] = pr.bool_("inflate_unknown", False)
        elif p.kind == "static":
            kw["lethal_cost_threshold"] = pr.int_("lethal_cost_threshold", 100, lo=0)
            kw["unknown_cost_value"] = pr.int_("unknown_cost_value", -1)
            kw["trinary_costmap"] = pr.bool_("trinary_costmap", True)
            kw["track_unknown_static"] = pr.bool_("track_unknown_space", True)
            pr.ignore("map_topic", "first_map_only", "subscribe_to_updates", "use_maximum")
        elif p.kind == "obstacle":
            kw["track_unknown_space"] = pr.bool_("track_unknown_space",
                                                 top["track_unknown_space"])
            names = pr.raw("observation_sources")
            names = top["observation_sources"] if names is None else names
            names_l = str(names).split() if names else []
            for sname in names_l:
                spec = pr.raw(sname)
                if spec is None:
                    spec = r.raw(sname)  # pre-hydro: sources at the costmap level
                if spec is None:
                    raise ConfigError(f"{ns}/{p.name}: observation source {sname!r} has no "
                                      "parameters")
                sources.append(replace(_source_from(spec, f"{ns}/{p.name}/{sname}", sname,
                                                    top, pr, warnings), layer=p.name))
            pr.ignore("combination_method", "footprint_clearing_enabled", "max_obstacle_height",
                      "obstacle_range", "raytrace_range", "z_voxels", "z_resolution",
                      "origin_z", "unknown_threshold", "mark_threshold", "publish_voxel_map")
        pr.finish()
    if not sources:
        # pre-hydro layout without a plugins list: sources named at the costmap level
        names = top["observation_sources"]
        for sname in (str(names).split() if names else []):
            spec = r.raw(sname)
            if spec is not None:
                sources.append(_source_from(spec, f"{ns}/{sname}", sname, top, r, warnings))
    kw["sources"] = tuple(sources)
    kw.setdefault("inflation_radius_m", top["inflation_radius"])
    kw.setdefault("cost_scaling_factor", top["cost_scaling_factor"])
    kw.setdefault("track_unknown_space", top["track_unknown_space"])
    r.finish(skip=plugin_names)
    return CostmapConfig(**kw)


def _source_from(spec: Any, where: str, name: str, top: dict[str, Any], parent: _Reader,
                 warnings: list[str]) -> ObservationSource:
    sr = _Reader(spec, where, warnings)
    data_type = sr.str_("data_type", "LaserScan")
    if data_type not in DATA_TYPES:
        raise ConfigError(f"{where}/data_type must be LaserScan, PointCloud or PointCloud2, "
                          f"got {data_type!r}")
    obstacle_range = parent.num("obstacle_range", top["obstacle_range"], lo=0.0)
    raytrace_range = parent.num("raytrace_range", top["raytrace_range"], lo=0.0)
    max_h = parent.num("max_obstacle_height", top["max_obstacle_height"], lo=0.0)
    out = ObservationSource(
        name=name,
        topic=sr.str_("topic", name),
        sensor_frame=sr.str_("sensor_frame", ""),
        data_type=data_type,
        marking=sr.bool_("marking", True),
        clearing=sr.bool_("clearing", False),
        inf_is_valid=sr.bool_("inf_is_valid", False),
        obstacle_range_m=sr.num("obstacle_range", obstacle_range, lo=0.0),
        raytrace_range_m=sr.num("raytrace_range", raytrace_range, lo=0.0),
        min_obstacle_height_m=sr.num("min_obstacle_height", top["min_obstacle_height"]),
        max_obstacle_height_m=sr.num("max_obstacle_height", max_h, lo=0.0),
        expected_update_rate_s=sr.num("expected_update_rate", 0.0, lo=0.0),
        observation_persistence_s=sr.num("observation_persistence", 0.0, lo=0.0),
    )
    sr.finish()
    return out


_MOVE_BASE_KEYS = {
    "controller_frequency": "controller_frequency_hz",
    "planner_frequency": "planner_frequency_hz",
    "planner_patience": "planner_patience_s",
    "controller_patience": "controller_patience_s",
    "conservative_reset_dist": "conservative_reset_dist_m",
    "oscillation_timeout": "oscillation_timeout_s",
    "oscillation_distance": "oscillation_distance_m",
}
_MOVE_BASE_NO_EFFECT = {"shutdown_costmaps", "make_plan_clear_costmap",
                        "make_plan_add_unreachable_goal", "restore_defaults", "use_sim_time"}
_PLANNER_KEYS: dict[str, dict[str, type]] = {
    "GlobalPlanner": {
        "old_navfn_behavior": bool, "use_quadratic": bool, "use_dijkstra": bool,
        "use_grid_path": bool, "allow_unknown": bool, "planner_window_x": float,
        "planner_window_y": float, "default_tolerance": float, "publish_scale": int,
        "planner_costmap_publish_frequency": float, "lethal_cost": int, "neutral_cost": int,
        "cost_factor": float, "publish_potential": bool, "orientation_mode": int,
        "orientation_window_size": int, "outline_map": bool, "visualize_potential": bool,
    },
    "NavfnROS": {
        "allow_unknown": bool, "planner_window_x": float, "planner_window_y": float,
        "default_tolerance": float, "visualize_potential": bool,
    },
}


def _planner_from(data: Any, ns: str, warnings: list[str]) -> dict[str, Any]:
    r = _Reader(data or {}, ns, warnings)
    out: dict[str, Any] = {}
    for key, typ in _PLANNER_KEYS[ns].items():
        if not r.has(key):
            continue
        if typ is bool:
            out[key] = r.bool_(key, False)
        elif typ is int:
            out[key] = r.int_(key, 0)
        else:
            out[key] = r.num(key, 0.0)
    for key in ("planner_window_x", "planner_window_y", "default_tolerance", "neutral_cost",
                "cost_factor", "lethal_cost"):
        if key in out and out[key] < 0:
            raise ConfigError(f"parameter {ns}/{key} must be >= 0, got {out[key]!r}")
    if "lethal_cost" in out and not 1 <= out["lethal_cost"] <= 255:
        raise ConfigError(f"parameter {ns}/lethal_cost must be in [1, 255], "
                          f"got {out['lethal_cost']!r}")
    if "orientation_mode" in out and not 0 <= out["orientation_mode"] <= 6:
        raise ConfigError(f"parameter {ns}/orientation_mode must be in [0, 6], "
                          f"got {out['orientation_mode']!r}")
    r.finish()
    # keys ROS' planner reads that depthnav's planner has no use for: say so, do not drop
    # them silently (planner_window_x, outline_map, visualize_potential ...)
    effective = {f.name for f in fields(GlobalPlannerConfig)} | set(PLANNER_ROS_NAMES)
    for key in out:
        if key not in effective:
            warnings.append(f"parameter {ns}/{key} has no effect in depthnav; ignored")
    return out


def _recoveries(r: _Reader, mb: dict[str, Any], tree: Mapping[str, Any], circumscribed: float,
                warnings: list[str]) -> tuple[RecoverySpec, ...]:
    raw = r.raw("recovery_behaviors")
    if raw is None:
        specs = [("conservative_reset", "clear_costmap_recovery/ClearCostmapRecovery")]
        if mb["clearing_rotation_allowed"]:
            specs.append(("rotate_recovery", "rotate_recovery/RotateRecovery"))
        specs.append(("aggressive_reset", "clear_costmap_recovery/ClearCostmapRecovery"))
        if mb["clearing_rotation_allowed"]:
            specs.append(("rotate_recovery", "rotate_recovery/RotateRecovery"))
    else:
        if not isinstance(raw, list):
            raise ConfigError(f"recovery_behaviors must be a list of {{name, type}}, got {raw!r}")
        specs = []
        for i, p in enumerate(raw):
            if not isinstance(p, Mapping) or "name" not in p or "type" not in p:
                raise ConfigError(f"recovery_behaviors[{i}] must be {{name, type}}, got {p!r}")
            if p["type"] not in RECOVERY_TYPES:
                raise ConfigError(f"recovery_behaviors[{i}]: unknown type {p['type']!r}; "
                                  f"known: {', '.join(RECOVERY_TYPES)}")
            specs.append((str(p["name"]), str(p["type"])))
    out = []
    for name, typ in specs:
        sub = tree.get(name) or {}
        sr = _Reader(sub, name, warnings)
        r.ignore(name)
        if name == "conservative_reset":
            default = mb["conservative_reset_dist_m"]
        elif name == "aggressive_reset":
            default = 4.0 * circumscribed
        else:
            default = 3.0
        dist = sr.num("reset_distance", default, lo=0.0)
        layers = sr.raw("layer_names")
        if layers is None:
            layers_t: tuple[str, ...] = ("obstacles",)  # clear_costmap_recovery's default
        elif isinstance(layers, list) and all(isinstance(x, str) for x in layers):
            layers_t = tuple(x.rsplit("/", 1)[-1] for x in layers)
        else:
            raise ConfigError(f"parameter {name}/layer_names must be a list of layer names, "
                              f"got {layers!r}")
        # keys depthnav does not implement: a value that would change what ROS does is warned
        for key, ros_default in (("affected_maps", "both"), ("invert_area_to_clear", False),
                                 ("force_updating", False)):
            v = sr.raw(key)
            if v is not None and v != ros_default:
                warnings.append(f"parameter {name}/{key} = {v!r} is not implemented in depthnav"
                                f" (it behaves as {ros_default!r}: both costmaps, outside the "
                                "square, updated at their next cycle)")
        sr.ignore("sim_granularity", "frequency")
        sr.finish()
        out.append(RecoverySpec(name, typ, dist, layers_t))
    return tuple(out)


#: RotateRecovery's limits, read from ``TrajectoryPlannerROS/`` as rotate_recovery.cpp does:
#: MoveBaseParams field -> (current name, deprecated name, ROS default, DWAConfig field of
#: depthnav's fallback)
_ROTATE_KEYS = {
    "rotate_max_vel_radps": ("max_vel_theta", "max_rotational_vel", 1.0, "max_vel_theta_radps"),
    "rotate_acc_lim_radps2": ("acc_lim_theta", "acc_lim_th", 3.2, "acc_lim_theta_radps2"),
    "rotate_min_vel_radps": ("min_in_place_vel_theta", "min_in_place_rotational_vel", 0.4,
                             "min_vel_theta_radps"),
}


def _rotate_limits(tree: Mapping[str, Any], mb: MoveBaseParams, dwa: DWAConfig,
                   warnings: list[str]) -> dict[str, float]:
    """The rotate recovery's limits.  ROS (rotate_recovery.cpp) reads them from the
    ``TrajectoryPlannerROS`` namespace whatever the local planner is; a key set there is
    used as is.  A key missing there would be ROS' default (1.0 rad/s, 3.2 rad/s^2,
    0.4 rad/s), which can exceed what a DWA robot allows: depthnav then falls back to the
    local planner's limit (min of ROS' default and DWA's max / acc; DWA's ``min_vel_theta``
    for the slowest turn) and says so (a warning naming the key, when the robot has a
    rotate recovery)."""
    raw = tree.get("TrajectoryPlannerROS")
    if raw is not None and not isinstance(raw, Mapping):
        raise ConfigError(f"TrajectoryPlannerROS must be a mapping, got {raw!r}")
    tp = _Reader(raw or {}, "TrajectoryPlannerROS", [])
    rotates = any(s.kind == "rotate" for s in mb.recovery_behaviors)
    out: dict[str, float] = {}
    for fname, (key, old, ros_default, dwa_field) in _ROTATE_KEYS.items():
        v = tp.num((key, old), None, lo=0.0)
        if v is not None:
            out[fname] = v
            continue
        local = float(getattr(dwa, dwa_field))
        out[fname] = local if fname == "rotate_min_vel_radps" else min(ros_default, local)
        if rotates and out[fname] != ros_default:
            warnings.append(
                f"parameter TrajectoryPlannerROS/{key} not set: the rotate recovery uses "
                f"{out[fname]:g} from the local planner (ROS would use its default "
                f"{ros_default:g}); set it to choose")
    return out


def _check_layer_names(mb: MoveBaseParams, costmaps: Mapping[str, CostmapConfig],
                       warnings: list[str]) -> None:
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
                warnings.append(f"parameter {spec.name}/layer_names: {name!r} is not an "
                                "obstacle layer; depthnav clears obstacle layers only (ROS "
                                "would reset it)")
            elif name not in obstacle:
                warnings.append(f"parameter {spec.name}/layer_names: no obstacle plugin named "
                                f"{name!r} (plugins: {', '.join(sorted(obstacle)) or 'none'});"
                                " this recovery clears nothing")


def _merge(dst: dict[str, Any], src: Mapping[str, Any]) -> dict[str, Any]:
    for k, v in src.items():
        if isinstance(v, Mapping) and isinstance(dst.get(k), Mapping):
            dst[k] = _merge(dict(dst[k]), v)
        else:
            dst[k] = copy.deepcopy(v)
    return dst


def nav_config_from_mapping(tree: Mapping[str, Any], *, source: str = "",
                            holonomic: bool = False) -> NavConfig:
    """Build a :class:`NavConfig` from a move_base parameter tree (see the module doc).

    Raises
    ------
    ConfigError
        Wrong types, negative distances / radii, unknown planner or layer names, a footprint
        of fewer than 3 points.
    """
    if not isinstance(tree, Mapping):
        raise ConfigError(f"a navigation configuration must be a mapping, got {type(tree)}")
    tree = dict(tree)
    if "move_base" in tree and isinstance(tree["move_base"], Mapping) and len(tree) == 1:
        tree = dict(tree["move_base"])
    warnings: list[str] = []
    common = tree.pop("costmap_common", None) or {}
    if not isinstance(common, Mapping):
        raise ConfigError(f"costmap_common must be a mapping, got {common!r}")
    r = _Reader(tree, "", warnings)
    mb: dict[str, Any] = {
        "base_global_planner": r.str_("base_global_planner", "navfn/NavfnROS"),
        "base_local_planner": r.str_("base_local_planner", "dwa_local_planner/DWAPlannerROS"),
        "recovery_behavior_enabled": r.bool_("recovery_behavior_enabled", True),
        "clearing_rotation_allowed": r.bool_("clearing_rotation_allowed", True),
        "max_planning_retries": r.int_("max_planning_retries", -1),
    }
    defaults: dict[str, Any] = {f.name: f.default for f in fields(MoveBaseParams)}
    for key, fname in _MOVE_BASE_KEYS.items():
        mb[fname] = r.num(key, float(defaults[fname]), lo=0.0)
    r.ignore(*_MOVE_BASE_NO_EFFECT)
    costmaps = {}
    for ns in ("global_costmap", "local_costmap"):
        data = _merge(copy.deepcopy(dict(common)), r.raw(ns) or {})
        costmaps[ns] = _costmap_from(data, ns, warnings)
    fp = costmaps["local_costmap"].footprint
    if fp is None:
        rr = costmaps["local_costmap"].robot_radius_m
        fp = tuple((rr * math.cos(a), rr * math.sin(a))
                   for a in (2 * math.pi * i / 16 for i in range(16)))
    pad = costmaps["local_costmap"].footprint_padding_m
    fp = tuple((x + math.copysign(pad, x), y + math.copysign(pad, y)) for x, y in fp)
    circ = max(math.hypot(x, y) for x, y in fp)
    mb["recovery_behaviors"] = _recoveries(r, mb, tree, circ, warnings)
    rot = _Reader(tree.get("rotate_recovery") or {}, "rotate_recovery", warnings)
    r.ignore("rotate_recovery")
    rot.ignore("sim_granularity", "frequency")
    rot.finish()
    move_base = MoveBaseParams(**mb)
    local_ns = LOCAL_PLANNERS[move_base.base_local_planner]
    dwa = _dwa_from(_Reader(r.raw(local_ns) or {}, local_ns, warnings), fp,
                    move_base.controller_frequency_hz, holonomic)
    rot_lim = _rotate_limits(tree, move_base, dwa, warnings)
    move_base = replace(move_base, rotate_max_vel_radps=rot_lim["rotate_max_vel_radps"],
                        rotate_acc_lim_radps2=rot_lim["rotate_acc_lim_radps2"],
                        rotate_min_vel_radps=rot_lim["rotate_min_vel_radps"])
    _check_layer_names(move_base, costmaps, warnings)
    planner_ns = GLOBAL_PLANNERS[move_base.base_global_planner]
    planner = _planner_from(r.raw(planner_ns), planner_ns, warnings)
    other = "NavfnROS" if planner_ns == "GlobalPlanner" else "GlobalPlanner"
    r.ignore(other, "TrajectoryPlannerROS")
    vs = _Reader(r.raw("velocity_smoother") or {}, "velocity_smoother", warnings)
    vf = VelocityFilterConfig(
        speed_lim_v_mps=vs.num("speed_lim_v", dwa.max_vel_trans_mps, lo=0.0),
        speed_lim_w_radps=vs.num("speed_lim_w", dwa.max_vel_theta_radps, lo=0.0),
        accel_lim_v_mps2=vs.num("accel_lim_v", dwa.acc_lim_x_mps2, lo=0.0),
        accel_lim_w_radps2=vs.num("accel_lim_w", dwa.acc_lim_theta_radps2, lo=0.0),
        decel_factor=vs.num("decel_factor", 1.0, lo=0.0),
    )
    vs.ignore("frequency", "robot_feedback", "quiet")
    vs.finish()
    r.finish()
    # a shipped preset lists the thesis' files as they were (keys without effect included):
    # said once at debug level, not on every run; a user's file is warned about
    level = logging.DEBUG if source.startswith("preset ") else logging.WARNING
    for w in warnings:
        log.log(level, "%s: %s", source or "navigation config", w)
    return NavConfig(move_base, dwa, planner, costmaps["global_costmap"],
                     costmaps["local_costmap"], vf, tuple(warnings), source)


def load_nav_config(*paths: str | Path, holonomic: bool = False) -> NavConfig:
    """Read ROS parameter files into one move_base tree and parse it.

    Files are merged in order (later values win).  A file whose name starts with
    ``costmap_common`` is loaded into both costmaps; every other file is read as the
    move_base namespace (``DWAPlannerROS:`` / ``global_costmap:`` ... inside it).
    """

    if not paths:
        raise ConfigError("load_nav_config needs at least one parameter file")
    tree: dict[str, Any] = {}
    for p in paths:
        data = read_yaml_mapping(p)
        if Path(p).name.startswith("costmap_common"):
            data = {"costmap_common": data}
        _merge(tree, data)
    return nav_config_from_mapping(tree, source=", ".join(str(p) for p in paths),
                                   holonomic=holonomic)


def _presets_dir() -> Any:
    return resources.files("depthnav.nav") / "presets"


def list_presets() -> list[str]:
    """Names of the shipped presets (``remedi``, ``skid_steer``)."""
    return sorted(p.name[:-5] for p in _presets_dir().iterdir() if p.name.endswith(".yaml"))


def load_preset(name: str, *, holonomic: bool = False) -> NavConfig:
    """Load a shipped preset by name (ConfigError listing the presets when unknown)."""
    import yaml

    f = _presets_dir() / f"{name}.yaml"
    if not f.is_file():
        raise ConfigError(f"unknown navigation preset {name!r}; known: {', '.join(list_presets())}")
    return nav_config_from_mapping(yaml.safe_load(f.read_text()), source=f"preset {name}",
                                   holonomic=holonomic)

