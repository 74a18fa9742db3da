"""``depthnav localize`` on small ROS 1 / ROS 2 bags written here (room loop, analytic
scans, drifting odometry, an unbiased gyro); CLI errors exit 2 and write nothing."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from depthnav.cli.main import main
from depthnav.geometry.se2 import between, compose, quaternion_from_yaw, wrap_angle
from depthnav.io.trajectory import read_tum

sys.path.insert(0, str(Path(__file__).parent))
from _maps import room_grid, room_scan  # noqa: E402

pytest.importorskip("rosbags")

DT = 0.1
N = 200


def _truth():
    t = np.arange(N) * DT
    a = np.linspace(0, 2 * math.pi, N)
    return t, np.column_stack([4 + 2.5 * np.cos(a), 2.5 + 1.6 * np.sin(a), a + math.pi / 2])


def _odom(truth):
    rel = between(truth[:-1], truth[1:])
    rel[:, :2] *= 1.03
    rel[:, 2] += 0.004
    out = [np.zeros(3)]
    for r in rel:
        out.append(compose(out[-1], r))
    return np.array(out), rel


def _write_bag(path: Path) -> None:
    from depthnav.io.bags import BagWriter

    t, truth = _truth()
    odom, rel = _odom(truth)
    with BagWriter(path) as w:
        f = w.factory
        t0 = 1_000_000_000
        w.write_msg("/tf_static", "tf2_msgs/msg/TFMessage", f.tf_message(
            [f.transform("base_link", "laser", (0.0, 0.0, 0.3), (0, 0, 0, 1), t0)]), t0,
            latched=True)
        for i in range(N):
            ns = t0 + int(round(t[i] * 1e9))
            v = rel[i - 1] / DT if i else np.zeros(3)
            w.write_msg("/odom", "nav_msgs/msg/Odometry", f.odometry(
                (odom[i, 0], odom[i, 1], 0.0), quaternion_from_yaw(odom[i, 2]),
                (v[0], 0, 0), (0, 0, v[2]), ns, "odom", "base_link",
                twist_cov=np.diag([1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-2]).ravel()), ns)
            true_w = (truth[i, 2] - truth[i - 1, 2]) / DT if i else 0.0
            imu = f.imu((0, 0, 0, 1), (0, 0, true_w), (0, 0, 9.80665), ns, "imu",
                        orientation_known=False)
            imu.angular_velocity_covariance = np.diag([1e-6, 1e-6, 1e-6]).ravel()
            w.write_msg("/imu/data", "sensor_msgs/msg/Imu", imu, ns)
            if i % 2 == 0:
                scan = room_scan(truth[i], 121, range_max=10.0)
                scan.frame_id = "laser"
                w.write_msg("/scan", "sensor_msgs/msg/LaserScan", f.laser_scan(scan, ns), ns)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    from depthnav.io.map_server import save_map

    d = tmp_path_factory.mktemp("bags")
    _write_bag(d / "run.bag")
    _write_bag(d / "run2.mcap")
    save_map(room_grid(), d / "room.yaml")
    return d


def _err(traj, t0=1.0):
    t, truth = _truth()
    p = traj.poses_2d()
    k = np.round((traj.stamps_s - t0) / DT).astype(int)
    ok = (k >= 0) & (k < N)
    return np.hypot(*(p[ok, :2] - truth[k[ok], :2]).T), wrap_angle(p[ok, 2] - truth[k[ok], 2])


@pytest.mark.parametrize("bag", ["run.bag", "run2.mcap"])
def test_amcl_on_bag(bags, tmp_path, bag, capsys):
    out = tmp_path / "amcl.tum"
    rc = main(["localize", str(bags / bag), "--filter", "amcl", "--map",
               str(bags / "room.yaml"), "--initial-pose", "6.5", "2.5", "90", "-o", str(out),
               "--no-progress"])
    assert rc == 0
    traj = read_tum(out)
    assert len(traj) == N // 2
    e, h = _err(traj)
    assert e.mean() < 0.15 and np.abs(h).mean() < math.radians(3)
    assert "/scan" in capsys.readouterr().out


def test_odom_ukf_madgwick_on_bag(bags, tmp_path):
    for f in ("odom", "ukf", "ekf", "madgwick"):
        out = tmp_path / f"{f}.tum"
        assert main(["localize", str(bags / "run.bag"), "--filter", f, "-o", str(out),
                     "--no-progress"]) == 0
    _, truth = _truth()
    odom = read_tum(tmp_path / "odom.tum").poses_2d()
    np.testing.assert_allclose(odom, _odom(truth)[0], atol=1e-6)
    # the UKF trusts the unbiased gyro (variance 1e-6) over the odometry yaw rate: its
    # heading drifts less than the odometry's (0.004 rad per step)
    ukf = read_tum(tmp_path / "ukf.tum")
    assert len(ukf) >= 0.95 * (N - 1) * DT * 30
    yaw_err_odom = abs(float(wrap_angle(odom[-1, 2] - (truth[-1, 2] - truth[0, 2]))))
    yaw_err_ukf = abs(float(wrap_angle(ukf.poses_2d()[-1, 2] - (truth[-1, 2] - truth[0, 2]))))
    assert yaw_err_odom > 0.7 and yaw_err_ukf < 0.1
    mg = read_tum(tmp_path / "madgwick.tum")
    assert abs(float(wrap_angle(mg.poses_2d()[-1, 2] - (truth[-2, 2] - truth[0, 2])))) < 0.05


def test_errors_exit_2_and_write_nothing(bags, tmp_path, capsys):
    out = tmp_path / "o.tum"
    garbage = tmp_path / "junk.bag"
    garbage.write_bytes(os.urandom(2000))
    fifo = tmp_path / "pipe.bag"
    os.mkfifo(fifo)
    cases = [
        [str(garbage), "--filter", "odom"],
        [str(fifo), "--filter", "odom"],
        [str(bags / "run.bag"), "--filter", "odom", "--odom-topic", "/nope"],
        [str(bags / "run.bag"), "--filter", "amcl"],  # no map
        [str(bags / "run.bag"), "--filter", "ukf", "--params", str(garbage)],
    ]
    for args in cases:
        capsys.readouterr()
        assert main(["localize", *args, "-o", str(out), "--no-progress"]) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0], (args, err)
        assert not out.exists()
    out.write_text("keep\n")
    assert main(["localize", str(bags / "run.bag"), "--filter", "odom", "-o", str(out)]) == 2
    assert out.read_text() == "keep\n"


def test_amcl_to_bag_with_tf(bags, tmp_path):
    from depthnav.geometry.se2 import compose, yaw_from_quaternion
    from depthnav.io.ros.reader import BagReader

    out = tmp_path / "amcl_out.mcap"
    assert main(["localize", str(bags / "run.bag"), "--filter", "amcl", "--map",
                 str(bags / "room.yaml"), "--initial-pose", "6.5", "2.5", "90", "-o", str(out),
                 "--no-progress"]) == 0
    with BagReader(out) as r:
        assert {t: i.count for t, i in r.topics.items()} == {
            "/localization/odometry": N // 2, "/localization/pose": N // 2, "/tf": N // 2}
        msgs = {}
        for conn, _, raw, _i in r.messages():
            msgs.setdefault(conn.topic, []).append(r.deserialize(raw, conn.msgtype))
    # map -> odom composed with the odometry gives the published pose (REP 105)
    _, truth = _truth()
    odom = _odom(truth)[0]
    tf = msgs["/tf"][-1].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("map", "odom")
    rot = tf.transform.rotation
    t_mo = np.array([tf.transform.translation.x, tf.transform.translation.y,
                     float(yaw_from_quaternion([rot.x, rot.y, rot.z, rot.w]))])
    pose = msgs["/localization/odometry"][-1].pose.pose
    k = N - 2  # the last scan
    np.testing.assert_allclose(compose(t_mo, odom[k])[:2], [pose.position.x, pose.position.y],
                               atol=1e-6)
    assert msgs["/localization/pose"][-1].pose.covariance[0] > 0
