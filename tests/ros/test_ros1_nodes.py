"""ROS 1 nodes through the real middleware (Debian's rospy, own rosmaster on loopback).

``depthnav node scan --ros1`` runs under an interpreter that has Debian's rospy
(``.venv-ros1``, made by .ci/run); the test peer (peer_ros1.py) publishes frames, changes
parameters on the parameter server and replays a bag written by Debian's rosbag.
Expected values: closed form (a wall at distance d ahead of a level camera reads d in the
centre bin; beyond range_max +inf) and the in-process converter.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from depthnav.perception.scan import DepthToScan
from depthnav.ros.params import scan_configs, scan_params
from tests.ros._middleware import (
    CAMERA,
    CAMERA_KW,
    HERE,
    Proc,
    free_port,
    ros1_python,
    run_peer,
    wall_frames,
)

DIST = [1.5, 2.0, 2.5, 3.0]
T0 = 1_700_000_000_123_456_789


@pytest.fixture()
def rosmaster(tmp_path):
    ros1_python()
    import os

    port = free_port()
    env = dict(os.environ)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOSTNAME="127.0.0.1", ROS_HOME=str(tmp_path / "roshome"),
               ROS_LOG_DIR=str(tmp_path / "roslog"), PYTHONUNBUFFERED="1")
    master = Proc(["rosmaster", "--core", "-p", str(port)], env, tmp_path / "master.log")
    import socket
    import time

    end = time.monotonic() + 20
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.1)
    yield env
    master.stop()


def test_scan_node_ros1_values_stamps_params_lazy_bag(tmp_path, rosmaster):
    py = ros1_python()
    env = rosmaster
    frames = wall_frames(DIST)
    node = Proc([py, "-m", "depthnav.ros", "scan", "--ros1", "image:=/cam/depth",
                 "camera_info:=/cam/info", "scan:=/scan_out", "_output_frame_id:=scan_frame",
                 "_sensor_mount_height:=0.5", "_range_min:=0.3", "_param_poll_period:=0.2"],
                env, tmp_path / "node.log")
    ns = [T0 + k * 33_000_000 for k in range(12)]
    phases = [
        {"frames": [[i, ns[i]] for i in range(4)]},
        {"set_params": {"range_max": 2.2}, "frames": [[i, ns[4 + i]] for i in range(4)]},
        {"set_params": {"range_min": 9.0}, "settle_s": 1.0,  # rejected: old values stay
         "bag": str(tmp_path / "recorded.bag"), "compression": "lz4",
         "frames": [[i, ns[8 + i]] for i in range(4)]},
    ]
    np.save(tmp_path / "frames.npy", frames)
    spec = {"frames": str(tmp_path / "frames.npy"), "camera": CAMERA_KW,
            "image_topic": "/cam/depth", "info_topic": "/cam/info", "frame_id": "cam_optical",
            "output_topic": "/scan_out", "node_name": "/depthnav_scan", "phases": phases}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    try:
        run_peer([py, str(HERE / "peer_ros1.py"), str(tmp_path / "spec.json"),
                  str(tmp_path / "out.json")], env, 120, tmp_path / "node.log")
    finally:
        node.stop()
    log = (tmp_path / "node.log").read_text(errors="replace")
    out = json.loads((tmp_path / "out.json").read_text())
    assert out["lazy_before"] == 0
    assert out["lazy_after"] >= 1
    assert "parameter update rejected" in log and "range_min" in log
    scans = out["scans"]
    assert [s["stamp"] for s in scans] == ns
    assert {s["frame_id"] for s in scans} == {"scan_frame"}
    for k, s in enumerate(scans):
        r = np.array([float(x) for x in s["ranges"]], np.float32)
        d = DIST[k % 4]
        limit = 5.0 if k < 4 else 2.2
        assert s["range_max"] == pytest.approx(limit)
        centre = r[len(r) // 2]
        if d <= limit:
            assert centre == pytest.approx(d, abs=1e-3)
        else:
            assert centre == math.inf
        given = {"output_frame_id": "scan_frame", "sensor_mount_height": 0.5,
                 "range_min": 0.3, **({"range_max": 2.2} if k >= 4 else {})}
        values = {n: p.default for n, p in scan_params().items()} | given
        cfg, mount, _ = scan_configs(values, CAMERA.height)
        ref = DepthToScan(CAMERA, cfg, mount).convert(frames[k % 4])
        np.testing.assert_array_equal(r, ref.ranges)
        assert s["angle_min"] == pytest.approx(ref.angle_min)
        assert s["angle_increment"] == pytest.approx(ref.angle_increment)


def _ros1_run(tmp_path, env, py, node_args, frame, cam_kw, outputs, main_topic, n=2,
              main_type="sensor_msgs/LaserScan"):
    node = Proc([py, "-m", "depthnav.ros", *node_args], env, tmp_path / "node.log")
    np.save(tmp_path / "frames.npy", frame[None])
    spec = {"frames": str(tmp_path / "frames.npy"), "camera": cam_kw,
            "image_topic": "/cam/depth", "info_topic": "/cam/info", "frame_id": "cam_optical",
            "output_topic": main_topic, "output_type": main_type, "extra_outputs": outputs,
            "node_name": "/x",
            "phases": [{"frames": [[0, T0 + k * 33_000_000] for k in range(n)]}]}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    try:
        run_peer([py, str(HERE / "peer_ros1.py"), str(tmp_path / "spec.json"),
                  str(tmp_path / "out.json")], env, 120, tmp_path / "node.log")
    finally:
        node.stop()
    return json.loads((tmp_path / "out.json").read_text())


def test_cliff_and_calibrate_nodes_ros1(tmp_path, rosmaster):
    from depthnav import CameraModel, SensorMount
    from depthnav.geometry.rays import floor_rays
    from tests._helpers.render import render_m, to_u16

    py = ros1_python()
    cam = CameraModel(320, 240, 286.0, 286.0, 159.5, 119.5)
    cam_kw = dict(width=320, height=240, fx=286.0, fy=286.0, cx=159.5, cy=119.5)
    mount = SensorMount.from_degrees(0.6, 30.0, 0.0)
    upper = render_m(cam, mount, max_depth_m=8.0)
    lower = render_m(cam, SensorMount(1.1, mount.tilt_rad), max_depth_m=8.0)
    d = floor_rays(cam, mount)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_hit = np.where(d[..., 2] < 0, 0.6 / -d[..., 2] * d[..., 0], np.inf)
    frame = to_u16(np.where(x_hit > 1.5, lower, upper))  # the floor ends 1.5 m ahead
    out = _ros1_run(tmp_path, rosmaster, py,
                    ["cliff", "--ros1", "image:=/cam/depth", "camera_info:=/cam/info",
                     "_sensor_mount_height:=0.6", "_sensor_tilt_angle:=30.0",
                     "_range_max:=6.0", "_used_depth_height:=240", "_output_frame_id:=cam"],
                    frame, cam_kw, {"/points": "geometry_msgs/PolygonStamped"}, "/cliff_scan")
    s = out["scans"][-1]
    r = np.array([float(x) for x in s["ranges"]])
    i0 = round(-s["angle_min"] / s["angle_increment"])
    assert abs(np.min(r[i0 - 2:i0 + 3]) - 1.5) < 0.02
    pts = np.array(out["extra"]["/points"][-1]["points"])
    assert len(pts) > 50 and pts[:, 0].min() > 1.45
    assert np.allclose(pts[:, 2], -0.6, atol=1e-3)
    assert out["extra"]["/points"][-1]["frame_id"] == "cam"

    sub = tmp_path / "calib"
    sub.mkdir()
    truth = SensorMount.from_degrees(0.8, 25.0, 0.0)
    out = _ros1_run(sub, rosmaster, py,
                    ["calibrate", "--ros1", "image:=/cam/depth", "camera_info:=/cam/info",
                     "_track:=false"],
                    to_u16(render_m(cam, truth, max_depth_m=6.0)), cam_kw,
                    {"/depth_sensor_pose/tilt_angle": "std_msgs/Float64"},
                    "/depth_sensor_pose/height", main_type="std_msgs/Float64")
    tilt = out["extra"]["/depth_sensor_pose/tilt_angle"]
    assert len(out["scans"]) == 2 and len(tilt) == 2
    assert abs(out["scans"][-1]["data"] - 0.8) < 0.005
    assert abs(tilt[-1]["data"] - 25.0) < 0.2


def _rotate(q, v):
    """Rotate v by the unit quaternion q = (x, y, z, w) (hand-written, v' = q v q*)."""
    x, y, z, w = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return r @ np.asarray(v, float)


def test_scan_node_publishes_tf_of_the_level_scan_frame(tmp_path, rosmaster):
    py = ros1_python()
    out = _ros1_run(tmp_path, rosmaster, py,
                    ["scan", "--ros1", "image:=/cam/depth", "camera_info:=/cam/info",
                     "_sensor_mount_height:=0.5", "_sensor_tilt_angle:=30.0",
                     "_output_frame_id:=scan_level", "_publish_tf:=true"],
                    wall_frames([2.0])[0], CAMERA_KW, {"/tf": "tf2_msgs/TFMessage"}, "/scan")
    tfs = [t for m in out["extra"]["/tf"] for t in m["transforms"]]
    assert len(tfs) == 2
    t = tfs[-1]
    assert (t["parent"], t["child"]) == ("cam_optical", "scan_level")
    assert t["stamp"] == out["scans"][-1]["stamp"]
    # the optical axis (0, 0, 1) tilted 30 deg down is (cos 30, 0, -sin 30) in the level
    # scan frame; the scan frame's z (up) is (0, -cos 30, -sin 30) in the optical frame
    a = math.radians(30.0)
    np.testing.assert_allclose(_rotate(t["q"], [math.cos(a), 0, -math.sin(a)]), [0, 0, 1],
                               atol=1e-6)
    np.testing.assert_allclose(_rotate(t["q"], [0, 0, 1]), [0, -math.cos(a), -math.sin(a)],
                               atol=1e-6)
