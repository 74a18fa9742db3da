"""Wrong units, scale and sign are spotted from the floor (issue 10, item 4).

The synthetic frames are rendered in closed form here (not with depthnav's ray tables): a
camera ``h`` above a flat floor, tilted down by ``t``, no roll; the optical ray of row ``v``
drops ``sin t + yn cos t`` metres per metre of depth (``yn = (v - cy) / fy``), so the floor
is at depth ``z = h / (sin t + yn cos t)`` where that is positive.
"""

import math

import numpy as np
import pytest

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.mount_check import check_mount, check_mount_values

CAM = CameraModel(320, 240, 285.0, 285.0, 159.5, 119.5)
H_M, TILT_DEG = 1.2, 30.0


def floor_frame(units_per_m=1000.0, h=H_M, tilt_deg=TILT_DEG, wall_m=None):
    t = math.radians(tilt_deg)
    v = np.arange(CAM.height, dtype=np.float64)[:, None]
    yn = (v - CAM.cy) / CAM.fy
    drop = math.sin(t) + yn * math.cos(t)
    with np.errstate(divide="ignore"):
        z = np.where(drop > 1e-6, h / drop, 0.0) * np.ones((1, CAM.width))
    z[z > 8.0] = 0.0
    if wall_m is not None:
        z = np.full(z.shape, wall_m)
    return np.rint(z * units_per_m).astype(np.uint16)


def codes(diags):
    return [d.code for d in diags]


def test_agreeing_mount_gives_nothing():
    assert check_mount(floor_frame(), CAM, SensorMount.from_degrees(H_M, TILT_DEG)) == []


def test_missing_depth_scale():
    frame = floor_frame(units_per_m=5000.0)  # TUM's scale, read as millimetres
    diags = check_mount(frame, CAM, SensorMount.from_degrees(H_M, TILT_DEG))
    assert codes(diags) == ["depth_scale"]
    assert "--depth-scale 5000" in diags[0].message and "5x too far" in diags[0].message
    assert check_mount(frame, CAM, SensorMount.from_degrees(H_M, TILT_DEG),
                       depth_scale=5000) == []


def test_tilt_in_radians_and_wrong_sign():
    frame = floor_frame()
    diags = check_mount(frame, CAM, SensorMount.from_degrees(H_M, math.radians(TILT_DEG)))
    assert codes(diags) == ["tilt_radians"]
    assert "0.523599 looks like radians" in diags[0].message
    diags = check_mount(frame, CAM, SensorMount.from_degrees(H_M, -TILT_DEG))
    assert codes(diags) == ["tilt_sign"]


def test_height_in_millimetres():
    diags = check_mount(floor_frame(), CAM, SensorMount.from_degrees(1200.0, TILT_DEG))
    assert codes(diags)[0] == "height_units"
    assert "--height 1.2" in diags[0].message
    assert codes(check_mount_values(SensorMount.from_degrees(120.0, TILT_DEG))) == ["height_units"]
    assert check_mount_values(SensorMount.from_degrees(2.5, TILT_DEG)) == []


def test_wrong_height_and_tilt_are_named():
    diags = check_mount(floor_frame(), CAM, SensorMount.from_degrees(0.8, TILT_DEG))
    assert codes(diags) == ["height_mismatch"] and "1.20 m below" in diags[0].message
    diags = check_mount(floor_frame(), CAM, SensorMount.from_degrees(H_M, 15.0))
    assert codes(diags) == ["tilt_mismatch"] and "30.0 deg" in diags[0].message


def test_odd_but_real_mount_is_not_flagged():
    # a nearly level camera 0.3 m up (a small robot): legitimate, agrees with its floor
    frame = floor_frame(h=0.3, tilt_deg=8.0)
    assert check_mount(frame, CAM, SensorMount.from_degrees(0.3, 8.0)) == []


def test_floor_expected_but_a_wall_seen():
    diags = check_mount(floor_frame(wall_m=1.0), CAM, SensorMount.from_degrees(H_M, TILT_DEG))
    assert codes(diags) == ["floor_as_obstacles"]


@pytest.fixture(scope="module")
def tum(shared_data):
    from depthnav.io.depth_image import read_depth_file

    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)
    return cam, read_depth_file(shared_data / "depth" / "tum" / "TUM_depth.png")


