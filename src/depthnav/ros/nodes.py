"""Middleware-free logic of the live nodes: numpy in, depthnav results out.

The ROS 1 and ROS 2 adapters (:mod:`depthnav.ros.ros1`, :mod:`depthnav.ros.ros2`) only
translate messages and parameters; everything that decides what is published lives here
and is tested without ROS.

Each node keeps *one* converter / calibrator / detector, built from the current camera
model, parameters and mount, and rebuilds it once when one of them changes (a parameter
update, a new ``camera_info`` with ``cam_model_update``, a new calibrated mount); frames
never allocate tables.  Not thread-safe by itself: adapters call it under one lock.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.cliff import CliffDetector, CliffResult
from depthnav.perception.floor_calibration import FloorCalibrator, FloorPrior
from depthnav.perception.floor_tracker import FloorEstimate, FloorTracker, TrackerConfig
from depthnav.perception.scan import DepthToScan
from depthnav.ros.params import (
    CALIBRATE_PARAMS,
    CLIFF_PARAMS,
    SCAN_PROFILES,
    NodeParam,
    calibrate_configs,
    cliff_configs,
    merged_values,
    scan_configs,
    scan_params,
)

__all__ = ["CalibrateNode", "CalibrateOutput", "CliffNode", "NodeBase", "ScanNode"]

Logger = Callable[[str], None]

#: debug_image grey level per pixel class of DepthToScan.classify (mono8)
DEBUG_LEVELS = np.array([0, 60, 255, 120, 180, 30], np.uint8)


def _same_camera(a: CameraModel | None, b: CameraModel) -> bool:
    return a is not None and a == b


class NodeBase:
    """Parameters (table + values), camera model, and the rebuild-once bookkeeping."""

    name = "node"

    @property
    def input_topics(self) -> tuple[str, str]:
        """``(image, camera_info)`` topics the adapters subscribe."""
        return ("image", "camera_info")

    def __init__(self, table: Mapping[str, NodeParam], params: Mapping[str, Any] | None,
                 warn: Logger | None = None) -> None:
        self.table = dict(table)
        self._warn = warn or (lambda msg: None)
        values, warnings = merged_values(self.table, params or {})
        self._validate(values)
        for w in warnings:
            self._warn(w)
        self.values = values
        self.camera: CameraModel | None = None
        self.rebuilds = 0

    # subclasses: check a complete value set (raise ConfigError), drop the built state
    def _validate(self, values: Mapping[str, Any]) -> None:
        raise NotImplementedError

    def _invalidate(self) -> None:
        raise NotImplementedError

    def set_params(self, changes: Mapping[str, Any]) -> list[str]:
        """Apply a live parameter update atomically: all changes or none.

        Returns the warnings; raises ConfigError (old values kept) on a bad value.  The
        tables are rebuilt once, on the next frame.
        """
        values, warnings = merged_values(self.table, {**self.values, **changes})
        self._validate(values)
        self.values = values
        self._invalidate()
        return warnings

    def on_camera_info(self, camera: CameraModel) -> None:
        """A camera_info arrived: kept if it is the first, or when ``cam_model_update``."""
        if self.camera is None or (self.values.get("cam_model_update")
                                   and not _same_camera(self.camera, camera)):
            self.camera = camera
            self._invalidate()


class ScanNode(NodeBase):
    """laserscan_kinect / depthimage_to_laserscan: depth + camera_info -> LaserScan.

    Parameters
    ----------
    params : mapping
        ``{name: value}`` with the names of :func:`depthnav.ros.params.scan_params`.
    profile : {"laserscan_kinect", "depthimage_to_laserscan"}
        Which peer's defaults and input topic names to use.
    """

    name = "scan"

    def __init__(self, params: Mapping[str, Any] | None = None,
                 profile: str = "laserscan_kinect", warn: Logger | None = None) -> None:
        self.profile = profile
        self._converter: DepthToScan | None = None
        self._mount_override: SensorMount | None = None
        self._tracker: FloorTracker | None = None
        self._frames = 0
        #: the last floor estimate of ``auto_calibrate`` (None before / without it)
        self.floor_estimate: FloorEstimate | None = None
        super().__init__(scan_params(profile), params, warn)

    @property
    def input_topics(self) -> tuple[str, str]:
        """``(image, camera_info)`` topic names of the profile."""
        return SCAN_PROFILES[self.profile][1]

    def _validate(self, values: Mapping[str, Any]) -> None:
        _, _, warnings = scan_configs(values)
        for w in warnings:
            self._warn(w)

    def _invalidate(self) -> None:
        self._converter = None
        if self._tracker is not None:  # a tracked mount is re-tracked under the new values
            self._tracker = None
            self._mount_override = None

    def _auto_calibrate(self, depth: np.ndarray, encoding: str | None, stamp_ns: int) -> None:
        """Feed the tracker; move the converter to its mount when it changed noticeably
        (1 mm / 0.05 deg: a rebuild, not per frame).  Before the first good fit the
        parameters' mount is used (the fallback); a jump is warned about."""
        self._frames += 1
        if (self._frames - 1) % int(self.values["auto_calibrate_every"]):
            return
        if self._tracker is None:
            assert self.camera is not None
            _, mount, _ = scan_configs(self.values)
            tol = float(self.values["auto_calibrate_tolerance"])
            prior = FloorPrior.rough(mount.height_m, mount.tilt_rad, mount.roll_rad,
                                     height_tol_m=tol, tilt_tol_rad=tol * math.radians(50.0))
            self._tracker = FloorTracker(self.camera, prior, tracker=TrackerConfig(window=30))
        est = self._tracker.update(depth, encoding=encoding, stamp_ns=stamp_ns)
        self.floor_estimate = est
        if est.jump and est.mount is not None:
            self._warn(f"auto_calibrate: the mount jumped (now height {est.mount.height_m:.3f} m,"
                       f" tilt {est.mount.tilt_deg:.2f} deg)")
        if est.source != "tracked" or est.mount is None:
            return
        cur = self._mount_override
        m = est.mount
        if (cur is None or abs(cur.height_m - m.height_m) > 1e-3
                or abs(cur.tilt_rad - m.tilt_rad) > math.radians(0.05)
                or abs(cur.roll_rad - m.roll_rad) > math.radians(0.05)):
            self._mount_override = m
            self._converter = None

    def set_mount(self, mount: SensorMount | None) -> None:
        """Use ``mount`` instead of the parameters' (a calibrated mount; None: back to the
        parameters)."""
        if mount != self._mount_override:
            self._mount_override = mount
            self._converter = None

    @property
    def converter(self) -> DepthToScan | None:
        """The current converter (built on demand; None before the first camera_info)."""
        if self._converter is None and self.camera is not None:
            cfg, mount, warnings = scan_configs(self.values, self.camera.height)
            for w in warnings:
                if not w.startswith("sensor_tilt_angle"):  # said once at start already
                    self._warn(w)
            self._converter = DepthToScan(self.camera, cfg, self._mount_override or mount)
            self.rebuilds += 1
        return self._converter

    def on_image(self, depth: np.ndarray, encoding: str | None, stamp_ns: int
                 ) -> LaserScan | None:
        """Convert one frame (stamp copied); None while no camera_info has arrived.

        Parameters
        ----------
        depth : ndarray (H, W), uint16 or float32
            The depth image (uint16 in millimetres, 0 = no reading; float32 in metres).
        encoding : str or None
            The image's encoding (``16UC1``, ``mono16``, ``32FC1``); None: from the dtype.
        stamp_ns : int
            The image's header stamp, ns, copied into the scan.
        """
        if self.camera is None:
            return None
        if self.values["auto_calibrate"]:
            self._auto_calibrate(depth, encoding, stamp_ns)
        conv = self.converter
        if conv is None:
            return None
        return conv.convert(depth, encoding, stamp=stamp_ns)

    def scan_frame_rotation(self) -> tuple[float, float, float, float] | None:
        """Quaternion ``(x, y, z, w)`` of the scan frame (x forward level, y left, z up, at the
        optical centre) in the camera's optical frame, from the current mount: the tf
        ``image frame -> output_frame_id`` (None before the first camera_info)."""
        from depthnav.io.ros.messages import quaternion_from_matrix

        conv = self.converter
        if conv is None:
            return None
        return quaternion_from_matrix(conv.mount.rotation_floor_from_optical().T)

    def debug_image(self, depth: np.ndarray, encoding: str | None) -> np.ndarray | None:
        """mono8 picture of the pixel classes (floor 60, obstacle 255, above band 120, out
        of range 180, below the floor 30, unused 0) of ``depth`` (encoded as ``encoding``,
        as in :meth:`on_image`); None before the first camera_info."""
        conv = self.converter
        if conv is None:
            return None
        return DEBUG_LEVELS[conv.classify(depth, encoding)]


