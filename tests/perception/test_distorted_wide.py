"""Wide, strongly distorted cameras: no crash, no garbage bearing, rayless pixels masked.

Issue 10 D: for such cameras the fixed-point undistortion did not converge, bearings became
NaN, a bin index became -2**31 and the column kernel wrote out of bounds (segfault). The
truth here is the forward lens model (``CameraModel.distort``), independent of the inverse.
"""

import logging
import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import UNDISTORT_TOLERANCE_PX, CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.scan import DepthToScan, ScanConfig

FX = 320 / math.tan(math.radians(36))  # 72 deg horizontal field of view at 640 px


def _wide_cameras(n, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        d = tuple(rng.uniform(-0.15, 0.15, 8))
        yield CameraModel(640, 480, FX, FX, 319.5, 239.5, d, "rational_polynomial")


@pytest.fixture(scope="module")
def rayless_camera():
    """The first of the random wide cameras that has pixels without a ray."""
    for cam in _wide_cameras(40):
        if not cam.ray_valid.all():
            return cam
    pytest.fail("no random wide camera with rayless pixels (the generator changed?)")


def test_every_kept_ray_maps_back_to_its_pixel():
    for cam in _wide_cameras(6):
        r = cam.pixel_rays
        u, v = cam.distort(r[..., 0], r[..., 1])
        vv, uu = np.mgrid[0:480, 0:640]
        err = np.hypot(u - uu, v - vv)
        ok = cam.ray_valid
        assert np.all(err[ok] <= UNDISTORT_TOLERANCE_PX * 1.01)
        assert np.all(np.isnan(r[~ok][..., :2]))


def test_mild_distortion_keeps_every_pixel():
    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5, (0.1, -0.2, 0.001, 0.001, 0.05))
    assert cam.ray_valid.all()


@pytest.mark.parametrize("projection", ["exact", "column"])
def test_rayless_camera_converts_within_bounds(rayless_camera, projection, caplog):
    mount = SensorMount.from_degrees(0.5, 0.0)
    with caplog.at_level(logging.WARNING):
        conv = DepthToScan(rayless_camera, ScanConfig(projection=projection), mount)
    assert "have no ray" in caplog.text
    t = conv.tables
    used = t.b0 <= t.b1
    assert np.all(t.b0[used] >= 0) and np.all(t.b1[used] < t.n_bins)
    scan = conv.convert(np.full((480, 640), 2000, np.uint16))  # a wall 2 m ahead
    bearings = scan.angles()
    assert np.all(np.isfinite(bearings))
    r = scan.ranges[np.isfinite(scan.ranges)]
    # a flat wall 2 m ahead: ranges 2 / cos(bearing) for bins that saw it, never below 2 m
    assert r.size > 100 and np.all(r >= 2.0 - 1e-3)


def test_tables_reject_out_of_bounds_spans(rayless_camera):
    conv = DepthToScan(rayless_camera, ScanConfig(projection="column"),
                       SensorMount.from_degrees(0.5, 0.0))
    t = conv.tables
    bad = t.b1.copy()
    bad[bad.argmax()] = t.n_bins  # one past the end
    from dataclasses import replace

    with pytest.raises(ConfigError, match="out of bounds|leaves"):
        replace(t, b1=bad)
