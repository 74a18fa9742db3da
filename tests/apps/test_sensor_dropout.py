"""A simulated run whose laser stops publishing mid-way (issue 10, item 11): with
``expected_update_rate`` set the navigator commands zero velocity while the scan is stale,
says which sensor, and drives on when the laser returns; without it (0, ROS' default) the
robot keeps driving on the last scan."""

from __future__ import annotations

import numpy as np
import pytest

from depthnav.apps.navigation import NavRunConfig, run_navigation
from depthnav.core.errors import ConfigError

RATE = {"costmap_common": {"obstacles": {"laser_scan_sensor": {"expected_update_rate": 0.3}}}}
DROP = (("scan", 2.0, 3.0),)  # the laser publishes nothing in [2, 5) s


def _run(overrides):
    return run_navigation(NavRunConfig(goal=(1.0, 0.0), sensors="laser", seed=0,
                                       time_limit_s=40.0, sensor_dropouts=DROP,
                                       overrides=overrides))


def test_laser_dropout_stops_the_robot_and_names_the_sensor():
    r = _run(RATE)
    stamps = np.array([t for t, _ in r.laser_scans])
    assert not np.any((stamps >= 2.0) & (stamps < 5.0)) and np.any(stamps >= 5.0)
    ev = [(t, e) for t, e in r.events if "sensor data" in e]
    # the last scan at 1.9 s; stale once older than 0.3 s: the first 8 Hz cycle after 2.2 s
    assert ev[0][0] == pytest.approx(2.25)
    assert "laser_scan_sensor (scan)" in ev[0][1] and "zero velocity" in ev[0][1]
    assert ev[1][0] == pytest.approx(5.0) and "current again" in ev[1][1]
    tr = r.trajectory
    # from the stop (the filter decelerates at acc_lim_x 0.1 m/s^2 from <= 0.25 m/s: 2.5 s)
    # the robot stands still until the laser returns
    still = (tr[:, 0] >= 2.25 + 2.6) & (tr[:, 0] < 5.0)
    assert still.any() and np.all(np.abs(tr[still, 4]) < 1e-9)
    assert r.reached


def test_without_expected_update_rate_the_robot_drives_blind():
    r = _run({})
    assert not [e for _, e in r.events if "sensor data" in e]
    tr = r.trajectory
    blind = (tr[:, 0] >= 3.0) & (tr[:, 0] < 5.0)
    assert np.all(tr[blind, 4] > 0.05)  # it keeps driving on the last scan


def test_sensor_dropouts_validated():
    with pytest.raises(ConfigError, match="sensor_dropouts"):
        NavRunConfig(goal=(1, 0), sensor_dropouts=(("lidar", 1.0, 1.0),))
    with pytest.raises(ConfigError, match="sensor_dropouts"):
        NavRunConfig(goal=(1, 0), sensor_dropouts=(("scan", -1.0, 1.0),))
