"""ROS 2 nodes through the real middleware (PyPI's Jazzy rclpy + Fast DDS, loopback only).

The node runs as ``depthnav node NAME --ros2`` in a subprocess; a test peer (peer_ros2.py,
another subprocess) publishes depth frames + camera info and records the raw CDR of what
the node publishes.  Expected values: closed form (a wall at distance d ahead of a level
camera reads d in the centre bin; beyond range_max +inf) and the in-process converter.
"""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from depthnav.io.ros.messages import MessageFactory
from depthnav.perception.scan import DepthToScan
from depthnav.ros.params import scan_configs, scan_params
from tests.ros._middleware import (
    CAMERA,
    CAMERA_KW,
    HERE,
    PY,
    Proc,
    random_domain,
    require_rclpy,
    ros2_env,
    run_peer,
    wall_frames,
)

DIST = [1.5, 2.0, 2.5, 3.0]
T0 = 1_700_000_000_123_456_789


def _start_node(tmp_path, env, args):
    log = tmp_path / "node.log"
    return Proc([PY, "-m", "depthnav.ros", *args], env, log), log


def _spec(tmp_path, frames, phases, **kw):
    np.save(tmp_path / "frames.npy", frames)
    spec = {"frames": str(tmp_path / "frames.npy"), "camera": CAMERA_KW,
            "image_topic": "/cam/depth", "info_topic": "/cam/info", "frame_id": "cam_optical",
            "output_topic": "/scan_out", "outputs": {"/scan_out": "sensor_msgs/msg/LaserScan"},
            "phases": phases, "node_name": "/depthnav_scan", **kw}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    return tmp_path / "spec.json"


