"""Convert a whole recording (bag, image folder, TUM folder, image list) into a scan bag.

:func:`convert_source` reads depth frames from a :class:`~depthnav.io.sources.DepthSource`,
converts each with :class:`~depthnav.perception.scan.DepthToScan` and writes
``sensor_msgs/LaserScan`` messages (header stamp = the image's, frame id = the scan
config's ``output_frame_id``) into a bag whose format the output extension picks
(:func:`depthnav.io.bags.output_format`).  Optionally:

* ``copy_topics`` - every other message of an input bag is copied through unchanged (raw
  bytes; re-encoded only between ROS 1 and ROS 2), so the output replays as a whole;
* ``calibrator`` - a floor tracker estimating the mount per frame; its estimate is written
  as ``std_msgs/Float64`` on ``/depth_sensor_pose/height`` (metres) and
  ``/depth_sensor_pose/tilt_angle`` (degrees, positive when the camera looks down), as the
  thesis' depth_sensor_pose node publishes them;
* ``cliff`` - a cliff detector; its points go out as ``sensor_msgs/PointCloud2`` on
  ``/cliff_points``;
* ``view`` - the depth image, its camera info, the converter's debug image and the
  transforms ``base_footprint -> <scan frame> -> <optical frame>`` (``/tf_static`` from the
  mount, ``/tf`` when calibrating) so Foxglove shows everything in place.

The output is written atomically (:class:`depthnav.io.bags.BagWriter`): an error or Ctrl-C
leaves nothing under the output name.
"""

from __future__ import annotations

import logging
import math
import resource
import sys
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import ConfigError, DepthnavError, InputError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.io.bags import BagWriter, output_format
from depthnav.io.depth_image import depth_to_metres
from depthnav.io.sources import BagSource, DepthFrame, DepthSource, open_depth_source
from depthnav.perception.cliff import CliffDetector
from depthnav.perception.scan import DepthToScan, ScanConfig

__all__ = [
    "check_not_input",
    "CLIFF_SCAN_TOPIC",
    "CLIFF_TOPIC",
    "ConvertReport",
    "HEIGHT_TOPIC",
    "TILT_TOPIC",
    "ROOT_FRAME",
    "convert_source",
    "peak_rss_mb",
]

log = logging.getLogger(__name__)

HEIGHT_TOPIC = "/depth_sensor_pose/height"
TILT_TOPIC = "/depth_sensor_pose/tilt_angle"
CLIFF_TOPIC = "/cliff_points"
CLIFF_SCAN_TOPIC = "/cliff_scan"
ROOT_FRAME = "base_footprint"
DEFAULT_OPTICAL_FRAME = "camera_depth_optical_frame"
VIEW_DEPTH_TOPIC = "/camera/depth/image_raw"
#: a calibrated mount rebuilds the converter's tables only past these changes
REBUILD_HEIGHT_M = 0.002
REBUILD_ANGLE_RAD = math.radians(0.05)

