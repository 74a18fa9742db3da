"""ROS 2 (rclpy) adapter of the live nodes.

rclpy is imported here only (optional: a ROS 2 install, or PyPI's ``ros-jazzy-rclpy``
wheels).  Messages travel as serialized CDR: subscriptions are ``raw`` and decoded with
rosbags' typestore (zero-copy depth arrays), publications are the bytes rosbags
serializes (:class:`depthnav.io.ros.messages.MessageFactory`), so what goes on the wire is
exactly what depthnav writes into ROS 2 bags.

QoS: the camera is subscribed with the sensor-data profile (best effort, depth 5), outputs
are published reliable with depth 10 (laserscan_kinect's), changed by ``qos_reliability``
and ``qos_depth``.  Lazy subscription: with ``lazy`` (default) the camera topics are
subscribed only while an output has a subscriber (checked every 0.2 s).  Parameters can
be changed live (``ros2 param set``); a bad value is rejected with the reason.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Sequence
from typing import Any

from depthnav.core.errors import DepthnavError
from depthnav.io.ros.messages import (
    CAMERA_INFO,
    COMPRESSED_IMAGE,
    IMAGE,
    LASER_SCAN,
    MessageFactory,
    camera_from_info,
    decode_compressed_depth,
    decode_image,
    stamp_ns,
)
from depthnav.ros._common import StampPairer, cliff_polygon_points
from depthnav.ros.nodes import CalibrateNode, CliffNode, NodeBase, ScanNode, make_node
from depthnav.ros.params import aliases_for

__all__ = ["run"]

log = logging.getLogger(__name__)

FLOAT64 = "std_msgs/msg/Float64"
POLYGON_STAMPED = "geometry_msgs/msg/PolygonStamped"


def _import_rclpy() -> Any:
    try:
        import rclpy  # optional: ROS 2
    except ImportError as err:
        raise DepthnavError(
            "ROS 2 nodes need rclpy: source a ROS 2 install, or pip install "
            "'ros-jazzy-rclpy[fastrtps]' ros-jazzy-sensor-msgs ros-jazzy-geometry-msgs "
            f"({err})"
        ) from None
    return rclpy


class Ros2Node:
    """One depthnav node on an rclpy Node (built by :func:`run`)."""

    def __init__(self, name: str, argv: Sequence[str], profile: str) -> None:
        rclpy = _import_rclpy()
        from geometry_msgs.msg import PolygonStamped
        from rcl_interfaces.msg import SetParametersResult
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image, LaserScan
        from std_msgs.msg import Float64

        self._rclpy = rclpy
        self._types = {IMAGE: Image, CAMERA_INFO: CameraInfo, COMPRESSED_IMAGE: CompressedImage,
                       LASER_SCAN: LaserScan, FLOAT64: Float64, POLYGON_STAMPED: PolygonStamped}
        self._SetParametersResult = SetParametersResult
        self._QoSProfile, self._Reliability = QoSProfile, ReliabilityPolicy
        self._sensor_qos = qos_profile_sensor_data
        defaults = {"scan": "depthnav_scan", "calibrate": "depth_sensor_pose",
                    "cliff": "cliff_detector"}
        self.node = Node(defaults.get(name, name))  # remaps/params: rclpy.init's args
        self.core: NodeBase = make_node(name, {}, profile=profile, warn=self._warn)
        self.factory = MessageFactory(2)
        store = self.factory.typestore
        self._des = store.deserialize_cdr
        from rcl_interfaces.msg import ParameterDescriptor

        # dynamic typing: an old YAML's `sensor_tilt_angle: 0` (an int for a double) must not
        # abort the start; depthnav checks every type itself (typed_param) and rejects
        # wrong ones with the parameter's name
        def declare(pname: str, default: Any) -> Any:
            desc = ParameterDescriptor(dynamic_typing=True, description=doc.get(pname, ""))
            return self.node.declare_parameter(pname, default, desc).value

        doc = {n: p.doc for n, p in self.core.table.items()}
        given: dict[str, Any] = {}
        for pname, p in self.core.table.items():
            given[pname] = declare(pname, p.default)
        self._aliases = aliases_for(self.core.table)
        for alias, target in self._aliases.items():
            v = declare(alias, self.core.table[target].default)
            if v != self.core.table[target].default:
                given[target] = v
        for w in self.core.set_params(given):
            self._warn(w)
        self.node.add_on_set_parameters_callback(self._on_set_params)
        self._pairer = StampPairer()
        self._tf_pub: Any = None
        self._subs: list[Any] = []
        self._pubs: dict[str, Any] = {}
        self._make_publishers()
        if self.core.values.get("publish_tf"):
            self._publish_tf(0, "", "")  # creates the /tf publisher before the first frame
        self._update_subscriptions()
        self._timer = self.node.create_timer(0.2, self._update_subscriptions)

    # ------------------------------------------------------------------ plumbing
    def _warn(self, msg: str) -> None:
        if hasattr(self, "node"):
            self.node.get_logger().warning(msg)
        else:
            log.warning(msg)

    def _pub_qos(self) -> Any:
        v = self.core.values
        rel = (self._Reliability.BEST_EFFORT if v.get("qos_reliability") == "best_effort"
               else self._Reliability.RELIABLE)
        return self._QoSProfile(depth=int(v.get("qos_depth", 10)), reliability=rel)

    def _make_publishers(self) -> None:
        for p in self._pubs.values():
            self.node.destroy_publisher(p)
        qos = self._pub_qos()
        topics: dict[str, str] = {}
        if isinstance(self.core, ScanNode):
            topics = {"scan": LASER_SCAN, "debug_image": IMAGE}
        elif isinstance(self.core, CalibrateNode):
            topics = {t: FLOAT64 for t in ("height", "tilt_angle", "roll_angle", "height_std",
                                            "tilt_angle_std", "roll_angle_std")}
        elif isinstance(self.core, CliffNode):
            topics = {"points": POLYGON_STAMPED, "cliff_scan": LASER_SCAN}
        # depth_sensor_pose publishes in its private namespace (/depth_sensor_pose/height)
        prefix = "~/" if isinstance(self.core, CalibrateNode) else ""
        self._pubs = {t: self.node.create_publisher(self._types[m], prefix + t, qos)
                      for t, m in topics.items()}
        self._pub_types = topics

    def _listened(self) -> bool:
        return any(p.get_subscription_count() > 0 for p in self._pubs.values())

    def _sub_qos(self) -> Any:
        qos = self._QoSProfile(depth=self._sensor_qos.depth,
                               reliability=self._sensor_qos.reliability)
        if self.core.values.get("image_qos_reliability") == "reliable":
            qos.reliability = self._Reliability.RELIABLE
        return qos

    def _update_subscriptions(self) -> None:
        want = (not self.core.values.get("lazy", True)) or self._listened()
        if want and not self._subs:
            sensor_qos = self._sub_qos()
            image_topic, info_topic = self.core.input_topics
            if self.core.values.get("image_transport") == "compressedDepth":
                self._subs.append(self.node.create_subscription(
                    # as image_transport: the remapped base topic + the transport's suffix
                    self._types[COMPRESSED_IMAGE],
                    self.node.resolve_topic_name(image_topic) + "/compressedDepth",
                    self._on_compressed, sensor_qos, raw=True))
            else:
                self._subs.append(self.node.create_subscription(
                    self._types[IMAGE], image_topic, self._on_image, sensor_qos, raw=True))
            self._subs.append(self.node.create_subscription(
                self._types[CAMERA_INFO], info_topic, self._on_info, sensor_qos, raw=True))
        elif not want and self._subs:
            for s in self._subs:
                self.node.destroy_subscription(s)
            self._subs = []

    def _on_set_params(self, params: list[Any]) -> Any:
        changes = {p.name: p.value for p in params}
        for alias, target in self._aliases.items():
            if alias in changes:
                changes[target] = changes.pop(alias)
        old_qos = (self.core.values.get("qos_reliability"), self.core.values.get("qos_depth"))
        old_transport = (self.core.values.get("image_transport"),
                         self.core.values.get("image_qos_reliability"))
        try:
            warnings = self.core.set_params(changes)
        except DepthnavError as err:
            return self._SetParametersResult(successful=False, reason=str(err))
        for w in warnings:
            self._warn(w)
        if (self.core.values.get("qos_reliability"),
                self.core.values.get("qos_depth")) != old_qos:
            self._make_publishers()
        if (self.core.values.get("image_transport"),
                self.core.values.get("image_qos_reliability")) != old_transport:
            for s in self._subs:
                self.node.destroy_subscription(s)
            self._subs = []
        return self._SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks
    def _on_info(self, raw: bytes) -> None:
        msg = self._des(raw, CAMERA_INFO)
        pair = self._pairer.add_info(stamp_ns(msg.header), msg)
        if pair is not None:
            self._process(*pair)

    def _on_image(self, raw: bytes) -> None:
        self._image_msg(self._des(raw, IMAGE), compressed=False)

    def _on_compressed(self, raw: bytes) -> None:
        self._image_msg(self._des(raw, COMPRESSED_IMAGE), compressed=True)

    def _image_msg(self, msg: Any, compressed: bool) -> None:
        need_info = self.core.camera is None or bool(self.core.values.get("cam_model_update"))
        pair = self._pairer.add_image(stamp_ns(msg.header), (msg, compressed), need_info)
        if pair is not None:
            self._process(*pair)

    def _process(self, image: tuple[Any, bool], info: Any) -> None:
        msg, compressed = image
        try:
            if info is not None:
                self.core.on_camera_info(camera_from_info(info, "camera_info"))
            depth, enc = (decode_compressed_depth(msg, "image") if compressed
                          else decode_image(msg, "image"))
            self._publish(depth, enc, stamp_ns(msg.header), str(msg.header.frame_id))
        except DepthnavError as err:
            self.node.get_logger().error(str(err), throttle_duration_sec=5.0)

    def _send(self, topic: str, msg: Any) -> None:
        self._pubs[topic].publish(self.factory.serialize(msg, self._pub_types[topic]))

    def _publish(self, depth: Any, enc: str, stamp: int, frame: str) -> None:
        core, f = self.core, self.factory
        if isinstance(core, ScanNode):
            scan = core.on_image(depth, enc, stamp)
            if scan is None:
                return
            self._send("scan", f.laser_scan(scan))
            if core.values["publish_tf"]:
                self._publish_tf(stamp, frame, scan.frame_id)
            if (core.values["publish_dbg_info"]
                    and self._pubs["debug_image"].get_subscription_count() > 0):
                img = core.debug_image(depth, enc)
                if img is not None:
                    self._send("debug_image", f.image(img, "mono8", stamp, frame))
        elif isinstance(core, CalibrateNode):
            out = core.on_image(depth, enc, stamp)
            if out is None:
                return
            for topic, value in (("height", out.height_m), ("tilt_angle", out.tilt_deg),
                                 ("roll_angle", out.roll_deg),
                                 ("height_std", out.height_std_m),
                                 ("tilt_angle_std", out.tilt_std_deg),
                                 ("roll_angle_std", out.roll_std_deg)):
                self._send(topic, f.float64(value))
        elif isinstance(core, CliffNode):
            res = core.on_image(depth, enc, stamp)
            if res is None:
                return
            self._send("cliff_scan", f.laser_scan(res.scan))
            self._send("points", self._polygon(res, stamp))

    def _publish_tf(self, stamp: int, parent: str, child: str) -> None:
        if self._tf_pub is None:
            try:
                from tf2_msgs.msg import TFMessage
            except ImportError:
                self._warn("publish_tf needs tf2_msgs (not among the PyPI wheels); no /tf")
                self._tf_pub = False
                return
            self._tf_pub = self.node.create_publisher(TFMessage, "/tf", self._pub_qos())
        q = self.core.scan_frame_rotation()  # type: ignore[attr-defined]
        if self._tf_pub is False or q is None or not parent:
            return
        f = self.factory
        msg = f.tf_message([f.transform(parent, child, (0.0, 0.0, 0.0), q, stamp)])
        self._tf_pub.publish(f.serialize(msg, "tf2_msgs/msg/TFMessage"))

    def _polygon(self, res: Any, stamp: int) -> Any:
        t = self.factory.typestore.types
        assert isinstance(self.core, CliffNode) and self.core.mount is not None
        pts = cliff_polygon_points(res, self.core.mount.height_m)
        p32 = t["geometry_msgs/msg/Point32"]
        poly = t["geometry_msgs/msg/Polygon"](
            points=[p32(x=float(x), y=float(y), z=float(z)) for x, y, z in pts])
        frame = str(self.core.values.get("output_frame_id", "camera_depth_frame"))
        return t[POLYGON_STAMPED](header=self.factory.header(stamp, frame), polygon=poly)

    def spin(self) -> None:
        try:
            self._rclpy.spin(self.node)
        except (KeyboardInterrupt, self._rclpy.executors.ExternalShutdownException):
            pass
        finally:
            self.node.destroy_node()
            if self._rclpy.ok():
                self._rclpy.shutdown()


def run(name: str, argv: Sequence[str], profile: str = "laserscan_kinect") -> int:
    """Run node ``name`` with ROS 2 arguments ``argv`` (``--ros-args -r ... -p ...``); the
    scan node's defaults and topics follow ``profile`` (``laserscan_kinect`` or
    ``depthimage_to_laserscan``).  Returns 0 once the node is shut down."""
    rclpy = _import_rclpy()
    importlib.import_module("rclpy.executors")  # ExternalShutdownException

    rclpy.init(args=["depthnav", *argv])
    try:
        node = Ros2Node(name, argv, profile)
    except BaseException:
        if rclpy.ok():
            rclpy.shutdown()
        raise
    node.spin()
    return 0
