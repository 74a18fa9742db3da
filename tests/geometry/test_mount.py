import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from depthnav import CameraModel, ConfigError, SensorMount
from depthnav.geometry.rays import (
    floor_depth_m,
    floor_rays,
    ray_angle_linear_rad,
    ray_angle_rad,
    tilt_compensation_factor,
)


@pytest.mark.parametrize("kw, match", [
    (dict(height_m=0.0, tilt_rad=0.1), "height_m must be > 0"),
    (dict(height_m=-1.0, tilt_rad=0.1), "height_m must be > 0"),
    (dict(height_m=1.0, tilt_rad=math.pi / 2), "90 deg"),
    (dict(height_m=1.0, tilt_rad=-2.0), "90 deg"),
    (dict(height_m=1.0, tilt_rad=0.0, roll_rad=1.6), "roll"),
    (dict(height_m=float("nan"), tilt_rad=0.0), "finite"),
])
def test_mount_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        SensorMount(**kw)
    with pytest.raises(ConfigError):
        SensorMount(**kw)


def test_rotation_closed_form_tilt_and_roll():
    a = math.radians(30)
    r = SensorMount(1.0, a).rotation_floor_from_optical()
    np.testing.assert_allclose(r[:, 2], [math.cos(a), 0, -math.sin(a)], atol=1e-12)  # forward
    np.testing.assert_allclose(r[:, 0], [0, -1, 0], atol=1e-12)  # image right = floor -y
    np.testing.assert_allclose(r[:, 1], [-math.sin(a), 0, -math.cos(a)], atol=1e-12)
    # roll > 0: the image's right side dips toward the floor
    rr = SensorMount(1.0, 0.0, math.radians(10)).rotation_floor_from_optical()
    assert rr[2, 0] < 0  # optical x (right) has a downward component
    np.testing.assert_allclose(rr.T @ rr, np.eye(3), atol=1e-12)
    assert np.linalg.det(rr) == pytest.approx(1.0)


@given(st.floats(0.1, 2.0), st.floats(-1.4, 1.4), st.floats(-1.4, 1.4),
       st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_optical_floor_round_trip_and_plane(h, tilt, roll, p):
    m = SensorMount(h, tilt, roll)
    p = np.array(p)
    np.testing.assert_allclose(m.floor_to_optical(m.optical_to_floor(p)), p, atol=1e-9)
    a, b, c, d = m.floor_plane_optical()
    pf = m.optical_to_floor(p)
    # signed distance to the floor plane in optical coordinates == height in floor frame
    assert a * p[0] + b * p[1] + c * p[2] + d == pytest.approx(pf[2], abs=1e-9)


def test_thesis_row_formulas_against_closed_forms():
    cam = CameraModel.kinect_v1()
    h, a = 1.25, math.radians(30)
    v = 479
    delta = math.atan((479 - 239.5) / 570.3)
    assert float(ray_angle_rad(v, cam)) == pytest.approx(delta)
    assert math.degrees(delta) == pytest.approx(22.7802, abs=1e-4)
    # thesis (4.6) linear approximation with 43 deg: (479 - 239.5 - 0.5) / 479 * 43
    lin = float(ray_angle_linear_rad(v, cam, math.radians(43)))
    assert math.degrees(lin) == pytest.approx(43 * 239 / 479)
    dg = float(floor_depth_m(delta, h, a))
    assert dg == pytest.approx(h * math.cos(delta) / math.sin(delta + a))
    assert dg == pytest.approx(1.4473, abs=1e-4)
    assert float(tilt_compensation_factor(delta, a)) == pytest.approx(
        math.cos(delta + a) / math.cos(delta))
    # the floor point of row v through the exact per-pixel rays: z * ray_z = -h at depth d_g
    ray = floor_rays(cam, SensorMount(h, a))[v, 320]
    row_centre_ray = floor_rays(cam, SensorMount(h, a), np.array([319.5]), np.array([479.0]))[0]
    assert h + dg * row_centre_ray[2] == pytest.approx(0.0, abs=1e-12)
    assert ray[2] == pytest.approx(row_centre_ray[2])  # no roll: height per metre is per row
    # above the horizon the floor is never reached
    assert np.isinf(floor_depth_m(-a - 0.01, h, a))


def test_bearing_of_tilted_camera_digest_example():
    """Digest 2.5: alpha 30, delta 20, u - cx = 300, fx = 570: column 27.8 deg, true 37.5."""
    fx = 570.0
    cam = CameraModel(640, 480, fx, fx, 319.5, 239.5)
    a, delta = math.radians(30), math.radians(20)
    v = 239.5 + fx * math.tan(delta)
    u = 319.5 - 300  # left of centre -> positive bearing
    ray = floor_rays(cam, SensorMount(1.0, a), np.array([u]), np.array([v]))[0]
    true = math.degrees(math.atan2(ray[1], ray[0]))
    column = math.degrees(math.atan(300 / fx))
    assert column == pytest.approx(27.76, abs=0.01)
    assert true == pytest.approx(37.5, abs=0.1)
    assert true == pytest.approx(
        math.degrees(math.atan(300 / fx * math.cos(delta) / math.cos(delta + a))), abs=1e-9)
