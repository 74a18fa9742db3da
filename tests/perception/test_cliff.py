"""Cliff detection: drop edges against closed forms and the simulator's stairs_down."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav import CameraModel, ConfigError, DepthToScan, InputError, ScanConfig, SensorMount
from depthnav.geometry.rays import floor_rays
from depthnav.perception.cliff import CliffConfig, CliffDetector
from tests._helpers.render import to_f32, to_u16

KINECT = CameraModel.kinect_v1()
SMALL = CameraModel(160, 120, 142.6, 142.6, 79.5, 59.5)


def drop_frame(camera: CameraModel, mount: SensorMount, edge_x: float, drop_m: float
               ) -> np.ndarray:
    """Flat floor up to x = edge_x, then a lower floor drop_m below (depth in metres)."""
    rays = floor_rays(camera, mount)
    with np.errstate(divide="ignore", invalid="ignore"):
        z_floor = np.where(rays[..., 2] < 0, mount.height_m / -rays[..., 2], np.nan)
        z_low = np.where(rays[..., 2] < 0, (mount.height_m + drop_m) / -rays[..., 2], np.nan)
    x = z_floor * rays[..., 0]
    return np.where(x > edge_x, z_low, z_floor)


def test_flat_floor_has_no_cliff_and_a_clear_scan():
    mount = SensorMount.from_degrees(0.5, 30.0)
    res = CliffDetector(SMALL, mount).detect(to_f32(drop_frame(SMALL, mount, 99.0, 0.0)))
    assert len(res) == 0 and res.n_blocks == 0 and res.nearest_m == math.inf
    assert not np.isfinite(res.scan.ranges).any()
    assert np.isposinf(res.scan.ranges).sum() > 0.5 * len(res.scan)


@pytest.mark.parametrize("h,tilt,roll,edge", [(0.5, 30.0, 0.0, 1.2), (1.25, 35.0, 3.0, 2.0),
                                              (0.4, 10.0, -2.0, 1.5)])
def test_drop_edge_is_found_at_its_distance(h, tilt, roll, edge):
    mount = SensorMount.from_degrees(h, tilt, roll)
    depth = drop_frame(KINECT, mount, edge, 0.2)
    res = CliffDetector(KINECT, mount).detect(to_u16(depth))
    assert len(res) > 1000
    # every cliff point lies on the floor plane beyond the edge, the nearest at the edge
    np.testing.assert_allclose(res.points_floor[:, 2], 0.0, atol=1e-9)
    assert res.points_floor[:, 0].min() == pytest.approx(edge, abs=0.02)
    assert res.points_floor[:, 0].min() >= edge - 0.01
    # measured points are the lower floor, 0.2 m down (mm rounding)
    assert np.nanmedian(res.measured_points[:, 2]) == pytest.approx(-0.2, abs=0.01)
    # the scan: nearest edge per bearing = edge / cos(bearing) for bins that saw it
    a = res.scan.angles()
    r = res.scan.ranges.astype(float)
    fin = np.isfinite(r)
    assert fin.sum() > 20
    np.testing.assert_allclose(r[fin] * np.cos(a[fin]), edge, atol=0.03)


def test_stairs_down_of_the_simulator_within_5_cm():
    """The shipped ``stairs_down`` scene, noise-free and with the simulator's Kinect noise."""
    from depthnav.sim.depth_camera import DepthCamera
    from depthnav.sim.scene import load_scene

    scene = load_scene("stairs_down")
    well = next(h for h in scene.holes if h.sx_m > 1.0)
    assert abs(well.yaw_rad) < 1e-9
    edge = well.cx_m - well.sx_m / 2  # the top edge, 3 m ahead of the start
    half_width = well.sy_m / 2
    x0, y0, _ = scene.start
    cam = DepthCamera(scene)
    for h, tilt, noise in ((0.5, 20.0, False), (1.25, 30.0, False), (1.25, 30.0, True)):
        mount = SensorMount.from_degrees(h, tilt)
        depth = cam.render(mount, x0, y0, 0.0, noise=noise, rng=1)
        res = CliffDetector(KINECT, mount).detect(depth)
        assert res.nearest_m == pytest.approx(edge - x0, abs=0.05)
        a = res.scan.angles()
        i0 = int(np.argmin(np.abs(a)))
        assert res.scan.ranges[i0] == pytest.approx(edge - x0, abs=0.05)
        # nothing outside the stairwell's width is a cliff (the box beside it is not)
        assert np.abs(res.points_floor[:, 1] + y0).max() <= half_width + 0.02


