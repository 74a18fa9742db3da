"""``depthnav calibrate`` / ``depthnav cliff`` / ``depthnav bench calibrate`` end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from depthnav import CameraModel, SensorMount
from depthnav.cli.main import main
from depthnav.geometry.rays import floor_rays
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.depth_image import write_depth_png
from depthnav.io.params import load_mount_yaml
from depthnav.perception.floor_calibration import depth_sigma_m
from tests._helpers.render import render_m, to_u16

CAM = CameraModel(320, 240, 285.15, 285.15, 159.5, 119.5)
TRUE = SensorMount.from_degrees(0.7, 22.0, -1.5)


@pytest.fixture()
def frame_files(tmp_path):
    rng = np.random.default_rng(0)
    z = np.nan_to_num(render_m(CAM, TRUE), nan=0.0)
    paths = []
    for i in range(4):
        noisy = np.where(z > 0, z + depth_sigma_m(z) * rng.standard_normal(z.shape), np.nan)
        p = tmp_path / f"f{i}.png"
        write_depth_png(p, to_u16(noisy))
        paths.append(str(p))
    cam = tmp_path / "cam.yaml"
    save_camera_info_yaml(CAM, cam)
    return paths, str(cam)


def test_single_frame_writes_a_mount_file_scan_can_read(frame_files, tmp_path, capsys):
    paths, cam = frame_files
    out = tmp_path / "mount.yaml"
    dbg = tmp_path / "dbg.png"
    rc = main(["calibrate", paths[0], "--camera-info", cam, "--height-range", "0.3", "1.6",
               "--tilt-range", "0", "60", "--out", str(out), "--debug-image", str(dbg)])
    text = capsys.readouterr().out
    assert rc == 0 and "status ok" in text and "+-" in text
    m = load_mount_yaml(out)
    assert m.height_m == pytest.approx(0.7, abs=0.003)
    assert m.tilt_deg == pytest.approx(22.0, abs=0.2)
    assert m.roll_deg == pytest.approx(-1.5, abs=0.2)
    doc = yaml.safe_load(out.read_text())
    assert set(doc) == {"sensor_mount_height", "sensor_tilt_angle", "sensor_roll_angle",
                        "sensor_mount_height_std", "sensor_tilt_angle_std",
                        "sensor_roll_angle_std"}
    assert 0 < doc["sensor_mount_height_std"] < 0.01
    from PIL import Image

    with Image.open(dbg) as im:
        assert im.size == (320, 240) and im.mode == "RGB"
        rgb = np.array(im)
    green = (rgb[..., 1] > rgb[..., 0] + 40) & (rgb[..., 1] > rgb[..., 2] + 40)
    assert green[150:].mean() > 0.3  # inliers drawn on the floor rows


def test_stream_runs_the_tracker_and_lists_unusable_frames(frame_files, tmp_path, capsys):
    paths, cam = frame_files
    blank = tmp_path / "blank.png"
    write_depth_png(blank, np.zeros(CAM.shape, np.uint16))
    out = tmp_path / "m.yaml"
    plot = tmp_path / "plot.png"
    rc = main(["calibrate", *paths[:2], str(blank), *paths[2:], "--camera-info", cam,
               "--out", str(out), "--plot", str(plot), "--median"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "frames: 5, used 4" in text and "blank.png: too_few_floor_points" in text
    assert load_mount_yaml(out).height_m == pytest.approx(0.7, abs=0.003)
    assert plot.stat().st_size > 1000


def test_unusable_frame_exits_1_and_writes_nothing(tmp_path, capsys):
    cam = tmp_path / "cam.yaml"
    save_camera_info_yaml(CAM, cam)
    blank = tmp_path / "blank.png"
    write_depth_png(blank, np.zeros(CAM.shape, np.uint16))
    out = tmp_path / "m.yaml"
    rc = main(["calibrate", str(blank), "--camera-info", str(cam), "--out", str(out)])
    assert rc == 1 and not out.exists()
    assert "too_few_floor_points" in capsys.readouterr().out


def test_user_errors_are_one_line(tmp_path, capsys, frame_files):
    paths, cam = frame_files
    assert main(["calibrate", paths[0]]) == 2
    assert "--camera-info is needed" in capsys.readouterr().err
    assert main(["calibrate", paths[0], "--camera-info", cam, "--rough", "0.7", "20",
                 "--height-range", "0.3", "1"]) == 2
    assert "either --rough" in capsys.readouterr().err
    exists = tmp_path / "exists.yaml"
    exists.write_text("x: 1\n")
    assert main(["calibrate", paths[0], "--camera-info", cam, "--out", str(exists)]) == 2
    assert "--force" in capsys.readouterr().err


def test_rough_prior_and_params_file(frame_files, tmp_path, capsys):
    paths, cam = frame_files
    params = tmp_path / "dsp.yaml"
    params.write_text("depth_sensor_pose:\n  ros__parameters:\n    mount_height_min: 0.5\n"
                      "    mount_height_max: 1.0\n    tilt_angle_min: 10.0\n"
                      "    tilt_angle_max: 40.0\n    rate: 2.0\n")
    assert main(["calibrate", paths[0], "--camera-info", cam, "--params", str(params)]) == 0
    captured = capsys.readouterr()
    assert "status ok" in captured.out and "rate has no effect" in captured.err
    assert main(["calibrate", paths[0], "--camera-info", cam, "--rough", "0.7", "22"]) == 0
    assert main(["calibrate", paths[0], "--camera-info", cam, "--rough", "1.5", "22"]) == 1


def test_calibrate_the_real_tum_frame(shared_data, tmp_path, capsys):
    cam = tmp_path / "tum.yaml"
    save_camera_info_yaml(CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5), cam)
    out = tmp_path / "mount.yaml"
    rc = main(["calibrate", str(shared_data / "depth" / "tum" / "TUM_depth.png"),
               "--camera-info", str(cam), "--depth-scale", "5000", "--height-range", "0.3",
               "2.0", "--tilt-range", "0", "60", "--out", str(out)])
    assert rc == 0, capsys.readouterr()
    m = load_mount_yaml(out)
    assert 1.6 <= m.height_m <= 1.85 and 24.0 <= m.tilt_deg <= 31.0


def test_cliff_cli_writes_points_and_scan(tmp_path, capsys):
    mount = SensorMount.from_degrees(0.5, 30.0)
    rays = floor_rays(CAM, mount)
    z_floor = np.where(rays[..., 2] < 0, 0.5 / -rays[..., 2], np.nan)
    depth = np.where(z_floor * rays[..., 0] > 1.3, 0.75 / -rays[..., 2], z_floor)
    frame = tmp_path / "drop.png"
    write_depth_png(frame, to_u16(depth))
    cam = tmp_path / "cam.yaml"
    save_camera_info_yaml(CAM, cam)
    csv_out, json_out, scan_out = tmp_path / "c.csv", tmp_path / "c.json", tmp_path / "s.json"
    rc = main(["cliff", str(frame), "--camera-info", str(cam), "--height", "0.5", "--tilt",
               "30", "-o", str(csv_out), "--scan-out", str(scan_out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "nearest cliff edge 1.3" in text
    pts = np.loadtxt(csv_out, delimiter=",", skiprows=2)
    assert pts.shape[1] == 5 and pts[:, 0].min() == pytest.approx(1.3, abs=0.02)
    assert main(["cliff", str(frame), "--camera-info", str(cam), "--height", "0.5", "--tilt",
                 "30", "-o", str(json_out)]) == 0
    doc = json.loads(json_out.read_text())
    assert doc["count"] == len(pts) and doc["nearest_m"] == pytest.approx(1.3, abs=0.02)
    scan = json.loads(scan_out.read_text())
    assert "ranges" in scan
    assert main(["cliff", str(frame), "--camera-info", str(cam)]) == 2
    assert "mount is needed" in capsys.readouterr().err


def test_bench_calibrate_quick_prints_the_table(capsys, monkeypatch):
    import depthnav.bench.calibrate as bc

    real = bc.run_sweep

    def tiny(**kw):
        kw.update(heights=(0.75,), tilts=(20.0,), rolls=(0.0,))
        return real(**kw)

    monkeypatch.setattr(bc, "run_sweep", tiny)
    assert main(["bench", "calibrate", "--quick", "--no-open3d"]) == 0
    text = capsys.readouterr().out
    assert "| 0.75 | 3 (3) | 3 |" in text
    assert "> 2 deg): 0 (target 0)" in text and "numpy" in text
    assert math.isfinite(float(text.split("calls): median ")[1].split(" ms")[0]))


def test_a_ros_bag_is_calibrated_with_its_own_camera_info(tmp_path, capsys):
    pytest.importorskip("rosbags", reason="rosbags (the 'ros' extra) is needed to write a bag")
    from depthnav.io.bags import BagWriter

    rng = np.random.default_rng(3)
    z = np.nan_to_num(render_m(CAM, TRUE), nan=0.0)
    bag = tmp_path / "run.bag"
    t0 = 1_700_000_000_000_000_000
    with BagWriter(bag) as w:
        f = w.factory
        w.write_msg("/cam/depth/camera_info", "sensor_msgs/msg/CameraInfo",
                    f.camera_info(CAM, t0, "opt"), t0)
        for i in range(3):
            t = t0 + (i + 1) * 33_333_333
            noisy = np.where(z > 0, z + depth_sigma_m(z) * rng.standard_normal(z.shape), np.nan)
            w.write_msg("/cam/depth/image_raw", "sensor_msgs/msg/Image",
                        f.image(to_u16(noisy), "16UC1", t, "opt"), t)
    out = tmp_path / "m.yaml"
    assert main(["calibrate", str(bag), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "frames: 3, used 3" in text
    m = load_mount_yaml(out)
    assert m.height_m == pytest.approx(0.7, abs=0.003)
    assert m.tilt_deg == pytest.approx(22.0, abs=0.2)
