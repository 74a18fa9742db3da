"""open_depth_source: image files, folders, TUM folders and bags (pairing, errors, skipping)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from depthnav.core.errors import BagError, InputError
from depthnav.geometry.camera import CameraModel
from depthnav.io.bags import BagWriter
from depthnav.io.depth_image import write_depth_png
from depthnav.io.ros.messages import encode_compressed_depth
from depthnav.io.sources import BagSource, FileSource, open_depth_source

CAM_A = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5)
CAM_B = CameraModel(16, 12, 20.0, 20.0, 7.5, 5.5)
T0 = 1_700_000_000_000_000_000
DT = 33_333_333


def _frames(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 6000, (12, 16), dtype=np.uint16) for _ in range(n)]


def _depth_bag(path: Path, frames, infos=(), topic="/cam/depth/image_raw",
               info_topic="/cam/depth/camera_info", compressed=False, encoding=None):
    """Frames at T0 + i DT; ``infos`` = [(stamp_ns, camera)] written at their stamps."""
    with BagWriter(path) as w:
        f = w.factory
        events = [(T0 + i * DT, 0, i) for i in range(len(frames))]
        events += [(st, 1, j) for j, (st, _) in enumerate(infos)]
        for t, kind, i in sorted(events):
            if kind == 0:
                a = frames[i]
                if compressed:
                    fmt, data = encode_compressed_depth(a)
                    w.write_msg(topic, "sensor_msgs/msg/CompressedImage",
                                f.compressed_image(fmt, data, t, "opt"), t)
                else:
                    enc = encoding or ("16UC1" if a.dtype == np.uint16 else "32FC1")
                    w.write_msg(topic, "sensor_msgs/msg/Image", f.image(a, enc, t, "opt"), t)
            else:
                w.write_msg(info_topic, "sensor_msgs/msg/CameraInfo",
                            f.camera_info(infos[i][1], t, "opt"), t)
    return path


def test_image_files_and_a_folder(tmp_path):
    frames = _frames(3)
    names = ["frame2_depth.png", "frame10_depth.png", "frame1_depth.png"]
    for name, a in zip(names, frames, strict=True):
        write_depth_png(tmp_path / name, a)
    from PIL import Image

    Image.new("RGB", (16, 12)).save(tmp_path / "frame1_color.png")  # not depth: left out
    with open_depth_source(tmp_path, camera=CAM_A) as src:
        assert isinstance(src, FileSource) and len(src) == 3
        got = list(src)
    assert [g.source_name for g in got] == ["frame1_depth.png", "frame2_depth.png",
                                            "frame10_depth.png"]
    np.testing.assert_array_equal(got[2].depth, frames[1])
    assert all(g.depth_scale == 1000.0 and g.camera == CAM_A and g.stamp_ns is None
               for g in got)
    with open_depth_source([tmp_path / names[0], tmp_path / names[1]], depth_scale=5000) as s:
        assert [g.depth_scale for g in s] == [5000.0, 5000.0]


def test_tum_folder_stamps_are_exact(tmp_path):
    (tmp_path / "depth").mkdir()
    frames = _frames(2, seed=3)
    lines = ["# depth maps", "# timestamp filename"]
    for st, a in zip(["1305031102.160407", "1305031102.194330"], frames, strict=True):
        write_depth_png(tmp_path / "depth" / f"{st}.png", a)
        lines.append(f"{st} depth/{st}.png")
    (tmp_path / "depth.txt").write_text("\n".join(lines) + "\n")
    with open_depth_source(tmp_path, camera=CAM_A) as src:
        got = list(src)
        assert "TUM folder" in src.describe()
    assert [g.stamp_ns for g in got] == [1305031102160407000, 1305031102194330000]
    assert [g.depth_scale for g in got] == [5000.0, 5000.0]
    np.testing.assert_array_equal(got[1].depth, frames[1])


def test_shared_tum_frame_as_a_folder(shared_data):
    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)
    with open_depth_source(shared_data / "depth" / "tum", depth_scale=5000, camera=cam) as src:
        got = list(src)
    assert len(got) == 1 and got[0].source_name == "TUM_depth.png"  # TUM_color.png skipped
    d = got[0].depth
    assert d.shape == (480, 640) and d.dtype == np.uint16
    assert 0.78 < np.count_nonzero(d) / d.size < 0.84  # MANIFEST: ~81% valid
    z = d[d > 0] / 5000.0
    assert 0.3 < np.median(z) < 4.0


@pytest.mark.parametrize("name", ["a.bag", "a.mcap", "a.db3"])
def test_bag_frames_take_the_nearest_camera_info(tmp_path, name):
    frames = _frames(6)
    # infos lag the images by 5 ms; the model changes from A to B at frame 3
    infos = [(T0 + i * DT + 5_000_000, CAM_A if i < 3 else CAM_B) for i in range(6)]
    bag = _depth_bag(tmp_path / name, frames, infos)
    with open_depth_source(bag) as src:
        assert isinstance(src, BagSource) and len(src) == 6
        assert src.info_topic == "/cam/depth/camera_info"
        got = list(src)
    assert [g.index for g in got] == list(range(6))
    assert [g.camera for g in got] == [CAM_A] * 3 + [CAM_B] * 3
    assert [g.stamp_ns for g in got] == [T0 + i * DT for i in range(6)]
    assert all(g.frame_id == "opt" and g.topic == "/cam/depth/image_raw" for g in got)
    for g, a in zip(got, frames, strict=True):
        np.testing.assert_array_equal(g.depth, a)


def test_camera_info_published_before_and_between(tmp_path):
    frames = _frames(4)
    # one info well before frame 0 (A), one just after frame 2 (B): frames 0, 1 nearer A?
    infos = [(T0 - 1_000_000, CAM_A), (T0 + 2 * DT + 1_000_000, CAM_B)]
    bag = _depth_bag(tmp_path / "b.bag", frames, infos)
    with open_depth_source(bag) as src:
        cams = [g.camera for g in src]
    # frame 1 at T0+DT: |DT+1ms| to A vs |DT+1ms| to B -> tie broken toward the earlier (A)
    assert cams == [CAM_A, CAM_A, CAM_B, CAM_B]


def test_missing_camera_info(tmp_path):
    bag = _depth_bag(tmp_path / "noinfo.mcap", _frames(2))
    with pytest.raises(InputError, match=r"missing camera info for /cam/depth/image_raw"):
        open_depth_source(bag)
    with open_depth_source(bag, camera=CAM_A) as src:
        assert [g.camera for g in src] == [CAM_A, CAM_A]
    # a camera info topic that never publishes
    bag2 = tmp_path / "silent.bag"
    with BagWriter(bag2) as w:
        w.add_topic("/cam/depth/camera_info", "sensor_msgs/msg/CameraInfo")
        for i, a in enumerate(_frames(3)):
            w.write_msg("/cam/depth/image_raw", "sensor_msgs/msg/Image",
                        w.factory.image(a, "16UC1", T0 + i, "opt"), T0 + i)
    with open_depth_source(bag2) as src:
        with pytest.raises(BagError, match=r"missing camera info: no message on "
                                           r"/cam/depth/camera_info"):
            list(src)


def test_topic_choice_and_ambiguity(tmp_path):
    bag = tmp_path / "two.bag"
    with BagWriter(bag) as w:
        for ns in ("/left/depth", "/right/depth"):
            for i, a in enumerate(_frames(2)):
                t = T0 + i * DT
                w.write_msg(f"{ns}/image_raw", "sensor_msgs/msg/Image",
                            w.factory.image(a, "16UC1", t, ns), t)
                w.write_msg(f"{ns}/camera_info", "sensor_msgs/msg/CameraInfo",
                            w.factory.camera_info(CAM_A, t, ns), t)
        w.write_msg("/rgb/image_raw", "sensor_msgs/msg/Image",
                    w.factory.image(np.zeros((12, 16, 3), np.uint8), "rgb8", T0, "rgb"), T0)
    with pytest.raises(InputError, match=r"several depth streams \(/left/depth/image_raw, "
                                         r"/right/depth/image_raw\); choose one with --topic"):
        open_depth_source(bag)
    with open_depth_source(bag, topic="/right/depth/image_raw") as src:
        assert src.info_topic == "/right/depth/camera_info"
        assert [g.frame_id for g in src] == ["/right/depth", "/right/depth"]
    with pytest.raises(InputError, match=r"/rgb/image_raw is not a depth stream"):
        open_depth_source(bag, topic="/rgb/image_raw")


def test_bad_frames_raise_or_are_skipped_and_counted(tmp_path):
    frames = _frames(5)
    frames[2] = np.zeros((6, 16), np.uint16)  # wrong size for the camera info
    infos = [(T0 + i * DT, CAM_A) for i in range(5)]
    bag = _depth_bag(tmp_path / "bad.mcap", frames, infos)
    with open_depth_source(bag) as src:
        with pytest.raises(BagError, match=r"/cam/depth/image_raw message 2: size mismatch: "
                                           r"image 16 x 6, camera info .* 16 x 12"):
            list(src)
    with open_depth_source(bag, skip_bad=True) as src:
        got = [g.index for g in src]
        assert got == [0, 1, 3, 4]
        assert src.skipped == 1 and "message 2" in src.problems[0]


def test_unsupported_encoding_mid_stream(tmp_path):
    bag = tmp_path / "enc.bag"
    with BagWriter(bag) as w:
        for i in range(3):
            t = T0 + i * DT
            enc = "8UC1" if i == 1 else "16UC1"
            a = np.zeros((12, 16), np.uint16 if i != 1 else np.uint8)
            w.write_msg("/d/image", "sensor_msgs/msg/Image", w.factory.image(a, enc, t, "o"), t)
    with open_depth_source(bag, camera=CAM_A) as src:
        with pytest.raises(BagError, match=r"/d/image message 1: unsupported depth encoding "
                                           r"'8UC1'"):
            list(src)
    with open_depth_source(bag, camera=CAM_A, skip_bad=True) as src:
        assert [g.index for g in src] == [0, 2] and src.skipped == 1


def test_compressed_depth_and_32fc1_bags(tmp_path):
    frames = _frames(3)
    infos = [(T0 + i * DT, CAM_A) for i in range(3)]
    bag = _depth_bag(tmp_path / "c.bag", frames, infos,
                     topic="/cam/depth/image_raw/compressedDepth", compressed=True)
    with open_depth_source(bag) as src:
        assert src.info_topic == "/cam/depth/camera_info"
        got = list(src)
    for g, a in zip(got, frames, strict=True):
        np.testing.assert_array_equal(g.depth, a)
    ff = [(a / 1000.0).astype(np.float32) for a in frames]
    bag = _depth_bag(tmp_path / "f.db3", ff, infos)
    with open_depth_source(bag) as src:
        got = list(src)
    assert all(g.encoding == "32FC1" for g in got)
    np.testing.assert_array_equal(got[1].depth, ff[1])


def test_input_errors(tmp_path):
    with pytest.raises(InputError, match="input not found"):
        open_depth_source(tmp_path / "nope.bag")
    with pytest.raises(InputError, match="no depth images found"):
        open_depth_source(tmp_path)
    with pytest.raises(InputError, match="depth_scale must be > 0"):
        open_depth_source(tmp_path, depth_scale=0)


def test_camera_infos_differing_only_in_distortion_are_kept_apart(tmp_path):
    cam_d = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5, distortion=(0.1, -0.05, 0.0, 0.0, 0.0))
    frames = _frames(4)
    infos = [(T0 + i * DT, CAM_A if i % 2 == 0 else cam_d) for i in range(4)]
    bag = _depth_bag(tmp_path / "d.db3", frames, infos)
    with open_depth_source(bag) as src:
        cams = [g.camera for g in src]
    assert cams == [CAM_A, cam_d, CAM_A, cam_d]


def test_bag_frames_stream_with_a_bounded_lag(tmp_path):
    """A camera info only at the start: each frame leaves after at most 8 more are read."""
    from depthnav.io import sources

    frames = _frames(40)
    bag = _depth_bag(tmp_path / "lag.mcap", frames, [(T0 - 1, CAM_A)])
    with open_depth_source(bag) as src:
        consumed = []
        inner = src.reader.messages

        def counting(topics=None):
            for item in inner(topics):
                if item[0].topic == src.stream.topic:
                    consumed.append(item[3])
                yield item

        src.reader.messages = counting
        lags = [len(consumed) - 1 - f.index for f in src]
    assert len(lags) == 40
    assert max(lags) == sources._PENDING_MAX  # never more frames held than that