def test_block_vote_drops_isolated_noise():
    mount = SensorMount.from_degrees(0.5, 30.0)
    depth = drop_frame(KINECT, mount, 99.0, 0.0)
    rng = np.random.default_rng(0)
    v = rng.integers(300, 480, 40)
    u = rng.integers(0, 640, 40)
    depth[v, u] *= 1.5  # 40 scattered pixels far below the floor
    det = CliffDetector(KINECT, mount, CliffConfig(block_size=8, block_points_thresh=5))
    res = det.detect(to_f32(depth))
    assert res.evidence.sum() == 40 and len(res) == 0
    loose = CliffDetector(KINECT, mount, CliffConfig(block_points_thresh=1)).detect(
        to_f32(depth))
    assert len(loose) == 40


def test_too_far_readings_count_and_missing_only_when_asked():
    mount = SensorMount.from_degrees(0.8, 30.0)
    depth = to_f32(drop_frame(KINECT, mount, 99.0, 0.0))
    hole = depth.copy()
    hole[400:440, 300:340] = np.inf  # "too far": a deep hole
    res = CliffDetector(KINECT, mount).detect(hole)
    assert len(res) == 1600
    assert np.isnan(res.measured_points).all()
    gap = depth.copy()
    gap[400:440, 300:340] = np.nan
    assert len(CliffDetector(KINECT, mount).detect(gap)) == 0
    assert len(CliffDetector(KINECT, mount, CliffConfig(missing_is_cliff=True)).detect(gap)) \
        == 1600


def test_scan_grid_matches_the_converter():
    mount = SensorMount.from_degrees(0.6, 20.0, 2.0)
    cliff = CliffDetector(KINECT, mount).detect(np.zeros(KINECT.shape, np.uint16)).scan
    conv = DepthToScan(KINECT, ScanConfig(range_min_m=0.4, range_max_m=4.0), mount)
    scan = conv.convert(np.zeros(KINECT.shape, np.uint16))
    assert len(cliff) == len(scan)
    assert cliff.angle_min == scan.angle_min and cliff.angle_increment == scan.angle_increment
    assert np.isnan(cliff.ranges).all()  # no reading anywhere: no data


def test_from_ros_params_and_validation():
    params = {"cliff_detector": {"ros__parameters": {
        "sensor_mount_height": 0.45, "sensor_tilt_angle": 20.0, "block_size": 16,
        "block_points_thresh": 30, "ground_margin": 0.08, "range_max": 3.0,
        "publish_depth": True, "depth_img_step_row": 2, "mystery": 3}}}
    det, warnings = CliffDetector.from_ros_params(SMALL, params)
    assert det.mount == SensorMount.from_degrees(0.45, 20.0)
    c = det.config
    assert (c.block_size, c.block_points_thresh, c.ground_margin_m, c.range_max_m, c.row_step) \
        == (16, 30, 0.08, 3.0, 2)
    assert any("mystery" in w for w in warnings)
    assert any("publish_depth" in w for w in warnings)
    cfg, _ = CliffConfig.from_ros_params({"block_size": 4})
    assert cfg.block_size == 4
    with pytest.raises(ConfigError, match="block_size"):
        CliffConfig.from_ros_params({"block_size": 2.5})
    with pytest.raises(ConfigError, match="sensor_mount_height"):
        CliffDetector.from_ros_params(SMALL, {"block_size": 8})
    with pytest.raises(ConfigError, match="range_min_m"):
        CliffConfig(range_min_m=5.0, range_max_m=4.0)
    with pytest.raises(InputError, match="camera is"):
        det.detect(np.zeros((5, 5), np.uint16))


