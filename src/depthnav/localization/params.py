"""robot_localization and amcl / nav2_amcl parameter files -> depthnav configs.

Layouts read (as users have them): ROS 1 flat (``frequency: 30``), ROS 1 namespaced
(``ekf_se: {frequency: 30, ...}``) and ROS 2 (``ekf_filter_node: {ros__parameters: {...}}``),
several nodes in one file: the node whose keys are the filter's is chosen, or the one named
by ``node``.  Keys keep their ROS names; angles in amcl files are radians already.  An unknown
key is a warning naming it (such files configure other nodes too); a known key with a wrong
type or range is a ConfigError naming key, value and file.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from depthnav.core.errors import ConfigError
from depthnav.io.params import read_yaml_mapping, typed_param
from depthnav.localization.fusion import FilterConfig, SensorConfig

__all__ = [
    "LoadedParams",
    "filter_config_from_mapping",
    "amcl_config_from_mapping",
    "load_amcl_params",
    "load_filter_params",
    "read_param_file",
    "ros_nodes",
    "select_node",
]

#: keys that mark a robot_localization filter node
FILTER_MARKERS = ("frequency", "two_d_mode", "process_noise_covariance", "odom0", "imu0",
                  "pose0", "twist0", "world_frame", "sensor_timeout")
#: keys that mark an amcl node
AMCL_MARKERS = ("min_particles", "max_particles", "kld_err", "pf_err", "laser_model_type",
                "odom_model_type", "robot_model_type", "update_min_d", "recovery_alpha_slow")

#: robot_localization keys with no meaning offline (accepted with a note)
FILTER_NO_EFFECT = frozenset({
    "publish_tf", "publish_acceleration", "print_diagnostics", "debug", "debug_out_file",
    "transform_time_offset", "transform_timeout", "smooth_lagged_data", "history_length",
    "dynamic_process_noise_covariance", "use_control", "stamped_control", "control_timeout",
    "control_config", "acceleration_limits", "deceleration_limits", "acceleration_gains",
    "deceleration_gains", "permit_corrected_publication", "reset_on_time_jump",
    "predict_to_current_time", "use_sim_time", "gravitational_acceleration",
    "disabled_at_startup", "tf_prefix", "qos_overrides", "clear_params",
})
_SENSOR_RE = re.compile(r"^(odom|imu|pose|twist)(\d+)(?:_(.+))?$")
_SENSOR_NO_EFFECT = frozenset({"queue_size", "nodelay", "pose_use_child_frame"})


@dataclass
class LoadedParams:
    """A parsed parameter file: the config, the node used, warnings naming ignored keys."""

    config: Any
    node: str
    warnings: list[str] = field(default_factory=list)
    source: str = ""


#: the largest parameter file read (bytes)
MAX_PARAM_BYTES = 16 * 1024 * 1024


def read_param_file(path: str | Path) -> dict[str, Any]:
    """A YAML mapping from a parameter file (:func:`depthnav.io.params.read_yaml_mapping`:
    regular files only, bounded, UTF-8, alias-safe); InputError naming the file otherwise."""
    return read_yaml_mapping(path)


def ros_nodes(data: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``{node_name: {param: value}}`` of a ROS 1 or ROS 2 parameter mapping.

    ROS 2: every ``<node>: ros__parameters:`` block (nested groups joined with dots);
    ROS 1: the top-level scalars form node ``""``, each top-level mapping a node.
    """
    nodes: dict[str, dict[str, Any]] = {}

    def flat(prefix: str, node: Mapping[str, Any], out: dict[str, Any]) -> None:
        for k, v in node.items():
            if isinstance(v, Mapping):
                flat(f"{prefix}{k}.", v, out)
            else:
                out[f"{prefix}{k}"] = v

    def find(path: list[str], node: Any) -> None:
        if not isinstance(node, Mapping):
            return
        for k, v in node.items():
            if k == "ros__parameters" and isinstance(v, Mapping):
                out: dict[str, Any] = {}
                flat("", v, out)
                nodes["/".join(path) or "/"] = out
            else:
                find([*path, str(k)], v)

    find([], data)
    if nodes:
        return {k.strip("/").split("/")[-1] or k: v for k, v in nodes.items()}
    top = {str(k): v for k, v in data.items() if not isinstance(v, Mapping)}
    if top:
        nodes[""] = top
    for k, v in data.items():
        if isinstance(v, Mapping):
            out: dict[str, Any] = {}
            flat("", v, out)
            nodes[str(k).strip("/").split("/")[-1]] = out
    return nodes