def test_scan_node_ros2_values_stamps_params_lazy(tmp_path):
    require_rclpy()
    env = ros2_env(random_domain())
    frames = wall_frames(DIST)
    node, log = _start_node(tmp_path, env, [
        "scan", "--ros2", "--ros-args", "-r", "image:=/cam/depth", "-r", "camera_info:=/cam/info",
        "-r", "scan:=/scan_out", "-p", "output_frame_id:=scan_frame",
        "-p", "sensor_mount_height:=0.5", "-p", "range_min:=0.3",
        "-p", "image_qos_reliability:=reliable"])  # exact counts: no lost frames
    try:
        phases = [[[i, T0 + i * 33_000_000] for i in range(4)],
                  [[i, T0 + (10 + i) * 33_000_000] for i in range(4)]]
        spec = _spec(tmp_path, frames, phases, set_params={"range_max": 2.2},
                     bad_params={"range_min": 9.0})
        run_peer([PY, str(HERE / "peer_ros2.py"), str(spec), str(tmp_path / "out.pkl")],
                 env, 90, log)
    finally:
        node.stop()
    out = pickle.loads((tmp_path / "out.pkl").read_bytes())
    # lazy subscription: no camera subscription until someone listened to the scan
    assert out["lazy_before"] == 0
    assert out["lazy_after"] >= 1
    assert out["lazy_end"] == 0  # unsubscribed again once the last listener left
    assert out["events"][0] == ("set_params", [True])
    ok, reason = out["events"][1][1][0]
    assert ok is False and "range_min" in reason
    raws = out["received"]["/scan_out"]
    assert len(raws) == 8
    f = MessageFactory(2)
    msgs = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/LaserScan") for r in raws]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
    assert stamps == [s for ph in phases for _, s in ph]
    assert {m.header.frame_id for m in msgs} == {"scan_frame"}
    # closed form: the centre bin reads the wall distance; beyond range_max 2.2 -> +inf
    for k, m in enumerate(msgs):
        d = DIST[k % 4]
        r = np.asarray(m.ranges)
        centre = r[len(r) // 2]
        limit = 5.0 if k < 4 else 2.2
        assert m.range_max == pytest.approx(limit)
        if d <= limit:
            assert centre == pytest.approx(d, abs=1e-3)
        else:
            assert centre == math.inf
    # and bin for bin what the in-process converter makes from the same parameters
    for k, m in enumerate(msgs):
        given = {"output_frame_id": "scan_frame", "sensor_mount_height": 0.5,
                 "range_min": 0.3, **({"range_max": 2.2} if k >= 4 else {})}
        values = {n: p.default for n, p in scan_params().items()} | given
        cfg, mount, _ = scan_configs(values, CAMERA.height)
        ref = DepthToScan(CAMERA, cfg, mount).convert(frames[k % 4], stamp=stamps[k])
        np.testing.assert_array_equal(np.asarray(m.ranges), ref.ranges)
        assert m.angle_min == pytest.approx(ref.angle_min)
        assert m.angle_increment == pytest.approx(ref.angle_increment)
        # the CDR on the wire is what rosbags serialises for that scan
        assert raws[k] == f.serialize(f.laser_scan(ref), "sensor_msgs/msg/LaserScan")


CYCLONE_LOOPBACK = (
    '<CycloneDDS><Domain id="any"><General><Interfaces>'
    '<NetworkInterface address="127.0.0.1"/></Interfaces>'
    '<AllowMulticast>false</AllowMulticast></General>'
    '<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>30'
    '</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
    '</Domain></CycloneDDS>'
)


def test_scan_cdr_seen_by_independent_cyclone_dds_peer(tmp_path):
    require_rclpy()
    pytest.importorskip("cyclonedds", reason="cyclonedds not installed (pip cyclonedds)")
    env = ros2_env(random_domain())
    frames = wall_frames(DIST)
    node, log = _start_node(tmp_path, env, [
        "scan", "--ros2", "--ros-args", "-r", "image:=/cam/depth", "-r", "camera_info:=/cam/info",
        "-r", "scan:=/scan_out", "-p", "lazy:=false", "-p", "sensor_mount_height:=0.5",
        "-p", "image_qos_reliability:=reliable"])
    cenv = dict(env, CYCLONEDDS_URI=CYCLONE_LOOPBACK)
    cyc = Proc([PY, str(HERE / "peer_cyclone.py"), "/scan_out", "4",
                str(tmp_path / "cyc.pkl"), "60"], cenv, tmp_path / "cyclone.log")
    try:
        import time

        time.sleep(2.0)  # let Cyclone and Fast DDS discover each other on loopback
        phases = [[[i, T0 + i * 33_000_000] for i in range(4)]]
        spec = _spec(tmp_path, frames, phases)
        run_peer([PY, str(HERE / "peer_ros2.py"), str(spec), str(tmp_path / "out.pkl")],
                 env, 90, log)
        cyc.p.wait(70)
    finally:
        cyc.stop()
        node.stop()
    got = pickle.loads((tmp_path / "cyc.pkl").read_bytes())
    assert len(got["raw"]) == 4, cyc.text()[-2000:]
    f = MessageFactory(2)
    for k, raw in enumerate(got["raw"]):
        values = {n: p.default for n, p in scan_params().items()} | {"sensor_mount_height": 0.5}
        cfg, mount, _ = scan_configs(values, CAMERA.height)
        stamp = T0 + k * 33_000_000
        ref = DepthToScan(CAMERA, cfg, mount).convert(frames[k], stamp=stamp)
        assert got["decoded"][k] == (stamp, "camera_depth_frame")
        assert raw == f.serialize(f.laser_scan(ref), "sensor_msgs/msg/LaserScan")


def test_compressed_depth_input_and_debug_image(tmp_path):
    require_rclpy()
    env = ros2_env(random_domain())
    frames = wall_frames(DIST)
    node, log = _start_node(tmp_path, env, [
        "scan", "--ros2", "--ros-args", "-r", "image:=/cam/depth", "-r", "camera_info:=/cam/info",
        "-r", "scan:=/scan_out", "-r", "debug_image:=/dbg", "-p", "sensor_mount_height:=0.5",
        "-p", "range_max:=2.2", "-p", "image_transport:=compressedDepth",
        "-p", "publish_dbg_info:=true", "-p", "image_qos_reliability:=reliable"])
    try:
        spec = _spec(tmp_path, frames, [[[i, T0 + i * 33_000_000] for i in range(4)]],
                     compressed=True,
                     outputs={"/scan_out": "sensor_msgs/msg/LaserScan",
                              "/dbg": "sensor_msgs/msg/Image"})
        run_peer([PY, str(HERE / "peer_ros2.py"), str(spec), str(tmp_path / "out.pkl")],
                 env, 90, log)
    finally:
        node.stop()
    out = pickle.loads((tmp_path / "out.pkl").read_bytes())
    f = MessageFactory(2)
    scans = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/LaserScan")
             for r in out["received"]["/scan_out"]]
    dbg = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/Image")
           for r in out["received"]["/dbg"]]
    assert len(scans) == 4 and len(dbg) == 4
    for k, (s, img) in enumerate(zip(scans, dbg, strict=True)):
        centre = np.asarray(s.ranges)[len(s.ranges) // 2]
        # compressedDepth PNG is lossless for 16UC1: the same closed form as raw frames
        assert centre == (pytest.approx(DIST[k], abs=1e-3) if DIST[k] <= 2.2 else math.inf)
        assert img.encoding == "mono8" and (img.width, img.height) == (160, 120)
        got = np.asarray(img.data).reshape(120, 160)
        # closed form: a wall pixel's horizontal range is d sqrt(1 + ((u - cx) / fx)^2);
        # obstacle (255) within range_max 2.2, out of range (180) beyond; the band is every
        # row clipped to the image, row step 2 (laserscan_kinect's default): odd rows unused
        u = np.arange(160)
        rng = DIST[k] * np.sqrt(1 + ((u - CAMERA.cx) / CAMERA.fx) ** 2)
        want = np.zeros((120, 160), np.uint8)
        want[0::2] = np.where(rng <= 2.2, 255, 180)
        np.testing.assert_array_equal(got, want)
        assert img.header.stamp.sec * 10**9 + img.header.stamp.nanosec == T0 + k * 33_000_000


def test_hostile_messages_are_logged_and_the_node_goes_on(tmp_path):
    require_rclpy()
    env = ros2_env(random_domain())
    frames = wall_frames(DIST)
    node, log = _start_node(tmp_path, env, [
        "scan", "--ros2", "--ros-args", "-r", "image:=/cam/depth", "-r", "camera_info:=/cam/info",
        "-r", "scan:=/scan_out", "-p", "sensor_mount_height:=0.5",
        "-p", "image_qos_reliability:=reliable", "-p", "cam_model_update:=true"])
    try:
        spec = _spec(tmp_path, frames, [[[i, T0 + i * 33_000_000] for i in range(2)]],
                     garbage_first=True)
        run_peer([PY, str(HERE / "peer_ros2.py"), str(spec), str(tmp_path / "out.pkl")],
                 env, 90, log)
    finally:
        rc = node.stop()
    text = node.text()
    out = pickle.loads((tmp_path / "out.pkl").read_bytes())
    f = MessageFactory(2)
    msgs = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/LaserScan")
            for r in out["received"]["/scan_out"]]
    # no scan from the garbage (stamps 5, 6, 7), both good frames converted afterwards
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs] == \
        [T0, T0 + 33_000_000]
    assert "size mismatch" in text
    assert "Traceback" not in text
    assert rc in (0, -2, 130)  # stopped by our SIGINT, not crashed


