"""Depth-to-scan conversion against closed forms on ray-cast frames."""

import math

import numpy as np
import pytest

from depthnav import CameraModel, ConfigError, DepthToScan, InputError, ScanConfig, SensorMount
from tests._helpers.render import render_m, to_f32, to_u16

CAM = CameraModel.kinect_v1()


def wall_box(d, half_width=10.0, height=3.0):
    return (d, d + 0.2, -half_width, half_width, 0.0, height)


@pytest.mark.parametrize("h", [0.3, 0.5, 0.8, 1.0, 1.25, 1.5])
@pytest.mark.parametrize("tilt_deg", [0, 10, 20, 30, 45, 60])
def test_floor_only_frames_give_no_obstacle(h, tilt_deg):
    mount = SensorMount.from_degrees(h, tilt_deg)
    depth = to_u16(render_m(CAM, mount))
    conv = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount)
    scan, free = conv.convert_with_free_range(depth)
    assert not np.isfinite(scan.ranges).any()
    # +inf ("nothing within range_max") only where the floor was seen out to range_max
    # (floor_only="nan", the default); the others saw the floor nearer: no reading
    # the legacy policy: every bin saw floor (or nothing when all of its pixels look above
    # the horizon)
    legacy = DepthToScan(CAM, ScanConfig(range_max_m=8.0, floor_only="inf"), mount)
    old = legacy.convert(depth)
    assert not np.isfinite(old.ranges).any()
    assert np.isposinf(old.ranges).sum() > 0.5 * len(old)
    far = (free >= np.float32(8.0) * (1 - 1e-5)) & np.isposinf(old.ranges)
    assert np.array_equal(np.isposinf(scan.ranges), far)
    assert np.array_equal(np.isnan(scan.ranges), ~far)


@pytest.mark.parametrize("roll_deg", [-5.0, 3.0, 8.0])
def test_floor_only_with_roll(roll_deg):
    mount = SensorMount.from_degrees(1.0, 25, roll_deg)
    depth = to_u16(render_m(CAM, mount))
    scan = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount).convert(depth)
    assert not np.isfinite(scan.ranges).any()
    # ignoring the roll turns part of the floor into false obstacles
    wrong = DepthToScan(CAM, ScanConfig(range_max_m=8.0), SensorMount.from_degrees(1.0, 25))
    assert np.isfinite(wrong.convert(depth).ranges).sum() > 20


@pytest.mark.parametrize("mount", [
    SensorMount.from_degrees(1.25, 30),
    SensorMount.from_degrees(0.45, 10),
    SensorMount.from_degrees(0.8, 20, 4.0),
])
@pytest.mark.parametrize("dtype", ["u16", "f32"])
def test_wall_range_is_d_over_cos_bearing_in_every_bin(mount, dtype):
    d = 2.5
    depth_m = render_m(CAM, mount, [wall_box(d)])
    depth = to_u16(depth_m) if dtype == "u16" else to_f32(depth_m)
    conv = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount)
    scan = conv.convert(depth)
    fin = np.isfinite(scan.ranges)
    # the outermost bins come from the bottom corners, which see floor before the wall
    assert fin.mean() > 0.6
    idx = np.flatnonzero(fin)
    assert np.all(np.diff(idx) == 1)
    expect = d / np.cos(scan.angles()[fin])
    assert np.abs(scan.ranges[fin] - expect).max() < 0.01


def _box_at_bearing(bearing_deg, dist=2.2, size=0.2, height=0.6):
    b = math.radians(bearing_deg)
    cx, cy = dist * math.cos(b), dist * math.sin(b)
    return (cx - size / 2, cx + size / 2, cy - size / 2, cy + size / 2, 0.0, height)


def _mean_bearing(scan):
    fin = np.isfinite(scan.ranges)
    return math.degrees(float(np.mean(scan.angles()[fin])))


def test_box_at_20_deg_appears_at_true_bearing_exact_not_column():
    mount = SensorMount.from_degrees(1.25, 30)
    box = _box_at_bearing(20.0)
    depth = to_u16(render_m(CAM, mount, [box]))
    exact = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount).convert(depth)
    column = DepthToScan(CAM, ScanConfig(range_max_m=8.0, projection="column"),
                         mount).convert(depth)
    # the box spans bearings atan of its corners: 17.6 .. 22.6 deg at 2.2 m
    assert _mean_bearing(exact) == pytest.approx(20.0, abs=0.6)
    assert _mean_bearing(column) < 20.0 - 1.0  # "off-centre obstacles narrow in"
    # nearest face at x = cx - 0.1
    near = 2.2 * math.cos(math.radians(20)) - 0.1
    fin = np.isfinite(exact.ranges)
    r_min = float(exact.ranges[fin].min())
    assert near <= r_min <= near / math.cos(math.radians(23))


