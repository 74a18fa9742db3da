import numpy as np
import pytest

from depthnav import InputError, LaserScan
from depthnav.io.atomic import atomic_path
from depthnav.io.depth_image import depth_to_metres, read_depth_file, write_depth_png
from depthnav.io.scan_files import read_scan, write_scan


def test_png_round_trip_and_npy(tmp_path):
    d = (np.arange(12, dtype=np.uint16) * 1000).reshape(3, 4)
    write_depth_png(tmp_path / "d.png", d)
    np.testing.assert_array_equal(read_depth_file(tmp_path / "d.png"), d)
    f = np.full((3, 4), 1.5, np.float32)
    np.save(tmp_path / "f.npy", f)
    assert read_depth_file(tmp_path / "f.npy").dtype == np.float32
    m = depth_to_metres(d)
    assert np.isnan(m[0, 0]) and m[0, 1] == pytest.approx(1.0)
    assert depth_to_metres(d, depth_scale=5000)[0, 1] == pytest.approx(0.2)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        read_depth_file(tmp_path / "nope.png")
    (tmp_path / "x.txt").write_text("hi")
    with pytest.raises(InputError, match="unsupported depth file"):
        read_depth_file(tmp_path / "x.txt")
    from PIL import Image

    Image.fromarray(np.zeros((3, 4, 3), np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(InputError, match="not a 16-bit depth image"):
        read_depth_file(tmp_path / "rgb.png")
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(InputError, match="cannot read image"):
        read_depth_file(tmp_path / "broken.png")


def test_atomic_path_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


@pytest.mark.parametrize("suffix", [".json", ".csv", ".npz"])
def test_scan_file_round_trip(tmp_path, suffix):
    s = LaserScan(angle_min=-0.1, angle_max=0.1, angle_increment=0.1, range_min=0.4,
                  range_max=5.0, ranges=[1.25, np.inf, np.nan], frame_id="cam", stamp=42,
                  scan_time=1 / 30)
    p = tmp_path / f"s{suffix}"
    write_scan(p, s)
    back = read_scan(p)
    np.testing.assert_array_equal(back.ranges, s.ranges)
    assert (back.angle_min, back.angle_increment, back.frame_id, back.stamp) == (
        -0.1, 0.1, "cam", 42)
    with pytest.raises(InputError, match="unsupported scan output"):
        write_scan(tmp_path / "s.txt", s)


def _png_header_only(width, height):
    """A PNG whose IHDR claims width x height 16-bit grey pixels (no pixel data)."""
    import struct
    import zlib

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b""))


@pytest.mark.parametrize("name, data, match", [
    ("empty.npy", b"", "cannot read .* as .npy"),
    ("trunc.npy", b"\x93NUMPY\x01\x00", "cannot read .* as .npy"),
    ("bomb.png", _png_header_only(100_000, 100_000), "decompression bomb|larger than"),
    ("big.png", _png_header_only(9000, 9000), "larger than"),
    ("bad.pgm", b"P5\n640 abc\n255\n", "cannot read image"),
    ("neg.pgm", b"P5\n-3 2\n65535\n", "cannot read image"),
])
def test_hostile_depth_files(tmp_path, name, data, match):
    f = tmp_path / name
    f.write_bytes(data)
    with pytest.raises(InputError, match=match):
        read_depth_file(f)


def test_size_checked_from_the_header_before_decoding(tmp_path):
    f = tmp_path / "hdr.png"
    f.write_bytes(_png_header_only(640, 480))  # no pixel data: decoding would fail
    with pytest.raises(InputError, match="480 x 640 .* camera is 240 x 320"):
        read_depth_file(f, expected_shape=(240, 320))
    np.save(tmp_path / "d.npy", np.zeros((4, 5), np.uint16))
    with pytest.raises(InputError, match="camera is 3 x 5"):
        read_depth_file(tmp_path / "d.npy", expected_shape=(3, 5))


def test_fifo_depth_frame_is_refused(tmp_path):
    import os

    fifo = tmp_path / "x.png"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="FIFO"):
        read_depth_file(fifo)
