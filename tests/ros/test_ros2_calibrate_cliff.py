"""calibrate (depth_sensor_pose) and cliff (cliff_detector) nodes on real ROS 2.

Frames come from the tests' own ray caster (tests/_helpers/render.py): a floor seen from a
known mount (truth: that mount), and a floor that ends in a drop 1.5 m ahead (truth: the
cliff edge at x = 1.5 m).
"""

from __future__ import annotations

import json
import math
import pickle

import numpy as np

from depthnav import CameraModel, SensorMount
from depthnav.io.ros.messages import MessageFactory
from tests._helpers.render import render_m, to_u16
from tests.ros._middleware import HERE, PY, Proc, random_domain, require_rclpy, ros2_env, run_peer

CAM = CameraModel(320, 240, 286.0, 286.0, 159.5, 119.5)
CAM_KW = dict(width=320, height=240, fx=286.0, fy=286.0, cx=159.5, cy=119.5)
T0 = 1_700_000_100_000_000_000


def _run(tmp_path, node_args, frames, outputs, wait_topic, n_frames, params=()):
    env = ros2_env(random_domain())
    np.save(tmp_path / "frames.npy", frames)
    spec = {"frames": str(tmp_path / "frames.npy"), "camera": CAM_KW,
            "image_topic": "/cam/depth", "info_topic": "/cam/info", "frame_id": "cam_optical",
            "output_topic": wait_topic, "outputs": outputs,
            "phases": [[[i % len(frames), T0 + i * 33_000_000] for i in range(n_frames)]],
            "node_name": "/x"}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    log = tmp_path / "node.log"
    node = Proc([PY, "-m", "depthnav.ros", *node_args, "--ros2", "--ros-args",
                 "-r", "image:=/cam/depth", "-r", "camera_info:=/cam/info",
                 *[a for kv in params for a in ("-p", kv)]], env, log)
    try:
        run_peer([PY, str(HERE / "peer_ros2.py"), str(tmp_path / "spec.json"),
                  str(tmp_path / "out.pkl")], env, 90, log)
    finally:
        node.stop()
    return pickle.loads((tmp_path / "out.pkl").read_bytes())


def test_calibrate_node_publishes_the_true_mount(tmp_path):
    require_rclpy()
    truth = SensorMount.from_degrees(0.8, 25.0, 0.0)
    frame = to_u16(render_m(CAM, truth, max_depth_m=6.0))
    # depth_sensor_pose's private topics: /depth_sensor_pose/height, ...
    outs = {f"/depth_sensor_pose/{t}": "std_msgs/msg/Float64"
            for t in ("height", "tilt_angle", "roll_angle", "height_std")}
    out = _run(tmp_path, ["calibrate"], frame[None], outs, "/depth_sensor_pose/height", 3)
    assert out["lazy_before"] == 0 and out["lazy_after"] >= 1
    f = MessageFactory(2)
    val = {t.rsplit("/", 1)[-1]: [f.typestore.deserialize_cdr(r, "std_msgs/msg/Float64").data
                                  for r in out["received"][t]] for t in outs}
    # the camera is subscribed best effort (sensor data QoS): a frame may be lost
    assert 1 <= len(val["height"]) <= 3
    # 1 mm depth quantisation: height within 5 mm, tilt and roll within 0.2 deg
    assert abs(val["height"][-1] - 0.8) < 0.005
    assert abs(val["tilt_angle"][-1] - 25.0) < 0.2
    assert abs(val["roll_angle"][-1]) < 0.2
    assert all(0 <= s < 0.01 for s in val["height_std"])


def test_cliff_node_finds_the_drop(tmp_path):
    require_rclpy()
    mount = SensorMount.from_degrees(0.6, 30.0, 0.0)
    upper = render_m(CAM, mount, max_depth_m=8.0)
    lower = render_m(CAM, SensorMount(1.1, mount.tilt_rad), max_depth_m=8.0)  # 0.5 m deeper
    # where the upper floor is hit beyond x = 1.5 m the floor has ended: the ray goes down
    from depthnav.geometry.rays import floor_rays

    d = floor_rays(CAM, mount)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_hit = np.where(d[..., 2] < 0, 0.6 / -d[..., 2] * d[..., 0], np.inf)
    depth = np.where(x_hit > 1.5, lower, upper)
    frame = to_u16(depth)
    outs = {"/cliff_scan": "sensor_msgs/msg/LaserScan",
            "/points": "geometry_msgs/msg/PolygonStamped"}
    out = _run(tmp_path, ["cliff"], frame[None], outs, "/cliff_scan", 2,
               params=("sensor_mount_height:=0.6", "sensor_tilt_angle:=30.0",
                       "range_max:=6.0", "used_depth_height:=240"))
    f = MessageFactory(2)
    scans = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/LaserScan")
             for r in out["received"]["/cliff_scan"]]
    polys = [f.typestore.deserialize_cdr(r, "geometry_msgs/msg/PolygonStamped")
             for r in out["received"]["/points"]]
    assert 1 <= len(scans) <= 2 and len(polys) == len(scans)  # best effort: may lose one
    s = scans[-1]
    r = np.asarray(s.ranges)
    i0 = round(-s.angle_min / s.angle_increment)  # the bin of bearing 0
    # nearest cliff edge straight ahead (with column step 2 every other fine bin sees only
    # farther cliff pixels, hence the minimum over the five central bins)
    centre = float(np.min(r[i0 - 2:i0 + 3]))
    assert abs(centre - 1.5) < 0.02
    pts = np.array([[p.x, p.y, p.z] for p in polys[-1].polygon.points])
    assert len(pts) > 50
    assert pts[:, 0].min() > 1.45  # no cliff point before the edge
    assert np.allclose(pts[:, 2], -0.6, atol=1e-3)  # on the floor plane, camera-relative
    assert scans[-1].header.stamp.sec * 10**9 + scans[-1].header.stamp.nanosec in \
        (T0, T0 + 33_000_000)
    assert math.isfinite(centre)

