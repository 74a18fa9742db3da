"""sensor_msgs <-> numpy: Image, CompressedImage (compressedDepth), CameraInfo, quaternions."""

from __future__ import annotations

import math
import struct
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import BagError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.io.ros.messages import (
    MessageFactory,
    camera_from_info,
    decode_compressed_depth,
    decode_image,
    encode_compressed_depth,
    quaternion_from_matrix,
)


def _img(arr: np.ndarray, encoding: str, big: bool = False, pad: int = 0):
    a = arr.astype(arr.dtype.newbyteorder(">" if big else "<"))
    rows = a.view(np.uint8).reshape(a.shape[0], -1)
    if pad:
        rows = np.concatenate([rows, np.full((rows.shape[0], pad), 7, np.uint8)], axis=1)
    return SimpleNamespace(encoding=encoding, height=arr.shape[0], width=arr.shape[1],
                           step=rows.shape[1], is_bigendian=int(big), data=rows.ravel())


def test_decode_16uc1_little_big_and_padded_rows():
    rng = np.random.default_rng(0)
    d = rng.integers(0, 65535, (3, 4), dtype=np.uint16)
    for big in (False, True):
        for pad in (0, 6):
            out, enc = decode_image(_img(d, "16UC1", big, pad))
            assert enc == "16UC1" and out.dtype == np.uint16
            np.testing.assert_array_equal(out, d)


def test_decode_32fc1_and_mono16():
    d = np.array([[0.5, np.nan], [np.inf, 2.25]], np.float32)
    out, enc = decode_image(_img(d, "32FC1"))
    assert enc == "32FC1"
    np.testing.assert_array_equal(out, d)
    out, enc = decode_image(_img(np.array([[1, 2]], np.uint16), "mono16"))
    assert enc == "16UC1" and out.tolist() == [[1, 2]]


def test_decode_errors_name_topic_and_index():
    msg = _img(np.zeros((3, 4), np.uint16), "16UC1")
    msg.data = msg.data[:-2]
    with pytest.raises(BagError, match=r"/cam/depth message 7: size mismatch: 22 data bytes"):
        decode_image(msg, "/cam/depth", 7)
    rgb = _img(np.zeros((3, 4), np.uint16), "rgb8")
    with pytest.raises(BagError, match=r"/cam message 0: unsupported depth encoding 'rgb8'"):
        decode_image(rgb, "/cam", 0)


def test_compressed_depth_16uc1_round_trip_is_exact():
    rng = np.random.default_rng(1)
    d = rng.integers(0, 65535, (6, 5), dtype=np.uint16)
    fmt, data = encode_compressed_depth(d)
    assert fmt == "16UC1; compressedDepth png"
    assert data[12:20] == b"\x89PNG\r\n\x1a\n"
    out, enc = decode_compressed_depth(SimpleNamespace(format=fmt, data=data), "/t", 0)
    assert enc == "16UC1"
    np.testing.assert_array_equal(out, d)


def test_compressed_depth_32fc1_inverse_depth_quantisation():
    # image_transport: v = A / d + B, A = q (q + 1), B = 1 - A / d_max; decode d = A / (v - B)
    d = np.array([[0.5, 1.0, 2.0, 4.0, np.nan, 0.0]], np.float32)
    fmt, data = encode_compressed_depth(d, depth_max_m=10.0, quantization=100.0)
    _, qa, qb = struct.unpack_from("<iff", data, 0)
    assert qa == pytest.approx(10100.0) and qb == pytest.approx(1.0 - 1010.0)
    out, enc = decode_compressed_depth(SimpleNamespace(format=fmt, data=data))
    assert enc == "32FC1"
    # the step of v near d is A / d^2, so the error is below d^2 / (2 A)
    fin = np.isfinite(d) & (d > 0)
    np.testing.assert_allclose(out[fin], d[fin], atol=4.0**2 / (2 * 10100.0) + 1e-6)
    assert np.isnan(out[~fin]).all()


def test_bare_png_and_unsupported_formats():
    from io import BytesIO

    from PIL import Image

    d = np.array([[1, 500], [65535, 0]], np.uint16)
    buf = BytesIO()
    Image.fromarray(d).save(buf, format="PNG")
    out, _ = decode_compressed_depth(SimpleNamespace(format="16UC1; png", data=buf.getvalue()))
    np.testing.assert_array_equal(out, d)
    with pytest.raises(BagError, match=r"/d message 3: compressedDepth RVL"):
        decode_compressed_depth(SimpleNamespace(format="16UC1; compressedDepth rvl",
                                                data=b"x" * 30), "/d", 3)
    with pytest.raises(BagError, match="is not PNG depth"):
        decode_compressed_depth(SimpleNamespace(format="jpeg", data=b"\xff\xd8" + b"0" * 30))


@pytest.mark.parametrize("ros", [1, 2])
def test_camera_info_round_trip_through_both_ros_versions(ros):
    cam = CameraModel(64, 48, 57.0, 58.0, 31.5, 23.5, distortion=(0.1, -0.02, 0, 0, 0.001))
    f = MessageFactory(ros)
    msg = f.camera_info(cam, 123, "opt")
    raw = f.serialize(msg, "sensor_msgs/msg/CameraInfo")
    ts = f.typestore
    back = (ts.deserialize_ros1(raw, "sensor_msgs/msg/CameraInfo") if ros == 1
            else ts.deserialize_cdr(raw, "sensor_msgs/msg/CameraInfo"))
    assert camera_from_info(back) == cam
    assert back.header.stamp.nanosec == 123 and back.header.frame_id == "opt"


def test_uncalibrated_camera_info_is_an_error():
    info = SimpleNamespace(k=np.zeros(9), d=np.zeros(5), width=4, height=3,
                           distortion_model="plumb_bob")
    with pytest.raises(BagError, match=r"/ci message 2: camera info is not calibrated"):
        camera_from_info(info, "/ci", 2)


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
def test_quaternion_of_mount_rotation_rebuilds_it(tilt, roll):
    r = SensorMount(1.0, tilt, roll).rotation_floor_from_optical()
    x, y, z, w = quaternion_from_matrix(r)
    assert math.isclose(x * x + y * y + z * z + w * w, 1.0, abs_tol=1e-12)
    rq = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    np.testing.assert_allclose(rq, r, atol=1e-9)
