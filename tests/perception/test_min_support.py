"""Minimum support (issue 10, item 1): a stray pixel is not an obstacle, a thin leg is.

Frames rendered here in closed form for a level camera (tilt 0, roll 0, no floor in view):
a pixel's depth along the optical axis is the distance of the plane it hits.
"""

import math

import numpy as np
import pytest

from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount

CAM = CameraModel(640, 480, 570.3, 570.3, 319.5, 239.5)
MOUNT = SensorMount.from_degrees(0.5, 0.0)


def wall(z_m=4.0):
    return np.full(CAM.shape, int(z_m * 1000), np.uint16)


def nearest(scan):
    fin = np.isfinite(scan.ranges)
    i = int(np.argmin(np.where(fin, scan.ranges, np.inf)))
    return float(scan.ranges[i]), float(scan.angles()[i])


@pytest.mark.parametrize("projection", ["exact", "column"])
def test_isolated_pixel_is_not_the_nearest_obstacle(projection):
    frame = wall(4.0)
    frame[200:211, 400:411] = 0  # a hole in the wall (a dark patch) ...
    frame[205, 405] = 2000       # ... with one stray reading at 2 m in its middle
    on = DepthToScan(CAM, ScanConfig(projection=projection, range_max_m=6.0), MOUNT)
    off = DepthToScan(CAM, ScanConfig(projection=projection, range_max_m=6.0, min_neighbors=0),
                      MOUNT)
    r_off, _ = nearest(off.convert(frame))
    r_on, _ = nearest(on.convert(frame))
    assert r_off == pytest.approx(2.0 * math.hypot(1.0, (405 - CAM.cx) / CAM.fx), rel=1e-4)
    assert r_on == pytest.approx(4.0, rel=1e-3)  # the wall straight ahead


@pytest.mark.parametrize("projection", ["exact", "column"])
def test_two_centimetre_leg_at_three_metres_is_kept(projection):
    # a vertical leg 2 cm wide, its centre 3 m ahead and 0.2 m to the right, wall at 5 m
    x_left, x_right, z_leg = 0.19, 0.21, 3.0
    u = np.arange(CAM.width)
    xn = (u - CAM.cx) / CAM.fx  # lateral offset per metre of depth, right positive
    hits = (xn * z_leg >= x_left) & (xn * z_leg <= x_right)
    assert 3 <= hits.sum() <= 4  # 3-4 pixels wide, as a real leg at that range
    frame = wall(5.0)
    frame[:, hits] = int(z_leg * 1000)
    conv = DepthToScan(CAM, ScanConfig(projection=projection, range_max_m=6.0), MOUNT)
    r, bearing = nearest(conv.convert(frame))
    assert r == pytest.approx(math.hypot(z_leg, 0.19), rel=2e-3)
    assert math.degrees(bearing) == pytest.approx(-math.degrees(math.atan2(0.19, z_leg)), abs=0.2)


def test_one_pixel_wide_wire_survives_with_its_vertical_neighbours():
    frame = wall(5.0)
    frame[100:300, 500] = 2500  # a 1-pixel-wide vertical wire 2.5 m ahead
    r, _ = nearest(DepthToScan(CAM, ScanConfig(range_max_m=6.0), MOUNT).convert(frame))
    assert r == pytest.approx(2.5 * math.hypot(1.0, (500 - CAM.cx) / CAM.fx), rel=1e-4)


def test_dense_speckle_takes_the_full_band_path_and_matches_the_reference():
    rng = np.random.default_rng(4)
    frame = wall(4.0)
    holes = rng.random(CAM.shape) < 0.6
    frame[holes] = 0
    speckle = holes & (rng.random(CAM.shape) < 0.05)
    frame[speckle] = rng.integers(500, 3000, int(speckle.sum()))  # > 5 % from the wall
    for projection in ("exact", "column"):
        conv = DepthToScan(CAM, ScanConfig(projection=projection, range_max_m=6.0), MOUNT)
        scan = conv.convert(frame)
        ref, _ = conv.convert_reference(frame)
        np.testing.assert_allclose(scan.ranges, ref.ranges, rtol=2e-6, equal_nan=True)
        fin = scan.ranges[np.isfinite(scan.ranges)]
        assert fin.size and fin.min() > 3.99  # no speckle survived: only the wall (4 m)


def test_config_validation():
    from depthnav.core.errors import ConfigError

    with pytest.raises(ConfigError, match="min_neighbors"):
        ScanConfig(min_neighbors=9)
    with pytest.raises(ConfigError, match="neighbor_tolerance"):
        ScanConfig(neighbor_tolerance=1.5)