def select_node(nodes: Mapping[str, Mapping[str, Any]], markers: tuple[str, ...],
                node: str | None, what: str, source: str) -> tuple[str, Mapping[str, Any]]:
    """The node named ``node``, else the only one holding one of ``markers``.

    Parameters
    ----------
    nodes : mapping
        Node name -> its flattened parameters (:func:`ros_nodes`).
    markers : tuple of str
        Parameter names that identify the wanted kind of node.
    node : str or None
        The node to take (``--node``); None: find it by ``markers``.
    what : str
        The kind of node, for the messages (``"amcl"``...).
    source : str
        The file the nodes come from, for the messages.

    Raises
    ------
    ConfigError
        ``node`` is absent, or no node or several nodes hold a marker.
    """
    if node is not None:
        if node not in nodes:
            raise ConfigError(f"node {node!r} not in {source}; it has: "
                              f"{', '.join(repr(n) for n in nodes) or 'no nodes'}")
        return node, nodes[node]
    hits = [n for n, p in nodes.items() if any(m in p for m in markers)]
    if not hits:
        raise ConfigError(f"{source} holds no {what} parameters (none of "
                          f"{', '.join(markers[:4])}...)")
    if len(hits) > 1:
        raise ConfigError(f"{source} holds several {what} nodes ({', '.join(hits)}); "
                          "choose one with --node")
    return hits[0], nodes[hits[0]]


