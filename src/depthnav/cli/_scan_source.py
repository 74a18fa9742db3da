"""``depthnav scan`` on a bag, a folder or several frames: the whole recording -> a scan bag.

Called by :mod:`depthnav.cli.scan` (which parses the arguments, builds the ScanConfig and
the mount) when the input is not one image; this module only builds the source, the
optional calibrator / cliff detector, calls :func:`depthnav.apps.convert.convert_source`
and prints its report.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
from typing import Any

from depthnav.core.errors import ConfigError, InputError
from depthnav.geometry.mount import SensorMount
from depthnav.perception.scan import ScanConfig

__all__ = ["build_calibrator", "build_cliff_detector", "calibrator_settings", "node_params",
           "run"]

log = logging.getLogger(__name__)


#: keys only depth_sensor_pose / cliff_detector have: a flat file with one of them is that
#: node's file
_POSE_KEYS = {"mount_height_min", "mount_height_max", "tilt_angle_min", "tilt_angle_max",
              "ransac_dist_thresh", "ransac_max_iter", "ground_max_points"}
_CLIFF_KEYS = {"block_size", "block_points_thresh"}


def node_params(data: dict[str, Any], node: str, distinctive: set[str]) -> dict[str, Any]:
    """The parameters of ROS node ``node`` in a parameter file's mapping ``data``.

    A section named after the node (``node:`` or ``/node:``, ROS 1 namespaced or ROS 2
    ``node: {ros__parameters: ...}``) wins; otherwise a flat file counts as the node's when
    it holds one of its ``distinctive`` keys; else no parameters.
    """
    from depthnav.io.params import flatten_ros_params, node_name

    for key, value in data.items():
        if node_name(key) == node and isinstance(value, dict):
            return flatten_ros_params({node: value})
    flat = flatten_ros_params(data)
    if any(k.rsplit(".", 1)[-1] in distinctive for k in flat):
        return flat
    return {}


def _param_file(args: argparse.Namespace) -> dict[str, Any]:
    if not getattr(args, "params", None):
        return {}
    from depthnav.io.params import read_yaml_mapping

    return read_yaml_mapping(args.params)


def build_calibrator(args: argparse.Namespace, mount: SensorMount | None) -> Any:
    """Factory ``camera -> FloorTracker`` for ``--auto-calibrate``.

    The prior: the rough mount (``--height/--tilt`` or the parameter file's
    ``sensor_mount_height`` / ``sensor_tilt_angle``) +- the tracker's default tolerances, else
    depth_sensor_pose's ``mount_height_min/max`` and ``tilt_angle_min/max`` from --params,
    else no prior; the calibration config from depth_sensor_pose's other keys.
    """
    from depthnav.perception.floor_tracker import FloorTracker

    prior, config = calibrator_settings(args, mount)

    def factory(camera: Any) -> FloorTracker:
        return FloorTracker(camera, prior, config)

    return factory


def calibrator_settings(args: argparse.Namespace, mount: SensorMount | None) -> tuple[Any, Any]:
    """``(FloorPrior, FloorCalibrationConfig)`` of ``--auto-calibrate`` (see build_calibrator)."""
    from depthnav.perception.floor_calibration import FloorCalibrationConfig, FloorPrior

    params = node_params(_param_file(args), "depth_sensor_pose", _POSE_KEYS)
    config = FloorCalibrationConfig()
    prior = FloorPrior.none()
    if params:
        src = f"{args.params} (depth_sensor_pose)"
        config, warnings = FloorCalibrationConfig.from_ros_params(params, src)
        prior, _ = FloorPrior.from_ros_params(params, src)
        for w in warnings:
            log.warning("%s", w)
    if mount is not None:
        prior = FloorPrior.rough(mount.height_m, mount.tilt_rad, mount.roll_rad)
    return prior, config


def build_cliff_detector(args: argparse.Namespace) -> Any:
    """The CliffConfig for ``--cliff`` (cliff_detector keys from --params)."""
    from depthnav.perception.cliff import CliffConfig

    params = node_params(_param_file(args), "cliff_detector", _CLIFF_KEYS)
    if not params:
        return CliffConfig()
    config, warnings = CliffConfig.from_ros_params(params, f"{args.params} (cliff_detector)")
    for w in warnings:
        log.warning("%s", w)
    return config


def run(args: argparse.Namespace, scan_config: ScanConfig, mount: SensorMount | None) -> int:
    """Convert ``args.inputs`` into the bag ``args.output``; print the report; return 0."""
    if not getattr(args, "output", None):
        raise InputError(
            "a bag, folder or several frames need -o OUT (.bag, .mcap, .db3 or a folder name)")
    camera = None
    if getattr(args, "camera_info", None):
        from depthnav.io.camera_info import load_camera_info_yaml

        camera = load_camera_info_yaml(args.camera_info)
    auto = bool(getattr(args, "auto_calibrate", False))
    if mount is None and not auto:
        raise ConfigError(
            "the camera mount is needed: give --height and --tilt, --mount, or --auto-calibrate")
    inputs = list(args.inputs) if isinstance(args.inputs, list | tuple) else [args.inputs]
    with _sigterm_as_interrupt():
        return _convert(args, inputs, scan_config, mount, camera, auto)


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Treat SIGTERM like Ctrl-C while converting, so the partial output is removed too."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _convert(args: argparse.Namespace, inputs: list[str], scan_config: ScanConfig,
             mount: SensorMount | None, camera: Any, auto: bool) -> int:
    from depthnav.apps.convert import convert_source
    from depthnav.io.sources import open_depth_source

    with open_depth_source(inputs if len(inputs) > 1 else inputs[0],
                           topic=getattr(args, "topic", None),
                           depth_scale=getattr(args, "depth_scale", None), camera=camera,
                           skip_bad=bool(getattr(args, "skip_bad", False))) as src:
        calibrator = build_calibrator(args, mount) if auto else None
        cliff = build_cliff_detector(args) if getattr(args, "cliff", False) else None
        report = convert_source(
            src, args.output, scan_config=scan_config, mount=None if auto else mount,
            calibrator=calibrator, out_topic=getattr(args, "out_topic", None) or "/scan_depth",
            copy_topics=bool(getattr(args, "copy_topics", False)), cliff=cliff,
            view=bool(getattr(args, "view", False)), force=bool(getattr(args, "force", False)),
            skip_bad=bool(getattr(args, "skip_bad", False)),
            progress=not getattr(args, "quiet", False),
            free_range_topic=getattr(args, "free_range_topic", None),
        )
    print(report.format())
    if report.frames_converted == 0:
        print("depthnav: error: no frame was converted", file=sys.stderr)
        return 2
    return 0
