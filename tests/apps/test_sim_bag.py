"""Simulator run folder -> bag; sim -> bag -> `depthnav scan` -> bag equals direct conversion."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from depthnav.apps.sim_bag import run_folder_to_bag
from depthnav.cli.main import main
from depthnav.core.errors import InputError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.io.bags import BagReader
from depthnav.io.camera_info import load_camera_info_yaml, save_camera_info_yaml
from depthnav.io.depth_image import read_depth_file, write_depth_png
from depthnav.io.ros.messages import camera_from_info, decode_image, quaternion_from_matrix
from depthnav.perception.scan import DepthToScan, ScanConfig

CAM = CameraModel(32, 24, 28.0, 28.0, 15.5, 11.5)
MOUNT = SensorMount.from_degrees(1.0, 25.0)
T0 = 1_700_000_000_000_000_000


def _csv(path: Path, header, rows) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def _hand_run(run: Path, n_depth: int = 4) -> Path:
    """A run folder as docs/sim.md describes it, built by hand."""
    from depthnav.geometry.rays import floor_rays

    (run / "depth").mkdir(parents=True)
    rays = floor_rays(CAM, MOUNT)
    rows = []
    for i in range(n_depth):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.minimum(np.where(rays[..., 2] < 0, 1.0 / -rays[..., 2], np.inf),
                           np.where(rays[..., 0] > 0, (1.5 + 0.1 * i) / rays[..., 0], np.inf))
        write_depth_png(run / f"depth/{i:06d}.png",
                        np.where(np.isfinite(t), np.rint(t * 1000), 0).astype(np.uint16))
        rows.append((i, T0 + i * 33_333_333, f"depth/{i:06d}.png"))
    _csv(run / "depth.csv", ("index", "stamp_ns", "file"), rows)
    st = [T0 + k * 10_000_000 for k in range(11)]
    _csv(run / "odom.csv", ("stamp_ns", "left_ticks", "right_ticks", "x", "y", "yaw", "v", "w"),
         [(s, k, k, 0.01 * k, 0.0, 0.02 * k, 1.0, 2.0) for k, s in enumerate(st)])
    _csv(run / "imu.csv", ("stamp_ns", "gyro_z", "acc_x", "acc_y", "acc_z"),
         [(s, 0.5, 0.1, 0.0, 9.81) for s in st[1:]])
    _csv(run / "ground_truth.csv", ("stamp_ns", "x", "y", "yaw", "v", "w"),
         [(s, 0.011 * k, 0.001, 0.021 * k, 1.1, 2.1) for k, s in enumerate(st)])
    _csv(run / "cmd_vel.csv", ("stamp_ns", "v", "w"), [(s, 1.0, 2.0) for s in st[1:]])
    _csv(run / "collisions.csv", ("stamp_ns", "object", "part", "x", "y", "yaw"), [])
    np.savez(run / "laser.npz", stamps_ns=np.array(st[::5], np.int64),
             ranges=np.full((3, 5), 2.0, np.float32), angle_min=-1.0, angle_max=1.0,
             angle_increment=0.5, time_increment=0.0, scan_time=0.1, range_min=0.02,
             range_max=4.0, frame_id=np.array("laser"))
    save_camera_info_yaml(CAM, run / "camera_info.yaml")
    q = quaternion_from_matrix(MOUNT.rotation_floor_from_optical())
    meta = {
        "format": "depthnav-sim-run", "version": 1, "start_stamp_ns": T0,
        "frames": {"map": "map", "odom": "odom", "base": "base_link",
                   "camera": "camera_depth_optical_frame", "laser": "laser", "imu": "imu_link"},
        "camera": {"frame_id": "camera_depth_optical_frame", "rate_hz": 30.0,
                   "depth_scale": 1000.0, "count": n_depth,
                   "T_base_optical": {"translation": [0.1, 0.0, 1.0], "rotation_xyzw": list(q)}},
        "laser": {"frame_id": "laser",
                  "T_base_laser": {"translation": [0.2, 0.0, 0.25],
                                   "rotation_xyzw": [0, 0, 0, 1]}},
    }
    (run / "meta.yaml").write_text(yaml.safe_dump(meta))
    return run


def _read(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with BagReader(path) as r:
        for c, t, raw, i in r.messages():
            out.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype, c.topic, i)))
    return out


@pytest.mark.parametrize("name", ["run.bag", "run.mcap"])
def test_run_folder_to_bag_topics_and_values(tmp_path, name):
    run = _hand_run(tmp_path / "run")
    counts = run_folder_to_bag(run, tmp_path / name)
    assert counts == {"/tf_static": 1, "/camera/depth/image_raw": 4,
                      "/camera/depth/camera_info": 4, "/odom": 11, "/tf": 11,
                      "/ground_truth/odom": 11, "/imu": 10, "/cmd_vel": 10, "/scan": 3}
    b = _read(tmp_path / name)
    stamps = [t for t, _ in b["/camera/depth/image_raw"]]
    assert stamps == [T0 + i * 33_333_333 for i in range(4)]
    img, enc = decode_image(b["/camera/depth/image_raw"][2][1])
    np.testing.assert_array_equal(img, read_depth_file(run / "depth/000002.png"))
    assert camera_from_info(b["/camera/depth/camera_info"][0][1]) == CAM
    odom = b["/odom"][5][1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    assert odom.pose.pose.position.x == pytest.approx(0.05)
    assert 2 * math.atan2(odom.pose.pose.orientation.z, odom.pose.pose.orientation.w) == \
        pytest.approx(0.1)
    assert (odom.twist.twist.linear.x, odom.twist.twist.angular.z) == (1.0, 2.0)
    gt = b["/ground_truth/odom"][10][1]
    assert gt.header.frame_id == "map" and gt.pose.pose.position.x == pytest.approx(0.11)
    imu = b["/imu"][0][1]
    assert imu.angular_velocity.z == 0.5 and imu.linear_acceleration.z == 9.81
    assert imu.orientation_covariance[0] == -1.0
    scan = b["/scan"][1][1]
    assert scan.header.frame_id == "laser" and list(scan.ranges) == [2.0] * 5
    tf = {(x.header.frame_id, x.child_frame_id): x.transform
          for x in b["/tf_static"][0][1].transforms}
    assert set(tf) == {("base_link", "camera_depth_optical_frame"), ("base_link", "laser"),
                       ("base_link", "imu_link")}
    assert tf[("base_link", "laser")].translation.z == 0.25
    dyn = b["/tf"][3][1].transforms[0]
    assert (dyn.header.frame_id, dyn.child_frame_id) == ("odom", "base_link")
    assert dyn.transform.translation.x == pytest.approx(0.03)


def test_run_folder_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="not a simulator run folder"):
        run_folder_to_bag(tmp_path / "empty", tmp_path / "x.bag")
    run = _hand_run(tmp_path / "run")
    with pytest.raises(InputError, match="would overwrite or sit inside the run"):
        run_folder_to_bag(run, run / "x.bag")
    run_folder_to_bag(run, tmp_path / "x.bag")
    with pytest.raises(InputError, match="exists; use --force"):
        run_folder_to_bag(run, tmp_path / "x.bag")
    (run / "meta.yaml").write_text("format: something-else\n")
    with pytest.raises(InputError, match="expected 'depthnav-sim-run'"):
        run_folder_to_bag(run, tmp_path / "y.bag", force=True)


def test_hand_run_bag_convert_read_back_equals_direct(tmp_path, capsys):
    run = _hand_run(tmp_path / "run")
    run_folder_to_bag(run, tmp_path / "run.db3")
    rc = main(["scan", str(tmp_path / "run.db3"), "-o", str(tmp_path / "scans.bag"),
               "--height", "1.0", "--tilt", "25", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    got = _read(tmp_path / "scans.bag")["/scan_depth"]
    conv = DepthToScan(CAM, ScanConfig(), MOUNT)
    for i, (t, msg) in enumerate(got):
        ref = conv.convert(read_depth_file(run / f"depth/{i:06d}.png"))
        np.testing.assert_array_equal(msg.ranges, ref.ranges)
        assert t == T0 + i * 33_333_333
    assert len(got) == 4 and np.isfinite(got[0][1].ranges).sum() > 10


def test_simulator_run_to_bag_to_scans_round_trip(tmp_path, capsys):
    sim_scene = pytest.importorskip("depthnav.sim.scene", reason="simulator not installed")
    from depthnav.sim.recorder import DriveConfig, TeleopScript, record_run
    from depthnav.sim.robots import robot_preset

    robot = robot_preset("remedi")
    summary = record_run(sim_scene.load_scene("table_room"), robot,
                         TeleopScript(((0.2, 0.0, 0.2),)), tmp_path / "run",
                         DriveConfig(seed=3))
    run_folder_to_bag(tmp_path / "run", tmp_path / "run.bag")
    mount = robot.camera.mount
    rc = main(["scan", str(tmp_path / "run.bag"), "-o", str(tmp_path / "scans.mcap"),
               "--height", repr(mount.height_m), "--tilt", repr(mount.tilt_deg), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    got = _read(tmp_path / "scans.mcap")["/scan_depth"]
    assert len(got) == summary.depth_frames > 3
    cam = load_camera_info_yaml(tmp_path / "run" / "camera_info.yaml")
    conv = DepthToScan(cam, ScanConfig(), SensorMount.from_degrees(mount.height_m,
                                                                   mount.tilt_deg))
    with (tmp_path / "run" / "depth.csv").open() as f:
        rows = list(csv.DictReader(f))
    for (t, msg), row in zip(got, rows, strict=True):
        ref = conv.convert(read_depth_file(tmp_path / "run" / row["file"]))
        np.testing.assert_array_equal(msg.ranges, ref.ranges)
        assert t == int(row["stamp_ns"])
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == int(row["stamp_ns"])


def test_run_folder_is_also_a_depth_source_equal_to_its_bag(tmp_path):
    from depthnav.apps.convert import convert_source
    from depthnav.io.sources import open_depth_source

    run = _hand_run(tmp_path / "run")
    with open_depth_source(run) as src:
        frames = list(src)
        assert "simulator run" in src.describe()
    assert [f.stamp_ns for f in frames] == [T0 + i * 33_333_333 for i in range(4)]
    assert all(f.camera == CAM and f.depth_scale == 1000.0 for f in frames)
    convert_source(run, tmp_path / "direct.mcap", scan_config=ScanConfig(), mount=MOUNT,
                   progress=False)
    run_folder_to_bag(run, tmp_path / "run.bag")
    convert_source(tmp_path / "run.bag", tmp_path / "via_bag.mcap", scan_config=ScanConfig(),
                   mount=MOUNT, progress=False)
    a = _read(tmp_path / "direct.mcap")["/scan_depth"]
    b = _read(tmp_path / "via_bag.mcap")["/scan_depth"]
    assert [t for t, _ in a] == [t for t, _ in b]
    for (_, ma), (_, mb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ma.ranges, mb.ranges)
        assert ma.header.stamp == mb.header.stamp


def test_converted_depth_scan_goes_to_scan2(tmp_path):
    run = _hand_run(tmp_path / "run")
    st = [T0 + i * 33_333_333 for i in range(4)]
    np.savez(run / "depth_scan.npz", stamps_ns=np.array(st[::2], np.int64),
             ranges=np.array([[1.5, np.inf, np.nan], [1.25, 2.0, np.inf]], np.float32),
             angle_min=-0.1, angle_max=0.1, angle_increment=0.1, time_increment=0.0,
             scan_time=1 / 30, range_min=0.4, range_max=5.0,
             frame_id=np.array("camera_depth_frame"))
    counts = run_folder_to_bag(run, tmp_path / "run.mcap")
    assert counts["/scan2"] == 2 and counts["/scan"] == 3
    b = _read(tmp_path / "run.mcap")
    t, msg = b["/scan2"][1]
    assert t == st[2] and msg.header.frame_id == "camera_depth_frame"
    assert list(msg.ranges[:2]) == [1.25, 2.0] and math.isinf(msg.ranges[2])
