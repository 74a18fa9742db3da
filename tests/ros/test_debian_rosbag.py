"""ROS 1 bags written by depthnav are read by Debian's real rosbag (python3-rosbag), plain,
bz2 and lz4 (issue 10 item 10: roslz4 rejected lz4.frame's default framing)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from depthnav.core.laserscan import LaserScan
from depthnav.io.ros import BagWriter
from tests.ros._middleware import CAMERA, debian_rosbag

READER = r"""
import json, sys, rosbag
out = {"compression": None, "messages": []}
with rosbag.Bag(sys.argv[1]) as bag:
    out["compression"] = bag.get_compression_info().compression
    for topic, msg, t in bag.read_messages():
        m = {"topic": topic, "t": t.to_nsec(), "stamp": msg.header.stamp.to_nsec(),
             "frame_id": msg.header.frame_id, "type": msg._type}
        if msg._type == "sensor_msgs/LaserScan":
            m["ranges"] = [repr(x) for x in msg.ranges]
        elif msg._type == "sensor_msgs/Image":
            m.update(encoding=msg.encoding, width=msg.width, height=msg.height,
                     data=msg.data.hex())
        elif msg._type == "sensor_msgs/CameraInfo":
            m["K"] = list(msg.K)
        out["messages"].append(m)
print(json.dumps(out))
"""


@pytest.mark.parametrize("compress", [False, "bz2", "lz4"])
def test_debian_rosbag_reads_depthnav_ros1_bags(tmp_path, compress):
    py = debian_rosbag()
    path = tmp_path / f"out_{compress}.bag"
    rng = np.random.default_rng(7)
    # big enough for several LZ4 blocks per chunk: 6 frames x 38 kB + incompressible noise
    depth = rng.integers(400, 5000, size=(6, CAMERA.height, CAMERA.width)).astype(np.uint16)
    ranges = [np.array([1.0, np.nan, np.inf, -np.inf, 2.5], np.float32) + k for k in range(6)]
    with BagWriter(path, compress=compress) as w:
        f = w.factory
        for k in range(6):
            t = 1_000_000_000 + k * 33_000_000
            w.write_msg("/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo",
                        f.camera_info(CAMERA, t, "cam"), t)
            w.write_msg("/camera/depth/image_raw", "sensor_msgs/msg/Image",
                        f.image(depth[k], "16UC1", t, "cam"), t)
            scan = LaserScan(angle_min=-0.2, angle_max=0.2, angle_increment=0.1,
                             time_increment=0.0, scan_time=0.033, range_min=0.4,
                             range_max=5.0, ranges=ranges[k], frame_id="base_scan", stamp=t)
            w.write_msg("/scan", "sensor_msgs/msg/LaserScan", f.laser_scan(scan), t)
    out = subprocess.run([py, "-c", READER, str(path)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout)
    assert got["compression"] == {False: "none", "bz2": "bz2", "lz4": "lz4"}[compress]
    msgs = got["messages"]
    assert len(msgs) == 18
    scans = [m for m in msgs if m["topic"] == "/scan"]
    images = [m for m in msgs if m["topic"] == "/camera/depth/image_raw"]
    infos = [m for m in msgs if m["topic"] == "/camera/depth/camera_info"]
    assert [m["stamp"] for m in scans] == [1_000_000_000 + k * 33_000_000 for k in range(6)]
    for k, m in enumerate(scans):
        assert m["frame_id"] == "base_scan"
        np.testing.assert_array_equal(np.array([float(x) for x in m["ranges"]], np.float32),
                                      ranges[k])
    for k, m in enumerate(images):
        assert (m["encoding"], m["width"], m["height"]) == ("16UC1", 160, 120)
        assert bytes.fromhex(m["data"]) == depth[k].astype("<u2").tobytes()
    assert infos[0]["K"] == [143.0, 0.0, 79.5, 0.0, 143.0, 59.5, 0.0, 0.0, 1.0]