LASER_SCAN = "sensor_msgs/msg/LaserScan"
FLOAT64 = "std_msgs/msg/Float64"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, MiB (Linux ``ru_maxrss`` is KiB)."""
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024.0 if sys.platform != "darwin" else r / 2**20


@dataclass
class ConvertReport:
    """What a conversion did.  ``messages`` counts what was written, per topic."""

    source: str
    output: str
    output_format: str
    frames_total: int | None = None
    frames_read: int = 0
    frames_converted: int = 0
    frames_skipped: int = 0
    frames_uncalibrated: int = 0
    messages: dict[str, int] = field(default_factory=dict)
    copied_messages: int = 0
    not_copied: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    peak_rss_mb: float = 0.0
    warnings: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    last_mount: SensorMount | None = None
    cliff_points: int = 0
    calibration_unused: int = 0
    calibration_notes: list[str] = field(default_factory=list)

    @property
    def fps(self) -> float:
        """Frames converted per second of wall time."""
        return self.frames_converted / self.seconds if self.seconds > 0 else float("nan")

    def format(self) -> str:
        """Multi-line summary for the CLI."""
        lines = [
            f"input:   {self.source}",
            f"output:  {self.output} ({self.output_format})",
            f"frames:  {self.frames_converted} converted of {self.frames_read} read"
            + (f" ({self.frames_total} in the input)" if self.frames_total is not None else "")
            + (f", {self.frames_skipped} skipped" if self.frames_skipped else "")
            + (f", {self.frames_uncalibrated} without calibration"
               if self.frames_uncalibrated else ""),
            f"speed:   {self.seconds:.2f} s, {self.fps:.1f} frames/s, "
            f"peak RSS {self.peak_rss_mb:.0f} MB",
            "written: " + ", ".join(f"{t} {n}" for t, n in sorted(self.messages.items())),
        ]
        if self.copied_messages:
            lines.append(f"copied:  {self.copied_messages} input messages (--copy-topics)")
        if self.last_mount is not None:
            m = self.last_mount
            lines.append(f"mount:   last estimate height {m.height_m:.4f} m, "
                         f"tilt {m.tilt_deg:.3f} deg, roll {m.roll_deg:.3f} deg")
        if self.calibration_unused:
            lines.append(f"calib:   {self.calibration_unused} frames the calibrator could not "
                         "use (estimate kept)")
            for n in self.calibration_notes[:5]:
                lines.append(f"         {n}")
        if self.cliff_points:
            lines.append(f"cliff:   {self.cliff_points} points")
        for topic, count in sorted(self.not_copied.items()):
            lines.append(f"warning: {topic}: {count} messages not copied")
        for w in self.warnings:
            lines.append(f"warning: {w}")
        for p in self.problems[:10]:
            lines.append(f"skipped: {p}")
        if len(self.problems) > 10:
            lines.append(f"skipped: ... {len(self.problems) - 10} more")
        return "\n".join(lines)


#: camera models kept at once (converters, cliff detectors, calibration trackers): a bag
#: with more distinct cameras than this rebuilds the least recently used one when it returns
MAX_CAMERA_MODELS = 4
#: intrinsics closer than this (relative) are one model: some drivers publish K and D that
#: drift in the last digits every frame, which must not build a converter per frame
SAME_CAMERA_RTOL = 1e-6


def _near(a: float, b: float) -> bool:
    return abs(a - b) <= SAME_CAMERA_RTOL * max(abs(a), abs(b)) + 1e-12


def same_camera(a: CameraModel, b: CameraModel) -> bool:
    """``a`` and ``b`` are one model: same size and distortion model, and every intrinsic
    (K and D) equal within :data:`SAME_CAMERA_RTOL` relative."""
    if a == b:
        return True
    if (a.width, a.height, a.distortion_model) != (b.width, b.height, b.distortion_model):
        return False
    n = max(len(a.distortion or ()), len(b.distortion or ()))
    da = (*(a.distortion or ()), *(0.0,) * n)[:n]  # missing trailing D are zero
    db = (*(b.distortion or ()), *(0.0,) * n)[:n]
    return (all(_near(x, y) for x, y in ((a.fx, b.fx), (a.fy, b.fy), (a.cx, b.cx),
                                         (a.cy, b.cy)))
            and all(_near(x, y) for x, y in zip(da, db, strict=True)))


class _Lru:
    """A small least-recently-used map from camera model to what is built for it."""

    def __init__(self, size: int = MAX_CAMERA_MODELS) -> None:
        self.size = size
        self._d: OrderedDict[CameraModel, Any] = OrderedDict()

    def get(self, key: CameraModel) -> Any:
        v = self._d.get(key)
        if v is not None:
            self._d.move_to_end(key)
        return v

    def put(self, key: CameraModel, value: Any) -> None:
        self._d[key] = value
        self._d.move_to_end(key)
        while len(self._d) > self.size:
            self._d.popitem(last=False)

    def __len__(self) -> int:
        return len(self._d)

    def keys(self) -> list[CameraModel]:
        return list(self._d)


class _Converters:
    """DepthToScan per camera model (a bounded LRU, near-identical intrinsics are one
    model), rebuilt for a new mount only past small changes."""

    def __init__(self, config: ScanConfig) -> None:
        self.config = config
        self._conv = _Lru()
        self._models = _Lru(2 * MAX_CAMERA_MODELS)

    def canonical(self, camera: CameraModel) -> CameraModel:
        """The model already seen that ``camera`` is near-identical to, else ``camera``."""
        if self._models.get(camera) is not None:
            return camera
        for known in reversed(self._models.keys()):
            if same_camera(known, camera):
                self._models.get(known)
                return known
        self._models.put(camera, True)
        return camera

    def get(self, camera: CameraModel, mount: SensorMount) -> DepthToScan:
        camera = self.canonical(camera)
        conv = self._conv.get(camera)
        if conv is not None:
            m = conv.mount
            if (abs(m.height_m - mount.height_m) <= REBUILD_HEIGHT_M
                    and abs(m.tilt_rad - mount.tilt_rad) <= REBUILD_ANGLE_RAD
                    and abs(m.roll_rad - mount.roll_rad) <= REBUILD_ANGLE_RAD):
                return conv
        conv = DepthToScan(camera, self.config, mount)
        self._conv.put(camera, conv)
        return conv


def _is_latched(conn: Any) -> bool:
    if conn.topic == "/tf_static":
        return True
    ext = getattr(conn, "ext", None)
    if getattr(ext, "latching", None):
        return True
    for q in getattr(ext, "offered_qos_profiles", None) or []:
        if getattr(getattr(q, "durability", None), "name", "") == "TRANSIENT_LOCAL":
            return True
    return False


def _mount_tf(w: Any, mount: SensorMount, scan_frame: str, optical_frame: str,
              stamp: int) -> list[Any]:
    """``base_footprint -> scan frame`` (identity) and ``scan frame -> optical frame``."""
    from depthnav.io.ros.messages import quaternion_from_matrix

    f = w.factory
    out = []
    if scan_frame != ROOT_FRAME:
        out.append(f.transform(ROOT_FRAME, scan_frame, (0, 0, 0), (0, 0, 0, 1), stamp))
    q = quaternion_from_matrix(mount.rotation_floor_from_optical())
    out.append(f.transform(scan_frame, optical_frame, (0.0, 0.0, mount.height_m), q, stamp))
    return out


class _Calibrators:
    """One tracker per camera: ``calibrator`` is a tracker (``update``) or a factory
    ``camera -> tracker``."""

    def __init__(self, calibrator: Any) -> None:
        self.calibrator = calibrator
        self._per_camera = _Lru()

    def estimate(self, frame: DepthFrame, camera: CameraModel
                 ) -> tuple[SensorMount | None, bool, str]:
        """``(mount, tracked, status)`` after ``frame``.

        ``mount`` is the tracker's current estimate (its fallback before the first good
        frame), ``tracked`` whether it comes from calibrated frames (only those values are
        published), ``status`` this frame's calibration status (``"ok"`` when used).
        """
        c = self.calibrator
        if not hasattr(c, "update") and callable(c):
            tracker = self._per_camera.get(camera)
            if tracker is None:
                tracker = c(camera)
                self._per_camera.put(camera, tracker)
        else:
            tracker = c
        res = tracker.update(frame.depth, depth_scale=frame.depth_scale)
        status = str(getattr(res, "status", "ok"))
        tracked = getattr(res, "source", "tracked") == "tracked"
        m = getattr(tracker, "mount", None)
        if not isinstance(m, SensorMount):
            m = res if isinstance(res, SensorMount) else getattr(res, "mount", None)
        if not isinstance(m, SensorMount):
            return None, False, status
        return m, tracked, status


class _Cliffs:
    """Cliff detectors per camera, following the converter's mount.

    ``cliff`` is a detector (``detect(depth, depth_scale)`` and ``with_mount``), a
    :class:`~depthnav.perception.cliff.CliffConfig`, or a factory ``(camera, mount) ->
    detector``.
    """

    def __init__(self, cliff: Any) -> None:
        self.cliff = cliff
        self._det = _Lru()

    def _detector(self, camera: CameraModel, mount: SensorMount) -> Any:
        d = self._det.get(camera)
        if d is not None and getattr(d, "mount", mount) == mount:
            return d
        c = self.cliff
        if d is not None and hasattr(d, "with_mount"):
            d = d.with_mount(mount)
        elif hasattr(c, "detect"):
            d = c.with_mount(mount) if hasattr(c, "with_mount") else c
        elif callable(c) and not hasattr(c, "__dataclass_fields__"):
            d = c(camera, mount)
        else:
            d = CliffDetector(camera, mount, c)
        self._det.put(camera, d)
        return d

    def detect(self, frame: DepthFrame, camera: CameraModel, mount: SensorMount) -> Any:
        return self._detector(camera, mount).detect(frame.depth, frame.depth_scale)


def convert_source(
    source: DepthSource | str | Path | Sequence[str | Path],
    output_path: str | Path,
    *,
    scan_config: ScanConfig,
    mount: SensorMount | None,
    calibrator: Any = None,
    out_topic: str = "/scan_depth",
    copy_topics: bool = False,
    cliff: Any = None,
    view: bool = False,
    force: bool = False,
    skip_bad: bool = False,
    progress: bool = True,
    camera: CameraModel | None = None,
    topic: str | None = None,
    depth_scale: float | None = None,
    view_debug_period_s: float = 0.2,
    free_range_topic: str | None = None,
) -> ConvertReport:
    """Convert every frame of ``source`` and write the scans to ``output_path``.

    Parameters
    ----------
    source : DepthSource or path(s)
        An open source, or what :func:`~depthnav.io.sources.open_depth_source` accepts
        (then ``camera``, ``topic``, ``depth_scale`` and ``skip_bad`` are passed to it).
    output_path : path
        ``.bag`` (ROS 1), ``.mcap`` / ``.db3`` (ROS 2 file) or an extension-less folder.
    scan_config : ScanConfig
    mount : SensorMount or None
        The camera mount; None needs a ``calibrator`` (frames before its first estimate are
        skipped and counted).
    calibrator : object or callable, optional
        A floor tracker (``update(depth, depth_scale=)``; its estimate read from its
        ``.mount`` or the returned value's ``.mount``), or a factory ``camera -> tracker``
        (one tracker per camera model, built on the first frame).
    out_topic : str
        Topic of the scans.
    copy_topics : bool
        Copy the input bag's other topics through.
    cliff : CliffConfig, detector or callable, optional
        Cliff detection (:class:`~depthnav.perception.cliff.CliffDetector` or a factory
        ``(camera, mount) -> detector``); its points (floor frame = scan frame, metres) go
        to ``/cliff_points`` (PointCloud2) and its nearest-edge scan to ``/cliff_scan``.
    view : bool
        Also write depth, camera info, debug image and transforms (for Foxglove).
    view_debug_period_s : float
        With ``view``: at most one debug image per this many seconds of stamps (a debug
        image costs ~45 ms at 640 x 480; 0 = every frame).
    force : bool
        Replace an existing output.
    skip_bad : bool
        Skip and count bad frames (also passed to the source when opening it here).
    progress : bool
        Show a tqdm progress bar on stderr (only when stderr is a terminal).
    free_range_topic : str, optional
        Also write each scan's per-bin free range
        (:meth:`~depthnav.perception.scan.DepthToScan.free_ranges`) as a LaserScan on this
        topic: same header, bins and limits, ``ranges`` = how far each bin's band was seen
        free (m, 0 = nothing). ``depthnav map --free-range-topic`` clears the scan's NaN bins
        up to it.

    Returns
    -------
    ConvertReport

    Raises
    ------
    InputError, BagError, ConfigError
        Bad input (naming the topic and message index), existing output without ``force``.
    """
    if mount is None and calibrator is None:
        raise ConfigError("the camera mount is needed: give a mount or a calibrator")

    fmt = output_format(output_path)  # fail early on a bad extension
    out = Path(output_path)
    if out.exists() and not force:
        raise InputError(f"output {out} exists; use --force to overwrite it")
    own = not isinstance(source, DepthSource)
    src: Any = (source if isinstance(source, DepthSource) else
                open_depth_source(source, topic=topic, depth_scale=depth_scale, camera=camera,
                                  skip_bad=skip_bad))
    try:
        check_not_input(src.input_paths, out)
        return _run(src, out, fmt, scan_config=scan_config, mount=mount, calibrator=calibrator,
                    out_topic=out_topic, copy_topics=copy_topics, cliff=cliff, view=view,
                    force=force, progress=progress, writer_cls=BagWriter,
                    debug_period_ns=int(view_debug_period_s * 1e9),
                    free_range_topic=free_range_topic)
    finally:
        if own:
            src.close()


def _run(src: Any, out: Path, fmt: Any, *, scan_config: ScanConfig,
         mount: SensorMount | None, calibrator: Any, out_topic: str, copy_topics: bool,
         cliff: Any, view: bool, force: bool, progress: bool, writer_cls: Any,
         debug_period_ns: int = 0, free_range_topic: str | None = None) -> ConvertReport:

    report = ConvertReport(source=src.describe(), output=str(out),
                           output_format=fmt.describe(), frames_total=src.count)
    is_bag = isinstance(src, BagSource)
    if copy_topics and not is_bag:
        report.warnings.append("--copy-topics ignored: the input is not a bag")
        copy_topics = False
    converters = _Converters(scan_config)
    calibrators = _Calibrators(calibrator) if calibrator is not None else None
    cliffs = _Cliffs(cliff) if cliff is not None else None
    scan_frame = scan_config.output_frame_id
    dt_ns = int(round(scan_config.scan_time_s * 1e9)) or 33_333_333
    t0 = time.perf_counter()
    bar = _progress_bar(progress, src.count)
    events = (src.iter_messages(copy_others=copy_topics) if is_bag
              else ((f, None, None, None) for f in src))
    try:
        last_mount = _loop(src, out, report, writer_cls=writer_cls, force=force, events=events,
                           mount=mount, calibrators=calibrators, cliffs=cliffs,
                           converters=converters, out_topic=out_topic,
                           copy_topics=copy_topics, view=view, calibrating=calibrator is not None,
                           scan_frame=scan_frame, dt_ns=dt_ns, bar=bar,
                           debug_period_ns=debug_period_ns, free_range_topic=free_range_topic)
    finally:
        if bar is not None:
            bar.close()
    report.seconds = time.perf_counter() - t0
    report.frames_skipped = src.skipped
    report.problems = list(src.problems)
    report.warnings.extend(src.warnings)
    report.peak_rss_mb = peak_rss_mb()
    report.last_mount = last_mount if calibrator is not None else None
    if report.frames_read == 0:
        report.warnings.append("the input held no depth frames")
    elif report.frames_converted == 0:
        report.warnings.append("no frame could be converted")
    log.info("converted %d frames in %.2f s", report.frames_converted, report.seconds)
    return report


def _loop(src: Any, out: Path, report: ConvertReport, *, writer_cls: Any, force: bool,
          events: Any, mount: SensorMount | None, calibrators: Any, cliffs: Any,
          converters: _Converters, out_topic: str, copy_topics: bool, view: bool,
          calibrating: bool, scan_frame: str, dt_ns: int, bar: Any,
          debug_period_ns: int, free_range_topic: str | None = None) -> SensorMount | None:
    """The per-message loop of :func:`convert_source`; returns the last mount used."""
    copy_map: dict[int, Any] = {}
    bad_copy: set[str] = set()
    tf_static_done = False
    last_mount: SensorMount | None = None
    no_stamp_noted = False
    next_debug_ns: int | None = None
    with writer_cls(out, force=force) as w:
        f = w.factory
        for x in w.stale_parts:
            report.warnings.append(f"{x} is the leftover of an interrupted run; delete it")
        scan_conn = w.add_topic(out_topic, LASER_SCAN)
        free_conn = (w.add_topic(free_range_topic, LASER_SCAN) if free_range_topic is not None
                     else None)
        for frame, conn, log_t, raw in events:
            if frame is None:
                if copy_topics:
                    _copy(w, src.reader, conn, log_t, raw, copy_map, bad_copy, report,
                          out_topic)
                continue
            report.frames_read += 1
            if copy_topics and conn is not None:  # the depth stream is copied too
                _copy(w, src.reader, conn, log_t, raw, copy_map, bad_copy, report, out_topic)
            if frame.stamp_ns is None:
                frame.stamp_ns = frame.index * dt_ns
                if not no_stamp_noted:
                    report.warnings.append(
                        f"the frames have no timestamps; stamped index x scan_time ({dt_ns} ns)")
                    no_stamp_noted = True
            t_log = frame.log_time_ns if frame.log_time_ns is not None else frame.stamp_ns
            camera = frame.camera
            if camera is not None:  # drifting intrinsics: one model, not one per frame
                camera = converters.canonical(camera)
            if camera is None:
                raise InputError(
                    f"{frame.source_name}: no camera intrinsics; give --camera-info CAM.yaml")
            m = mount
            if calibrators is not None:
                try:
                    est, tracked, status = calibrators.estimate(frame, camera)
                except DepthnavError as err:
                    est, tracked, status = None, False, str(err)
                if status != "ok":
                    report.calibration_unused += 1
                    if len(report.calibration_notes) < 20:
                        report.calibration_notes.append(f"{frame.source_name}: {status}")
                if est is not None and tracked:
                    w.write_msg(HEIGHT_TOPIC, FLOAT64, f.float64(est.height_m), t_log)
                    w.write_msg(TILT_TOPIC, FLOAT64, f.float64(est.tilt_deg), t_log)
                m = est if est is not None else m
            if m is None:
                report.frames_uncalibrated += 1
                _tick(bar)
                continue
            conv = converters.get(camera, m)
            try:
                if free_conn is None:
                    scan = conv.convert(frame.depth, frame.encoding, stamp=frame.stamp_ns,
                                        depth_scale=frame.depth_scale)
                else:
                    scan, free = conv.convert_with_free_range(
                        frame.depth, frame.encoding, stamp=frame.stamp_ns,
                        depth_scale=frame.depth_scale)
            except InputError as err:
                where = (f"{frame.topic} message {frame.index}" if frame.topic
                         else frame.source_name)
                err2 = InputError(f"{where}: {err}")
                if not src.skip_bad:
                    raise err2 from err
                src._problem(err2)
                _tick(bar)
                continue
            w.write(scan_conn, t_log, f.serialize(f.laser_scan(scan), LASER_SCAN))
            if free_conn is not None:
                w.write(free_conn, t_log, f.serialize(
                    f.laser_scan(replace(scan, ranges=free)), LASER_SCAN))
            report.frames_converted += 1
            if cliffs is not None:
                res = cliffs.detect(frame, camera, conv.mount)
                pts = _cliff_points(res)
                report.cliff_points += len(pts)
                w.write_msg(CLIFF_TOPIC, POINT_CLOUD2,
                            f.point_cloud_xyz(pts, frame.stamp_ns, scan_frame), t_log)
                cscan = getattr(res, "scan", None)
                if cscan is not None:
                    cscan.frame_id, cscan.stamp = scan_frame, frame.stamp_ns
                    w.write_msg(CLIFF_SCAN_TOPIC, LASER_SCAN, f.laser_scan(cscan), t_log)
            optical = frame.frame_id or DEFAULT_OPTICAL_FRAME
            if view:
                debug = next_debug_ns is None or frame.stamp_ns >= next_debug_ns
                if debug:
                    next_debug_ns = frame.stamp_ns + debug_period_ns
                _write_view(w, frame, conn, raw, src, conv, optical, t_log, copy_topics, debug)
                if not tf_static_done and not calibrating:
                    w.write_msg("/tf_static", TF_MESSAGE,
                                f.tf_message(_mount_tf(w, conv.mount, scan_frame, optical,
                                                       frame.stamp_ns)), t_log, latched=True)
                    tf_static_done = True
                elif calibrating:
                    w.write_msg("/tf", TF_MESSAGE,
                                f.tf_message(_mount_tf(w, conv.mount, scan_frame, optical,
                                                       frame.stamp_ns)), t_log)
            last_mount = conv.mount
            _tick(bar)
        report.messages = dict(w.counts)
    return last_mount


def check_not_input(inputs: Sequence[Path], out: Path) -> None:
    """InputError when writing ``out`` could replace or land inside one of the ``inputs``
    (the same path, a parent folder of it or a path inside it)."""
    o = out.resolve()
    for p in inputs:
        q = Path(p).resolve()
        if o == q or q in o.parents or o in q.parents:
            raise InputError(f"output {out} would overwrite or sit inside the input {p}; "
                             "choose another output path")


def _progress_bar(progress: bool, total: int | None) -> Any:
    if not progress or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


def _tick(bar: Any) -> None:
    if bar is not None:
        bar.update(1)


def _copy(w: Any, reader: Any, conn: Any, log_t: int, raw: bytes, copy_map: dict[int, Any],
          bad: set[str], report: ConvertReport, out_topic: str) -> None:
    topic = conn.topic
    if topic in bad:
        report.not_copied[topic] = report.not_copied.get(topic, 0) + 1
        return
    key = id(conn)
    oc = copy_map.get(key)
    try:
        if oc is None:
            if topic == out_topic:
                report.warnings.append(
                    f"{topic} of the input not copied: it is the output scan topic")
                bad.add(topic)
                report.not_copied[topic] = 1
                return
            msgdef, digest = reader.message_definition(conn, w.ros_version)
            oc = w.add_topic(topic, conn.msgtype, msgdef=msgdef, digest=digest,
                             latched=_is_latched(conn))
            copy_map[key] = oc
        data = reader.convert_raw(raw, conn.msgtype, w.ros_version)
    except DepthnavError as err:
        bad.add(topic)
        report.not_copied[topic] = report.not_copied.get(topic, 0) + 1
        report.warnings.append(f"{topic} ({conn.msgtype}) not copied: {err}")
        return
    except Exception as err:  # rosbags conversion of an unknown / odd type
        bad.add(topic)
        report.not_copied[topic] = report.not_copied.get(topic, 0) + 1
        report.warnings.append(f"{topic} ({conn.msgtype}) not copied: {err}")
        return
    w.write(oc, log_t, data)
    report.copied_messages += 1


def _cliff_points(res: Any) -> np.ndarray:
    """(N, 3) float32 points of a detector result (``points_floor`` / ``points`` / array)."""
    if res is None:
        return np.zeros((0, 3), np.float32)
    pts = getattr(res, "points_floor", None)
    if pts is None:
        pts = getattr(res, "points", res)
    pts = np.asarray(pts, dtype=np.float32)
    if pts.size == 0:
        return pts.reshape(0, 3)
    if pts.shape[-1] == 2:
        pts = np.concatenate([pts, np.zeros((len(pts), 1), np.float32)], axis=1)
    return pts.reshape(-1, 3)


def _write_view(w: Any, frame: DepthFrame, conn: Any, raw: bytes | None, src: DepthSource,
                conv: DepthToScan, optical: str, t_log: int, copied: bool,
                debug: bool = True) -> None:
    """Depth image + camera info (unless copied through) and the debug image."""
    f = w.factory
    depth_topic = frame.topic or VIEW_DEPTH_TOPIC
    if not copied:
        if (raw is not None and conn is not None and getattr(src, "ros_version", 0)
                == w.ros_version and conn.msgtype == IMAGE):
            oc = w.add_topic(depth_topic, IMAGE)
            w.write(oc, t_log, raw)
        else:
            depth, enc = frame.depth, frame.encoding
            if enc == "16UC1" and frame.depth_scale != 1000.0:
                # ROS reads 16UC1 as millimetres: other scales (TUM 5000) go out as metres

                depth, enc = depth_to_metres(depth, enc, frame.depth_scale), "32FC1"
            w.write_msg(depth_topic + ("" if frame.topic is None or conn is None
                                       or conn.msgtype == IMAGE else "/decoded"),
                        IMAGE, f.image(depth, enc, frame.stamp_ns, optical), t_log)
        info_topic = (getattr(src, "info_topic", None)
                      or _sibling(depth_topic, "camera_info"))
        w.write_msg(info_topic, CAMERA_INFO,
                    f.camera_info(conv.camera, frame.stamp_ns, optical), t_log)
    if not debug:
        return
    from depthnav.viz.scan_plots import debug_image

    rgb = debug_image(frame.depth, conv, encoding=frame.encoding,
                      depth_scale=frame.depth_scale)
    dbg_topic = _sibling(depth_topic, "debug_image")
    w.write_msg(dbg_topic, IMAGE, f.image(rgb, "rgb8", frame.stamp_ns, optical), t_log)


def _sibling(topic: str, name: str) -> str:
    import posixpath

    for s in ("/compressedDepth", "/compressed"):
        if topic.endswith(s):
            topic = topic[: -len(s)]
    parent = posixpath.dirname(topic)
    return posixpath.join(parent or "/", name)
