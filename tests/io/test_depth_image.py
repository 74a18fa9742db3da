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
    with pytest.raises(InputError, match="not found"):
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
