"""ROS 2 test peer (run as a subprocess by test_ros2_nodes.py): publishes depth frames and
camera info, records what the node publishes, optionally changes a node parameter.

Usage: peer_ros2.py SPEC.json OUT.pkl   (SPEC: see test_ros2_nodes.py)
"""

from __future__ import annotations

import json
import pickle
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from depthnav.geometry.camera import CameraModel
from depthnav.io.ros.messages import MessageFactory


def main() -> int:
    spec = json.loads(open(sys.argv[1]).read())
    frames = np.load(spec["frames"])
    cam = CameraModel(**spec["camera"])
    rclpy.init()
    node = Node("depthnav_test_peer")
    f = MessageFactory(2)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if spec.get("compressed"):
        from sensor_msgs.msg import CompressedImage

        from depthnav.io.ros.messages import encode_compressed_depth

        pub_img = node.create_publisher(CompressedImage, spec["image_topic"] + "/compressedDepth",
                                        qos)
    else:
        pub_img = node.create_publisher(Image, spec["image_topic"], qos)
    pub_info = node.create_publisher(CameraInfo, spec["info_topic"], qos)
    out: dict = {"received": {}, "lazy_before": None, "events": []}

    def spin(dt: float) -> None:
        end = time.monotonic() + dt
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.02)

    # lazy subscription: nobody listens to the outputs yet -> the node must not subscribe
    deadline = time.monotonic() + 20
    while node.count_publishers(spec["output_topic"]) == 0 and time.monotonic() < deadline:
        spin(0.1)
    spin(1.0)
    out["lazy_before"] = pub_img.get_subscription_count()
    received: dict[int, list[bytes]] = {}

    def on_out(raw: bytes, topic: str) -> None:
        received.setdefault(topic, []).append(raw)

    subs = []
    for topic, typ in spec["outputs"].items():
        mod, _, name = typ.replace("/msg/", ".msg.").rpartition(".")
        cls = getattr(__import__(mod, fromlist=[name]), name)
        subs.append(node.create_subscription(cls, topic, lambda m, t=topic: on_out(m, t),
                                             qos, raw=True))
    deadline = time.monotonic() + 20
    while pub_img.get_subscription_count() == 0 and time.monotonic() < deadline:
        spin(0.05)
    out["lazy_after"] = pub_img.get_subscription_count()
    spin(0.5)

    def send(i: int, stamp: int) -> None:
        info = f.serialize(f.camera_info(cam, stamp, spec["frame_id"]),
                           "sensor_msgs/msg/CameraInfo")
        if spec.get("compressed"):
            fmt, data = encode_compressed_depth(frames[i])
            img = f.serialize(f.compressed_image(fmt, data, stamp, spec["frame_id"]),
                              "sensor_msgs/msg/CompressedImage")
        else:
            img = f.serialize(f.image(frames[i], "16UC1", stamp, spec["frame_id"]),
                              "sensor_msgs/msg/Image")
        pub_info.publish(info)
        pub_img.publish(img)

    def wait_for(topic: str, n: int, timeout: float = 10.0) -> None:
        end = time.monotonic() + timeout
        while len(received.get(topic, [])) < n and time.monotonic() < end:
            spin(0.02)

    main_topic = spec["output_topic"]
    count = 0
    if spec.get("garbage_first"):
        # hostile input: a truncated image, an unsupported encoding, an uncalibrated
        # camera_info; the node must log and go on
        t = f.typestore.types
        bad = f.image(frames[0], "16UC1", 5, spec["frame_id"])
        short = t["sensor_msgs/msg/Image"](header=bad.header, height=bad.height,
                                            width=bad.width, encoding="16UC1", is_bigendian=0,
                                            step=bad.step, data=bad.data[:100])
        rgb = t["sensor_msgs/msg/Image"](header=f.header(6, spec["frame_id"]), height=2,
                                          width=2, encoding="rgb8", is_bigendian=0, step=6,
                                          data=np.zeros(12, np.uint8))
        info = f.camera_info(cam, 5, spec["frame_id"])
        info6 = f.camera_info(cam, 6, spec["frame_id"])
        info7 = f.camera_info(cam, 7, spec["frame_id"])
        info7.k[:] = 0.0
        for msg, typ in ((info, "CameraInfo"), (short, "Image"), (info6, "CameraInfo"),
                         (rgb, "Image"), (info7, "CameraInfo")):
            (pub_info if typ == "CameraInfo" else pub_img).publish(
                f.serialize(msg, f"sensor_msgs/msg/{typ}"))
            spin(0.1)
        img7 = f.image(frames[0], "16UC1", 7, spec["frame_id"])
        pub_img.publish(f.serialize(img7, "sensor_msgs/msg/Image"))
        spin(0.5)
    for phase, stamps in enumerate(spec["phases"]):
        if phase > 0 and spec.get("set_params"):
            from rcl_interfaces.srv import SetParameters
            from rclpy.parameter import Parameter

            cli = node.create_client(SetParameters, spec["node_name"] + "/set_parameters")
            cli.wait_for_service(timeout_sec=10)
            req = SetParameters.Request()
            req.parameters = [Parameter(k, value=v).to_parameter_msg()
                              for k, v in spec["set_params"].items()]
            fut = cli.call_async(req)
            end = time.monotonic() + 10
            while not fut.done() and time.monotonic() < end:
                spin(0.02)
            out["events"].append(("set_params", [r.successful for r in fut.result().results]))
            if spec.get("bad_params"):
                req.parameters = [Parameter(k, value=v).to_parameter_msg()
                                  for k, v in spec["bad_params"].items()]
                fut = cli.call_async(req)
                end = time.monotonic() + 10
                while not fut.done() and time.monotonic() < end:
                    spin(0.02)
                out["events"].append(("bad_params", [(r.successful, r.reason)
                                                     for r in fut.result().results]))
        for i, stamp in stamps:
            send(i, stamp)
            count += 1
            wait_for(main_topic, count)
    spin(0.3)
    out["received"] = received
    # lazy subscription, the other way: nobody listens any more -> the node unsubscribes
    for sub in subs:
        node.destroy_subscription(sub)
    end = time.monotonic() + 5
    while pub_img.get_subscription_count() > 0 and time.monotonic() < end:
        spin(0.05)
    out["lazy_end"] = pub_img.get_subscription_count()
    with open(sys.argv[2], "wb") as fh:
        pickle.dump(out, fh)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