def test_table_top_seen_at_its_edge_and_dropped_above_height_band():
    mount = SensorMount.from_degrees(1.25, 30)
    top = (1.5, 2.5, -0.6, 0.6, 0.72, 0.75)  # a table top, no legs
    depth = to_u16(render_m(CAM, mount, [top]))
    scan = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount).convert(depth)
    a = scan.angles()
    centre = np.abs(a) < math.atan2(0.55, 1.5)
    assert np.isfinite(scan.ranges[centre]).all()
    np.testing.assert_allclose(scan.ranges[centre], 1.5 / np.cos(a[centre]), atol=0.02)
    low = DepthToScan(CAM, ScanConfig(range_max_m=8.0, obstacle_height_max_m=0.7), mount)
    dropped = low.convert(depth)
    assert not np.isfinite(dropped.ranges).any()
    # a laser-like band at 0.25 m sees nothing either (the thesis' point)
    labels = low.classify(depth)
    assert (labels == 3).sum() > 1000  # above-band pixels


def test_uint16_and_float32_agree():
    mount = SensorMount.from_degrees(1.0, 20)
    depth_m = render_m(CAM, mount, [_box_at_bearing(-10.0), wall_box(3.5)])
    u16 = to_u16(depth_m)
    f32 = (u16.astype(np.float32) / 1000.0)
    f32[u16 == 0] = np.nan
    conv = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount)
    a, b = conv.convert(u16), conv.convert(f32)
    np.testing.assert_allclose(a.ranges, b.ranges, rtol=1e-6, equal_nan=True)
    # an explicit scale: the same frame stored in TUM units (5000 per metre)
    tum = np.clip(np.rint(u16.astype(np.float64) * 5), 0, 65535).astype(np.uint16)
    c = conv.convert(tum, depth_scale=5000)
    np.testing.assert_allclose(a.ranges, c.ranges, rtol=1e-5, equal_nan=True)


def test_special_values_rep117():
    """A level 9 x 5 camera: NaN / +Inf / a wall / -Inf / 0 by column."""
    cam = CameraModel(9, 5, 9.0, 9.0, 4.0, 2.0)
    mount = SensorMount(1.0, 0.0)
    f = np.full((5, 9), 2.0, np.float32)
    f[:, 0:2] = np.nan
    f[:, 2:4] = np.inf
    f[:, 5:7] = -np.inf
    f[:, 7:9] = 0.0
    conv = DepthToScan(cam, ScanConfig(range_max_m=4.0, ground_remove=False), mount)
    scan = conv.convert(f)
    col_bearing = np.arctan(-(np.arange(9) - 4.0) / 9.0)
    idx = np.rint((col_bearing - scan.angle_min) / scan.angle_increment).astype(int)
    r = scan.ranges[idx]
    assert np.isnan(r[0]) and np.isnan(r[8])
    assert np.isposinf(r[2])
    assert r[4] == pytest.approx(2.0)
    assert np.isneginf(r[6])
    # uint16: zero is no reading, a reading nearer than range_min is -Inf
    u = np.zeros((5, 9), np.uint16)
    u[:, 4] = 300  # 0.3 m < range_min 0.4
    s2 = conv.convert(u)
    assert np.isneginf(s2.ranges[idx[4]]) and np.isnan(s2.ranges[idx[0]])
    # finite ranges respect the limits
    assert scan.range_min == 0.4 and scan.range_max == 4.0


def test_per_bin_minimum_keeps_nearest():
    mount = SensorMount.from_degrees(1.0, 15)
    near = _box_at_bearing(0.0, dist=1.5, size=0.3, height=0.4)
    far = wall_box(3.0)
    depth = to_u16(render_m(CAM, mount, [near, far]))
    conv = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount)
    scan = conv.convert(depth)
    i0 = int(np.argmin(np.abs(scan.angles())))
    assert scan.ranges[i0] == pytest.approx(1.35, abs=0.005)
    ref, pixel = conv.convert_reference(depth)
    np.testing.assert_allclose(scan.ranges, ref.ranges, rtol=1e-6)  # NaN/inf must match
    assert pixel[i0, 0] >= 0


def test_no_angular_holes_for_thin_obstacle_low_in_image():
    """A thin pole seen only in the bottom rows must fill every bin it spans."""
    mount = SensorMount.from_degrees(1.25, 35)
    pole = (1.05, 1.09, 0.50, 0.54, 0.0, 0.12)  # 4 cm pole, 12 cm tall, left of centre
    depth = to_u16(render_m(CAM, mount, [pole]))
    scan = DepthToScan(CAM, ScanConfig(range_max_m=8.0, range_min_m=0.3), mount).convert(depth)
    fin = np.flatnonzero(np.isfinite(scan.ranges))
    assert fin.size >= 2
    assert np.all(np.diff(fin) == 1)  # contiguous, no empty bin in between


