"""convert_source / `depthnav scan` on recordings: bag -> bag equals direct conversion."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from depthnav.apps.convert import convert_source
from depthnav.cli.main import main
from depthnav.core.errors import BagError, InputError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.io.bags import BagReader, BagWriter
from depthnav.io.depth_image import write_depth_png
from depthnav.io.sources import open_depth_source
from depthnav.perception.scan import DepthToScan, ScanConfig

CAM = CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5)
MOUNT = SensorMount.from_degrees(0.8, 20.0)
CFG = ScanConfig(range_max_m=6.0, output_frame_id="cam_scan")
T0 = 1_700_000_000_000_000_000
DT = 33_333_333


def _scene_frames(n: int, camera: CameraModel = CAM, mount: SensorMount = MOUNT):
    """Floor + a wall moving from 2.0 m toward the camera (uint16 mm), per frame."""
    from depthnav.geometry.rays import floor_rays

    rays = floor_rays(camera, mount)
    out = []
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(rays[..., 2] < 0, mount.height_m / -rays[..., 2], np.inf)
        for i in range(n):
            t_wall = np.where(rays[..., 0] > 0, (2.0 - 0.05 * i) / rays[..., 0], np.inf)
            t = np.minimum(t_floor, t_wall)
            out.append(np.where(np.isfinite(t), np.rint(t * 1000), 0).astype(np.uint16))
    return out


def _bag(path: Path, n: int = 6, extra: bool = True, camera: CameraModel = CAM,
         frames=None) -> Path:
    frames = frames if frames is not None else _scene_frames(n, camera)
    with BagWriter(path) as w:
        f = w.factory
        for i, a in enumerate(frames):
            t = T0 + i * DT
            w.write_msg("/cam/depth/image_raw", "sensor_msgs/msg/Image",
                        f.image(a, "16UC1", t, "cam_optical"), t + 1000)
            w.write_msg("/cam/depth/camera_info", "sensor_msgs/msg/CameraInfo",
                        f.camera_info(camera, t, "cam_optical"), t + 2000)
            if extra:
                w.write_msg("/battery", "std_msgs/msg/Float64", f.float64(12.0 - i), t + 3000)
    return path


def _read(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with BagReader(path) as r:
        for c, t, raw, i in r.messages():
            out.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype, c.topic, i),
                                                bytes(raw)))
    return out


@pytest.mark.parametrize(("src_name", "out_name"), [
    ("in.bag", "out.bag"), ("in.bag", "out.mcap"), ("in.mcap", "out.db3"),
    ("in.db3", "out_folder"), ("in.mcap", "out.mcap"),
])
def test_bag_to_bag_equals_converting_the_frames_directly(tmp_path, src_name, out_name):
    src = _bag(tmp_path / src_name)
    rep = convert_source(src, tmp_path / out_name, scan_config=CFG, mount=MOUNT,
                         progress=False)
    assert (rep.frames_read, rep.frames_converted, rep.frames_skipped) == (6, 6, 0)
    assert rep.messages == {"/scan_depth": 6}
    got = _read(tmp_path / out_name)["/scan_depth"]
    conv = DepthToScan(CAM, CFG, MOUNT)
    for i, (a, (t, msg, _)) in enumerate(zip(_scene_frames(6), got, strict=True)):
        ref = conv.convert(a, stamp=T0 + i * DT)
        np.testing.assert_array_equal(msg.ranges, ref.ranges)
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == T0 + i * DT
        assert msg.header.frame_id == "cam_scan"
        assert t == T0 + i * DT + 1000  # the image's record time
        assert msg.angle_min == pytest.approx(ref.angle_min)
        assert msg.angle_increment == pytest.approx(ref.angle_increment)
    # the wall comes 5 cm closer per frame: the centre bin sees it
    mid = [m.ranges[len(m.ranges) // 2] for _, m, _ in got]
    np.testing.assert_allclose(np.diff(mid), -0.05, atol=2e-3)


def test_copy_topics_same_version_copies_raw_bytes(tmp_path):
    src = _bag(tmp_path / "in.mcap")
    rep = convert_source(src, tmp_path / "out.mcap", scan_config=CFG, mount=MOUNT,
                         copy_topics=True, progress=False)
    inp, out = _read(src), _read(tmp_path / "out.mcap")
    assert set(out) == set(inp) | {"/scan_depth"}
    for topic, msgs in inp.items():
        assert [(t, raw) for t, _, raw in out[topic]] == [(t, raw) for t, _, raw in msgs]
    assert rep.copied_messages == 18 and not rep.not_copied


def test_copy_topics_across_ros_versions_keeps_values(tmp_path):
    src = _bag(tmp_path / "in.bag")
    convert_source(src, tmp_path / "out.mcap", scan_config=CFG, mount=MOUNT,
                   copy_topics=True, progress=False)
    out = _read(tmp_path / "out.mcap")
    assert [m.data for _, m, _ in out["/battery"]] == [12.0 - i for i in range(6)]
    from depthnav.io.ros.messages import camera_from_info, decode_image

    assert camera_from_info(out["/cam/depth/camera_info"][0][1]) == CAM
    img, enc = decode_image(out["/cam/depth/image_raw"][3][1])
    np.testing.assert_array_equal(img, _scene_frames(6)[3])
    assert out["/cam/depth/image_raw"][3][1].header.frame_id == "cam_optical"


class _StubTracker:
    """Estimates nothing for the first frame, then a fixed mount."""

    def __init__(self, mount: SensorMount) -> None:
        self.n, self.m, self.mount = 0, mount, None

    def update(self, depth, depth_scale=None):
        self.n += 1
        if self.n > 1:
            self.mount = self.m
        return self.mount


class _StubCliff:
    def __init__(self, mount=None) -> None:
        self.mount = mount

    def with_mount(self, mount):
        return _StubCliff(mount)

    def detect(self, depth, depth_scale=None):
        return np.array([[1.0, 0.5, 0.0], [1.5, -0.25, 0.0]], np.float32) * (depth.mean() > 0)


def test_calibration_and_cliff_topics(tmp_path):
    src = _bag(tmp_path / "in.bag", n=4)
    est = SensorMount.from_degrees(0.81, 21.5)
    made = []

    def factory(camera):
        made.append(camera)
        return _StubTracker(est)

    rep = convert_source(src, tmp_path / "out.bag", scan_config=CFG, mount=None,
                         calibrator=factory, cliff=_StubCliff(), progress=False, view=True)
    assert made == [CAM]
    assert (rep.frames_converted, rep.frames_uncalibrated) == (3, 1)
    out = _read(tmp_path / "out.bag")
    assert [m.data for _, m, _ in out["/depth_sensor_pose/height"]] == [pytest.approx(0.81)] * 3
    # tilt in degrees, positive down, as depth_sensor_pose publishes it
    assert [m.data for _, m, _ in out["/depth_sensor_pose/tilt_angle"]] == \
        [pytest.approx(21.5)] * 3
    conv = DepthToScan(CAM, CFG, est)
    frames = _scene_frames(4)
    for i, (_, m, _) in enumerate(out["/scan_depth"]):
        np.testing.assert_array_equal(m.ranges, conv.convert(frames[i + 1]).ranges)
    cloud = out["/cliff_points"][0][1]
    assert cloud.header.frame_id == "cam_scan" and cloud.width == 2
    pts = np.frombuffer(cloud.data.tobytes(), np.float32).reshape(-1, 3)
    np.testing.assert_allclose(pts, [[1.0, 0.5, 0.0], [1.5, -0.25, 0.0]])
    assert rep.cliff_points == 6
    assert rep.last_mount == est
    # --view while calibrating: the mount transform follows the estimate on /tf
    tfs = [m.transforms[-1] for _, m, _ in out["/tf"]]
    assert len(tfs) == 3 and "/tf_static" not in out
    assert [t.transform.translation.z for t in tfs] == [pytest.approx(0.81)] * 3


def test_view_mcap_has_images_and_transforms_matching_the_mount(tmp_path):
    src = _bag(tmp_path / "in.bag", n=2)
    convert_source(src, tmp_path / "view.mcap", scan_config=CFG, mount=MOUNT, view=True,
                   progress=False)
    out = _read(tmp_path / "view.mcap")
    assert {"/scan_depth", "/cam/depth/image_raw", "/cam/depth/camera_info",
            "/cam/depth/debug_image", "/tf_static"} <= set(out)
    dbg = out["/cam/depth/debug_image"][0][1]
    assert (dbg.encoding, dbg.height, dbg.width, dbg.step) == ("rgb8", 48, 64, 192)
    tfs = {(t.header.frame_id, t.child_frame_id): t.transform
           for t in out["/tf_static"][0][1].transforms}
    assert set(tfs) == {("base_footprint", "cam_scan"), ("cam_scan", "cam_optical")}
    tr = tfs[("cam_scan", "cam_optical")]
    assert (tr.translation.x, tr.translation.y, tr.translation.z) == (0.0, 0.0, 0.8)
    q = tr.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    np.testing.assert_allclose(r, MOUNT.rotation_floor_from_optical(), atol=1e-12)
    # the optical axis points forward and 20 deg down in the scan frame
    assert math.degrees(math.atan2(-r[2, 2], r[0, 2])) == pytest.approx(20.0)


def test_image_folder_to_bag_with_synthetic_stamps(tmp_path):
    frames = _scene_frames(3)
    (tmp_path / "imgs").mkdir()
    for i, a in enumerate(frames):
        write_depth_png(tmp_path / "imgs" / f"d{i}.png", a)
    rep = convert_source(tmp_path / "imgs", tmp_path / "s.bag", scan_config=CFG, mount=MOUNT,
                         camera=CAM, progress=False)
    assert rep.frames_converted == 3
    assert any("no timestamps" in w for w in rep.warnings)
    got = _read(tmp_path / "s.bag")["/scan_depth"]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m, _ in got]
    assert stamps == [0, DT, 2 * DT]
    with pytest.raises(InputError, match=r"no camera intrinsics; give --camera-info"):
        convert_source(tmp_path / "imgs", tmp_path / "t.bag", scan_config=CFG, mount=MOUNT,
                       progress=False)
    assert not (tmp_path / "t.bag").exists()


def test_existing_output_and_bad_frames(tmp_path):
    frames = _scene_frames(4)
    frames[1] = frames[1][:40]  # wrong size
    src = _bag(tmp_path / "in.mcap", frames=frames)
    out = tmp_path / "o.bag"
    with pytest.raises(BagError, match=r"/cam/depth/image_raw message 1: size mismatch"):
        convert_source(src, out, scan_config=CFG, mount=MOUNT, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.mcap"]
    rep = convert_source(src, out, scan_config=CFG, mount=MOUNT, skip_bad=True,
                         progress=False)
    assert (rep.frames_converted, rep.frames_skipped) == (3, 1)
    assert "message 1" in rep.problems[0] and "skipped:" in rep.format()
    with pytest.raises(InputError, match="exists; use --force"):
        convert_source(src, out, scan_config=CFG, mount=MOUNT, progress=False)
    with open_depth_source(src, skip_bad=True) as s:
        rep2 = convert_source(s, out, scan_config=CFG, mount=MOUNT, force=True, progress=False)
    assert rep2.frames_converted == 3


def _cli(*argv: str) -> int:
    return main(list(argv))


def test_cli_scan_bag_and_exit_codes(tmp_path, capsys):
    src = _bag(tmp_path / "in.bag")
    rc = _cli("scan", str(src), "-o", str(tmp_path / "s.mcap"), "--height", "0.8",
              "--tilt", "20", "--frame-id", "cam_scan", "--range-max", "6", "--quiet",
              "--copy-topics")
    text = capsys.readouterr().out
    assert rc == 0
    assert "frames:  6 converted of 6 read" in text and "frames/s" in text
    got = _read(tmp_path / "s.mcap")
    conv = DepthToScan(CAM, CFG, MOUNT)
    np.testing.assert_array_equal(got["/scan_depth"][2][1].ranges,
                                  conv.convert(_scene_frames(6)[2]).ranges)
    assert "/battery" in got
    # existing output, truncated input: one line on stderr, exit code 2
    rc = _cli("scan", str(src), "-o", str(tmp_path / "s.mcap"), "--height", "0.8",
              "--tilt", "20", "--quiet")
    err = capsys.readouterr().err
    assert rc == 2 and "exists; use --force" in err
    bad = tmp_path / "trunc.bag"
    bad.write_bytes(src.read_bytes()[:5000])
    rc = _cli("scan", str(bad), "-o", str(tmp_path / "x.bag"), "--height", "0.8",
              "--tilt", "20", "--quiet")
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "trunc.bag" in err and "truncated" in err
    assert not (tmp_path / "x.bag").exists()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_during_a_conversion_leaves_no_output(tmp_path, sig):
    from depthnav.bench.bags import write_synthetic_bag

    src = write_synthetic_bag(tmp_path / "big.bag", 900, extra_topic=False)
    out = tmp_path / "out"
    out.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "depthnav.cli.main", "scan", str(src), "-o",
         str(out / "scans.mcap"), "--height", "1.25", "--tilt", "30", "--view"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    def written() -> int:  # bytes in the hidden .scans.mcap.*.part folder so far
        return sum(f.stat().st_size for f in out.rglob("*") if f.is_file())

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and written() < 8 << 20 and proc.poll() is None:
        time.sleep(0.02)
    if proc.poll() is not None:
        pytest.fail(f"the conversion ended early: {proc.communicate()[1][-2000:]}")
    assert written() >= 8 << 20, "the conversion never got going"
    assert not (out / "scans.mcap").exists()
    assert proc.poll() is None, "the conversion finished before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted; no partial output was left behind" in err
    assert list(out.iterdir()) == []


def _cliff_frames(n: int, camera: CameraModel, mount: SensorMount, drop_x: float = 2.2):
    """Floor that drops by 0.4 m beyond x = drop_x (uint16 mm); no drop for drop_x=inf."""
    from depthnav.geometry.rays import floor_rays

    rays = floor_rays(camera, mount)
    rz = rays[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(rz < 0, mount.height_m / -rz, np.nan)
        far = np.where(rz < 0, (mount.height_m + 0.4) / -rz, np.nan)
    z = np.where(z * rays[..., 0] > drop_x, far, z)
    a = np.where(np.isfinite(z) & (z < 8), np.rint(z * 1000), 0).astype(np.uint16)
    return [a] * n


def test_cli_auto_calibrate_and_cliff_on_a_bag(tmp_path, capsys):
    cam = CameraModel(160, 120, 142.6, 142.6, 79.5, 59.5)
    mount = SensorMount.from_degrees(0.8, 20.0)
    # 3 frames of plain floor (calibration), then 2 where the floor drops 0.4 m at 2.2 m (the
    # calibrator refuses those as ambiguous and keeps its estimate; the cliff detector fires)
    frames = _cliff_frames(3, cam, mount, np.inf) + _cliff_frames(2, cam, mount)
    src = _bag(tmp_path / "floor.bag", camera=cam, frames=frames)
    params = tmp_path / "p.yaml"
    params.write_text("depth_sensor_pose:\n  ros__parameters:\n    mount_height_min: 0.5\n"
                      "    mount_height_max: 1.0\n    tilt_angle_min: 5.0\n"
                      "    tilt_angle_max: 40.0\n"
                      "cliff_detector:\n  ros__parameters:\n    block_size: 8\n"
                      "    block_points_thresh: 10\n")
    rc = main(["scan", str(src), "-o", str(tmp_path / "out.mcap"), "--auto-calibrate",
               "--cliff", "--params", str(params), "--quiet"])
    cap = capsys.readouterr()
    text = cap.out
    assert rc == 0, cap.err
    assert "mount:   last estimate height 0.8000 m" in text
    assert "calib:   2 frames the calibrator could not use" in text
    out = _read(tmp_path / "out.mcap")
    heights = [m.data for _, m, _ in out["/depth_sensor_pose/height"]]
    tilts = [m.data for _, m, _ in out["/depth_sensor_pose/tilt_angle"]]
    assert len(heights) == 5 and len(out["/scan_depth"]) == 5
    np.testing.assert_allclose(heights, 0.8, atol=2e-3)
    np.testing.assert_allclose(tilts, 20.0, atol=0.1)  # degrees, positive down
    assert [m.width for _, m, _ in out["/cliff_points"][:3]] == [0, 0, 0]
    cloud = out["/cliff_points"][3][1]
    pts = np.frombuffer(cloud.data.tobytes(), np.float32).reshape(-1, 3)
    assert len(pts) > 20 and cloud.header.frame_id == "camera_depth_frame"
    # the drop begins at x = 2.2 m: every cliff point lies on the floor beyond it
    np.testing.assert_allclose(pts[:, 2], 0.0, atol=1e-6)
    assert pts[:, 0].min() == pytest.approx(2.2, abs=0.05)
    cscan = out["/cliff_scan"][3][1]
    assert np.min(cscan.ranges[np.isfinite(cscan.ranges)]) == pytest.approx(2.2, abs=0.06)


def test_copy_topics_carries_a_custom_type_across_ros_versions(tmp_path):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg("std_msgs/Header header\nfloat64 value\nuint8[] blob\n",
                                   "my_msgs/msg/Foo"))
    foo = ts.types["my_msgs/msg/Foo"]
    src = tmp_path / "custom.mcap"
    frames = _scene_frames(3)
    with BagWriter(src) as w:
        f = w.factory
        msgdef, _ = ts.generate_msgdef("my_msgs/msg/Foo", ros_version=2)
        c = w.add_topic("/foo", "my_msgs/msg/Foo", msgdef=msgdef,
                        digest=ts.hash_rihs01("my_msgs/msg/Foo"))
        for i, a in enumerate(frames):
            t = T0 + i * DT
            w.write_msg("/d/image", "sensor_msgs/msg/Image", f.image(a, "16UC1", t, "o"), t)
            w.write_msg("/d/camera_info", "sensor_msgs/msg/CameraInfo",
                        f.camera_info(CAM, t, "o"), t)
            m = foo(header=f.header(t, "x"), value=i + 0.5, blob=np.arange(i + 1, dtype=np.uint8))
            w.write(c, t, ts.serialize_cdr(m, "my_msgs/msg/Foo"))
    rep = convert_source(src, tmp_path / "o.bag", scan_config=CFG, mount=MOUNT,
                         copy_topics=True, progress=False)
    assert rep.copied_messages == 9 and not rep.not_copied
    back = tmp_path / "back.mcap"
    convert_source(tmp_path / "o.bag", back, scan_config=CFG, mount=MOUNT, copy_topics=True,
                   out_topic="/scan2", progress=False)
    for path in (tmp_path / "o.bag", back):
        foos = [m for _, m, _ in _read(path)["/foo"]]
        assert [m.value for m in foos] == [0.5, 1.5, 2.5]
        assert [m.blob.tolist() for m in foos] == [[0], [0, 1], [0, 1, 2]]
        assert [m.header.frame_id for m in foos] == ["x"] * 3
    assert set(_read(back)) == {"/d/image", "/d/camera_info", "/foo", "/scan_depth", "/scan2"}


def test_leftover_part_folder_is_reported_not_used(tmp_path):
    src = _bag(tmp_path / "in.bag", n=2)
    stale = tmp_path / ".o.mcap.k1ll3d.part"
    stale.mkdir()
    (stale / "o").mkdir()
    rep = convert_source(src, tmp_path / "o.mcap", scan_config=CFG, mount=MOUNT,
                         progress=False)
    assert any("leftover of an interrupted run" in w and str(stale) in w for w in rep.warnings)
    assert stale.is_dir() and (tmp_path / "o.mcap").is_file()


def test_bench_bags_tiny(tmp_path, capsys):
    import argparse

    from depthnav.bench import bags as bench

    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    args = p.parse_args(["--seconds", "0.2", "--formats", "mcap", "--workdir", str(tmp_path)])
    assert bench.run(args) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.startswith("mcap ")]
    assert [(r[3], r[4]) for r in rows] == [("no", "6"), ("yes", "6")]
    assert all(float(r[6]) > 0 and float(r[8]) > 50 for r in rows)  # frames/s, RSS MB
    assert list(tmp_path.iterdir()) == []


def test_output_never_replaces_the_input(tmp_path):
    src = _bag(tmp_path / "in.mcap", n=2)
    before = src.read_bytes()
    with pytest.raises(InputError, match="would overwrite or sit inside the input"):
        convert_source(src, src, scan_config=CFG, mount=MOUNT, force=True, progress=False)
    (tmp_path / "imgs").mkdir()
    write_depth_png(tmp_path / "imgs" / "a.png", _scene_frames(1)[0])
    with pytest.raises(InputError, match="would overwrite or sit inside the input"):
        convert_source(tmp_path / "imgs", tmp_path / "imgs", scan_config=CFG, mount=MOUNT,
                       camera=CAM, force=True, progress=False)
    assert src.read_bytes() == before and (tmp_path / "imgs" / "a.png").is_file()


def test_view_of_a_tum_frame_writes_metres(shared_data, tmp_path):
    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)
    rep = convert_source(shared_data / "depth" / "tum", tmp_path / "v.mcap",
                         scan_config=ScanConfig(), mount=SensorMount.from_degrees(1.7, 27.0),
                         camera=cam, depth_scale=5000, view=True, progress=False)
    assert rep.frames_converted == 1
    out = _read(tmp_path / "v.mcap")
    from depthnav.io.depth_image import read_depth_file
    from depthnav.io.ros.messages import decode_image

    img, enc = decode_image(out["/camera/depth/image_raw"][0][1])
    raw = read_depth_file(shared_data / "depth" / "tum" / "TUM_depth.png")
    assert enc == "32FC1"  # 5000 units per metre would be misread as mm by ROS tools
    np.testing.assert_allclose(img[raw > 0], raw[raw > 0] / 5000.0, rtol=1e-6)
    assert np.isnan(img[raw == 0]).all()
    scan = out["/scan_depth"][0][1]
    assert np.isfinite(scan.ranges).sum() > 50  # the desk and the office in front


def test_free_range_topic_and_depthnav_map_clearing_up_to_it(tmp_path):
    # a wall 3 m ahead on the left half, floor only on the right: the right's outer bins saw
    # the floor only near the camera (NaN + free range), its centre bins out to range_max
    from depthnav.apps.mapping import map_log
    from depthnav.mapping.slam import SlamConfig
    from tests._helpers.render import render_m, to_u16

    frames = [to_u16(render_m(CAM, MOUNT, [(3.0, 3.2, 0.0, 3.0, 0.0, 2.0)]))] * 6
    src = _bag(tmp_path / "in.bag", frames=frames, extra=False)
    out = tmp_path / "out.bag"
    rep = convert_source(src, out, scan_config=CFG, mount=MOUNT, progress=False,
                         free_range_topic="/scan_depth_free_range")
    assert rep.messages == {"/scan_depth": 6, "/scan_depth_free_range": 6}
    got = _read(out)
    conv = DepthToScan(CAM, CFG, MOUNT)
    scan, free = conv.convert_with_free_range(frames[0])
    for (_, s, _), (_, f, _) in zip(got["/scan_depth"], got["/scan_depth_free_range"],
                                    strict=True):
        np.testing.assert_array_equal(s.ranges, scan.ranges)
        np.testing.assert_array_equal(f.ranges, free)
        assert f.header.stamp == s.header.stamp and f.angle_min == s.angle_min
    nan_free = np.isnan(scan.ranges) & (free > 0.3)
    assert nan_free.sum() >= 3  # the case the free ranges are for
    cfg = SlamConfig(max_laser_range=6.0)
    plain = map_log(out, cfg, scan_topic="/scan_depth", no_odometry=True)
    with_free = map_log(out, cfg, scan_topic="/scan_depth", no_odometry=True,
                        free_range_topic="/scan_depth_free_range")
    n_plain = int((np.asarray(plain.grid.data) == 0).sum())
    n_free = int((np.asarray(with_free.grid.data) == 0).sum())
    assert n_free > n_plain  # the floor the camera saw in the NaN bins is now free
    # the wall's occupied cells are the same (the grids' windows differ by the free ranges)
    assert (np.asarray(plain.grid.data) == 100).sum() == \
        (np.asarray(with_free.grid.data) == 100).sum() > 20
    with pytest.raises(InputError):
        map_log(out, cfg, scan_topic="/scan_depth", no_odometry=True,
                free_range_topic="/no_such_topic")
