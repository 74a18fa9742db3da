"""Per-bin free range of the depth-to-scan conversion and the ``floor_only`` policy (issue 12).

The closed forms: a camera at height ``h`` pitched down by ``t`` (no roll) over an empty
floor.  Image row ``v`` (``k = (v - cy) / fy``) sees the floor at optical depth
``h / (sin t + k cos t)``, i.e. on the line ``x = h / tan(t + atan k)`` of the floor: the
farthest floor point along a bearing ``theta`` is on the band's top row,
``x_top / cos theta``, unless the bearing's floor line leaves the image through a side
column ``u_e`` first, where ``-d sin theta = m (d cos theta cos t + h sin t)`` with
``m = (u_e - cx) / fx``; capped at ``range_max``.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from depthnav import CameraModel, ConfigError, DepthToScan, ScanConfig, SensorMount
from depthnav.core.errors import DepthnavError
from tests._helpers.strategies import cameras, mounts


def floor_depth_image(cam: CameraModel, h: float, t: float) -> np.ndarray:
    """Optical depth (m, float32) of an empty floor; 0 (no reading) above the horizon."""
    k = (np.arange(cam.height, dtype=np.float64) - cam.cy) / cam.fy
    den = math.sin(t) + k * math.cos(t)
    z = np.where(den > 1e-9, h / np.where(den > 1e-9, den, 1.0), 0.0)
    return np.repeat(z[:, None], cam.width, axis=1).astype(np.float32)


def farthest_floor_m(theta: np.ndarray, cam: CameraModel, h: float, t: float, top_row: int,
                     range_max: float) -> np.ndarray:
    """The closed form of the module docstring."""
    k = (top_row - cam.cy) / cam.fy
    depression = t + math.atan(k)
    x_top = h / math.tan(depression) if depression > 0 else np.inf
    d_top = x_top / np.cos(theta)
    m = np.where(theta > 0, (0 - cam.cx) / cam.fx, (cam.width - 1 - cam.cx) / cam.fx)
    with np.errstate(divide="ignore", invalid="ignore"):
        d_side = m * h * math.sin(t) / -(np.sin(theta) + m * np.cos(theta) * math.cos(t))
    d_side = np.where(d_side > 0, d_side, np.inf)
    return np.minimum(np.minimum(d_top, d_side), range_max)


CASES = [  # camera, height m, tilt deg, scan_height
    (CameraModel(320, 240, 280.0, 280.0, 159.5, 119.5), 0.8, 30.0, None),
    (CameraModel(320, 240, 280.0, 280.0, 159.5, 119.5), 1.25, 20.0, None),
    (CameraModel(320, 240, 280.0, 280.0, 159.5, 119.5), 0.5, 45.0, None),
    (CameraModel(400, 300, 300.0, 300.0, 199.5, 149.5), 1.0, 25.0, 120),
]


@pytest.mark.parametrize("cam,h,tilt_deg,scan_height", CASES)
def test_free_range_is_the_farthest_floor_point_of_each_bearing(cam, h, tilt_deg, scan_height):
    t = math.radians(tilt_deg)
    rmax = 5.0
    conv = DepthToScan(cam, ScanConfig(range_min_m=0.1, range_max_m=rmax,
                                       scan_height=scan_height), SensorMount(h, t))
    depth = floor_depth_image(cam, h, t)
    scan, free = conv.convert_with_free_range(depth, "32FC1")
    legacy = DepthToScan(cam, ScanConfig(range_min_m=0.1, range_max_m=rmax,
                                         scan_height=scan_height, floor_only="inf"),
                         SensorMount(h, t))
    # legacy: every bin that holds a pixel +inf (the outermost bin may hold none: NaN)
    old = legacy.convert(depth, "32FC1").ranges
    seen = ~np.isnan(old)
    assert np.isposinf(old[seen]).all() and seen.sum() >= len(old) - 2
    assert np.isnan(scan.ranges[~seen]).all()
    free, scan_r = free[seen], scan.ranges[seen]
    top = int(conv.tables.rows[0])
    theta = scan.angles()[seen]
    # each bin is set by pixels whose centre bearings lie within one bin of its centre:
    # the value lies between the closed form's extremes over that interval
    off = np.linspace(-1.0, 1.0, 41) * scan.angle_increment
    truth = farthest_floor_m(theta[:, None] + off[None, :], cam, h, t, top, rmax)
    lo, hi = truth.min(axis=1), truth.max(axis=1)
    assert np.all(free >= lo * (1 - 1e-4)) and np.all(free <= hi * (1 + 1e-4))
    centre = farthest_floor_m(theta, cam, h, t, top, rmax)
    assert np.percentile(np.abs(free - centre) / centre, 90) < 0.05
    # the NumPy reference agrees with the kernels
    np.testing.assert_allclose(conv.free_ranges_reference(depth, "32FC1")[seen], free,
                               rtol=1e-5)
    # floor_only="nan" (default): +inf exactly where the floor was seen out to range_max
    assert not np.isfinite(scan_r).any()
    reached = lo >= rmax * (1 - 1e-5)
    short = hi < rmax * (1 - 1e-3)
    assert np.isposinf(scan_r[reached]).all() and np.isnan(scan_r[short]).all()
    assert short.sum() > 10  # the outer bearings see the floor only near the robot


def test_outer_bins_of_a_tilted_camera_see_the_floor_to_about_a_metre():
    # the case that cleared walls in the mapping experiment: h = 0.8 m, 30 deg down; the
    # outer bin's farthest floor point is h / sin(t) / (1 + ...) ~ 0.8 m, the centre's
    # x_top = h / tan(t - vfov / 2) = 0.8 / tan(30 - 23.05 deg) = 6.6 m
    cam = CameraModel(320, 240, 280.0, 280.0, 159.5, 119.5)
    t = math.radians(30.0)
    conv = DepthToScan(cam, ScanConfig(range_min_m=0.1, range_max_m=10.0), SensorMount(0.8, t))
    _, free = conv.convert_with_free_range(floor_depth_image(cam, 0.8, t), "32FC1")
    x_top = 0.8 / math.tan(t + math.atan(-119.5 / 280.0))
    assert free[len(free) // 2] == pytest.approx(x_top, rel=1e-4)
    assert free[0] < 0.85 and free[-1] < 0.85


def test_a_wall_bin_keeps_its_range_and_points_above_the_band_count_for_nothing():
    # level camera, rows k = -0.4 .. 0.4 (step 0.2), h = 0.5 m, band top 1.2 m, a ceiling at
    # 2 m: upward rows end above the band (no evidence: their rays crossed the band only
    # part of the way); downward rows see the floor at 0.5 / k = 2.5 and 1.25 m
    cam = CameraModel(3, 5, 5.0, 5.0, 1.0, 2.0)
    h, hi, ceiling = 0.5, 1.2, 2.0
    k = (np.arange(5) - 2.0) / 5.0
    kk = np.where(k == 0, 1.0, k)
    z = np.where(k > 0, h / kk, np.where(k < 0, (ceiling - h) / -kk, 0.0))
    depth = np.repeat(z[:, None], 3, axis=1).astype(np.float32)
    # bins of 0.05 rad: the side columns (bearing +-0.197 rad) are four bins away, so the
    # centre bin's free range comes from the centre column alone
    conv = DepthToScan(cam, ScanConfig(range_min_m=0.1, range_max_m=5.0, min_neighbors=0,
                                       obstacle_height_max_m=hi, angle_increment_rad=0.05),
                       SensorMount(h, 0.0))
    scan, free = conv.convert_with_free_range(depth, "32FC1")
    c = int(np.argmin(np.abs(scan.angles())))
    # not the ceiling's horizontal distance 7.5 (capped 5), which would claim "free to
    # range_max" through the band above 1.2 m it never looked at
    assert free[c] == pytest.approx(2.5, rel=1e-5)
    assert math.isnan(scan.ranges[c])
    np.testing.assert_allclose(conv.free_ranges_reference(depth, "32FC1"), free, rtol=1e-5)
    # without the band's top the ceiling is an obstacle: at 1.5 / 0.4 = 3.75 m (the range)
    # and at 7.5 m, beyond range_max, which shows the bearing free to range_max
    conv2 = DepthToScan(cam, ScanConfig(range_min_m=0.1, range_max_m=5.0, min_neighbors=0,
                                        angle_increment_rad=0.05), SensorMount(h, 0.0))
    s2, f2 = conv2.convert_with_free_range(depth, "32FC1")
    assert f2[c] == pytest.approx(5.0) and s2.ranges[c] == pytest.approx(3.75, rel=1e-5)
    # an obstacle (1 m tall box face at 2 m across the view) gives a finite range
    depth2 = depth.copy()
    depth2[1:4] = 2.0  # rows k = -0.2, 0, 0.2: heights 0.9, 0.5, 0.1 m at 2 m
    s3 = conv.convert(depth2, "32FC1")
    assert s3.ranges[c] == pytest.approx(2.0, rel=1e-5)


def test_floor_only_is_validated():
    with pytest.raises(ConfigError, match="floor_only"):
        ScanConfig(floor_only="observed")


configs = st.builds(ScanConfig, range_min_m=st.floats(0.0, 1.0), range_max_m=st.floats(1.5, 10.0),
                    projection=st.sampled_from(["exact", "column"]),
                    min_neighbors=st.integers(0, 4),
                    obstacle_height_max_m=st.one_of(st.none(), st.floats(0.3, 3.0)),
                    floor_only=st.sampled_from(["nan", "inf"]))


@settings(max_examples=120, deadline=None)
@given(cameras(), mounts, configs, st.sampled_from([np.uint16, np.float32]), st.data())
def test_free_range_kernels_match_the_reference_and_bound_the_policy(camera, mount, config,
                                                                     dtype, data):
    if config.projection == "column" and mount.roll_rad != 0.0:
        mount = SensorMount(mount.height_m, mount.tilt_rad, 0.0)
    try:
        conv = DepthToScan(camera, config, mount)
    except DepthnavError:
        return
    shape = (camera.height, camera.width)
    if dtype == np.uint16:
        frame = data.draw(hnp.arrays(np.uint16, shape, elements=st.integers(0, 12000)))
    else:
        frame = data.draw(hnp.arrays(np.float32, shape, elements=st.one_of(
            st.floats(-1.0, 12.0, width=32), st.sampled_from([np.nan, np.inf, -np.inf, 0.0]))))
    scan, free = conv.convert_with_free_range(frame)
    ref = conv.free_ranges_reference(frame)
    np.testing.assert_allclose(free, ref, rtol=2e-5, atol=1e-6)
    assert free.dtype == np.float32 and free.shape == scan.ranges.shape
    assert np.all((free >= 0) & (free <= np.float32(config.range_max_m)))
    rmax = np.float32(config.range_max_m)
    if config.floor_only == "nan":
        # +inf only where the band was seen free out to range_max
        assert np.all(free[np.isposinf(scan.ranges)] >= rmax * (1 - 1e-5))
    # the policy on top of the legacy ranges, for the kernels and for the reference
    legacy = DepthToScan(camera, replace(config, floor_only="inf"), mount)
    for got, old, fr in ((scan, legacy.convert(frame), free),
                         (conv.convert_reference(frame)[0], legacy.convert_reference(frame)[0],
                          ref)):
        want = old.ranges.copy()
        if config.floor_only == "nan":
            want[np.isposinf(want) & (fr < rmax * (1 - 1e-5))] = np.nan
        np.testing.assert_array_equal(got.ranges, want)


def test_a_mapper_no_longer_clears_through_a_wall_the_camera_never_saw():
    # the bug of issue 12: a wall along the right side 1 m away (y = -1), camera 0.8 m high,
    # 30 deg down; the outer right bearings see the floor only to ~0.8 m, short of the wall
    # (1 / sin 40 deg = 1.56 m along the outermost one)
    from depthnav.mapping.occupancy import OccupancyConfig, OccupancyMapper, ScanSource
    from tests._helpers.render import render_m, to_u16

    cam = CameraModel(160, 120, 140.0, 140.0, 79.5, 59.5)
    mount = SensorMount(0.8, math.radians(30.0))
    depth = to_u16(render_m(cam, mount, [(0.0, 10.0, -1.2, -1.0, 0.0, 2.0)]))

    def behind_the_wall_touched(floor_only):
        conv = DepthToScan(cam, ScanConfig(range_max_m=5.0, floor_only=floor_only), mount)
        scan, free = conv.convert_with_free_range(depth)
        m = OccupancyMapper(OccupancyConfig(resolution=0.05, max_laser_range=5.0),
                            (-1.0, -6.0), (240, 240))
        m.integrate(ScanSource(np.zeros((1, 3)), scan.ranges[None, :], scan.angles(),
                               scan.range_min, scan.range_max, free_ranges=free[None, :]))
        iy_wall = int((-1.2 - -6.0) / 0.05)  # rows below y = -1.2 m: behind the wall
        return scan, free, int(m.touched[:iy_wall].sum())

    scan, free, n_new = behind_the_wall_touched("nan")
    right = scan.angles() < -math.radians(35.0)
    assert np.isnan(scan.ranges[right]).all() and (free[right] < 1.5).all()
    assert n_new == 0  # nothing behind the wall was cleared
    old_scan, _, n_old = behind_the_wall_touched("inf")
    assert np.isposinf(old_scan.ranges[right][1:]).all()  # (the outermost bin: no pixel)
    assert n_old > 100  # the legacy +inf cleared fans of cells behind the wall
