"""ROS 1 (rospy) adapter of the live nodes.

rospy is imported here only (optional: a ROS 1 install, e.g. Debian's ``python3-rospy``;
a virtualenv reaches Debian's packages when made with ``--system-site-packages``, and as a
fallback this module appends ``/usr/lib/python3/dist-packages`` when rospy is missing).

Parameters are the node's private ones (``_range_max:=3`` on the command line, a
``<rosparam>`` in a launch file).  Live updates: Debian packages no dynamic_reconfigure, so
the node re-reads its private parameters every ``param_poll_period`` seconds (``rosparam
set /depthnav_scan/range_max 3`` takes effect within that time; a bad value is rejected
with an error and the old configuration stays).  Lazy subscription: the camera topics are
subscribed only while an output has a subscriber (checked every 0.2 s).  Images and
camera_info are paired by stamp (image_transport's CameraSubscriber).
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from depthnav.core.errors import DepthnavError
from depthnav.io.ros.messages import (
    camera_from_info,
    decode_compressed_depth,
    decode_image,
)
from depthnav.ros._common import StampPairer, cliff_polygon_points
from depthnav.ros.nodes import CalibrateNode, CliffNode, NodeBase, ScanNode, make_node
from depthnav.ros.params import aliases_for

__all__ = ["run"]

DEBIAN_DIST = "/usr/lib/python3/dist-packages"


def _import_rospy() -> Any:
    try:
        import rospy  # optional: ROS 1
    except ImportError as first:
        if os.path.isdir(DEBIAN_DIST) and DEBIAN_DIST not in sys.path:
            sys.path.append(DEBIAN_DIST)  # Debian's python3-rospy from a plain venv
            try:
                import rospy  # optional: ROS 1
            except ImportError as err:
                raise DepthnavError(_missing(err)) from None
        else:
            raise DepthnavError(_missing(first)) from None
    return rospy


def _missing(err: BaseException) -> str:
    return ("ROS 1 nodes need rospy and sensor_msgs (Debian: apt-get install python3-rospy "
            "python3-sensor-msgs python3-geometry-msgs; ROS: source setup.bash; ROS 2 packages "
            "in the same environment shadow ROS 1's std_msgs / sensor_msgs: use a separate "
            f"one): {err}")


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.secs) * 1_000_000_000 + int(header.stamp.nsecs)


class Ros1Node:
    """One depthnav node on rospy (built by :func:`run`)."""

    def __init__(self, name: str, argv: Sequence[str], profile: str) -> None:
        rospy = _import_rospy()
        from geometry_msgs.msg import Point32, PolygonStamped
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image, LaserScan
        from std_msgs.msg import Float64, Header

        self.rospy = rospy
        self.msgs = dict(Image=Image, CameraInfo=CameraInfo, CompressedImage=CompressedImage,
                         LaserScan=LaserScan, Float64=Float64, Header=Header,
                         PolygonStamped=PolygonStamped, Point32=Point32)
        defaults = {"scan": "depthnav_scan", "calibrate": "depth_sensor_pose",
                    "cliff": "cliff_detector"}
        rospy.init_node(defaults.get(name, name), argv=["depthnav", *argv],
                        disable_signals=False)
        self.lock = threading.Lock()
        self._tf_pub: Any = None
        self.core: NodeBase = make_node(name, {}, profile=profile, warn=rospy.logwarn)
        for w in self.core.set_params(self._read_params()):
            rospy.logwarn(w)
        self._pairer = StampPairer()
        self._subs: list[Any] = []
        self._pubs: dict[str, Any] = {}
        self._make_publishers()
        if self.core.values.get("publish_tf"):
            self._make_tf_publisher()  # now: subscribers connect before the first frame
        rospy.Timer(rospy.Duration(0.2), lambda _e: self._update_subscriptions())
        period = float(self.core.values.get("param_poll_period", 1.0))
        if period > 0:
            rospy.Timer(rospy.Duration(period), lambda _e: self._poll_params())
        self._update_subscriptions()

    def _read_params(self) -> dict[str, Any]:
        got = self.rospy.get_param("~", {})
        alias = aliases_for(self.core.table)
        out: dict[str, Any] = {}
        for k, v in (got.items() if isinstance(got, dict) else ()):
            k = alias.get(k, k)
            if k in self.core.table:
                out[k] = v
        return out

    def _poll_params(self) -> None:
        given = self._read_params()
        changes = {k: v for k, v in given.items() if self.core.values.get(k) != v}
        if not changes:
            return
        with self.lock:
            try:
                for w in self.core.set_params(changes):
                    self.rospy.logwarn(w)
                self.rospy.loginfo("parameters updated: %s", ", ".join(sorted(changes)))
            except DepthnavError as err:
                # keep the old configuration; say so once per bad value
                key = repr(sorted(changes.items()))
                if getattr(self, "_last_bad", None) != key:
                    self.rospy.logerr("parameter update rejected: %s", err)
                    self._last_bad = key

    def _make_publishers(self) -> None:
        rospy, m = self.rospy, self.msgs
        q = int(self.core.values.get("qos_depth", 10))
        if isinstance(self.core, ScanNode):
            topics = {"scan": m["LaserScan"], "debug_image": m["Image"]}
        elif isinstance(self.core, CalibrateNode):
            topics = {t: m["Float64"] for t in ("height", "tilt_angle", "roll_angle",
                                                 "height_std", "tilt_angle_std",
                                                 "roll_angle_std")}
        else:
            topics = {"points": m["PolygonStamped"], "cliff_scan": m["LaserScan"]}
        # depth_sensor_pose publishes in its private namespace (/depth_sensor_pose/height)
        prefix = "~" if isinstance(self.core, CalibrateNode) else ""
        self._pubs = {t: rospy.Publisher(prefix + t, cls, queue_size=q)
                      for t, cls in topics.items()}

    def _listened(self) -> bool:
        return any(p.get_num_connections() > 0 for p in self._pubs.values())

    def _update_subscriptions(self) -> None:
        rospy, m = self.rospy, self.msgs
        want = (not self.core.values.get("lazy", True)) or self._listened()
        if want and not self._subs:
            image_topic, info_topic = self.core.input_topics
            if self.core.values.get("image_transport") == "compressedDepth":
                self._subs.append(rospy.Subscriber(
                    # as image_transport: the remapped base topic + the transport's suffix
                    rospy.resolve_name(image_topic) + "/compressedDepth", m["CompressedImage"],
                    lambda msg: self._on_image(msg, True), queue_size=2, buff_size=1 << 24))
            else:
                self._subs.append(rospy.Subscriber(
                    image_topic, m["Image"], lambda msg: self._on_image(msg, False),
                    queue_size=2, buff_size=1 << 24))
            self._subs.append(rospy.Subscriber(info_topic, m["CameraInfo"], self._on_info,
                                               queue_size=2))
        elif not want and self._subs:
            for s in self._subs:
                s.unregister()
            self._subs = []

    # ------------------------------------------------------------------ callbacks
    def _on_info(self, msg: Any) -> None:
        with self.lock:
            pair = self._pairer.add_info(_stamp_ns(msg.header), msg)
            if pair is not None:
                self._process(*pair)

    def _on_image(self, msg: Any, compressed: bool) -> None:
        with self.lock:
            need = self.core.camera is None or bool(self.core.values.get("cam_model_update"))
            pair = self._pairer.add_image(_stamp_ns(msg.header), (msg, compressed), need)
            if pair is not None:
                self._process(*pair)

    def _process(self, image: tuple[Any, bool], info: Any) -> None:
        msg, compressed = image
        try:
            if info is not None:
                self.core.on_camera_info(camera_from_info(info, "camera_info"))
            depth, enc = (decode_compressed_depth(msg, "image") if compressed
                          else decode_image(msg, "image"))
            self._publish(depth, enc, msg.header)
        except DepthnavError as err:
            self.rospy.logerr_throttle(5.0, str(err))

    def _header(self, stamp: Any, frame_id: str) -> Any:
        return self.msgs["Header"](stamp=stamp, frame_id=frame_id)

    def _scan_msg(self, scan: Any, stamp: Any) -> Any:
        return self.msgs["LaserScan"](
            header=self._header(stamp, scan.frame_id), angle_min=float(scan.angle_min),
            angle_max=float(scan.angle_max), angle_increment=float(scan.angle_increment),
            time_increment=float(scan.time_increment), scan_time=float(scan.scan_time),
            range_min=float(scan.range_min), range_max=float(scan.range_max),
            ranges=np.asarray(scan.ranges, np.float32).tolist(),
            intensities=np.asarray(scan.intensities, np.float32).tolist())

    def _publish(self, depth: Any, enc: str, header: Any) -> None:
        core, stamp_ns = self.core, _stamp_ns(header)
        if isinstance(core, ScanNode):
            scan = core.on_image(depth, enc, stamp_ns)
            if scan is None:
                return
            self._pubs["scan"].publish(self._scan_msg(scan, header.stamp))
            if core.values["publish_tf"]:
                self._publish_tf(header, scan.frame_id)
            dbg = self._pubs["debug_image"]
            if core.values["publish_dbg_info"] and dbg.get_num_connections() > 0:
                img = core.debug_image(depth, enc)
                if img is not None:
                    dbg.publish(self.msgs["Image"](
                        header=self._header(header.stamp, header.frame_id),
                        height=img.shape[0], width=img.shape[1], encoding="mono8",
                        is_bigendian=0, step=img.shape[1], data=img.tobytes()))
        elif isinstance(core, CalibrateNode):
            out = core.on_image(depth, enc, stamp_ns)
            if out is None:
                return
            f64 = self.msgs["Float64"]
            for topic, value in (("height", out.height_m), ("tilt_angle", out.tilt_deg),
                                 ("roll_angle", out.roll_deg),
                                 ("height_std", out.height_std_m),
                                 ("tilt_angle_std", out.tilt_std_deg),
                                 ("roll_angle_std", out.roll_std_deg)):
                self._pubs[topic].publish(f64(data=float(value)))
        elif isinstance(core, CliffNode):
            res = core.on_image(depth, enc, stamp_ns)
            if res is None:
                return
            self._pubs["cliff_scan"].publish(self._scan_msg(res.scan, header.stamp))
            assert core.mount is not None
            pts = cliff_polygon_points(res, core.mount.height_m)
            poly = self.msgs["PolygonStamped"]()
            poly.header = self._header(header.stamp,
                                       str(core.values.get("output_frame_id", "")))
            p32 = self.msgs["Point32"]
            poly.polygon.points = [p32(x=float(x), y=float(y), z=float(z)) for x, y, z in pts]
            self._pubs["points"].publish(poly)

    def _make_tf_publisher(self) -> None:
        from tf2_msgs.msg import TFMessage

        self._tf_pub = self.rospy.Publisher("/tf", TFMessage, queue_size=10)
        self._TFMessage = TFMessage

    def _publish_tf(self, header: Any, child: str) -> None:
        q = self.core.scan_frame_rotation()  # type: ignore[attr-defined]
        if q is None or not header.frame_id:
            return
        if self._tf_pub is None:
            self._make_tf_publisher()
        from geometry_msgs.msg import Quaternion, Transform, TransformStamped, Vector3

        t = TransformStamped(header=self._header(header.stamp, header.frame_id),
                             child_frame_id=child,
                             transform=Transform(translation=Vector3(0.0, 0.0, 0.0),
                                                 rotation=Quaternion(*q)))
        self._tf_pub.publish(self._TFMessage(transforms=[t]))

    def spin(self) -> None:
        self.rospy.spin()


def run(name: str, argv: Sequence[str], profile: str = "laserscan_kinect") -> int:
    """Run node ``name`` with ROS 1 arguments ``argv`` (remaps, ``_param:=value``); the scan
    node's defaults and topics follow ``profile`` (``laserscan_kinect`` or
    ``depthimage_to_laserscan``).  Returns 0 once the node is shut down."""
    node = Ros1Node(name, argv, profile)
    node.spin()
    return 0
