"""Measuring peer of ``depthnav bench ros`` (run as ``python -m depthnav.ros._bench_peer``).

Publishes depth frames (+ camera_info) at a fixed rate with the current wall-clock time as
header stamp, subscribes the node's scan and records, per scan, the latency from the
image stamp to its arrival here (an upper bound of stamp -> publish: it includes the
delivery to this peer), and the node process' CPU time (``/proc/PID/stat``) over the run.
Writes a JSON report.  rospy / rclpy are imported lazily (``--ros 1|2``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import numpy as np

from depthnav.geometry.camera import CameraModel


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _ros2(args: argparse.Namespace, frames: np.ndarray, cam: CameraModel) -> dict[str, Any]:
    import rclpy  # optional: ROS 2
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image, LaserScan

    from depthnav.io.ros.messages import MessageFactory

    rclpy.init()
    node = Node("depthnav_bench_peer")
    f = MessageFactory(2)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub_img = node.create_publisher(Image, "image", qos)
    pub_info = node.create_publisher(CameraInfo, "camera_info", qos)
    lat: list[float] = []

    def on_scan(raw: bytes) -> None:
        now = time.time_ns()
        m = f.typestore.deserialize_cdr(raw, "sensor_msgs/msg/LaserScan")
        lat.append((now - (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)) / 1e6)

    node.create_subscription(LaserScan, "scan", on_scan, qos, raw=True)
    end = time.monotonic() + 30
    while pub_img.get_subscription_count() == 0 and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)

    def send(i: int) -> None:
        stamp = time.time_ns()
        pub_info.publish(f.serialize(f.camera_info(cam, stamp, "cam"),
                                     "sensor_msgs/msg/CameraInfo"))
        pub_img.publish(f.serialize(f.image(frames[i % len(frames)], "16UC1", stamp, "cam"),
                                    "sensor_msgs/msg/Image"))

    def spin(until: float) -> None:
        while True:
            left = until - time.monotonic()
            if left <= 0:
                return
            rclpy.spin_once(node, timeout_sec=min(left, 0.005))

    out = _drive(args, send, spin, lat)
    node.destroy_node()
    rclpy.shutdown()
    return out


def _ros1(args: argparse.Namespace, frames: np.ndarray, cam: CameraModel) -> dict[str, Any]:
    import rospy  # optional: ROS 1
    from sensor_msgs.msg import CameraInfo, Image, LaserScan
    from std_msgs.msg import Header

    rospy.init_node("depthnav_bench_peer", anonymous=True, disable_signals=True)
    pub_img = rospy.Publisher("image", Image, queue_size=10)
    pub_info = rospy.Publisher("camera_info", CameraInfo, queue_size=10)
    lat: list[float] = []

    def on_scan(m: Any) -> None:
        lat.append((time.time_ns() - m.header.stamp.to_nsec()) / 1e6)

    rospy.Subscriber("scan", LaserScan, on_scan, queue_size=50)
    end = time.monotonic() + 30
    while pub_img.get_num_connections() == 0 and time.monotonic() < end:
        time.sleep(0.05)
    info = cam.to_camera_info()
    blobs = [frames[i].astype("<u2").tobytes() for i in range(len(frames))]

    def send(i: int) -> None:
        ns = time.time_ns()
        h = Header(stamp=rospy.Time(ns // 10**9, ns % 10**9), frame_id="cam")
        pub_info.publish(CameraInfo(header=h, height=cam.height, width=cam.width,
                                    distortion_model=cam.distortion_model,
                                    D=list(info["d"]), K=list(np.ravel(info["k"])),
                                    R=list(np.ravel(info["r"])), P=list(np.ravel(info["p"]))))
        pub_img.publish(Image(header=h, height=cam.height, width=cam.width, encoding="16UC1",
                              is_bigendian=0, step=cam.width * 2, data=blobs[i % len(blobs)]))

    def spin(until: float) -> None:
        left = until - time.monotonic()
        if left > 0:
            time.sleep(left)

    out = _drive(args, send, spin, lat)
    rospy.signal_shutdown("bench done")
    return out


def _drive(args: argparse.Namespace, send: Any, spin: Any, lat: list[float]) -> dict[str, Any]:
    period = 1.0 / args.rate
    for i in range(min(10, args.frames)):  # warm-up: compile, first camera_info, tables
        send(i)
        spin(time.monotonic() + period)
    spin(time.monotonic() + 1.0)
    lat.clear()
    c0, t0 = cpu_s(args.pid), time.monotonic()
    for i in range(args.frames):
        send(i)
        spin(t0 + (i + 1) * period)
    spin(time.monotonic() + 1.0)
    c1, t1 = cpu_s(args.pid), time.monotonic()
    a = np.asarray(lat, dtype=np.float64)
    return {
        "frames_sent": args.frames, "scans_received": int(a.size),
        "latency_ms_median": float(np.median(a)) if a.size else None,
        "latency_ms_p95": float(np.percentile(a, 95)) if a.size else None,
        "latency_ms_max": float(a.max()) if a.size else None,
        "node_cpu_ms_per_frame": (c1 - c0) * 1000.0 / max(args.frames, 1),
        "node_cpu_fraction_of_one_core": (c1 - c0) / (t1 - t0),
        "node_rss_mb": rss_mb(args.pid),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="depthnav.ros._bench_peer")
    p.add_argument("--ros", type=int, choices=(1, 2), required=True)
    p.add_argument("--frames-file", required=True)
    p.add_argument("--camera", required=True, help="JSON of CameraModel fields")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--rate", type=float, default=30.0)
    p.add_argument("--pid", type=int, required=True, help="the node's process id")
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    frames = np.load(args.frames_file)
    cam = CameraModel(**json.loads(args.camera))
    out = (_ros1 if args.ros == 1 else _ros2)(args, frames, cam)
    with open(args.out, "w") as fh:
        json.dump(out, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
