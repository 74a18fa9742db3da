"""`depthnav info`: topics, types, counts, rates, depth/camera pairs; the nav2 MCAP."""

from __future__ import annotations

import json

import numpy as np
import pytest

from depthnav.cli.main import main
from depthnav.geometry.camera import CameraModel
from depthnav.io.bags import BagWriter

CAM = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5)
T0 = 1_700_000_000_000_000_000


def test_info_on_the_nav2_mcap_names_the_custom_type(shared_data, capsys):
    rc = main(["info", str(shared_data / "bags" / "nav2_mcap")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "format:    ROS 2 mcap, zstd (file) compressed" in out
    assert "duration:  11.501 s, 693 messages, 3 topics" in out
    row = next(line for line in out.splitlines() if line.startswith("/local_costmap/costmap"))
    assert "nav2_msgs/msg/Costmap" in row and "231" in row and "custom type" in row
    assert "20.00" in row  # 231 messages over 11.5 s
    assert "depth streams: none" in out


def test_info_json_and_depth_pairs(tmp_path, capsys):
    bag = tmp_path / "d.bag"
    with BagWriter(bag) as w:
        f = w.factory
        for i in range(11):
            t = T0 + i * 100_000_000  # 10 Hz over 1 s
            w.write_msg("/kinect/depth/image_raw", "sensor_msgs/msg/Image",
                        f.image(np.zeros((12, 16), np.uint16), "16UC1", t, "k"), t)
            w.write_msg("/kinect/depth/camera_info", "sensor_msgs/msg/CameraInfo",
                        f.camera_info(CAM, t, "k"), t)
        w.write_msg("/kinect/rgb/image_raw", "sensor_msgs/msg/Image",
                    f.image(np.zeros((12, 16, 3), np.uint8), "rgb8", T0, "k"), T0)
    rc = main(["info", str(bag)])
    text = capsys.readouterr().out
    assert rc == 0
    assert " * /kinect/depth/image_raw (Image 16UC1, 11 msgs) + /kinect/depth/camera_info" in text
    assert "note: /kinect/rgb/image_raw: Image rgb8 is not a depth encoding" in text
    rc = main(["info", str(bag), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["ros_version"] == 1 and doc["selected"] == "/kinect/depth/image_raw"
    rates = {t["topic"]: t["rate_hz"] for t in doc["topics"]}
    assert rates["/kinect/depth/image_raw"] == pytest.approx(10.0)
    assert rates["/kinect/rgb/image_raw"] is None
    assert doc["depth_streams"] == [{"topic": "/kinect/depth/image_raw",
                                     "type": "sensor_msgs/msg/Image", "encoding": "16UC1",
                                     "count": 11, "camera_info": "/kinect/depth/camera_info"}]


def test_info_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 50)
    rc = main(["info", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("depthnav: error: cannot open bag") and err.count("\n") == 1
    rc = main(["info", str(tmp_path / "missing.bag")])
    assert rc == 2 and "not found" in capsys.readouterr().err


# -- issue 10, item 7: `depthnav info` says what a file is, or that depthnav does not read it

def _png(path, array):
    from PIL import Image

    Image.fromarray(array).save(path)
    return path


@pytest.mark.parametrize("name, make, rc, says", [
    ("depth.png", lambda p: _png(p, np.zeros((4, 6), np.uint16)), 0,
     "16-bit depth image (PNG, 6 x 4, 16UC1)"),
    ("colour.png", lambda p: _png(p, np.zeros((4, 6, 3), np.uint8)), 2,
     "colour image (PNG, 6 x 4, mode RGB); not a depth image"),
    ("f.npy", lambda p: np.save(p, np.zeros((3, 5), np.float32)), 0,
     "depth frame (.npy, 5 x 3, float32, 32FC1)"),
    ("v.npy", lambda p: np.save(p, np.zeros(7, np.float64)), 2, "not a depth frame"),
    ("cam.yaml", lambda p: p.write_text("image_width: 640\nimage_height: 480\n"
                                        "camera_matrix: {data: [1, 0, 1, 0, 1, 1, 0, 0, 1]}\n"),
     0, "camera info"),
    ("notes.yaml", lambda p: p.write_text("a: 1\nb: 2\n"), 2, "not a file depthnav recognises"),
    ("x.zstd", lambda p: p.write_bytes(b"\x28\xb5\x2f\xfd" + bytes(20)), 2,
     "zstd-compressed file; depthnav does not read it: unpack it first"),
    ("blob.bin", lambda p: p.write_bytes(bytes(range(256)) * 4), 2, "binary file"),
    ("empty.png", lambda p: p.write_bytes(b""), 2, "empty file"),
])
def test_info_names_what_a_file_is(tmp_path, capsys, name, make, rc, says):
    f = tmp_path / name
    make(f)
    before = f.read_bytes()
    assert main(["info", str(f)]) == rc
    out = capsys.readouterr()
    assert says in (out.out + out.err)
    assert "1 depth image" not in out.out
    assert f.read_bytes() == before


@pytest.mark.parametrize("name", ["x.png", "cam.yaml", "x.mcap", "run.bag"])
def test_info_refuses_a_fifo_without_blocking(tmp_path, capsys, name):
    import os
    import threading

    fifo = tmp_path / name
    os.mkfifo(fifo)
    result = {}
    t = threading.Thread(target=lambda: result.setdefault("rc", main(["info", str(fifo)])),
                         daemon=True)
    t.start()
    t.join(timeout=30)
    assert not t.is_alive(), f"depthnav info {name} blocked on a FIFO"
    assert result["rc"] == 2
    assert "FIFO" in capsys.readouterr().err
