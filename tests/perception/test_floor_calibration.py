"""Floor calibration: plane <-> mount round trips, exact recovery, guard, bad input, real frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav import CameraModel, ConfigError, InputError, SensorMount
from depthnav.core.errors import CalibrationError
from depthnav.geometry.rays import floor_depth_m, floor_rays, ray_angle_rad
from depthnav.perception import _ransac
from depthnav.perception.floor_calibration import (
    FloorCalibrationConfig,
    FloorCalibrator,
    FloorPrior,
    calibrate_floor,
    depth_sigma_m,
    mount_from_plane,
)
from tests._helpers.render import render_m, to_f32, to_u16

KINECT = CameraModel.kinect_v1()
SMALL = CameraModel(160, 120, 142.6, 142.6, 79.5, 59.5)
TUM_CAMERA = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)


def noisy_u16(depth_m: np.ndarray, seed: int = 0) -> np.ndarray:
    """Kinect-like axial noise on true depths, then millimetres."""
    rng = np.random.default_rng(seed)
    z = np.nan_to_num(depth_m, nan=0.0)
    return to_u16(np.where(z > 0, z + depth_sigma_m(z) * rng.standard_normal(z.shape), np.nan))


# ---------------------------------------------------------------------- plane <-> mount
@settings(max_examples=60, deadline=None)
@given(h=st.floats(0.05, 3.0), tilt=st.floats(-80, 80), roll=st.floats(-80, 80))
def test_mount_from_plane_inverts_floor_plane_optical(h, tilt, roll):
    m = SensorMount.from_degrees(h, tilt, roll)
    back = mount_from_plane(m.floor_plane_optical())
    assert back.height_m == pytest.approx(h, abs=1e-12)
    assert back.tilt_rad == pytest.approx(m.tilt_rad, abs=1e-9)
    assert back.roll_rad == pytest.approx(m.roll_rad, abs=1e-9)


def test_mount_from_plane_accepts_any_scale_and_sign():
    m = SensorMount.from_degrees(0.8, 25.0, -4.0)
    p = m.floor_plane_optical()
    for plane in (-3.0 * p, 0.5 * p):
        back = mount_from_plane(plane)
        assert back.height_m == pytest.approx(0.8)
        assert back.tilt_deg == pytest.approx(25.0)
        assert back.roll_deg == pytest.approx(-4.0)


def test_mount_from_plane_sign_conventions():
    # looking down: the floor normal (up) has a negative optical-z component
    assert mount_from_plane([0.0, -math.cos(0.3), -math.sin(0.3), 1.0]).tilt_rad == \
        pytest.approx(0.3)
    # right side dips: the up normal leans toward -x (left) in the optical frame
    assert mount_from_plane([-math.sin(0.1), -math.cos(0.1), 0.0, 1.0]).roll_rad == \
        pytest.approx(0.1)
    with pytest.raises(CalibrationError, match="passes through the camera"):
        mount_from_plane([0.0, -1.0, 0.0, 0.0])
    with pytest.raises(CalibrationError, match="not a floor"):
        mount_from_plane([0.0, 1.0, 0.0, 1.0])  # a ceiling: normal points down


# ---------------------------------------------------------------------- exact recovery
@pytest.mark.parametrize("h,tilt,roll", [
    (0.3, 0.0, 0.0), (0.45, 10.0, 3.0), (0.8, 25.0, -2.0), (1.25, 30.0, 5.0),
    (1.5, 45.0, -5.0), (1.0, 5.0, 0.0),
])
def test_noise_free_frames_recover_the_mount_exactly(h, tilt, roll):
    true = SensorMount.from_degrees(h, tilt, roll)
    res = calibrate_floor(to_f32(render_m(KINECT, true, max_depth_m=4.5)), KINECT)
    assert res.status == "ok", res.message
    assert abs(res.height_m - h) < 1e-3
    assert abs(math.degrees(res.tilt_rad) - tilt) < 0.05
    assert abs(math.degrees(res.roll_rad) - roll) < 0.05
    assert res.residual_rms_m < 1e-5
    np.testing.assert_allclose(res.plane, true.floor_plane_optical(), atol=1e-5)
    assert res.mount == SensorMount(res.height_m, res.tilt_rad, res.roll_rad)


def test_millimetre_frames_recover_within_a_millimetre():
    true = SensorMount.from_degrees(0.6, 20.0, 2.0)
    res = calibrate_floor(to_u16(render_m(KINECT, true)), KINECT)
    assert res.status == "ok"
    assert abs(res.height_m - 0.6) < 1e-3
    assert abs(math.degrees(res.tilt_rad) - 20.0) < 0.05
    assert abs(math.degrees(res.roll_rad) - 2.0) < 0.05


def test_tum_scale_is_applied():
    true = SensorMount.from_degrees(0.9, 30.0)
    depth = np.clip(np.rint(np.nan_to_num(render_m(SMALL, true), nan=0) * 5000), 0,
                    65535).astype(np.uint16)
    res = calibrate_floor(depth, SMALL, depth_scale=5000)
    assert res.height_m == pytest.approx(0.9, abs=1e-3)
    wrong = calibrate_floor(depth, SMALL, depth_scale=1000)  # 5x too deep: 4.5 m "height"
    assert not (wrong.ok and abs(wrong.height_m - 0.9) < 0.1)


def test_noisy_roll_recovery_and_uncertainty():
    for roll in (-3.0, 3.0):
        true = SensorMount.from_degrees(1.0, 25.0, roll)
        res = calibrate_floor(noisy_u16(render_m(KINECT, true), seed=3), KINECT)
        assert res.status == "ok"
        err = math.degrees(res.roll_rad) - roll
        assert abs(err) < 0.2
        assert abs(err) <= 3 * math.degrees(res.roll_std_rad)
        assert 0 < res.height_std_m < 0.01


def test_same_seed_same_result_and_rng_is_used():
    true = SensorMount.from_degrees(0.7, 15.0)
    depth = noisy_u16(render_m(KINECT, true), seed=1)
    a = calibrate_floor(depth, KINECT, seed=5)
    b = calibrate_floor(depth, KINECT, seed=5)
    assert a.height_m == b.height_m and a.tilt_rad == b.tilt_rad
    c = calibrate_floor(depth, KINECT, rng=np.random.default_rng(5))
    assert c.height_m == pytest.approx(a.height_m, abs=2e-3)


# ---------------------------------------------------------------------- priors
def test_rough_prior_band_is_algorithm_1_with_exact_ray_angle():
    """With no roll the rough prior keeps the pixels near floor_depth_m(ray_angle_rad(v))."""
    true = SensorMount.from_degrees(0.8, 30.0)
    cfg = FloorCalibrationConfig(row_step=1, col_step=1)
    prior = FloorPrior.rough(0.8, math.radians(30.0), height_tol_m=0.0, tilt_tol_rad=0.0,
                             roll_tol_rad=0.0)
    cal = FloorCalibrator(SMALL, prior, cfg)
    v = np.arange(SMALL.height, dtype=float)
    zf = floor_depth_m(ray_angle_rad(v, SMALL), 0.8, true.tilt_rad)
    depth = np.repeat(zf[:, None], SMALL.width, axis=1)
    depth = np.where(depth <= cfg.max_depth_m, depth, np.nan).astype(np.float32)
    exact = cal.calibrate(depth)
    assert exact.ok and exact.height_m == pytest.approx(0.8, abs=1e-4)
    region = cal.candidate_region
    rows_with_floor = np.isfinite(depth[:, 0])
    # every pixel whose predicted floor is nearer than max_depth is a candidate; rows whose
    # floor lies well beyond it (or above the horizon) are not
    assert region[rows_with_floor].all()
    assert not region[~(zf <= 1.1 * cfg.max_depth_m)].any()
    assert exact.candidate_count == int(rows_with_floor.sum()) * SMALL.width
    # 30 % deeper than the predicted floor: outside the band, no candidates
    far = cal.calibrate((depth * 1.3).astype(np.float32))
    assert far.status == "too_few_floor_points" and far.candidate_count == 0


def test_range_prior_excludes_a_floor_outside_it():
    true = SensorMount.from_degrees(1.2, 20.0)
    depth = to_f32(render_m(KINECT, true))
    low = FloorPrior.ranges(0.2, 0.8, 0.0, math.radians(40.0))
    res = calibrate_floor(depth, KINECT, low)
    assert res.status != "ok"
    ok = calibrate_floor(depth, KINECT, FloorPrior.ranges(1.0, 1.5, 0.0, math.radians(40.0)))
    assert ok.ok and ok.height_m == pytest.approx(1.2, abs=1e-3)


def test_prior_and_config_validation():
    with pytest.raises(ConfigError, match="height_min_m"):
        FloorPrior(height_min_m=2.0, height_max_m=1.0)
    with pytest.raises(ConfigError, match="tilt_min_rad"):
        FloorPrior(tilt_min_rad=0.5, tilt_max_rad=0.1)
    with pytest.raises(ConfigError, match="row_step"):
        FloorCalibrationConfig(row_step=0)
    with pytest.raises(ConfigError, match="ransac_confidence"):
        FloorCalibrationConfig(ransac_confidence=1.0)
    with pytest.raises(ConfigError, match="min_depth_m"):
        FloorCalibrationConfig(min_depth_m=5.0, max_depth_m=4.0)


def test_from_ros_params_depth_sensor_pose_ros2():
    params = {"depth_sensor_pose": {"ros__parameters": {
        "mount_height_min": 0.3, "mount_height_max": 1.6, "tilt_angle_min": 0,
        "tilt_angle_max": 60, "range_max": 3.5, "depth_img_step_row": 3,
        "ransac_max_iter": 200, "ground_max_points": 5000, "publish_depth": False,
        "weird_key": 1}}}
    prior, w1 = FloorPrior.from_ros_params(params)
    cfg, w2 = FloorCalibrationConfig.from_ros_params(params)
    assert prior.height_max_m == 1.6 and prior.tilt_max_rad == pytest.approx(math.radians(60))
    assert cfg.max_depth_m == 3.5 and cfg.row_step == 3 and cfg.ransac_max_iter == 200
    assert cfg.ground_max_points == 5000
    assert any("weird_key" in w for w in w1) and any("publish_depth" in w for w in w2)
    with pytest.raises(ConfigError, match="ransac_max_iter"):
        FloorCalibrationConfig.from_ros_params({"ransac_max_iter": 2.5})
    with pytest.raises(ConfigError, match="mount_height_min"):
        FloorPrior.from_ros_params({"mount_height_min": "low"})


# ---------------------------------------------------------------------- guard
def test_table_top_covering_the_lower_image_is_not_taken_for_the_floor():
    """Camera 1.25 m, 30 deg down; a 0.75 m table top fills most of the lower image."""
    true = SensorMount.from_degrees(1.25, 30.0)
    table = (0.3, 1.1, -0.5, 0.5, 0.72, 0.75)
    depth_m = render_m(KINECT, true, boxes=[table])
    rz = floor_rays(KINECT, true)[..., 2]
    on_table = np.abs(1.25 + depth_m * rz - 0.75) < 0.005
    assert on_table[240:].mean() > 0.5  # the table top really covers most of the lower half
    for depth in (to_f32(depth_m), noisy_u16(depth_m, seed=2)):
        res = calibrate_floor(depth, KINECT)
        assert res.status in ("ok", "ambiguous")
        if res.ok:
            assert abs(res.height_m - 1.25) < 0.01
        assert not (res.has_estimate and res.ok and abs(res.height_m - 0.5) < 0.05)
    res = calibrate_floor(to_f32(depth_m), KINECT)
    assert res.ok and len(res.planes) >= 2
    assert any(abs(p.height_m - 0.5) < 0.01 for p in res.planes[1:])  # the table was seen


def test_table_top_with_the_floor_out_of_reach_is_ambiguous():
    """Only the table top can be fitted (the floor is seen past the table, beyond
    max_depth_m), but pixels below it show it is not the floor: ambiguous, not a guess."""
    true = SensorMount.from_degrees(1.25, 30.0)
    depth_m = render_m(KINECT, true, boxes=[(0.3, 2.0, -1.5, 1.5, 0.72, 0.75)])
    rz = floor_rays(KINECT, true)[..., 2]
    floor = np.abs(1.25 + depth_m * rz) < 0.005
    assert np.nanmin(depth_m[floor]) > 4.5  # no floor within the default max_depth_m
    for depth in (to_f32(depth_m), noisy_u16(depth_m, seed=5)):
        res = calibrate_floor(depth, KINECT)
        assert res.status == "ambiguous", res.message
        assert res.below_count > 1000
        assert res.height_m == pytest.approx(0.5, abs=0.01)  # what it fitted: the table top


def test_floor_seen_only_far_at_grazing_angles_is_flagged():
    """A level camera high up sees the floor only far away: the fit must not be confident."""
    true = SensorMount.from_degrees(1.5, 0.0)
    res = calibrate_floor(noisy_u16(render_m(KINECT, true), seed=4), KINECT)
    assert res.status in ("ill_conditioned", "too_few_floor_points", "ambiguous")
    if res.has_estimate:
        assert abs(res.height_m - 1.5) <= 3 * res.height_std_m + 0.005


# ---------------------------------------------------------------------- bad input
def test_bad_frames_give_a_status_not_an_exception():
    zero = np.zeros(KINECT.shape, np.uint16)
    assert calibrate_floor(zero, KINECT).status == "too_few_floor_points"
    nan = np.full(KINECT.shape, np.nan, np.float32)
    assert calibrate_floor(nan, KINECT).status == "too_few_floor_points"
    inf = np.full(KINECT.shape, np.inf, np.float32)
    assert calibrate_floor(inf, KINECT).status == "too_few_floor_points"
    wall = np.full(KINECT.shape, 2000, np.uint16)  # a wall 2 m ahead, no floor at all
    res = calibrate_floor(wall, KINECT)
    assert res.status == "too_few_floor_points" and not res.has_estimate
    with pytest.raises(CalibrationError, match="no floor estimate"):
        _ = res.mount


def test_wrong_shape_or_dtype_raises_input_error():
    with pytest.raises(InputError, match="camera is 480 x 640"):
        calibrate_floor(np.zeros((10, 10), np.uint16), KINECT)
    with pytest.raises(InputError, match="dtype"):
        calibrate_floor(np.zeros(KINECT.shape, np.int32), KINECT)


# ---------------------------------------------------------------------- kernels
def test_ransac_iterations_closed_form():
    assert _ransac.ransac_iterations(0.5, 0.99) == pytest.approx(
        math.log(0.01) / math.log(1 - 0.125))
    assert _ransac.ransac_iterations(1.0, 0.99) == 1.0
    assert _ransac.ransac_iterations(0.0, 0.99) == math.inf


def test_plane_hypotheses_orientation_and_degenerate_triplets():
    p0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    p1 = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    p2 = np.array([[0.0, 1.0, 1.0], [2.0, 2.0, 2.0]])  # second triplet collinear
    n, d, valid = _ransac.plane_hypotheses(p0, p1, p2)
    assert valid.tolist() == [True, False]
    np.testing.assert_allclose(n[0], [0.0, -1.0, 0.0])  # points toward the origin's side
    assert d[0] == pytest.approx(1.0)


def test_weighted_fit_ignores_zero_weight_outliers():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-1, 1, 200), np.full(200, 0.5), rng.uniform(1, 3, 200)])
    pts[:20, 1] += 0.3
    w = np.ones(200)
    w[:20] = 0.0
    n, d = _ransac.weighted_plane_fit(pts, w)
    np.testing.assert_allclose(np.abs(n), [0, 1, 0], atol=1e-12)
    assert d == pytest.approx(0.5)


# ---------------------------------------------------------------------- sweep subset
def test_error_targets_on_a_seeded_subset_of_the_sweep():
    from depthnav.bench.calibrate import run_sweep, summarize

    cases = run_sweep(heights=(0.4, 1.0, 1.5), tilts=(10.0, 30.0), rolls=(0.0, 3.0),
                      scenes=("open", "furniture", "table"), seed=7)
    s = summarize(cases)
    assert s["target_cases"] >= 30
    assert s["target_ok"] == s["target_cases"]
    assert s["height_med_mm"] <= 3.0 and s["height_max_mm"] <= 10.0
    assert s["tilt_med_deg"] <= 0.2 and s["tilt_max_deg"] <= 0.5
    assert s["roll_med_deg"] <= 0.2 and s["roll_max_deg"] <= 0.5
    assert s["wrong_plane"] == 0
    assert s["coverage_3sigma"] >= 0.99


# ---------------------------------------------------------------------- real frame
def test_tum_frame_calibrates_to_a_plausible_floor(shared_data):
    from depthnav.io.depth_image import read_depth_file

    depth = read_depth_file(shared_data / "depth" / "tum" / "TUM_depth.png")
    for prior in (FloorPrior.none(), FloorPrior.ranges(0.3, 2.0, 0.0, math.radians(60))):
        res = calibrate_floor(depth, TUM_CAMERA, prior, depth_scale=5000)
        assert res.status == "ok", res.message
        # MANIFEST: roughly 26-28 deg down at 1.6-1.8 m (a plane fit, no ground truth)
        assert 1.6 <= res.height_m <= 1.85
        assert 24.0 <= math.degrees(res.tilt_rad) <= 31.0
        assert abs(math.degrees(res.roll_rad)) < 5.0
        # the noise part alone is small; the reported sigma adds the across-image part
        assert res.noise_std[0] < 0.01 and math.degrees(res.noise_std[1]) < 0.5
        assert res.height_std_m >= res.noise_std[0] and res.roll_std_rad >= res.noise_std[2]
        rows = np.nonzero(res.inlier_mask.any(axis=1))[0]
        assert rows.max() >= 440  # the floor fills the bottom rows


def _roll_of_plane_fit(points):
    """Roll (rad) of the least-squares plane through optical-frame points (independent SVD)."""
    c = points.mean(axis=0)
    n = np.linalg.svd(points - c)[2][-1]
    d = -float(n @ c)
    if d < 0:
        n, d = -n, -d
    return math.atan2(-n[0], -n[1])


def test_roll_sigma_covers_the_disagreement_of_the_image_halves(shared_data):
    """Issue 10, item 3: on real frames the roll sigma was 0.02 deg while halves disagreed."""
    from depthnav.io.depth_image import read_depth_file

    depth = read_depth_file(shared_data / "depth" / "tum" / "TUM_depth.png")
    res = calibrate_floor(depth, TUM_CAMERA, depth_scale=5000)
    vv, uu = np.nonzero(res.inlier_mask)
    z = depth[vv, uu] / 5000.0
    pts = np.stack([(uu - TUM_CAMERA.cx) / TUM_CAMERA.fx * z,
                    (vv - TUM_CAMERA.cy) / TUM_CAMERA.fy * z, z], axis=1)
    left, right = pts[uu < TUM_CAMERA.cx], pts[uu >= TUM_CAMERA.cx]
    gap = abs(_roll_of_plane_fit(left) - _roll_of_plane_fit(right))
    assert math.degrees(gap) > 0.5  # the real floor is not one plane across the image
    assert res.roll_std_rad >= 0.5 * gap  # ... and the reported sigma says so


def test_status_is_an_enum_that_still_compares_as_text():
    from depthnav.perception.floor_calibration import CalibrationStatus, FloorCalibration

    r = FloorCalibration(status="ambiguous")
    assert r.status is CalibrationStatus.AMBIGUOUS and r.status == "ambiguous"
    assert r.to_dict()["status"] == "ambiguous" and type(r.to_dict()["status"]) is str
    with pytest.raises(ConfigError, match="status must be one of"):
        FloorCalibration(status="fine")
