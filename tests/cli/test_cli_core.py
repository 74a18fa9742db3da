"""CLI: scan / mount / help, with exit codes and one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from depthnav import CameraModel, SensorMount
from depthnav.cli.main import main
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.depth_image import write_depth_png
from tests._helpers.render import render_m, to_u16

CAM = CameraModel.kinect_v1()


@pytest.fixture()
def frame(tmp_path):
    mount = SensorMount.from_degrees(1.25, 30)
    box = (1.8, 2.0, -0.3, 0.3, 0.0, 0.5)
    write_depth_png(tmp_path / "f.png", to_u16(render_m(CAM, mount, [box])))
    save_camera_info_yaml(CAM, tmp_path / "cam.yaml")
    return tmp_path


def test_scan_single_frame_outputs(frame, capsys):
    rc = main(["scan", str(frame / "f.png"), "--camera-info", str(frame / "cam.yaml"),
               "--height", "1.25", "--tilt", "30", "-o", str(frame / "s.json"),
               "--debug-image", str(frame / "dbg.png"), "--plot", str(frame / "top.png")])
    assert rc == 0
    out = capsys.readouterr().out
    assert "nearest 1.80" in out
    d = json.loads((frame / "s.json").read_text())
    fin = [r for r in d["ranges"] if isinstance(r, float)]
    assert min(fin) == pytest.approx(1.8, abs=0.01)
    from PIL import Image

    with Image.open(frame / "dbg.png") as im:
        assert im.size == (640, 480) and im.mode == "RGB"
        px = np.array(im)
    assert (px == (230, 0, 0)).all(axis=-1).sum() > 50  # chosen pixels marked
    assert (frame / "top.png").stat().st_size > 1000


def test_scan_params_file_and_column(frame, capsys):
    (frame / "p.yaml").write_text("laserscan_kinect:\n  ros__parameters:\n"
                                  "    sensor_mount_height: 1.25\n    sensor_tilt_angle: 30.0\n"
                                  "    range_max: 4.0\n    depth_img_row_step: 2\n")
    rc = main(["scan", str(frame / "f.png"), "--camera-info", str(frame / "cam.yaml"),
               "--params", str(frame / "p.yaml"), "--projection", "column",
               "-o", str(frame / "s.csv")])
    assert rc == 0
    lines = (frame / "s.csv").read_text().splitlines()
    assert "# range_max: 4.0" in lines
    assert sum(1 for ln in lines if ln and ln[0].isdigit()) == 640  # one bin per column


@pytest.mark.parametrize("extra, match", [
    (["--tilt", "95"], "90 deg"),
    (["--range-min", "3", "--range-max", "2"], "range_min"),
    (["--scan-height", "500"], "scan_height"),
    (["--encoding", "32FC1"], "needs dtype"),
])
def test_scan_user_errors_exit_2_nothing_written(frame, capsys, extra, match):
    argv = ["scan", str(frame / "f.png"), "--camera-info", str(frame / "cam.yaml"),
            "--height", "1.25", "--tilt", "30", "-o", str(frame / "s.json"), *extra]
    # later flags win in argparse, so --tilt 95 overrides
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert match in err and err.count("\n") == 1
    assert not (frame / "s.json").exists()


def test_scan_size_mismatch_and_missing_file(frame, capsys):
    small = CameraModel(320, 240, 285.0, 285.0, 159.5, 119.5)
    save_camera_info_yaml(small, frame / "small.yaml")
    rc = main(["scan", str(frame / "f.png"), "--camera-info", str(frame / "small.yaml"),
               "--height", "1", "--tilt", "10", "-o", str(frame / "s.json")])
    assert rc == 2 and "image size" in capsys.readouterr().err
    rc = main(["scan", str(frame / "nope.png"), "--camera-info", str(frame / "cam.yaml"),
               "--height", "1", "--tilt", "10", "-o", str(frame / "s.json")])
    assert rc == 2 and "does not exist" in capsys.readouterr().err
    (frame / "s.json").write_text("{}")
    rc = main(["scan", str(frame / "f.png"), "--camera-info", str(frame / "cam.yaml"),
               "--height", "1", "--tilt", "10", "-o", str(frame / "s.json")])
    assert rc == 2 and "--force" in capsys.readouterr().err
    assert (frame / "s.json").read_text() == "{}"


def test_no_traceback_in_a_real_process(frame):
    p = subprocess.run([sys.executable, "-m", "depthnav.cli.main", "scan", str(frame / "f.png"),
                        "--camera-info", str(frame / "cam.yaml"), "--height", "0",
                        "--tilt", "10", "-o", str(frame / "s.json")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert p.stderr.strip() == (
        "depthnav: error: height_m must be > 0 (camera above the floor), got 0.0")


def test_mount_commands(capsys, tmp_path):
    assert main(["mount", "--thesis-table"]) == 0
    out = capsys.readouterr().out
    assert "   1.4       30.0     0.5    1.11 |  1.11    1.33 |  1.33" in out
    assert main(["mount", "--height", "1.4", "--tilt", "30", "--distance", "0.5",
                 "--plot", str(tmp_path / "side.png")]) == 0
    out = capsys.readouterr().out
    assert "(4.9): 1.114 m" in out and "1.325" in out
    assert (tmp_path / "side.png").exists()
    assert main(["mount", "--recommend", "--robot-height", "1.5", "--see-height", "0.05",
                 "--at", "1.0", "--stop-distance", "3.0"]) == 0
    assert "recommended: height" in capsys.readouterr().out
    assert main(["mount", "--recommend", "--robot-height", "1.5"]) == 2
    assert "--see-height" in capsys.readouterr().err


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    from depthnav.cli.main import COMMAND_MODULES

    for name in COMMAND_MODULES:
        assert f"depthnav {name}" in out


def test_scan_auto_calibrate_recovers_the_mount(tmp_path, capsys):
    mount = SensorMount.from_degrees(0.9, 22, 1.5)
    box = (1.8, 2.0, -0.3, 0.3, 0.0, 0.5)
    write_depth_png(tmp_path / "f.png", to_u16(render_m(CAM, mount, [box])))
    save_camera_info_yaml(CAM, tmp_path / "cam.yaml")
    rc = main(["scan", str(tmp_path / "f.png"), "--camera-info", str(tmp_path / "cam.yaml"),
               "--auto-calibrate", "-o", str(tmp_path / "s.json")])
    assert rc == 0
    out = capsys.readouterr().out
    assert "auto-calibrated: height 0.900 m, tilt 22.00 deg, roll 1.50 deg (ok)" in out
    assert "nearest 1.80" in out