@dataclass(frozen=True)
class CalibrateOutput:
    """What the calibrate node publishes for one frame (None: nothing to publish yet)."""

    height_m: float
    tilt_deg: float
    roll_deg: float
    height_std_m: float
    tilt_std_deg: float
    roll_std_deg: float
    source: str
    jump: bool
    mount: SensorMount


class CalibrateNode(NodeBase):
    """depth_sensor_pose: depth + camera_info -> mount height / tilt (and roll).

    With ``track`` (default) the per-frame fits go through :class:`FloorTracker` (moving
    window, outlier and jump detection; before the first good frame nothing is
    published); without it every frame's own fit is published when it succeeds.
    """

    name = "calibrate"

    def __init__(self, params: Mapping[str, Any] | None = None,
                 warn: Logger | None = None) -> None:
        self._tracker: FloorTracker | None = None
        self._calibrator: FloorCalibrator | None = None
        self._last_ns: int | None = None
        super().__init__(CALIBRATE_PARAMS, params, warn)


    def _validate(self, values: Mapping[str, Any]) -> None:
        calibrate_configs(values)

    def _invalidate(self) -> None:
        self._tracker = None
        self._calibrator = None

    def on_image(self, depth: np.ndarray, encoding: str | None, stamp_ns: int
                 ) -> CalibrateOutput | None:
        """Estimate the mount from one frame (the tracker with ``track``, else a one-frame
        calibration); None while no camera_info has arrived, for frames skipped by ``rate``
        or without a floor estimate.

        Parameters
        ----------
        depth : ndarray (H, W), uint16 or float32
            The depth image.
        encoding : str or None
            The image's encoding; None: from the dtype.
        stamp_ns : int
            The image's header stamp, ns (the ``rate`` limit is applied on it).
        """
        if self.camera is None:
            return None
        rate = float(self.values["rate"])
        if rate > 0 and self._last_ns is not None and stamp_ns - self._last_ns < 1e9 / rate:
            return None  # depth_sensor_pose's rate: skip frames in between
        self._last_ns = stamp_ns
        prior, config, tracker_cfg = calibrate_configs(self.values)
        if self.values["track"]:
            if self._tracker is None:
                self._tracker = FloorTracker(self.camera, prior, config, tracker_cfg)
                self.rebuilds += 1
            est: FloorEstimate = self._tracker.update(depth, encoding=encoding,
                                                      stamp_ns=stamp_ns)
            if est.source != "tracked" or est.mount is None:
                return None
            m = est.mount
            return CalibrateOutput(m.height_m, m.tilt_deg, m.roll_deg, est.height_std_m,
                                   math.degrees(est.tilt_std_rad),
                                   math.degrees(est.roll_std_rad), est.source, est.jump, m)
        if self._calibrator is None:
            self._calibrator = FloorCalibrator(self.camera, prior, config)
            self.rebuilds += 1
        res = self._calibrator.calibrate(depth, encoding=encoding)
        if not res.ok:
            return None
        m = res.mount
        return CalibrateOutput(m.height_m, m.tilt_deg, m.roll_deg, res.height_std_m,
                               math.degrees(res.tilt_std_rad), math.degrees(res.roll_std_rad),
                               "frame", False, m)


