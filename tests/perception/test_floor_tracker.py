"""FloorTracker: smoothing, robust option, fallback when the floor is hidden, jump flag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav import CameraModel, ConfigError, SensorMount
from depthnav.perception.floor_calibration import FloorPrior, depth_sigma_m
from depthnav.perception.floor_tracker import FloorTracker, TrackerConfig
from tests._helpers.render import render_m, to_u16

CAM = CameraModel(320, 240, 285.15, 285.15, 159.5, 119.5)


def frames(mount: SensorMount, n: int, seed: int, sigma_scale: float = 1.0) -> list:
    rng = np.random.default_rng(seed)
    z = np.nan_to_num(render_m(CAM, mount), nan=0.0)
    out = []
    for _ in range(n):
        noisy = z + sigma_scale * depth_sigma_m(z) * rng.standard_normal(z.shape)
        out.append(to_u16(np.where(z > 0, noisy, np.nan)))
    return out


TRUE = SensorMount.from_degrees(0.8, 25.0, 1.0)


def test_moving_average_is_the_mean_of_the_frames_and_shrinks_the_error():
    tr = FloorTracker(CAM, tracker=TrackerConfig(window=100))
    singles = []
    for f in frames(TRUE, 8, seed=1, sigma_scale=4.0):
        est = tr.update(f)
        assert est.frame_used and est.source == "tracked"
        singles.append([est.frame.height_m, est.frame.tilt_rad, est.frame.roll_rad])
    singles = np.array(singles)
    m = tr.mount
    np.testing.assert_allclose([m.height_m, m.tilt_rad, m.roll_rad], singles.mean(axis=0),
                               rtol=0, atol=1e-12)
    assert est.window_count == 8
    err_avg = abs(m.height_m - 0.8)
    assert err_avg <= np.median(np.abs(singles[:, 0] - 0.8)) + 1e-4
    assert est.height_std_m > 0 and est.height_std_m < 0.005


def test_window_keeps_only_the_last_n_frames():
    tr = FloorTracker(CAM, tracker=TrackerConfig(window=3))
    fs = frames(TRUE, 5, seed=2, sigma_scale=3.0)
    hs = [tr.update(f).frame.height_m for f in fs]
    assert tr.window_count == 3
    assert tr.mount.height_m == pytest.approx(np.mean(hs[-3:]), abs=1e-12)


def test_median_is_robust_to_a_single_bad_frame():
    cfg = TrackerConfig(window=10, method="median", jump_height_m=10.0, jump_angle_rad=1.0)
    tr = FloorTracker(CAM, tracker=cfg)
    good = frames(TRUE, 4, seed=3)
    bumped = frames(SensorMount.from_degrees(0.9, 25.0, 1.0), 1, seed=4)
    for f in good[:2] + bumped + good[2:]:
        tr.update(f)
    assert tr.window_count == 5  # huge jump limits: the odd frame entered the window
    assert abs(tr.mount.height_m - 0.8) < 0.003  # ... but the median ignores it


def test_hidden_floor_falls_back_to_the_last_good_estimate():
    tr = FloorTracker(CAM)
    tr.update(frames(TRUE, 1, seed=5)[0])
    before = tr.mount
    for bad in (np.zeros(CAM.shape, np.uint16), np.full(CAM.shape, 1500, np.uint16)):
        est = tr.update(bad)
        assert est.status == "too_few_floor_points"
        assert not est.frame_used and est.source == "tracked"
        assert est.mount == before and tr.mount == before


def test_prior_nominal_mount_before_the_first_good_frame():
    prior = FloorPrior.rough(0.75, math.radians(20.0))
    tr = FloorTracker(CAM, prior=prior)
    est = tr.update(np.zeros(CAM.shape, np.uint16))
    assert est.source == "prior" and est.mount == SensorMount(0.75, math.radians(20.0))
    assert math.isnan(est.height_std_m)
    bare = FloorTracker(CAM)
    est = bare.update(np.zeros(CAM.shape, np.uint16))
    assert est.source == "none" and est.mount is None and bare.mount is None


def test_a_bumped_mount_is_flagged_as_a_jump_after_consistent_frames():
    tr = FloorTracker(CAM, tracker=TrackerConfig(window=100, jump_frames=3))
    for f in frames(TRUE, 4, seed=6):
        assert not tr.update(f).jump
    bumped = SensorMount.from_degrees(0.8, 31.0, 1.0)  # tilt changed by 6 deg (a ramp)
    flags = [tr.update(f) for f in frames(bumped, 4, seed=7)]
    assert [e.outlier for e in flags[:2]] == [True, True]
    assert [e.jump for e in flags] == [False, False, True, False]
    assert flags[0].mount.tilt_deg == pytest.approx(25.0, abs=0.1)  # not yet moved
    assert flags[2].window_count == 3
    assert tr.mount.tilt_deg == pytest.approx(31.0, abs=0.1)


def test_single_outlier_does_not_move_the_estimate():
    tr = FloorTracker(CAM, tracker=TrackerConfig(jump_frames=2))
    fs = frames(TRUE, 3, seed=8)
    odd = frames(SensorMount.from_degrees(1.0, 25.0, 1.0), 1, seed=9)[0]
    tr.update(fs[0])
    est = tr.update(odd)
    assert est.outlier and not est.jump and not est.frame_used
    tr.update(fs[1])
    assert tr.window_count == 2 and abs(tr.mount.height_m - 0.8) < 0.003


def test_tracker_config_validation():
    with pytest.raises(ConfigError, match="method"):
        TrackerConfig(method="mode")
    with pytest.raises(ConfigError, match="window"):
        TrackerConfig(window=0)
    with pytest.raises(ConfigError, match="jump_height_m"):
        TrackerConfig(jump_height_m=-1.0)
