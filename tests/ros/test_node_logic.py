"""The nodes' middleware-free logic (no ROS needed): parameters, tilt sign, rebuild-once,
camera model updates, stamp pairing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import CameraModel
from depthnav.ros._common import StampPairer
from depthnav.ros.nodes import ScanNode, make_node
from depthnav.ros.params import merged_values, scan_configs, scan_params
from tests.ros._middleware import CAMERA, wall_frames


def test_laserscan_kinect_defaults_and_depthimage_profile():
    lk = scan_params("laserscan_kinect")
    assert (lk["range_min"].default, lk["range_max"].default, lk["scan_height"].default,
            lk["depth_img_row_step"].default, lk["ground_remove_en"].default,
            lk["output_frame_id"].default) == (0.5, 5.0, 440, 2, False, "camera_depth_frame")
    d2l = scan_params("depthimage_to_laserscan")
    assert (d2l["range_min"].default, d2l["range_max"].default, d2l["scan_height"].default,
            d2l["scan_time"].default, d2l["projection"].default) == (0.45, 10.0, 1, 0.033,
                                                                     "column")
    node = ScanNode({"output_frame": "laser"}, profile="depthimage_to_laserscan")
    assert node.values["output_frame_id"] == "laser"
    assert node.input_topics == ("depth", "depth_camera_info")


def test_tilt_sign_minus_one_reads_laserscan_kinect_negative_down():
    base = {n: p.default for n, p in scan_params().items()}
    _, m_pos, w_pos = scan_configs(base | {"sensor_tilt_angle": 30.0})
    _, m_neg, w_neg = scan_configs(base | {"sensor_tilt_angle": -30.0, "tilt_sign": -1})
    assert m_pos.tilt_rad == pytest.approx(math.radians(30.0))
    assert m_neg.tilt_rad == pytest.approx(math.radians(30.0))
    assert w_pos == [] and w_neg == []
    _, m_up, w_up = scan_configs(base | {"sensor_tilt_angle": -45.0})
    assert m_up.tilt_rad == pytest.approx(math.radians(-45.0))  # accepted: may look up
    assert len(w_up) == 1 and "tilt_sign: -1" in w_up[0]
    with pytest.raises(ConfigError, match="tilt_sign"):
        scan_configs(base | {"tilt_sign": 2})


def test_unknown_and_no_effect_keys_warn_wrong_types_fail():
    values, warnings = merged_values(scan_params(), {"threads_num": 4, "rangemax": 3.0})
    assert values["threads_num"] == 4
    assert any("threads_num has no effect" in w for w in warnings)
    assert any("unknown parameter rangemax" in w for w in warnings)
    with pytest.raises(ConfigError, match="range_max"):
        merged_values(scan_params(), {"range_max": "far"})


def test_bad_live_update_keeps_old_values_and_good_one_rebuilds_once():
    node = ScanNode({"sensor_mount_height": 0.5, "range_min": 0.3})
    node.on_camera_info(CAMERA)
    frame = wall_frames([2.0])[0]
    s1 = node.on_image(frame, None, 1)
    assert node.rebuilds == 1
    node.on_image(frame, None, 2)
    assert node.rebuilds == 1  # no per-frame rebuild
    with pytest.raises(ConfigError, match="range_min"):
        node.set_params({"range_min": 9.0})
    assert node.values["range_min"] == 0.3
    node.set_params({"range_max": 1.5, "range_min": 0.2})
    s2 = node.on_image(frame, None, 3)
    assert node.rebuilds == 2
    c = len(s1.ranges) // 2
    assert s1.ranges[c] == pytest.approx(2.0, abs=1e-3)
    assert s2.ranges[c] == math.inf and s2.range_max == 1.5 and s2.stamp == 3


def test_camera_model_kept_unless_cam_model_update():
    other = CameraModel(160, 120, 150.0, 150.0, 79.5, 59.5)
    node = ScanNode({"sensor_mount_height": 0.5})
    node.on_camera_info(CAMERA)
    node.on_camera_info(other)
    assert node.camera == CAMERA
    node.set_params({"cam_model_update": True})
    node.on_camera_info(other)
    assert node.camera == other


def test_scan_height_clipped_to_small_images():
    node = ScanNode({"sensor_mount_height": 0.5})  # laserscan_kinect's 440 rows
    node.on_camera_info(CAMERA)  # 120 rows
    assert node.converter is not None
    assert node.converter.config.scan_height == 120


def test_debug_image_levels():
    node = ScanNode({"sensor_mount_height": 0.5, "range_max": 1.8})
    node.on_camera_info(CAMERA)
    img = node.debug_image(wall_frames([2.0])[0], None)
    assert img.dtype == np.uint8 and img.shape == (120, 160)
    assert set(np.unique(img)) <= {0, 180}  # every band pixel: obstacle beyond range_max


def test_stamp_pairer_pairs_by_stamp_and_bounds_its_buffers():
    p = StampPairer(maxlen=3)
    assert p.add_image(1, "img1") is None
    assert p.add_info(2, "info2") is None
    assert p.add_info(1, "info1") == ("img1", "info1")
    assert p.add_image(2, "img2") == ("img2", "info2")
    for k in range(10, 20):
        p.add_image(k, k)
    assert len(p._images) == 3
    assert p.add_image(5, "x", need_info=False) == ("x", None)


def test_make_node_names():
    assert make_node("cliff").name == "cliff"
    assert make_node("calibrate").name == "calibrate"
    with pytest.raises(ConfigError):
        make_node("nope")


def test_only_depthnav_ros_imports_the_middleware():
    import ast
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "src" / "depthnav"
    for path in src.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for n in names:
                top = n.split(".")[0]
                if top in ("rospy", "rclpy", "rosbag", "sensor_msgs", "geometry_msgs",
                           "std_msgs", "rcl_interfaces"):
                    assert path.parent.name == "ros", \
                        f"{path} imports {n}"


def test_auto_calibrate_moves_the_scan_to_the_floors_mount():
    from depthnav import CameraModel, SensorMount
    from tests._helpers.render import render_m, to_u16

    cam = CameraModel(320, 240, 286.0, 286.0, 159.5, 119.5)
    truth = SensorMount.from_degrees(0.8, 25.0, 0.0)
    # floor + a wall 2.0 m ahead (1 m high): closed form centre range 2.0 m
    frame = to_u16(render_m(cam, truth, boxes=[(2.0, 2.5, -3.0, 3.0, 0.0, 1.0)]))
    given = {"sensor_mount_height": 0.75, "sensor_tilt_angle": 22.0, "ground_remove_en": True,
             "range_max": 6.0, "auto_calibrate": True, "auto_calibrate_every": 1}
    node = ScanNode(given)
    node.on_camera_info(cam)
    for k in range(4):
        scan = node.on_image(frame, None, k)
    m = node.converter.mount
    assert abs(m.height_m - 0.8) < 0.005 and abs(m.tilt_deg - 25.0) < 0.2
    assert node.floor_estimate.source == "tracked"
    c = round(-scan.angle_min / scan.angle_increment)
    assert scan.ranges[c] == pytest.approx(2.0, abs=0.01)
    rebuilds = node.rebuilds
    node.on_image(frame, None, 5)
    assert node.rebuilds == rebuilds  # same floor: no rebuild
    # without it the wrong parameter mount sees the floor as obstacles / misses
    plain = ScanNode({k: v for k, v in given.items() if not k.startswith("auto")})
    plain.on_camera_info(cam)
    assert plain.converter.mount.height_m == 0.75


def test_calibrate_rate_skips_frames_in_between():
    from depthnav import CameraModel, SensorMount
    from depthnav.ros.nodes import CalibrateNode
    from tests._helpers.render import render_m, to_u16

    cam = CameraModel(320, 240, 286.0, 286.0, 159.5, 119.5)
    frame = to_u16(render_m(cam, SensorMount.from_degrees(0.8, 25.0)))
    node = CalibrateNode({"rate": 10.0, "track": False})
    node.on_camera_info(cam)
    outs = [node.on_image(frame, None, k * 33_333_333) for k in range(7)]  # 30 Hz, 0.2 s
    assert [o is not None for o in outs] == [True, False, False, False, True, False, False]
    assert abs(outs[0].height_m - 0.8) < 0.005