class CliffNode(NodeBase):
    """cliff_detector: depth + camera_info -> cliff points and a LaserScan of the nearest
    cliff edge per bearing (for a costmap's obstacle layer)."""

    name = "cliff"

    def __init__(self, params: Mapping[str, Any] | None = None,
                 warn: Logger | None = None) -> None:
        self._detector: CliffDetector | None = None
        super().__init__(CLIFF_PARAMS, params, warn)

    def _validate(self, values: Mapping[str, Any]) -> None:
        _, _, warnings = cliff_configs(values)
        for w in warnings:
            self._warn(w)

    def _invalidate(self) -> None:
        self._detector = None

    @property
    def mount(self) -> SensorMount | None:
        """The detector's mount (None before the first frame)."""
        return None if self._detector is None else self._detector.mount

    def on_image(self, depth: np.ndarray, encoding: str | None, stamp_ns: int
                 ) -> CliffResult | None:
        """Detect cliffs in one frame; None while no camera_info has arrived.

        Parameters
        ----------
        depth : ndarray (H, W), uint16 or float32
            The depth image.
        encoding : str or None
            The image's encoding; None: from the dtype.
        stamp_ns : int
            The image's header stamp, ns, copied into the result.
        """
        if self.camera is None:
            return None
        if self._detector is None:
            cfg, mount, _ = cliff_configs(self.values)
            self._detector = CliffDetector(self.camera, mount, cfg)
            self.rebuilds += 1
        return self._detector.detect(depth, encoding=encoding, stamp_ns=stamp_ns)


NODES: dict[str, type[NodeBase]] = {"scan": ScanNode, "calibrate": CalibrateNode,
                                    "cliff": CliffNode}


def make_node(name: str, params: Mapping[str, Any] | None = None, *,
              profile: str = "laserscan_kinect", warn: Logger | None = None) -> NodeBase:
    """The node logic called ``name`` (scan, calibrate, cliff)."""
    if name == "scan":
        return ScanNode(params, profile, warn)
    if name not in NODES:
        raise ConfigError(f"node must be one of {sorted(NODES)}, got {name!r}")
    return NODES[name](params, warn)  # type: ignore[arg-type]