def test_band_rows_scan_height_and_row_step():
    conv = DepthToScan(CAM, ScanConfig(scan_height=400, row_step=3), SensorMount(1.0, 0.3))
    rows = conv.tables.rows
    assert rows[0] == int(239.5 - 200) == 39
    assert rows[-1] <= 39 + 399 and rows[-1] == 39 + 3 * 133
    assert np.all(np.diff(rows) == 3)
    # an obstacle visible only outside the band is not in the scan
    mount = SensorMount.from_degrees(1.25, 30)
    low_box = _box_at_bearing(0.0, dist=1.1, size=0.2, height=0.1)
    depth = to_u16(render_m(CAM, mount, [low_box]))
    band = DepthToScan(CAM, ScanConfig(scan_height=100, range_max_m=8.0), mount)
    full = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount)
    assert np.isfinite(full.convert(depth).ranges).any()
    assert not np.isfinite(band.convert(depth).ranges).any()


def test_column_defaults_match_depthimage_to_laserscan():
    conv = DepthToScan(CAM, ScanConfig(projection="column"), SensorMount(1.0, 0.2))
    scan = conv.convert(np.zeros(CAM.shape, np.uint16))
    amax = math.atan(319.5 / 570.3)
    amin = -math.atan((639 - 319.5) / 570.3)
    assert scan.angle_max == pytest.approx(amax)
    assert scan.angle_min == pytest.approx(amin)
    assert scan.angle_increment == pytest.approx((amax - amin) / 639)
    assert len(scan) == 640
    assert round((scan.angle_max - scan.angle_min) / scan.angle_increment) + 1 == len(scan)


def test_exact_angle_grid_and_length():
    conv = DepthToScan(CAM, ScanConfig(), SensorMount.from_degrees(1.25, 30))
    scan = conv.convert(np.zeros(CAM.shape, np.uint16))
    inc = 2 * math.atan(0.5 / 570.3)
    assert scan.angle_increment == pytest.approx(inc)
    assert round((scan.angle_max - scan.angle_min) / inc) + 1 == len(scan)
    # the exact grid covers the wider bearings of the bottom corners (37.5 deg-like)
    assert scan.angle_max > math.atan(320 / 570.3) + math.radians(5)
    assert np.isnan(scan.ranges).all()


def test_column_method_floor_removal_per_row():
    mount = SensorMount.from_degrees(1.25, 30)
    depth = to_u16(render_m(CAM, mount))
    conv = DepthToScan(CAM, ScanConfig(projection="column", range_max_m=8.0), mount)
    assert not np.isfinite(conv.convert(depth).ranges).any()
    keep = DepthToScan(CAM, ScanConfig(projection="column", range_max_m=8.0,
                                       ground_remove=False), mount)
    assert np.isfinite(keep.convert(depth).ranges).mean() > 0.9


@pytest.mark.parametrize("kw, match", [
    (dict(range_min_m=2.0, range_max_m=1.0), "range_min_m"),
    (dict(range_min_m=-0.1), "range_min_m"),
    (dict(row_step=0), "row_step"),
    (dict(scan_height=0), "scan_height"),
    (dict(projection="fisheye"), "projection"),
    (dict(ground_margin_m=-0.01), "ground_margin_m"),
    (dict(obstacle_height_max_m=0.02), "obstacle_height_max_m"),
    (dict(angle_increment_rad=0.0), "angle_increment_rad"),
    (dict(ground_remove="yes"), "ground_remove"),
])
def test_bad_config_raises_value_error(kw, match):
    with pytest.raises(ValueError, match=match):
        ScanConfig(**kw)


def test_bad_inputs():
    conv = DepthToScan(CAM, ScanConfig(), SensorMount(1.0, 0.3))
    with pytest.raises(InputError, match="image size must equal"):
        conv.convert(np.zeros((240, 320), np.uint16))
    with pytest.raises(InputError, match="int32"):
        conv.convert(np.zeros(CAM.shape, np.int32))
    with pytest.raises(InputError, match="'8UC1'"):
        conv.convert(np.zeros(CAM.shape, np.uint8), encoding="8UC1")
    with pytest.raises(InputError, match="needs dtype"):
        conv.convert(np.zeros(CAM.shape, np.uint16), encoding="32FC1")
    with pytest.raises(ConfigError, match="scan_height"):
        DepthToScan(CAM, ScanConfig(scan_height=481), SensorMount(1.0, 0.3))
    with pytest.raises(ConfigError, match="roll"):
        DepthToScan(CAM, ScanConfig(projection="column"), SensorMount(1.0, 0.3, 0.05))


