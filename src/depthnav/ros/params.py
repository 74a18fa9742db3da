"""Parameter tables of the live nodes: the peers' names and defaults -> depthnav configs.

Middleware-free.  Each node declares a table of :class:`NodeParam` (name, default, type);
the ROS 1 adapter reads them as private parameters (``~name``), the ROS 2 adapter
declares them.  ``*_configs(values)`` turn a complete ``{name: value}`` mapping into the
frozen depthnav configs, raising :class:`~depthnav.core.errors.ConfigError` naming the
parameter on a wrong value (a live update with a bad value is rejected, the old
configuration stays).

Angles are degrees in parameters (as in the peers' files) and radians inside.

**Tilt sign** (``tilt_sign``): depthnav and the thesis' formulas read ``sensor_tilt_angle``
as positive when the camera looks down (``tilt_sign: 1``, the default).  laserscan_kinect's
own shipped YAML writes a downward camera as a negative angle; such a file is read
correctly with ``tilt_sign: -1``.  A negative ``sensor_tilt_angle`` below -5 deg with the
default sign is accepted (a camera may look up) but warned about, naming the fix.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from depthnav.core.errors import ConfigError
from depthnav.geometry.mount import SensorMount
from depthnav.io.params import typed_param
from depthnav.perception.cliff import CliffConfig
from depthnav.perception.floor_calibration import FloorCalibrationConfig, FloorPrior
from depthnav.perception.floor_tracker import TrackerConfig
from depthnav.perception.scan import ScanConfig

__all__ = [
    "CALIBRATE_PARAMS",
    "CLIFF_PARAMS",
    "NODE_PARAMS",
    "NodeParam",
    "SCAN_PROFILES",
    "calibrate_configs",
    "cliff_configs",
    "merged_values",
    "scan_configs",
    "scan_params",
]


@dataclass(frozen=True)
class NodeParam:
    """One node parameter: ROS name, default (its type is the parameter's type), meaning,
    the depthnav field it maps to and whether it has no effect in depthnav."""

    name: str
    default: Any
    doc: str
    maps_to: str = ""
    no_effect: bool = False

    @property
    def type(self) -> type:
        d = self.default
        return bool if isinstance(d, bool) else int if isinstance(d, int) else \
            float if isinstance(d, float) else str


def _table(*params: NodeParam) -> dict[str, NodeParam]:
    return {p.name: p for p in params}


# ---------------------------------------------------------------------- scan
_SCAN_COMMON = (
    NodeParam("range_min", 0.5, "minimum range, m", "ScanConfig.range_min_m"),
    NodeParam("range_max", 5.0, "maximum range, m", "ScanConfig.range_max_m"),
    NodeParam("scan_height", 440, "rows of the band around cy (clipped to the image)",
              "ScanConfig.scan_height"),
    NodeParam("depth_img_row_step", 2, "use every n-th row", "ScanConfig.row_step"),
    NodeParam("cam_model_update", False,
              "rebuild the tables when camera_info changes (otherwise the first is kept)",
              "node"),
    NodeParam("sensor_mount_height", 0.4, "optical centre above the floor, m",
              "SensorMount.height_m"),
    NodeParam("sensor_tilt_angle", 0.0, "tilt, deg, positive down (see tilt_sign)",
              "SensorMount.tilt_rad"),
    NodeParam("ground_remove_en", False, "drop floor pixels", "ScanConfig.ground_remove"),
    NodeParam("ground_margin", 0.05, "floor margin, m", "ScanConfig.ground_margin_m"),
    NodeParam("tilt_compensation_en", False,
              "column projection: tilt-compensated distances (exact: always)",
              "ScanConfig.tilt_compensation"),
    NodeParam("publish_dbg_info", False, "publish debug_image (also only while subscribed)",
              "node"),
    NodeParam("threads_num", 1, "laserscan_kinect's worker threads (depthnav: one core)",
              "", no_effect=True),
    NodeParam("scan_offset", 0.5, "depthimage_to_laserscan's band position; depthnav's band "
              "is always centred on cy", "", no_effect=True),
    # depthnav's own
    NodeParam("projection", "exact", "exact (whole mount) or column (thesis' method)",
              "ScanConfig.projection"),
    NodeParam("sensor_roll_angle", 0.0, "roll, deg, positive when the image's right dips",
              "SensorMount.roll_rad"),
    NodeParam("tilt_sign", 1, "1: sensor_tilt_angle positive down (depthnav, thesis); -1: "
              "negative down (laserscan_kinect's shipped YAML)", "SensorMount.tilt_rad"),
    NodeParam("obstacle_height_max", 0.0, "ignore points higher than this, m (0: no limit)",
              "ScanConfig.obstacle_height_max_m"),
    NodeParam("angle_increment", 0.0, "bin width, deg (0: the camera's pixel pitch)",
              "ScanConfig.angle_increment_rad"),
    NodeParam("scan_time", 1.0 / 30.0, "seconds between scans, copied into the message",
              "ScanConfig.scan_time_s"),
    NodeParam("output_frame_id", "camera_depth_frame", "header.frame_id of the scan",
              "ScanConfig.output_frame_id"),
    NodeParam("min_neighbors", 2, "minimum support: a pixel counts only with this many of its "
              "8 neighbours at its depth (0: off; removes stray pixels)",
              "ScanConfig.min_neighbors"),
    NodeParam("neighbor_tolerance", 0.05, "depth difference, as a fraction of the depth, under "
              "which a neighbour supports a pixel", "ScanConfig.neighbor_tolerance"),
    NodeParam("image_transport", "raw", "raw or compressedDepth (subscribes image/"
              "compressedDepth)", "node"),
    NodeParam("publish_tf", False, "broadcast /tf: the image's frame -> output_frame_id (the "
              "level scan frame at the optical centre, from the current mount)", "node"),
    NodeParam("auto_calibrate", False, "track the mount from the floor (FloorTracker; the "
              "parameters' mount +- auto_calibrate_tolerance is the prior and the fallback)",
              "FloorTracker"),
    NodeParam("auto_calibrate_every", 5, "feed every n-th frame to the tracker", "node"),
    NodeParam("auto_calibrate_tolerance", 0.1, "prior half-width: height m (tilt: x 50 deg)",
              "FloorPrior.rough"),
    NodeParam("qos_reliability", "reliable", "publisher reliability: reliable or best_effort",
              "node (ROS 2)"),
    NodeParam("image_qos_reliability", "best_effort", "camera subscription reliability "
              "(sensor data: best_effort; reliable avoids losing large frames)", "node (ROS 2)"),
    NodeParam("qos_depth", 10, "publisher queue depth", "node"),
    NodeParam("lazy", True, "subscribe to the camera only while someone listens", "node"),
    NodeParam("param_poll_period", 1.0, "ROS 1: seconds between checks of ~parameters "
              "for live updates (0: off)", "node (ROS 1)"),
)

#: profile -> (defaults overriding the table's, input topics (image, camera_info))
SCAN_PROFILES: dict[str, tuple[dict[str, Any], tuple[str, str]]] = {
    # laserscan_kinect (ROS 2 node's declared defaults)
    "laserscan_kinect": ({}, ("image", "camera_info")),
    # depthimage_to_laserscan: one band row, one bin per column, no floor handling
    "depthimage_to_laserscan": (
        {"range_min": 0.45, "range_max": 10.0, "scan_height": 1, "depth_img_row_step": 1,
         "scan_time": 0.033, "projection": "column", "tilt_compensation_en": False,
         "ground_remove_en": False, "cam_model_update": True},
        ("depth", "depth_camera_info"),
    ),
}

#: other spellings of the peers -> the table's name (used when the table has the target):
#: depthimage_to_laserscan's output_frame; ROS 1 cliff_detector's depth_img_step_row/col
#: (its ROS 2 node and laserscan_kinect say depth_img_row_step)
ALIASES = {"output_frame": "output_frame_id", "depth_img_step_row": "depth_img_row_step",
           "depth_img_step_col": "depth_img_col_step"}
SCAN_ALIASES = ALIASES  # kept name


def aliases_for(table: Mapping[str, NodeParam]) -> dict[str, str]:
    """The aliases that apply to ``table`` (alias not in it, target in it)."""
    return {a: t for a, t in ALIASES.items() if a not in table and t in table}


def scan_params(profile: str = "laserscan_kinect") -> dict[str, NodeParam]:
    """The scan node's parameter table with the profile's defaults."""
    if profile not in SCAN_PROFILES:
        raise ConfigError(f"profile must be one of {sorted(SCAN_PROFILES)}, got {profile!r}")
    over = SCAN_PROFILES[profile][0]
    return _table(*(NodeParam(p.name, over.get(p.name, p.default), p.doc, p.maps_to,
                              p.no_effect) for p in _SCAN_COMMON))


# ---------------------------------------------------------------------- calibrate
CALIBRATE_PARAMS = _table(
    NodeParam("range_min", 0.4, "nearest depth used, m", "FloorCalibrationConfig.min_depth_m"),
    NodeParam("range_max", 4.0, "farthest depth used, m", "FloorCalibrationConfig.max_depth_m"),
    NodeParam("mount_height_min", 0.1, "prior: lowest mount, m", "FloorPrior.height_min_m"),
    NodeParam("mount_height_max", 3.0, "prior: highest mount, m", "FloorPrior.height_max_m"),
    NodeParam("tilt_angle_min", -10.0, "prior: smallest tilt, deg (positive down)",
              "FloorPrior.tilt_min_rad"),
    NodeParam("tilt_angle_max", 70.0, "prior: largest tilt, deg", "FloorPrior.tilt_max_rad"),
    NodeParam("ransac_max_iter", 400, "RANSAC iterations",
              "FloorCalibrationConfig.ransac_max_iter"),
    NodeParam("ransac_dist_thresh", 0.01, "RANSAC inlier distance, m",
              "FloorCalibrationConfig.ransac_dist_m"),
    NodeParam("ground_max_points", 6000, "most floor points used",
              "FloorCalibrationConfig.ground_max_points"),
    NodeParam("depth_img_step_row", 2, "row step", "FloorCalibrationConfig.row_step"),
    NodeParam("depth_img_step_col", 4, "column step", "FloorCalibrationConfig.col_step"),
    NodeParam("used_depth_height", 0, "bottom rows used (0: all)",
              "FloorCalibrationConfig.used_rows"),
    NodeParam("rate", 0.0, "depth_sensor_pose's processing rate, Hz (0: every frame)",
              "node"),
    NodeParam("cam_model_update", False, "rebuild on camera_info change", "node"),
    NodeParam("publish_depth", False, "depth_sensor_pose's debug depth", "", no_effect=True),
    # depthnav's own
    NodeParam("track", True, "smooth with the floor tracker (fallback and jump flag)",
              "FloorTracker"),
    NodeParam("tracker_window", 10, "frames in the tracker window", "TrackerConfig.window"),
    NodeParam("lazy", True, "subscribe to the camera only while someone listens", "node"),
    NodeParam("qos_reliability", "reliable", "publisher reliability", "node (ROS 2)"),
    NodeParam("image_qos_reliability", "best_effort", "camera subscription reliability",
              "node (ROS 2)"),
    NodeParam("qos_depth", 10, "publisher queue depth", "node"),
    NodeParam("param_poll_period", 1.0, "ROS 1: seconds between ~parameter checks", "node"),
)

# ---------------------------------------------------------------------- cliff
CLIFF_PARAMS = _table(
    NodeParam("range_min", 0.5, "nearest depth used, m", "CliffConfig.range_min_m"),
    NodeParam("range_max", 5.0, "farthest depth used, m", "CliffConfig.range_max_m"),
    NodeParam("depth_img_row_step", 2, "row step", "CliffConfig.row_step"),
    NodeParam("depth_img_col_step", 2, "column step", "CliffConfig.col_step"),
    NodeParam("cam_model_update", False, "rebuild on camera_info change", "node"),
    NodeParam("sensor_mount_height", 0.4, "optical centre above the floor, m",
              "SensorMount.height_m"),
    NodeParam("sensor_tilt_angle", 0.0, "tilt, deg, positive down (see tilt_sign)",
              "SensorMount.tilt_rad"),
    NodeParam("sensor_roll_angle", 0.0, "roll, deg", "SensorMount.roll_rad"),
    NodeParam("tilt_sign", 1, "as the scan node's", "SensorMount.tilt_rad"),
    NodeParam("ground_margin", 0.05, "depth below the floor that counts, m",
              "CliffConfig.ground_margin_m"),
    NodeParam("block_size", 8, "vote block, px", "CliffConfig.block_size"),
    NodeParam("block_points_thresh", 10, "evidence pixels per block",
              "CliffConfig.block_points_thresh"),
    NodeParam("used_depth_height", 200, "bottom rows used", "CliffConfig.used_rows"),
    NodeParam("publish_depth", False, "cliff_detector's debug depth", "", no_effect=True),
    NodeParam("output_frame_id", "camera_depth_frame", "frame of the cliff scan", "node"),
    NodeParam("lazy", True, "subscribe to the camera only while someone listens", "node"),
    NodeParam("qos_reliability", "reliable", "publisher reliability", "node (ROS 2)"),
    NodeParam("image_qos_reliability", "best_effort", "camera subscription reliability",
              "node (ROS 2)"),
    NodeParam("qos_depth", 10, "publisher queue depth", "node"),
    NodeParam("param_poll_period", 1.0, "ROS 1: seconds between ~parameter checks", "node"),
)

NODE_PARAMS = {"calibrate": CALIBRATE_PARAMS, "cliff": CLIFF_PARAMS}


def merged_values(table: Mapping[str, NodeParam], given: Mapping[str, Any]
                  ) -> tuple[dict[str, Any], list[str]]:
    """Defaults of ``table`` overridden by ``given`` (type-checked): ``(values, warnings)``.

    Unknown names are warned about (a launch file may set parameters for other nodes);
    depthimage_to_laserscan's ``output_frame`` is read as ``output_frame_id``.
    """
    values = {k: p.default for k, p in table.items()}
    warnings: list[str] = []
    alias = aliases_for(table)
    for key, value in given.items():
        name = alias.get(key, key)
        if name not in table:
            warnings.append(f"unknown parameter {key} ignored")
            continue
        p = table[name]
        if p.no_effect and value != p.default:
            warnings.append(f"parameter {key} has no effect in depthnav; ignored")
        values[name] = typed_param(key, value, p.type)
    return values, warnings


def _mount(values: Mapping[str, Any]) -> tuple[SensorMount, list[str]]:
    sign = values.get("tilt_sign", 1)
    if sign not in (1, -1):
        raise ConfigError(f"parameter tilt_sign must be 1 or -1, got {sign!r}")
    tilt_deg = float(values["sensor_tilt_angle"])
    warnings = []
    if sign == 1 and tilt_deg < -5.0:
        warnings.append(
            f"sensor_tilt_angle {tilt_deg:g} deg is read as looking {-tilt_deg:g} deg UP "
            "(depthnav: positive down); laserscan_kinect's shipped YAML writes a downward "
            "camera as negative: set tilt_sign: -1 if the camera looks down"
        )
    try:
        mount = SensorMount.from_degrees(float(values["sensor_mount_height"]), sign * tilt_deg,
                                         float(values.get("sensor_roll_angle", 0.0)))
    except ConfigError as err:
        raise ConfigError(f"mount parameters: {err}") from err
    return mount, warnings


def _positive_or_none(values: Mapping[str, Any], name: str) -> float | None:
    v = float(values[name])
    return v if v > 0 else None


def scan_configs(values: Mapping[str, Any], image_height: int | None = None
                 ) -> tuple[ScanConfig, SensorMount, list[str]]:
    """Complete scan-node values -> ``(ScanConfig, SensorMount, warnings)``.

    ``scan_height`` larger than ``image_height`` is clipped to it (laserscan_kinect's 440
    default on a 240-row image), with a warning.

    Parameters
    ----------
    values : mapping
        The scan node's parameter values by ROS name (every entry of the table set).
    image_height : int, optional
        Rows of the depth image, when known.

    Raises
    ------
    ConfigError
        A value is out of range (the message uses the ROS parameter names).
    """
    mount, warnings = _mount(values)
    h = int(values["scan_height"])
    if image_height is not None and h > image_height:
        warnings.append(f"scan_height {h} > image height {image_height}: using {image_height}")
        h = image_height
    inc_deg = _positive_or_none(values, "angle_increment")
    try:
        cfg = ScanConfig(
            range_min_m=float(values["range_min"]),
            range_max_m=float(values["range_max"]),
            scan_height=h,
            row_step=int(values["depth_img_row_step"]),
            ground_remove=bool(values["ground_remove_en"]),
            ground_margin_m=float(values["ground_margin"]),
            tilt_compensation=bool(values["tilt_compensation_en"]),
            obstacle_height_max_m=_positive_or_none(values, "obstacle_height_max"),
            projection=str(values["projection"]),
            angle_increment_rad=None if inc_deg is None else math.radians(inc_deg),
            output_frame_id=str(values["output_frame_id"]),
            scan_time_s=float(values["scan_time"]),
            min_neighbors=int(values["min_neighbors"]),
            neighbor_tolerance=float(values["neighbor_tolerance"]),
        )
    except ConfigError as err:
        raise ConfigError(f"scan parameters: {_ros_names(str(err))}") from None
    _check_node_values(values)
    return cfg, mount, warnings


def _ros_names(message: str) -> str:
    """A ScanConfig error in the ROS parameter names the user wrote (range_min_m -> range_min)."""
    import re

    for p in _SCAN_COMMON:
        if p.maps_to.startswith("ScanConfig."):
            field = p.maps_to.split(".", 1)[1]
            if field != p.name:
                message = re.sub(rf"\b{re.escape(field)}\b", p.name, message)
    return message


def _check_node_values(values: Mapping[str, Any]) -> None:
    if values.get("image_transport", "raw") not in ("raw", "compressedDepth"):
        raise ConfigError("parameter image_transport must be raw or compressedDepth, got "
                          f"{values['image_transport']!r}")
    for key in ("qos_reliability", "image_qos_reliability"):
        if values.get(key, "reliable") not in ("reliable", "best_effort"):
            raise ConfigError(f"parameter {key} must be reliable or best_effort, got "
                              f"{values[key]!r}")
    if not 1 <= int(values.get("qos_depth", 10)) <= 1000:
        raise ConfigError(f"parameter qos_depth must be in 1..1000, got {values['qos_depth']}")


def calibrate_configs(values: Mapping[str, Any]
                      ) -> tuple[FloorPrior, FloorCalibrationConfig, TrackerConfig]:
    """Complete calibrate-node values -> ``(FloorPrior, FloorCalibrationConfig,
    TrackerConfig)`` via the existing depth_sensor_pose key mapping."""
    ros = {k: values[k] for k in ("range_min", "range_max", "mount_height_min",
                                  "mount_height_max", "tilt_angle_min", "tilt_angle_max",
                                  "ransac_max_iter", "ransac_dist_thresh", "ground_max_points",
                                  "depth_img_step_row", "depth_img_step_col")}
    if int(values["used_depth_height"]) > 0:
        ros["used_depth_height"] = int(values["used_depth_height"])
    try:
        prior, _ = FloorPrior.from_ros_params(ros)
        config, _ = FloorCalibrationConfig.from_ros_params(ros)
        tracker = TrackerConfig(window=int(values["tracker_window"]))
    except (ConfigError, TypeError) as err:
        raise ConfigError(f"calibrate parameters: {err}") from err
    _check_node_values(values)
    return prior, config, tracker


def cliff_configs(values: Mapping[str, Any]) -> tuple[CliffConfig, SensorMount, list[str]]:
    """Complete cliff-node values -> ``(CliffConfig, SensorMount, warnings)``."""
    mount, warnings = _mount(values)
    ros = {k: values[k] for k in ("range_min", "range_max", "ground_margin", "block_size",
                                  "block_points_thresh", "used_depth_height",
                                  "output_frame_id")}
    ros["depth_img_step_row"] = values["depth_img_row_step"]
    ros["depth_img_step_col"] = values["depth_img_col_step"]
    try:
        config, _ = CliffConfig.from_ros_params(ros)
    except (ConfigError, TypeError) as err:
        raise ConfigError(f"cliff parameters: {err}") from err
    _check_node_values(values)
    return config, mount, warnings
