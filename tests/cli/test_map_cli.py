"""depthnav map / evaluate: end to end on a small synthetic bag, user errors, real aces slice."""

import math
import os
from pathlib import Path

import numpy as np
import pytest

from depthnav.cli.main import main
from depthnav.core.laserscan import LaserScan
from depthnav.io.trajectory import read_tum

from ..mapping._synthetic import cast, loop_path, loop_world

T0_NS = 1_600_000_000_000_000_000


def _write_bag(path: Path, n: int = 70) -> np.ndarray:
    from depthnav.geometry.se2 import quaternion_from_yaw
    from depthnav.io.ros.messages import MessageFactory
    from depthnav.io.ros.writer import BagWriter

    truth = loop_path(n, laps=0.3)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 181)
    segs = loop_world()
    f = MessageFactory(1)
    with BagWriter(path) as w:
        for k, p in enumerate(truth):
            t = T0_NS + k * 200_000_000
            r = cast(segs, p, angles, 12.0)
            r[~np.isfinite(r)] = 12.0  # a SICK reports range_max for "no return"
            scan = LaserScan(angles[0], angles[-1], angles[1] - angles[0], 0.1, 12.0, r,
                             frame_id="laser", stamp=t)
            w.write_msg("/scan", "sensor_msgs/msg/LaserScan", f.laser_scan(scan), t)
            q = quaternion_from_yaw(p[2])
            w.write_msg("/odom", "nav_msgs/msg/Odometry",
                        f.odometry([p[0], p[1], 0.0], q, [0, 0, 0], [0, 0, 0], t, "odom",
                                   "base_link"), t)
    return truth


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("bag")
    truth = _write_bag(d / "loop.bag")
    return d / "loop.bag", truth


def test_map_writes_map_trajectory_and_picture(small_bag, tmp_path, capsys):
    bag, truth = small_bag
    out = tmp_path / "m.yaml"
    tum = tmp_path / "est.tum"
    assert main(["map", str(bag), "-o", str(out), "--trajectory", str(tum), "--quiet"]) == 0
    assert out.is_file() and out.with_suffix(".pgm").is_file() and out.with_suffix(".png").is_file()
    traj = read_tum(tum)
    assert len(traj) == len(truth)
    np.testing.assert_allclose(traj.stamps_s, T0_NS * 1e-9 + 0.2 * np.arange(len(truth)))
    err = np.hypot(*(traj.poses_2d()[:, :2] - truth[:, :2]).T)
    assert err.max() < 0.05
    from depthnav.io.map_server import load_map

    g = load_map(out)
    # the outer wall x = 8 is mapped as occupied near y = 0 (the robot starts at (6, 0))
    v = g.value_at(np.array([7.99, 8.01]), np.array([0.0, 0.0]))
    assert (v == 100).any()
    assert "70 scans" in capsys.readouterr().out


def _assert_user_error(capsys, argv, match):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0], err


def test_garbage_bag_fifo_and_existing_output(tmp_path, capsys, small_bag):
    garbage = tmp_path / "junk.bag"
    garbage.write_bytes(os.urandom(4096))
    out = tmp_path / "m.yaml"
    _assert_user_error(capsys, ["map", str(garbage), "-o", str(out), "--quiet"], "junk.bag")
    fifo = tmp_path / "pipe.bag"
    os.mkfifo(fifo)
    _assert_user_error(capsys, ["map", str(fifo), "-o", str(out), "--quiet"],
                       "not a regular file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.bag", "pipe.bag"]
    out.write_text("keep")
    _assert_user_error(capsys, ["map", str(small_bag[0]), "-o", str(out), "--quiet"],
                       "exists; use --force")
    assert out.read_text() == "keep" and not out.with_suffix(".pgm").exists()
    _assert_user_error(capsys, ["map", str(small_bag[0]), "-o", str(tmp_path / "m.pgm")],
                       ".yaml")
    _assert_user_error(capsys, ["map", str(small_bag[0]), "-o", str(tmp_path / "x.yaml"),
                                "--scan-topic", "/nope", "--quiet"], "/nope")


def test_evaluate_prints_the_relations_metric(tmp_path, capsys):
    tum = tmp_path / "e.tum"
    tum.write_text("0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 1 1 0 0 0 0.7071067811865476 "
                   "0.7071067811865476\n")
    rel = tmp_path / "r.relations"
    rel.write_text(f"0 1 1 0 0 0 0 0\n1 2 0 1.1 0 0 0 {math.pi / 2 + 0.1}\n")
    assert main(["evaluate", str(tum), "--relations", str(rel)]) == 0
    out = capsys.readouterr().out
    assert "0.0500 +- 0.0500 m" in out and "2.8648 +- 2.8648 deg" in out
    ref = tmp_path / "ref.tum"
    ref.write_text("0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 1 1.2 0 0 0 0.7071067811865476 "
                   "0.7071067811865476\n")
    png = tmp_path / "e.png"
    assert main(["evaluate", str(tum), "--reference", str(ref), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "APE translation [m] (3 poses): rmse 0.1155" in out and png.is_file()
    _assert_user_error(capsys, ["evaluate", str(tum), "--reference", str(ref), "--plot",
                                str(png)], "exists")


def test_map_on_a_slice_of_the_aces_log(shared_data):
    from depthnav.apps.mapping import map_log
    from depthnav.geometry.trajectory_metrics import relations_error
    from depthnav.io.trajectory import read_relations
    from depthnav.mapping.slam import SlamConfig

    d = shared_data / "slam" / "freiburg"
    if not (d / "aces.orig.bag").is_file():
        pytest.skip(f"aces log not found in {d}")
    run = map_log(d / "aces.orig.bag", SlamConfig(), first_scans=800)
    rel = read_relations(d / "aces.relations")
    e = relations_error(run.slam.stamps_s, run.slam.poses, rel.stamp1_s, rel.stamp2_s,
                        rel.poses_2d(), 0.001)
    assert e.used > 50
    # the targets (0.05 m, 1 deg) on the relations inside the slice
    assert e.trans_mean_m < 0.05 and e.rot_mean_deg < 1.0
    assert run.slam.loop_closures >= 1


def test_params_file_errors_are_one_line(tmp_path, capsys, small_bag):
    bad = tmp_path / "slam.yaml"
    bad.write_text("slam_toolbox:\n  ros__parameters:\n    scan_buffer_size: 2.5\n")
    _assert_user_error(capsys, ["map", str(small_bag[0]), "-o", str(tmp_path / "m.yaml"),
                                "--params", str(bad), "--quiet"], "scan_buffer_size")
    bad.write_text("slam_toolbox:\n  ros__parameters:\n    resolution: -0.05\n")
    _assert_user_error(capsys, ["map", str(small_bag[0]), "-o", str(tmp_path / "m.yaml"),
                                "--params", str(bad), "--quiet"], "resolution")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slam.yaml"]