def _matrix(key: str, value: Any, source: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise ConfigError(f"parameter {key} in {source} must be a list of 225 numbers")
    out = tuple(typed_param(key, v, float, source) for v in value)
    if len(out) != 225:
        raise ConfigError(f"parameter {key} in {source} must have 225 entries (15 x 15), "
                          f"got {len(out)}")
    return out


def filter_config_from_mapping(params: Mapping[str, Any], filter_type: str = "ekf",
                               source: str = "") -> tuple[FilterConfig, list[str]]:
    """One node's robot_localization parameters -> :class:`FilterConfig` and warnings.

    Parameters
    ----------
    params : mapping
        The node's parameters, flattened (``odom0_config``, ``frequency``...).
    filter_type : str
        ``"ekf"`` or ``"ukf"``; a different ``filter_type`` in ``params`` only warns.
    source : str
        Where the parameters come from, for the messages.

    Raises
    ------
    ConfigError
        A parameter has the wrong type or shape.
    """
    warnings: list[str] = []
    kw: dict[str, Any] = {"filter_type": filter_type}
    sensors: dict[str, dict[str, Any]] = {}
    for key, value in params.items():
        m = _SENSOR_RE.match(key)
        if m:
            name = m.group(1) + m.group(2)
            s = sensors.setdefault(name, {})
            sub = m.group(3)
            if sub is None:
                s["topic"] = typed_param(key, value, str, source)
            elif sub == "config":
                if not isinstance(value, list | tuple) or len(value) != 15:
                    raise ConfigError(f"parameter {key} in {source} must be 15 booleans, "
                                      f"got {value!r}")
                s["config"] = tuple(typed_param(key, v, bool, source) for v in value)
            elif sub in ("differential", "relative", "remove_gravitational_acceleration"):
                s[sub] = typed_param(key, value, bool, source)
            elif sub == "pose_rejection_threshold" or (sub == "rejection_threshold"
                                                       and m.group(1) == "pose"):
                s["pose_rejection_threshold"] = typed_param(key, value, float, source)
            elif sub == "rejection_threshold" and m.group(1) == "twist":
                s["twist_rejection_threshold"] = typed_param(key, value, float, source)
            elif sub in ("twist_rejection_threshold", "angular_velocity_rejection_threshold",
                         "linear_acceleration_rejection_threshold"):
                v = typed_param(key, value, float, source)
                s["twist_rejection_threshold"] = min(v, s.get("twist_rejection_threshold",
                                                              math.inf))
            elif sub in _SENSOR_NO_EFFECT:
                pass
            else:
                warnings.append(f"unknown parameter {key} ignored")
            continue
        if key == "frequency":
            kw["frequency_hz"] = typed_param(key, value, float, source)
        elif key == "sensor_timeout":
            kw["sensor_timeout_s"] = typed_param(key, value, float, source)
        elif key == "two_d_mode":
            kw["two_d_mode"] = typed_param(key, value, bool, source)
        elif key in ("process_noise_covariance", "initial_estimate_covariance"):
            kw[key] = _matrix(key, value, source)
        elif key == "initial_state":
            if not isinstance(value, list | tuple) or len(value) != 15:
                raise ConfigError(f"parameter initial_state in {source} must be 15 numbers")
            kw["initial_state"] = tuple(typed_param(key, v, float, source) for v in value)
        elif key in ("alpha", "kappa", "beta"):
            kw[key] = typed_param(key, value, float, source)
        elif key == "filter_type":
            ft = typed_param(key, value, str, source)
            if ft != filter_type:
                warnings.append(f"filter_type {ft!r} in the file; running {filter_type!r}")
        elif key in ("map_frame", "odom_frame", "base_link_frame", "world_frame"):
            kw[key] = typed_param(key, value, str, source)
        elif key in FILTER_NO_EFFECT or key.endswith(("_queue_size", "_nodelay")):
            continue
        else:
            warnings.append(f"unknown parameter {key} ignored")
    built = []
    for name in sensors:  # the file's order
        s = sensors[name]
        if "topic" not in s:
            warnings.append(f"{name}_* parameters without a {name} topic ignored")
            continue
        if "config" not in s:
            s["config"] = (False,) * 15
            warnings.append(f"{name} has no {name}_config: it fuses nothing")
        built.append(SensorConfig(name=name, **s))
    kw["sensors"] = tuple(built)
    return FilterConfig(**kw), warnings


def load_filter_params(path: str | Path, filter_type: str = "ekf",
                       node: str | None = None) -> LoadedParams:
    """Read a robot_localization YAML file (see the module docstring): ``path`` the file,
    ``filter_type`` ``"ekf"`` or ``"ukf"``, ``node`` the node to take (None: the only
    robot_localization node in the file)."""
    data = read_param_file(path)
    nodes = ros_nodes(data)
    name, params = select_node(nodes, FILTER_MARKERS, node, "robot_localization", str(path))
    cfg, warnings = filter_config_from_mapping(params, filter_type, str(path))
    return LoadedParams(cfg, name, warnings, str(path))


#: amcl (ROS 1) and nav2_amcl key -> (AmclConfig field, type)
AMCL_PARAM_MAP: dict[str, tuple[str, type]] = {
    "min_particles": ("min_particles", int),
    "max_particles": ("max_particles", int),
    "kld_err": ("pf_err", float),
    "kld_z": ("pf_z", float),
    "pf_err": ("pf_err", float),
    "pf_z": ("pf_z", float),
    "odom_model_type": ("robot_model_type", str),
    "robot_model_type": ("robot_model_type", str),
    "laser_model_type": ("laser_model_type", str),
    "laser_max_beams": ("max_beams", int),
    "max_beams": ("max_beams", int),
    "laser_max_range": ("laser_max_range_m", float),
    "laser_min_range": ("laser_min_range_m", float),
    "laser_likelihood_max_dist": ("laser_likelihood_max_dist_m", float),
    "laser_sigma_hit": ("sigma_hit_m", float),
    "sigma_hit": ("sigma_hit_m", float),
    "laser_lambda_short": ("lambda_short", float),
    "lambda_short": ("lambda_short", float),
    "do_beamskip": ("do_beamskip", bool),
    "beam_skip_distance": ("beam_skip_distance_m", float),
    "beam_skip_threshold": ("beam_skip_threshold", float),
    "beam_skip_error_threshold": ("beam_skip_error_threshold", float),
    "update_min_d": ("update_min_d_m", float),
    "update_min_a": ("update_min_a_rad", float),
    "resample_interval": ("resample_interval", int),
    "recovery_alpha_slow": ("recovery_alpha_slow", float),
    "recovery_alpha_fast": ("recovery_alpha_fast", float),
    "selective_resampling": ("selective_resampling", bool),  # Beluga AMCL's name
    "resample_method": ("resample_method", str),  # depthnav's own from here
    "global_temperature": ("global_temperature", float),
    "temperature_decay": ("temperature_decay", float),
    "divergence_reset": ("divergence_reset", float),
    "hypothesis_particles": ("hypothesis_particles", int),
    "hypothesis_temperature": ("hypothesis_temperature", float),
    "hypothesis_random": ("hypothesis_random", float),
    "hypothesis_ratio": ("hypothesis_ratio", float),
    "hypothesis_updates": ("hypothesis_updates", int),
    "set_initial_pose": ("set_initial_pose", bool),
}
for _i in range(1, 6):
    AMCL_PARAM_MAP[f"odom_alpha{_i}"] = (f"alpha{_i}", float)
    AMCL_PARAM_MAP[f"alpha{_i}"] = (f"alpha{_i}", float)
for _z in ("z_hit", "z_short", "z_max", "z_rand"):
    AMCL_PARAM_MAP[f"laser_{_z}"] = (_z, float)
    AMCL_PARAM_MAP[_z] = (_z, float)

#: amcl keys with no meaning offline
AMCL_NO_EFFECT = frozenset({
    "base_frame_id", "odom_frame_id", "global_frame_id", "tf_broadcast", "transform_tolerance",
    "gui_publish_rate", "save_pose_rate", "use_map_topic", "first_map_only",
    "selective_resampling", "scan_topic", "map_topic", "always_reset_initial_pose",
    "use_sim_time", "bond_disable_heartbeat_timeout", "restore_defaults", "qos_overrides",
    "receive_map_topic", "initial_pose.z",
})


def amcl_config_from_mapping(params: Mapping[str, Any], source: str = ""
                             ) -> tuple[Any, list[str]]:
    """One node's amcl / nav2_amcl parameters -> :class:`AmclConfig` and warnings.

    ROS 1 ``initial_pose_x/_y/_a`` and ``initial_cov_xx/_yy/_aa``, nav2's
    ``initial_pose: {x, y, yaw}`` (flattened to ``initial_pose.x``...) are both read.

    Parameters
    ----------
    params : mapping
        The node's parameters, flattened.
    source : str
        Where the parameters come from, for the messages.

    Raises
    ------
    ConfigError
        A parameter has the wrong type.
    """
    from depthnav.localization.amcl import AmclConfig  # numba kernels: only for amcl files

    kw: dict[str, Any] = {}
    warnings: list[str] = []
    pose = list(AmclConfig().initial_pose)
    cov = list(AmclConfig().initial_cov)
    pose_keys = {"initial_pose_x": 0, "initial_pose_y": 1, "initial_pose_a": 2,
                 "initial_pose.x": 0, "initial_pose.y": 1, "initial_pose.yaw": 2}
    cov_keys = {"initial_cov_xx": 0, "initial_cov_yy": 1, "initial_cov_aa": 2}
    has_pose = False
    for key, value in params.items():
        if key in AMCL_PARAM_MAP:
            fname, typ = AMCL_PARAM_MAP[key]
            kw[fname] = typed_param(key, value, typ, source)
        elif key in pose_keys:
            pose[pose_keys[key]] = typed_param(key, value, float, source)
            has_pose = True
        elif key in cov_keys:
            cov[cov_keys[key]] = typed_param(key, value, float, source)
        elif key in AMCL_NO_EFFECT:
            continue
        else:
            warnings.append(f"unknown parameter {key} ignored")
    kw["initial_pose"] = tuple(pose)
    kw["initial_cov"] = tuple(cov)
    if has_pose and "set_initial_pose" not in kw:
        kw["set_initial_pose"] = True
    return AmclConfig(**kw), warnings


def load_amcl_params(path: str | Path, node: str | None = None) -> LoadedParams:
    """Read an amcl (ROS 1) or nav2_amcl (ROS 2) YAML file ``path``; ``node`` the node to
    take (None: the only amcl node in the file)."""
    data = read_param_file(path)
    nodes = ros_nodes(data)
    name, params = select_node(nodes, AMCL_MARKERS, node, "amcl", str(path))
    cfg, warnings = amcl_config_from_mapping(params, str(path))
    return LoadedParams(cfg, name, warnings, str(path))
