"""Issue 10 E: the bag conversion's per-camera caches stay bounded.

Some drivers publish K and D drifting in the last digits every frame; each distinct
CameraModel used to build (and keep) one converter, growing memory per frame.
"""

from __future__ import annotations

import numpy as np
import pytest

from depthnav.apps import convert as cv
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.scan import ScanConfig

CAM = CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5, distortion=(0.05, -0.02, 0.0, 0.0, 0.0))
MOUNT = SensorMount.from_degrees(0.8, 20.0)
CFG = ScanConfig(range_max_m=6.0, output_frame_id="cam_scan")


def _drifted(rng: np.random.Generator, rel: float) -> CameraModel:
    j = 1.0 + rng.uniform(-rel, rel, 9)
    d = CAM.distortion or ()
    return CameraModel(64, 48, 57.0 * j[0], 57.0 * j[1], 31.5 * j[2], 23.5 * j[3],
                       distortion=tuple(float(x * s) for x, s in zip(d, j[4:], strict=True)))


def test_same_camera_tolerance():
    # relative drift below 1e-6 is one model, above it is another (hand-picked values)
    assert cv.same_camera(CAM, CameraModel(64, 48, 57.0 * (1 + 4e-7), 57.0, 31.5, 23.5,
                                           distortion=CAM.distortion))
    assert not cv.same_camera(CAM, CameraModel(64, 48, 57.0 * (1 + 3e-6), 57.0, 31.5, 23.5,
                                               distortion=CAM.distortion))
    assert not cv.same_camera(CAM, CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5))  # D differs
    assert not cv.same_camera(CAM, CameraModel(80, 48, 57.0, 57.0, 31.5, 23.5,
                                               distortion=CAM.distortion))
    # a D given with fewer (zero) trailing coefficients is the same model
    assert cv.same_camera(CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5, distortion=(0.1, 0.0)),
                          CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5,
                                      distortion=(0.1, 0.0, 0.0, 0.0, 0.0)))


def test_drifting_intrinsics_build_one_converter_over_many_frames(monkeypatch):
    built = []
    real = cv.DepthToScan

    def counting(*a, **k):
        built.append(a[0])
        return real(*a, **k)

    monkeypatch.setattr(cv, "DepthToScan", counting)
    convs = cv._Converters(CFG)
    rng = np.random.default_rng(3)
    used = {id(convs.get(_drifted(rng, 4e-7), MOUNT)) for _ in range(500)}
    assert len(built) == 1 and len(used) == 1
    assert len(convs._conv) == 1


def test_many_distinct_cameras_keep_at_most_a_few_converters(monkeypatch):
    built = []
    real = cv.DepthToScan
    monkeypatch.setattr(cv, "DepthToScan", lambda *a, **k: built.append(1) or real(*a, **k))
    convs = cv._Converters(CFG)
    for i in range(40):  # 40 truly different cameras (fx 1 % apart)
        convs.get(CameraModel(64, 48, 57.0 * (1 + 0.01 * i), 57.0, 31.5, 23.5), MOUNT)
        assert len(convs._conv) <= cv.MAX_CAMERA_MODELS
        assert len(convs._models) <= 2 * cv.MAX_CAMERA_MODELS
    assert len(built) == 40
    # the most recent ones are kept (LRU): coming back to the last one builds nothing
    convs.get(CameraModel(64, 48, 57.0 * (1 + 0.01 * 39), 57.0, 31.5, 23.5), MOUNT)
    assert len(built) == 40


def test_bag_with_drifting_camera_info_converts_with_one_converter(tmp_path, monkeypatch):
    pytest.importorskip("rosbags")
    from depthnav.io.bags import BagWriter
    from tests.apps.test_convert import DT, T0, _scene_frames

    built = []
    real = cv.DepthToScan
    monkeypatch.setattr(cv, "DepthToScan", lambda *a, **k: built.append(1) or real(*a, **k))
    rng = np.random.default_rng(5)
    frames = _scene_frames(60, CAM, MOUNT)
    src = tmp_path / "drift.mcap"
    with BagWriter(src) as w:
        f = w.factory
        for i, a in enumerate(frames):
            t = T0 + i * DT
            w.write_msg("/cam/depth/camera_info", "sensor_msgs/msg/CameraInfo",
                        f.camera_info(_drifted(rng, 5e-7), t, "cam_optical"), t + 500)
            w.write_msg("/cam/depth/image_raw", "sensor_msgs/msg/Image",
                        f.image(a, "16UC1", t, "cam_optical"), t + 1000)
    rep = cv.convert_source(src, tmp_path / "o.mcap", scan_config=CFG, mount=MOUNT,
                            progress=False)
    assert rep.frames_converted == 60
    assert len(built) == 1  # before: 60, one per distinct (drifting) CameraInfo