def test_scan_metadata_and_stamp():
    cfg = ScanConfig(output_frame_id="base_scan", scan_time_s=0.1, range_min_m=0.5, range_max_m=4.5)
    scan = DepthToScan(CAM, cfg, SensorMount(1.0, 0.3)).convert(
        np.zeros(CAM.shape, np.uint16), stamp=123456789)
    assert (scan.frame_id, scan.stamp, scan.scan_time) == ("base_scan", 123456789, 0.1)
    assert (scan.range_min, scan.range_max, scan.time_increment) == (0.5, 4.5, 0.0)
    assert scan.ranges.dtype == np.float32


def test_distorted_camera_wall_and_reference_parity():
    cam = CameraModel(640, 480, 570.0, 570.0, 320.0, 240.0,
                      distortion=(0.08, -0.15, 0.0005, -0.0008, 0.02))
    mount = SensorMount.from_degrees(1.0, 20, 2.0)
    depth = to_u16(render_m(cam, mount, [wall_box(3.0)]))  # the renderer honours distortion
    conv = DepthToScan(cam, ScanConfig(range_max_m=8.0), mount)
    assert conv.tables.rays is not None  # the per-pixel ray kernel
    scan = conv.convert(depth)
    ref, _ = conv.convert_reference(depth)
    np.testing.assert_allclose(scan.ranges, ref.ranges, rtol=1e-6)
    fin = np.isfinite(scan.ranges)
    assert fin.mean() > 0.6
    assert np.abs(scan.ranges[fin] - 3.0 / np.cos(scan.angles()[fin])).max() < 0.01


def test_real_tum_frame(shared_data):
    from depthnav.io.depth_image import read_depth_file

    depth = read_depth_file(shared_data / "depth" / "tum" / "TUM_depth.png")
    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)
    # a plane fit of this frame's floor (MANIFEST: ~26-28 deg down at 1.6-1.8 m)
    mount = SensorMount.from_degrees(1.75, 28.0, -1.0)
    conv = DepthToScan(cam, ScanConfig(range_max_m=5.0), mount)
    labels = conv.classify(depth, depth_scale=5000)
    rows = labels[380:466]
    valid = rows > 0
    assert (rows[valid] == 1).mean() > 0.6  # the lower rows are mostly floor
    scan = conv.convert(depth, depth_scale=5000)
    fin = np.isfinite(scan.ranges)
    assert fin.mean() > 0.7
    assert 1.2 < float(scan.ranges[fin].min()) < 1.5  # the nearest chair
    # ignoring the tilt turns the floor into obstacles
    flat = DepthToScan(cam, ScanConfig(range_max_m=5.0), SensorMount.from_degrees(1.75, 0.0))
    assert (flat.classify(depth, depth_scale=5000)[380:466] == 2).mean() > 0.5


def test_reference_attributes_each_bin_to_its_nearest_pixel():
    mount = SensorMount.from_degrees(1.25, 30)
    depth_m = render_m(CAM, mount, [_box_at_bearing(5.0, dist=1.6, size=0.3, height=0.5),
                                    wall_box(2.8)])
    depth = to_u16(depth_m)
    conv = DepthToScan(CAM, ScanConfig(range_max_m=8.0), mount)
    scan, pixel = conv.convert_reference(depth)
    fin = np.isfinite(scan.ranges)
    assert fin.sum() > 300 and (pixel[fin] >= 0).all() and (pixel[~fin] == -1).all()
    # the winning pixel's own range equals the bin's range
    rays = conv.tables.band_rays()
    row_index = {r: i for i, r in enumerate(conv.tables.rows)}
    for b in np.flatnonzero(fin):
        v, u = pixel[b]
        ray = rays[row_index[v], u]
        z = depth[v, u] / 1000.0
        assert z * np.hypot(ray[0], ray[1]) == pytest.approx(scan.ranges[b], rel=1e-5)


def test_old_scan_config_names_still_work_and_warn():
    """issue 9: the names without units are deprecated aliases for one release."""
    with pytest.warns(DeprecationWarning, match="range_max_m"):
        c = ScanConfig(range_max=8.0, scan_time_s=0.1)
    assert c.range_max_m == 8.0
    with pytest.warns(DeprecationWarning, match="scan_time_s"):
        assert c.scan_time == 0.1
    with pytest.raises(TypeError, match="not both"), pytest.warns(DeprecationWarning):
        ScanConfig(range_min=0.5, range_min_m=0.5)
