import math

import numpy as np
import pytest
import yaml

from depthnav import CameraModel, ConfigError, InputError


def test_kinect_defaults_and_fov():
    cam = CameraModel.kinect_v1()
    assert cam.shape == (480, 640)
    # 640 px at fx = 570.3 -> 2 atan(320 / 570.3) = 58.59 deg between outer pixel edges
    assert math.degrees(cam.fov_h_rad) == pytest.approx(2 * math.degrees(math.atan(320 / 570.3)))
    assert math.degrees(cam.fov_v_rad) == pytest.approx(45.64, abs=0.01)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(fx=0.0), "fx must be > 0"),
        (dict(fy=-1.0), "fy must be > 0"),
        (dict(cx=700.0), "cx must lie inside"),
        (dict(cy=-3.0), "cy must lie inside"),
        (dict(width=0), "width must be an integer"),
        (dict(distortion=(0.1, 0, 0, 0, 0, 0)), "at most 5"),
    ],
)
def test_validation(kwargs, match):
    base = dict(width=640, height=480, fx=570.3, fy=570.3, cx=319.5, cy=239.5)
    base.update(kwargs)
    with pytest.raises(ConfigError, match=match):
        CameraModel(**base)


def test_from_camera_info_dict_ros1_ros2_and_yaml(tmp_path):
    ros2 = {"width": 640, "height": 480, "k": [525, 0, 319.5, 0, 526, 239.5, 0, 0, 1],
            "d": [0, 0, 0, 0, 0], "distortion_model": "plumb_bob"}
    ros1 = {"width": 640, "height": 480, "K": [525, 0, 319.5, 0, 526, 239.5, 0, 0, 1],
            "D": [], "distortion_model": ""}
    a = CameraModel.from_camera_info(ros2)
    b = CameraModel.from_camera_info(ros1)
    assert a == b
    assert (a.fx, a.fy, a.cx, a.cy, a.distortion) == (525.0, 526.0, 319.5, 239.5, None)
    calib = {"image_width": 640, "image_height": 480, "camera_name": "depth",
             "camera_matrix": {"rows": 3, "cols": 3,
                               "data": [525, 0, 319.5, 0, 526, 239.5, 0, 0, 1]},
             "distortion_model": "plumb_bob",
             "distortion_coefficients": {"rows": 1, "cols": 5,
                                         "data": [0.1, -0.2, 0.001, 0.002, 0.0]}}
    p = tmp_path / "cam.yaml"
    p.write_text(yaml.safe_dump(calib))
    with pytest.warns(DeprecationWarning, match="load_camera_info_yaml"):
        c = CameraModel.from_camera_info(p)
    assert c.distortion == (0.1, -0.2, 0.001, 0.002, 0.0)
    # round trip through the writer
    from depthnav.io.camera_info import load_camera_info_yaml, save_camera_info_yaml

    q = tmp_path / "cam2.yaml"
    save_camera_info_yaml(c, q)
    assert load_camera_info_yaml(q) == c


def test_from_camera_info_errors(tmp_path):
    with pytest.raises(InputError, match="no intrinsic matrix"):
        CameraModel.from_camera_info({"width": 4, "height": 3})
    with pytest.raises(InputError, match="9 values"):
        CameraModel.from_camera_info({"width": 4, "height": 3, "k": [1, 2, 3]})
    with pytest.raises(InputError, match="not found"), pytest.warns(DeprecationWarning):
        CameraModel.from_camera_info(tmp_path / "missing.yaml")
    from depthnav.io.camera_info import load_camera_info_yaml

    with pytest.raises(InputError, match="does not exist"):
        load_camera_info_yaml(tmp_path / "missing.yaml")


def test_undistortion_inverts_distortion():
    cam = CameraModel(640, 480, 570.0, 570.0, 320.0, 240.0,
                      distortion=(0.12, -0.25, 0.001, -0.0015, 0.05))
    vv, uu = np.mgrid[0:480:7, 0:640:9].astype(float)
    x, y = cam.normalized_coords(uu, vv)
    u2, v2 = cam.distort(x, y)
    np.testing.assert_allclose(u2, uu, atol=1e-6)
    np.testing.assert_allclose(v2, vv, atol=1e-6)
    rays = cam.pixel_rays
    assert rays.shape == (480, 640, 3)
    # distortion moves the corner ray noticeably relative to the pinhole
    assert abs(rays[0, 0, 0] - (0 - 320) / 570) > 1e-3


def test_check_frame_mismatch():
    cam = CameraModel.kinect_v1()
    with pytest.raises(InputError, match="image size must equal"):
        cam.check_frame((240, 320))
