"""Bag reading / writing in every format: round trips, atomic output, damaged input, info."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pytest

from depthnav.core.errors import BagError, InputError
from depthnav.core.laserscan import LaserScan
from depthnav.io.bags import (
    BagReader,
    BagWriter,
    output_format,
    pair_camera_info,
    summarize_bag,
)

FORMATS = ["scans.bag", "scans.mcap", "scans.db3", "scans_folder"]


def _scan(i: int) -> LaserScan:
    r = np.linspace(0.5, 4.0, 11, dtype=np.float32) + i
    r[3], r[4], r[5] = np.nan, np.inf, -np.inf
    return LaserScan(angle_min=-0.5, angle_max=0.5, angle_increment=0.1, range_min=0.4,
                     range_max=20.0, ranges=r, scan_time=1 / 30, frame_id="camera_depth_frame",
                     stamp=1_700_000_000_000_000_000 + i * 33_000_000)


def _write_scans(path: Path, n: int = 5, **kw) -> None:
    with BagWriter(path, **kw) as w:
        for i in range(n):
            s = _scan(i)
            w.write_msg("/scan_depth", "sensor_msgs/msg/LaserScan", w.factory.laser_scan(s),
                        s.stamp)


def _sha(path: Path) -> str:
    if path.is_dir():
        return "".join(_sha(p) for p in sorted(path.iterdir()))
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", FORMATS)
def test_write_read_round_trip_every_format(tmp_path, name):
    out = tmp_path / name
    _write_scans(out, compress=True)
    assert out.is_dir() == (name == "scans_folder")
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no .part left behind
    with BagReader(out) as r:
        assert r.ros_version == (1 if name.endswith(".bag") else 2)
        assert r.topics["/scan_depth"].count == 5
        got = [(t, r.deserialize(raw, c.msgtype, c.topic, i))
               for c, t, raw, i in r.messages()]
    assert len(got) == 5
    for i, (t, msg) in enumerate(got):
        ref = _scan(i)
        assert t == ref.stamp
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == ref.stamp
        assert msg.header.frame_id == "camera_depth_frame"
        np.testing.assert_array_equal(msg.ranges, ref.ranges)  # NaN / +-inf kept
        assert msg.angle_increment == pytest.approx(0.1)


def test_output_format_by_extension():
    assert output_format("a.bag").ros_version == 1
    assert output_format("a.mcap").storage == "mcap"
    assert output_format("a.db3").single_file and output_format("a.db3").storage == "sqlite3"
    assert not output_format("runs/a").single_file
    with pytest.raises(InputError, match=r"cannot tell the bag format of x.json"):
        output_format("x.json")


@pytest.mark.parametrize("name", ["s.bag", "s.mcap", "s_dir"])
def test_existing_output_needs_force_and_is_replaced_whole(tmp_path, name):
    out = tmp_path / name
    _write_scans(out, n=2)
    before = _sha(out)
    with pytest.raises(InputError, match="exists; use --force"):
        _write_scans(out, n=3)
    assert _sha(out) == before
    _write_scans(out, n=4, force=True)
    with BagReader(out) as r:
        assert r.message_count == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("name", ["s.bag", "s.mcap", "s.db3"])
def test_error_while_writing_leaves_nothing(tmp_path, name):
    out = tmp_path / name
    with pytest.raises(KeyboardInterrupt):
        with BagWriter(out) as w:
            w.write_msg("/x", "std_msgs/msg/Float64", w.factory.float64(1.0), 1)
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_failed_rewrite_keeps_the_old_output(tmp_path):
    out = tmp_path / "keep.mcap"
    _write_scans(out, n=2)
    before = _sha(out)
    with pytest.raises(RuntimeError):
        with BagWriter(out, force=True) as w:
            w.write_msg("/x", "std_msgs/msg/Float64", w.factory.float64(1.0), 1)
            raise RuntimeError("crash")
    assert _sha(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.mcap"]


@pytest.mark.parametrize("name", ["t.bag", "t.mcap", "t.db3"])
@pytest.mark.parametrize("frac", [0.3, 0.97])
def test_truncated_bag_gives_one_bag_error(tmp_path, name, frac):
    good = tmp_path / ("good" + Path(name).suffix)
    _write_scans(good, n=40)
    data = good.read_bytes()
    bad = tmp_path / name
    bad.write_bytes(data[: int(len(data) * frac)])
    with pytest.raises(BagError, match=rf"bag .*{name}.*truncated"):
        with BagReader(bad) as r:
            for _ in r.messages():
                pass


def test_garbage_file_is_a_bag_error(tmp_path):
    p = tmp_path / "junk.bag"
    p.write_bytes(b"not a bag at all" * 100)
    with pytest.raises(BagError, match=r"cannot open bag .*junk.bag"):
        BagReader(p).open()
    with pytest.raises(InputError, match="bag not found"):
        BagReader(tmp_path / "missing.mcap")


def test_reading_never_changes_the_input(tmp_path):
    for name in ("r.bag", "r.mcap", "r.db3", "r_dir"):
        p = tmp_path / name
        _write_scans(p, n=3)
        os.chmod(p, 0o555 if p.is_dir() else 0o444)
        before = (_sha(p), sorted(os.listdir(tmp_path)))
        with BagReader(p) as r:
            assert sum(1 for _ in r.messages()) == 3
        assert (_sha(p), sorted(os.listdir(tmp_path))) == before


def test_camera_info_pairing_by_namespace():
    infos = ["/cam/depth/camera_info", "/cam/rgb/camera_info", "/other/camera_info"]
    assert pair_camera_info("/cam/depth/image_raw", infos) == "/cam/depth/camera_info"
    assert pair_camera_info("/cam/depth/image_raw/compressedDepth", infos) == \
        "/cam/depth/camera_info"
    assert pair_camera_info("/cam/depth_registered/image", ["/cam/camera_info"]) == \
        "/cam/camera_info"
    assert pair_camera_info("/depth", ["/cam/camera_info"]) is None


def test_info_lists_the_nav2_mcap_and_names_its_custom_type(shared_data):
    s = summarize_bag(shared_data / "bags" / "nav2_mcap")
    assert (s.ros_version, s.storage) == (2, "mcap")
    assert s.compression and "zstd" in s.compression
    counts = {t.topic: (t.msgtype, t.count) for t in s.topics}
    assert counts == {"/local_costmap/costmap": ("nav2_msgs/msg/Costmap", 231),
                      "/cmd_vel_smoothed": ("geometry_msgs/msg/Twist", 231),
                      "/clock": ("rosgraph_msgs/msg/Clock", 231)}
    assert s.message_count == 693
    assert s.duration_ns == 11500531887
    costmap = next(t for t in s.topics if t.msgtype == "nav2_msgs/msg/Costmap")
    assert not costmap.known and costmap.decodable
    text = s.format()
    assert "nav2_msgs/msg/Costmap" in text and "custom type" in text
    assert s.streams == [] and "has no depth stream" in s.selection_note
    assert s.rate_hz(costmap) == pytest.approx(230 / 11.500531887)


def test_rosbags_is_imported_lazily_and_its_absence_is_one_clear_error(tmp_path, monkeypatch):
    import subprocess
    import sys

    code = ("import sys, depthnav.io.bags, depthnav.io.sources, depthnav.apps.convert, "
            "depthnav.apps.sim_bag, depthnav.cli.info, depthnav.cli._scan_source; "
            "print(any(m.startswith('rosbags') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
    p = tmp_path / "a.bag"
    _write_scans(p, n=1)
    monkeypatch.setitem(sys.modules, "rosbags.rosbag1", None)
    with pytest.raises(InputError, match=r"needs rosbags: install depthnav\[ros\]"):
        BagReader(p).open()


@pytest.mark.parametrize(("name", "want"), [("c.bag", "lz4"), ("c.mcap", "zstd (chunks)"),
                                             ("u.mcap", None)])
def test_info_reports_chunk_compression(tmp_path, name, want):
    p = tmp_path / name
    _write_scans(p, n=3, compress=name.startswith("c"))
    assert summarize_bag(p).compression == want


def test_corruption_mid_stream_names_the_last_good_message(tmp_path):
    good = tmp_path / "g.mcap"
    rng = np.random.default_rng(0)
    with BagWriter(good, compress=True) as w:  # zstd chunks: damage breaks decompression
        for i in range(300):
            a = rng.integers(0, 50, (64, 128), dtype=np.uint16)
            w.write_msg("/blob", "sensor_msgs/msg/Image",
                        w.factory.image(a, "16UC1", i, "f"), i)
    data = bytearray(good.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 4096] = rng.integers(0, 256, 4096, np.uint8).tobytes()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    n = 0
    with pytest.raises(BagError, match=r"bad.mcap is truncated or corrupt after /blob message "
                                       r"\d+"):
        with BagReader(bad) as r:
            for _ in r.messages():
                n += 1
    assert 0 < n < 300


@pytest.mark.parametrize("compress", [False, True])
def test_mcap_chunks_carry_crcs_and_a_flipped_byte_is_caught(tmp_path, compress):
    """Issue 10 F: flipped bytes in an uncompressed MCAP were read back as valid pixels."""
    from depthnav.io.ros.mcap_crc import chunk_crcs

    good = tmp_path / "g.mcap"
    rng = np.random.default_rng(1)
    with BagWriter(good, compress=compress) as w:
        for i in range(40):
            a = rng.integers(0, 5000, (48, 64), dtype=np.uint16)
            w.write_msg("/depth", "sensor_msgs/msg/Image", w.factory.image(a, "16UC1", i, "f"),
                        i)
    crcs = chunk_crcs(good)
    assert crcs and all(stored == computed != 0 for stored, computed in crcs)
    if compress:
        return
    data = bytearray(good.read_bytes())
    # flip one bit in the pixel payload of a message in the middle of the file
    mid = len(data) // 2
    data[mid] ^= 0x10
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(BagError, match="(?i)checksum"), BagReader(bad) as r:
        for _ in r.messages():
            pass
