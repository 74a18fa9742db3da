"""read_laser_log: topic choice, odometry pose vs tf, the scanner's mount, bad layouts."""

import math

import numpy as np
import pytest

from depthnav.core.errors import BagError, InputError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.se2 import quaternion_from_yaw
from depthnav.io.laser_log import read_laser_log

T0 = 1_600_000_000_000_000_000


def _write(path, n=5, odom_topics=("/odom",), change_layout=False, mount=True):
    from depthnav.io.ros.messages import MessageFactory
    from depthnav.io.ros.writer import BagWriter

    f = MessageFactory(1)
    with BagWriter(path) as w:
        if mount:
            tr = f.transform("base_link", "laser", [0.2, 0.1, 0.3],
                             quaternion_from_yaw(0.5), T0)
            w.write_msg("/tf_static", "tf2_msgs/msg/TFMessage", f.tf_message([tr]), T0)
        for k in range(n):
            t = T0 + k * 100_000_000
            beams = 7 if (change_layout and k == 3) else 5
            scan = LaserScan(-1.0, 1.0, 0.5, 0.1, 10.0, np.full(beams, 2.0 + k), frame_id="laser",
                             stamp=t + 50_000_000)
            w.write_msg("/scan", "sensor_msgs/msg/LaserScan", f.laser_scan(scan), t)
            for j, topic in enumerate(odom_topics):
                q = quaternion_from_yaw(0.1 * k)
                w.write_msg(topic, "nav_msgs/msg/Odometry",
                            f.odometry([k + 10.0 * j, 0.0, 0.0], q, [9, 0, 0], [0, 0, 0], t,
                                       "odom", "base_link"), t)
            tr = f.transform("odom", "base_link", [2.0 * k, 0.0, 0.0], quaternion_from_yaw(0.0),
                             t)
            w.write_msg("/tf", "tf2_msgs/msg/TFMessage", f.tf_message([tr]), t)
    return path


def test_scans_odometry_pose_and_mount(tmp_path):
    log = read_laser_log(_write(tmp_path / "a.bag", odom_topics=("/ground_truth/odom", "/odom")))
    assert log.ranges.shape == (5, 5) and log.scan_topic == "/scan"
    np.testing.assert_allclose(log.stamps_s - T0 * 1e-9, 0.05 + 0.1 * np.arange(5), atol=1e-6)
    np.testing.assert_allclose(log.angles_rad, [-1.0, -0.5, 0.0, 0.5, 1.0])
    # /odom (x = 10 + k) is preferred over /ground_truth/odom (x = k); the twist is ignored
    assert log.odom_source == "/odom (pose)"
    np.testing.assert_allclose(log.odom_poses[:, 0], 10.0 + np.arange(5.0))
    np.testing.assert_allclose(log.odom_poses[:, 2], 0.1 * np.arange(5))
    np.testing.assert_allclose(log.base_to_sensor, (0.2, 0.1, 0.5))


def test_odometry_from_tf_and_none(tmp_path):
    bag = _write(tmp_path / "b.bag")
    log = read_laser_log(bag, use_tf=True)
    np.testing.assert_allclose(log.odom_poses[:, 0], 2.0 * np.arange(5))
    assert log.odom_source.startswith("tf odom -> base_link")
    assert read_laser_log(bag, no_odometry=True).odom_poses is None


def test_ambiguous_topics_and_layout_changes_are_named(tmp_path):
    bag = _write(tmp_path / "c.bag", odom_topics=("/wheel", "/visual"))
    with pytest.raises(InputError, match="several odometry topics.*--odom-topic"):
        read_laser_log(bag)
    assert read_laser_log(bag, odom_topic="/visual").odom_poses[0, 0] == 10.0
    with pytest.raises(InputError, match="/nope"):
        read_laser_log(bag, scan_topic="/nope")
    with pytest.raises(BagError, match="beam layout changed"):
        read_laser_log(_write(tmp_path / "d.bag", change_layout=True))


def test_missing_mount_warns_and_uses_the_base_origin(tmp_path, caplog):
    log = read_laser_log(_write(tmp_path / "e.bag", mount=False))
    assert log.base_to_sensor == (0.0, 0.0, 0.0)
    assert "no base_link -> laser transform" in caplog.text
    assert math.isclose(log.range_max, 10.0)