def test_real_tum_frame(tum):
    cam, depth = tum
    mount = SensorMount.from_degrees(1.737, 27.55, -1.1)  # depthnav calibrate's estimate
    assert check_mount(depth, cam, mount, depth_scale=5000) == []
    diags = check_mount(depth, cam, mount)  # --depth-scale forgotten
    assert codes(diags) == ["depth_scale"] and "--depth-scale 5000" in diags[0].message
    assert codes(check_mount(depth, cam, SensorMount.from_degrees(1.737, 0.48),
                             depth_scale=5000)) == ["tilt_radians"]
    assert codes(check_mount(depth, cam, SensorMount.from_degrees(1.737, -27.5),
                             depth_scale=5000)) == ["tilt_sign"]


def test_cli_scan_warns_and_still_converts(tum, tmp_path, caplog):
    from depthnav.cli.main import main
    from depthnav.io.camera_info import save_camera_info_yaml
    from depthnav.io.depth_image import write_depth_png

    cam, depth = tum
    save_camera_info_yaml(cam, tmp_path / "tum.yaml")
    write_depth_png(tmp_path / "f.png", depth)
    rc = main(["scan", str(tmp_path / "f.png"), "--camera-info", str(tmp_path / "tum.yaml"),
               "--height", "1.737", "--tilt", "27.55", "-o", str(tmp_path / "s.json")])
    assert rc == 0 and (tmp_path / "s.json").is_file()
    warnings = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert len(warnings) == 1 and "--depth-scale 5000" in warnings[0]


def test_likely_depth_scale_for_calibrate():
    from depthnav.perception.floor_calibration import FloorPrior
    from depthnav.perception.mount_check import likely_depth_scale

    frame = floor_frame(units_per_m=5000.0)
    units, mount = likely_depth_scale(frame, CAM, FloorPrior.none())
    assert units == 5000.0
    assert mount.height_m == pytest.approx(H_M, abs=0.01)
    assert mount.tilt_deg == pytest.approx(TILT_DEG, abs=0.2)
    assert likely_depth_scale(floor_frame(wall_m=1.0), CAM, FloorPrior.none()) is None


def test_the_check_fits_the_real_floor_without_numba_as_the_compiled_calibration(tum):
    """The mount check's floor fit (plain-NumPy kernels) equals `depthnav calibrate`'s
    compiled one on the real TUM frame (to rounding), so its verdicts are the calibration's."""
    from depthnav.perception.floor_calibration import calibrate_floor

    cam, depth = tum
    fast = calibrate_floor(depth, cam, depth_scale=5000)
    ref = calibrate_floor(depth, cam, depth_scale=5000, kernels="numpy")
    assert fast.ok and ref.ok and ref.inlier_count == fast.inlier_count
    assert abs(ref.height_m - fast.height_m) < 1e-9
    assert abs(ref.tilt_rad - fast.tilt_rad) < 1e-9 and abs(ref.roll_rad - fast.roll_rad) < 1e-9
    assert abs(fast.height_m - 1.737) < 0.01  # and both are the frame's known mount


def test_a_one_frame_scan_with_a_mount_check_does_not_load_numba(tum, tmp_path):
    """`depthnav scan frame.png` with a mount: the conversion's first frame and the mount
    check both run without numba (its ~0.5 s load is the one-frame command's start-up)."""
    import subprocess
    import sys

    from depthnav.io.camera_info import save_camera_info_yaml
    from depthnav.io.depth_image import write_depth_png

    cam, depth = tum
    save_camera_info_yaml(cam, tmp_path / "tum.yaml")
    write_depth_png(tmp_path / "f.png", depth)
    code = (
        "import sys\n"
        "from depthnav.cli.main import main\n"
        f"rc = main(['scan', {str(tmp_path / 'f.png')!r}, '--camera-info', "
        f"{str(tmp_path / 'tum.yaml')!r}, '--depth-scale', '5000', '--height', '1.737', "
        f"'--tilt', '27.55', '-o', {str(tmp_path / 's.json')!r}])\n"
        "print('RESULT', rc, 'numba' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True)
    last = out.stdout.strip().splitlines()[-1]
    assert last.split() == ["RESULT", "0", "False"], out.stderr
    assert (tmp_path / "s.json").is_file()