def test_old_parameter_file_with_integers_for_floats(tmp_path):
    """A laserscan_kinect-style ROS 2 YAML (integers where the node has doubles, a
    downward camera written negative with tilt_sign: -1) starts the node unchanged."""
    require_rclpy()
    env = ros2_env(random_domain())
    (tmp_path / "lk.yaml").write_text(
        "/**:\n  ros__parameters:\n    sensor_mount_height: 0.5\n    sensor_tilt_angle: 0\n"
        "    range_max: 3\n    output_frame_id: lk_frame\n    depth_img_row_step: 1\n"
        "    tilt_sign: -1\n")
    frames = wall_frames(DIST)
    node, log = _start_node(tmp_path, env, [
        "scan", "--ros2", "--ros-args", "-r", "image:=/cam/depth", "-r", "camera_info:=/cam/info",
        "-r", "scan:=/scan_out", "--params-file", str(tmp_path / "lk.yaml"),
        "-p", "image_qos_reliability:=reliable"])
    try:
        spec = _spec(tmp_path, frames, [[[i, T0 + i * 33_000_000] for i in range(3)]])
        run_peer([PY, str(HERE / "peer_ros2.py"), str(spec), str(tmp_path / "out.pkl")],
                 env, 90, log)
    finally:
        node.stop()
    out = pickle.loads((tmp_path / "out.pkl").read_bytes())
    f = MessageFactory(2)
    msgs = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/LaserScan")
            for r in out["received"]["/scan_out"]]
    assert len(msgs) == 3
    for k, m in enumerate(msgs):
        assert m.header.frame_id == "lk_frame" and m.range_max == 3.0
        assert np.asarray(m.ranges)[len(m.ranges) // 2] == pytest.approx(DIST[k], abs=1e-3)


def test_impossible_parameter_at_start_is_one_line_exit_2():
    require_rclpy()
    import subprocess

    out = subprocess.run([PY, "-m", "depthnav.ros", "scan", "--ros2", "--ros-args",
                          "-p", "range_min:=9.0"], env=ros2_env(random_domain()),
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert out.returncode == 2
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("depthnav: error:")]
    assert errors == ["depthnav: error: scan parameters: range_min (9) must be < range_max (5)"]
    assert "Traceback" not in out.stderr


def test_depthimage_to_laserscan_profile_topics_and_names(tmp_path):
    """--profile depthimage_to_laserscan: topics depth + depth_camera_info, output_frame,
    one band row, one bin per column (column projection)."""
    require_rclpy()
    env = ros2_env(random_domain())
    frames = wall_frames(DIST)
    node, log = _start_node(tmp_path, env, [
        "scan", "--profile", "depthimage_to_laserscan", "--ros2", "--ros-args",
        "-r", "depth:=/cam/depth", "-r", "depth_camera_info:=/cam/info", "-r", "scan:=/scan_out",
        "-p", "output_frame:=laser", "-p", "image_qos_reliability:=reliable"])
    try:
        spec = _spec(tmp_path, frames, [[[i, T0 + i * 33_000_000] for i in range(4)]])
        run_peer([PY, str(HERE / "peer_ros2.py"), str(spec), str(tmp_path / "out.pkl")],
                 env, 90, log)
    finally:
        node.stop()
    out = pickle.loads((tmp_path / "out.pkl").read_bytes())
    f = MessageFactory(2)
    msgs = [f.typestore.deserialize_cdr(r, "sensor_msgs/msg/LaserScan")
            for r in out["received"]["/scan_out"]]
    assert len(msgs) == 4
    for k, m in enumerate(msgs):
        r = np.asarray(m.ranges)
        assert m.header.frame_id == "laser" and len(r) == CAMERA.width
        assert (m.range_min, m.range_max) == (pytest.approx(0.45), pytest.approx(10.0))
        assert m.scan_time == pytest.approx(0.033)
        # a flat wall at d reads d / cos(bearing) in every bin, to within the difference
        # between a column's true bearing atan(-(u - cx) / fx) and its bin's uniformly
        # spaced angle (depthimage_to_laserscan's one bin per column); d at the nearest point
        theta = m.angle_min + m.angle_increment * np.arange(len(r))
        np.testing.assert_allclose(r, DIST[k] / np.cos(theta), atol=0.015)
        assert r.min() == pytest.approx(DIST[k], abs=1e-3)
