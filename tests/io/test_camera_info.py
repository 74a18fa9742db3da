"""Camera info files: the formats users have, and the mistakes they make (issue 10, item 6)."""

import logging
import os
import threading

import numpy as np
import pytest

from depthnav.core.errors import InputError
from depthnav.io.camera_info import (
    EXAMPLE_CAMERAS,
    example_camera_info_path,
    load_camera_info_yaml,
)

CALIB = """image_width: 640
image_height: 480
camera_name: depth
camera_matrix: {rows: 3, cols: 3, data: [525.0, 0, 319.5, 0, 525.0, 239.5, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0.1, -0.2, 0.0, 0.0, 0.0]}
"""

# what `ros2 topic echo --once /camera/depth/camera_info` prints (block lists, trailing ---)
ROS2_ECHO = """header:
  stamp:
    sec: 1700000000
    nanosec: 5
  frame_id: camera_depth_optical_frame
height: 480
width: 640
distortion_model: plumb_bob
d:
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
k:
- 570.3
- 0.0
- 319.5
- 0.0
- 570.3
- 239.5
- 0.0
- 0.0
- 1.0
r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
p: [570.3, 0.0, 319.5, 0.0, 0.0, 570.3, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 0
binning_y: 0
roi:
  x_offset: 0
  y_offset: 0
  height: 0
  width: 0
  do_rectify: false
---
"""


def _write(tmp_path, text, name="cam.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_calibration_layout(tmp_path):
    cam = load_camera_info_yaml(_write(tmp_path, CALIB))
    assert (cam.width, cam.height, cam.fx, cam.cy) == (640, 480, 525.0, 239.5)
    assert cam.distortion == (0.1, -0.2, 0.0, 0.0, 0.0)


def test_ros2_topic_echo_dump_with_separator(tmp_path):
    cam = load_camera_info_yaml(_write(tmp_path, ROS2_ECHO + ROS2_ECHO))
    assert (cam.width, cam.height, cam.fx, cam.cx) == (640, 480, 570.3, 319.5)
    assert cam.distortion is None


def test_typo_key_warns_with_the_closest_key(tmp_path, caplog):
    text = CALIB.replace("distortion_coefficients", "distortion_coeficients")
    f = _write(tmp_path, text)
    with caplog.at_level(logging.WARNING):
        cam = load_camera_info_yaml(f)
    assert "distortion_coeficients" in caplog.text
    assert "did you mean 'distortion_coefficients'" in caplog.text
    assert str(f) in caplog.text
    assert cam.distortion is None  # the typo'd key is not read: said, not silent


@pytest.mark.parametrize("old, new, match", [
    ("distortion_model: plumb_bob", "distortion_model: plumb_bobb",
     "unknown distortion_model 'plumb_bobb' \\(did you mean 'plumb_bob'\\?\\)"),
    ("image_width: 640", "image_width: 640.7", "whole number"),
    ("image_width: 640", "image_width: '640'", "whole number"),
    ("0, 0, 1]}", "0, 0, 2]}", "must be \\[fx, 0, cx, 0, fy, cy, 0, 0, 1\\]"),
    ("0, 0, 1]}", "0, 0]}", "9 values"),
    ("525.0, 0, 319.5", "525.0, 0, .nan", "NaN"),
    ("525.0, 0, 319.5", "-525.0, 0, 319.5", "fx"),
    ("data: [0.1, -0.2", "data: [x, -0.2", "numbers"),
])
def test_impossible_values_fail_naming_the_file(tmp_path, old, new, match):
    assert old in CALIB
    f = _write(tmp_path, CALIB.replace(old, new))
    with pytest.raises(InputError, match=match) as info:
        load_camera_info_yaml(f)
    assert str(f) in str(info.value)


def test_hostile_files(tmp_path):
    garbage = tmp_path / "g.yaml"
    garbage.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(InputError, match="not a text file"):
        load_camera_info_yaml(garbage)
    with pytest.raises(InputError, match="folder"):
        load_camera_info_yaml(tmp_path)
    with pytest.raises(InputError, match="does not exist"):
        load_camera_info_yaml(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="mapping"):
        load_camera_info_yaml(_write(tmp_path, "- 1\n- 2\n", "list.yaml"))
    with pytest.raises(InputError, match="not valid YAML"):
        load_camera_info_yaml(_write(tmp_path, "a: [1, 2\n", "broken.yaml"))


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "cam.yaml"
    os.mkfifo(fifo)
    result = {}

    def load():
        try:
            load_camera_info_yaml(fifo)
        except InputError as err:
            result["err"] = str(err)

    t = threading.Thread(target=load, daemon=True)
    t.start()
    t.join(timeout=20)
    assert not t.is_alive(), "reading a FIFO blocked"
    assert "FIFO" in result["err"]


def test_alias_bomb_is_refused(tmp_path):
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 10):
        prev = f"*a{i - 1}"
        lines.append(f"a{i}: &a{i} [{', '.join([prev] * 10)}]")
    f = _write(tmp_path, "\n".join(lines) + "\n")  # 10**10 nodes when expanded
    with pytest.raises(InputError, match="alias bomb"):
        load_camera_info_yaml(f)


@pytest.mark.parametrize("name", EXAMPLE_CAMERAS)
def test_shipped_examples_load(name):
    cam = load_camera_info_yaml(example_camera_info_path(name))
    assert (cam.width, cam.height) == (640, 480)
    # a 640 x 480 depth camera of this class sees 58-80 deg horizontally
    assert 55.0 < np.degrees(cam.fov_h_rad) < 85.0


def test_unknown_example_name():
    with pytest.raises(InputError, match="did you mean 'kinect_v1'"):
        example_camera_info_path("kinect_v2")
