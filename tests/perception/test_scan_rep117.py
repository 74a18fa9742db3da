"""REP 117 invariants of DepthToScan.convert over random cameras, mounts and frames, and
depthnav's own error type for every invalid input (issue 10, "Done when")."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount
from depthnav.core.errors import DepthnavError
from tests._helpers.strategies import cameras, mounts

configs = st.builds(ScanConfig, range_min_m=st.floats(0.0, 1.0), range_max_m=st.floats(1.5, 10.0),
                    projection=st.sampled_from(["exact", "column"]),
                    min_neighbors=st.integers(0, 4),
                    obstacle_height_max_m=st.one_of(st.none(), st.floats(0.3, 3.0)))


def _frame(draw, camera, dtype):
    shape = (camera.height, camera.width)
    if dtype == np.uint16:
        return draw(hnp.arrays(np.uint16, shape, elements=st.integers(0, 12000)))
    return draw(hnp.arrays(np.float32, shape, elements=st.one_of(
        st.floats(-1.0, 12.0, width=32), st.sampled_from([np.nan, np.inf, -np.inf, 0.0]))))


@settings(max_examples=120, deadline=None)
@given(cameras(), mounts, configs, st.sampled_from([np.uint16, np.float32]), st.data())
def test_rep117_invariants(camera, mount, config, dtype, data):
    if config.projection == "column" and mount.roll_rad != 0.0:
        mount = SensorMount(mount.height_m, mount.tilt_rad, 0.0)
    try:
        conv = DepthToScan(camera, config, mount)
    except DepthnavError:
        return  # e.g. no band pixel looks forward: refused with depthnav's own error
    scan = conv.convert(_frame(data.draw, camera, dtype))
    r = scan.ranges
    assert r.dtype == np.float32 and r.ndim == 1 and len(r) >= 1
    fin = np.isfinite(r)
    # finite ranges lie within [range_min, range_max]; everything else is NaN or +-inf
    assert np.all(r[fin] >= np.float32(config.range_min_m) * (1 - 1e-6))
    assert np.all(r[fin] <= np.float32(config.range_max_m) * (1 + 1e-6))
    assert np.all(np.isnan(r[~fin]) | np.isinf(r[~fin]))
    assert np.all(np.isfinite(scan.angles()))
    assert scan.angle_increment > 0 and math.isclose(
        scan.angle_max, scan.angle_min + (len(r) - 1) * scan.angle_increment, abs_tol=1e-9)


CAM = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5)
CONV = DepthToScan(CAM, ScanConfig(), SensorMount(0.5, 0.3))


@pytest.mark.parametrize("bad", [
    np.zeros((12, 15), np.uint16),            # wrong width
    np.zeros((12, 16, 3), np.uint16),         # colour
    np.zeros((12, 16), np.int32),             # wrong dtype
    np.zeros((12, 16), np.float64),
    np.zeros((0, 0), np.uint16),
    [[0] * 16] * 12,                          # not an array
    "frame.png",
])
def test_invalid_frames_raise_depthnav_errors(bad):
    with pytest.raises(DepthnavError):
        CONV.convert(bad)


@pytest.mark.parametrize("kwargs", [
    {"encoding": "8UC1"}, {"encoding": "32FC1"},  # 32FC1 does not match uint16
    {"depth_scale": 0.0}, {"depth_scale": -5.0}, {"depth_scale": float("nan")},
])
def test_invalid_options_raise_depthnav_errors(kwargs):
    with pytest.raises(DepthnavError):
        CONV.convert(np.zeros((12, 16), np.uint16), **kwargs)


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True,
                                                                 allow_infinity=True))
def test_bad_config_values_raise_depthnav_errors(rmin, rmax):
    try:
        cfg = ScanConfig(range_min_m=rmin, range_max_m=rmax)
    except DepthnavError:
        return
    assert 0 <= cfg.range_min_m < cfg.range_max_m < math.inf
