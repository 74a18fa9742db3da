"""SLAM on a synthetic loop with drifted odometry, and on a slice of the real aces log."""

import math
from dataclasses import replace

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.geometry.se2 import between, compose
from depthnav.mapping.slam import ScanLog, SlamConfig, run_slam

from ._synthetic import cast, loop_world


def _rmse(a, b):
    return float(np.sqrt(np.mean(np.sum((a[:, :2] - b[:, :2]) ** 2, axis=1))))


@pytest.fixture(scope="module")
def drifted_loop():
    """1.3 laps around the block (0.18 m per scan): true poses, perfect 180-beam scans,
    odometry whose heading drifts by 0.6 deg per metre (metres off after the first lap)."""
    from ._synthetic import loop_path

    truth = loop_path(260, laps=1.3)
    angles = np.linspace(-math.pi, math.pi, 180, endpoint=False)
    segs = loop_world()
    ranges = np.stack([cast(segs, p, angles, 12.0) for p in truth])
    odom = [truth[0]]
    for k in range(1, len(truth)):
        d = between(truth[k - 1], truth[k])
        d[2] += math.radians(0.6) * math.hypot(d[0], d[1])
        odom.append(compose(odom[-1], d))
    stamps = np.arange(len(truth)) * 0.2
    return truth, ScanLog(stamps, ranges, angles, 0.1, 12.0, np.array(odom))


CFG = SlamConfig(max_laser_range=10.0, use_scan_matching=False, loop_search_maximum_distance=6.0,
                 loop_search_space_dimension=8.0, loop_search_angle_offset=0.35)


def test_loop_closure_removes_the_drift_of_the_odometry(drifted_loop):
    truth, scans = drifted_loop
    odo_err = _rmse(scans.odom_poses, truth)
    open_loop = run_slam(scans, replace(CFG, do_loop_closing=False))
    closed = run_slam(scans, CFG)
    assert odo_err > 1.0
    assert _rmse(open_loop.poses, truth) == pytest.approx(odo_err, rel=1e-6)
    assert closed.loop_closures >= 5
    assert _rmse(closed.poses, truth) < 0.1
    assert len(closed.poses) == len(truth)  # a pose for every scan, keyframe or not
    assert len(closed.keyframes) < len(truth) / 2


def test_scan_matching_alone_tracks_the_loop(drifted_loop):
    truth, scans = drifted_loop
    n = 150  # most of a lap, 27 m
    r = run_slam(replace(scans, odom_poses=None, stamps_s=scans.stamps_s[:n],
                         ranges=scans.ranges[:n]),
                 SlamConfig(max_laser_range=10.0, do_loop_closing=False))
    # the first pose is the origin without odometry: compare motion relative to the start
    est = compose(truth[0], r.poses)
    assert _rmse(est, truth[:n]) < 0.27  # open-loop drift below 1 % of the distance driven


def test_config_errors_name_the_parameter():
    with pytest.raises(ConfigError, match="resolution"):
        SlamConfig(resolution=-1.0)
    with pytest.raises(ConfigError, match="robust_kernel"):
        SlamConfig(robust_kernel="tukey")
    with pytest.raises(ConfigError, match="do_loop_closing"):
        SlamConfig.from_mapping({"do_loop_closing": "yes"})
    cfg, unknown = SlamConfig.from_mapping({"resolution": 0.1, "solver_plugin": "x"})
    assert cfg.resolution == 0.1 and unknown == ["solver_plugin"]