def test_debug_image_marks_cliff_pixels_red():
    from depthnav.viz.calibration import CLIFF_TINT, cliff_debug_image

    mount = SensorMount.from_degrees(0.5, 30.0)
    depth = to_f32(drop_frame(SMALL, mount, 1.2, 0.3))
    res = CliffDetector(SMALL, mount).detect(depth)
    rgb = cliff_debug_image(depth, res)
    assert rgb.shape == (*SMALL.shape, 3) and rgb.dtype == np.uint8
    red = (rgb[..., 0] > 150) & (rgb[..., 1] < 120) & (rgb[..., 2] < 120)
    assert np.array_equal(red, res.mask) and res.mask.any()
    assert CLIFF_TINT[0] > 200


# -- issue 10, item 2: no false cliffs in the corners of a flat real floor, real ones kept --

def test_real_tum_floor_has_no_cliff_with_its_calibrated_mount(shared_data):
    from depthnav.io.depth_image import read_depth_file

    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)
    depth = read_depth_file(shared_data / "depth" / "tum" / "TUM_depth.png")
    for roll_deg in (-1.1, 0.0):  # depthnav calibrate's estimate, and level
        det = CliffDetector(cam, SensorMount.from_degrees(1.737, 27.55, roll_deg), CliffConfig())
        res = det.detect(depth, depth_scale=5000)
        assert len(res) == 0, f"roll {roll_deg}: {len(res)} cliff pixels on a flat floor"


def _corner_drop_frame(cam, h_m, tilt_deg, y_edge_m, drop_m):
    """Closed form: flat floor, but left of y = y_edge_m the floor is drop_m lower."""
    t = math.radians(tilt_deg)
    vv, uu = np.mgrid[0:cam.height, 0:cam.width].astype(np.float64)
    xn, yn = (uu - cam.cx) / cam.fx, (vv - cam.cy) / cam.fy
    rate = math.sin(t) + yn * math.cos(t)  # metres of descent per metre of depth
    with np.errstate(divide="ignore", invalid="ignore"):
        z_floor = np.where(rate > 0, h_m / rate, np.inf)
        z_low = np.where(rate > 0, (h_m + drop_m) / rate, np.inf)
    z = np.where(-z_floor * xn > y_edge_m, z_low, z_floor)
    z[~np.isfinite(z) | (z > 6.0)] = 0.0
    return np.rint(z * 1000).astype(np.uint16)


def test_a_real_drop_in_the_image_corner_is_still_found():
    cam = CameraModel(640, 480, 570.3, 570.3, 319.5, 239.5)
    depth = _corner_drop_frame(cam, 1.0, 30.0, y_edge_m=0.4, drop_m=0.18)  # one stair step
    res = CliffDetector(cam, SensorMount.from_degrees(1.0, 30.0), CliffConfig()).detect(depth)
    assert len(res) > 200
    # every cliff point lies beyond the edge (y > 0.4 m, left), on the floor plane
    assert np.all(res.points_floor[:, 1] > 0.4 - 1e-6)
    # and the pixels are in the image's left part, down to its bottom-left corner
    assert res.pixels[:, 0].min() < 16 and res.pixels[:, 1].max() > 460


def test_radial_tolerance_off_restores_the_plain_threshold():
    cam = CameraModel(640, 480, 570.3, 570.3, 319.5, 239.5)
    depth = _corner_drop_frame(cam, 1.0, 30.0, y_edge_m=0.4, drop_m=0.08)  # 8 cm: like bias
    mount = SensorMount.from_degrees(1.0, 30.0)

    def corner_pixels(res):  # cliff pixels in the bottom-left 60 x 60 corner
        return int(((res.pixels[:, 0] < 60) & (res.pixels[:, 1] >= 420)).sum())

    tolerant = CliffDetector(cam, mount, CliffConfig()).detect(depth)
    plain = CliffDetector(cam, mount, CliffConfig(radial_tolerance_m=0.0)).detect(depth)
    assert corner_pixels(plain) > 100 and corner_pixels(tolerant) == 0
    assert len(tolerant) > 0  # nearer the image centre the 8 cm step is still a cliff
