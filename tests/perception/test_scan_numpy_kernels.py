"""The NumPy kernels (``DepthToScan(kernels="numpy")``, the first frame of ``"auto"``) equal
the compiled ones bit for bit: ranges, free ranges, per-bin keys, the winning pixels and the
filtered pass; and ``import depthnav`` needs no numba."""

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from depthnav import CameraModel, ConfigError, DepthToScan, ScanConfig, SensorMount
from depthnav.bench.scan import _with_speckle, synthetic_frames
from depthnav.perception import _scan_kernels, _scan_numpy
from tests._helpers.strategies import cameras, mounts

TUM = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "depth" / "tum" / \
    "TUM_depth.png"

configs = st.builds(
    ScanConfig,
    range_min_m=st.floats(0.0, 1.0),
    range_max_m=st.floats(1.5, 8.0),
    row_step=st.integers(1, 3),
    ground_remove=st.booleans(),
    obstacle_height_max_m=st.one_of(st.none(), st.floats(0.3, 2.0)),
    projection=st.sampled_from(["exact", "column"]),
    min_neighbors=st.integers(0, 8),
    neighbor_tolerance=st.floats(0.01, 1.0),
    floor_only=st.sampled_from(["nan", "inf"]),
)


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def _assert_same(conv_c: DepthToScan, conv_n: DepthToScan, depth: np.ndarray,
                 depth_scale: float | None = None) -> None:
    """Every output of the two converters is the same, bit for bit."""
    sc, fc = conv_c.convert_with_free_range(depth, depth_scale=depth_scale)
    sn, fn = conv_n.convert_with_free_range(depth, depth_scale=depth_scale)
    np.testing.assert_array_equal(_bits(sn.ranges), _bits(sc.ranges))
    np.testing.assert_array_equal(_bits(fn), _bits(fc))
    np.testing.assert_array_equal(_bits(conv_n.convert(depth, depth_scale=depth_scale).ranges),
                                  _bits(conv_c.convert(depth, depth_scale=depth_scale).ranges))
    inv = np.float32(1.0 if depth.dtype.kind == "f" else 1.0 / (depth_scale or 1000.0))
    # exact: a slot per bin and the one-pass kernel's guard bin
    n_win = conv_c.n_bins + 1 if conv_c.config.projection == "exact" else conv_c.camera.width
    # one pass with the winners tracked (the minimum-support rounds' input), and the pass
    # that filters every candidate pixel (their fall-back)
    wc = np.full(n_win, -1, np.int32)
    wn = wc.copy()
    kc, wkc, frc = conv_c._run_kernels(_scan_kernels, depth, inv, wc, want_free=True)
    kn, wkn, frn = conv_n._run_kernels(_scan_numpy, depth, inv, wn, want_free=True)
    np.testing.assert_array_equal(_bits(kn), _bits(kc))
    assert wkc is not None and wkn is not None and frc is not None and frn is not None
    np.testing.assert_array_equal(_bits(wkn), _bits(wkc))
    np.testing.assert_array_equal(wn[:wkc.size], wc[:wkc.size])  # the guard is scratch
    np.testing.assert_array_equal(_bits(frn), _bits(frc))
    if conv_c.config.min_neighbors:
        kc = conv_c._run_kernels(_scan_kernels, depth, inv, None, filter_support=True)[0]
        kn = conv_n._run_kernels(_scan_numpy, depth, inv, None, filter_support=True)[0]
        np.testing.assert_array_equal(_bits(kn), _bits(kc))
        v = np.empty(n_win, np.int64)
        u = np.empty(n_win, np.int64)
        vn, un = v.copy(), u.copy()
        stride = conv_c.camera.width + 1 if conv_c.config.projection == "exact" else 0
        tol = np.float32(conv_c.config.neighbor_tolerance)
        m = conv_c.config.min_neighbors
        wc = wc[:wkc.size]  # without the guard
        n_c = _scan_kernels.unsupported_winners(depth, conv_c.tables.rows, wkc, wc, stride,
                                                inv, tol, m, v, u)
        n_n = _scan_numpy.unsupported_winners(depth, conv_c.tables.rows, wkc, wc, stride, inv,
                                              tol, m, vn, un)
        assert n_n == n_c
        np.testing.assert_array_equal(vn[:n_n], v[:n_c])
        np.testing.assert_array_equal(un[:n_n], u[:n_c])


@st.composite
def frames_for(draw, cam: CameraModel):
    """uint16 (random, or flat patches with holes and speckle) or float32 with NaN, +-Inf,
    0, -0 and negatives."""
    shape = (cam.height, cam.width)
    kind = draw(st.sampled_from(["u16", "patches", "f32"]))
    if kind == "u16":
        return draw(hnp.arrays(np.uint16, shape, elements=st.integers(0, 9000)))
    if kind == "patches":
        base = np.full(shape, draw(st.integers(300, 6000)), np.uint16)
        base[:, draw(st.integers(0, cam.width - 1)):] = draw(st.integers(300, 6000))
        holes = draw(hnp.arrays(np.bool_, shape))
        speckle = draw(hnp.arrays(np.uint16, shape, elements=st.integers(0, 9000)))
        return np.where(holes, speckle, base).astype(np.uint16)
    return draw(hnp.arrays(np.float32, shape, elements=st.one_of(
        st.floats(-1.0, 9.0, width=32),
        st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -0.0]))))


@settings(max_examples=120, deadline=None)
@given(st.data())
def test_numpy_kernels_equal_compiled_bit_for_bit(data):
    cam = data.draw(cameras())
    config = data.draw(configs)
    mount = data.draw(mounts)
    if config.projection == "column":
        mount = SensorMount(mount.height_m, mount.tilt_rad, 0.0)
    try:
        conv_c = DepthToScan(cam, config, mount, kernels="compiled")
    except ConfigError:  # no pixel looks forward, or the like: nothing to compare
        return
    conv_n = DepthToScan(cam, config, mount, kernels="numpy")
    _assert_same(conv_c, conv_n, data.draw(frames_for(cam)))


@pytest.mark.parametrize("projection", ["exact", "column"])
@pytest.mark.parametrize("min_neighbors", [0, 2])
def test_numpy_kernels_equal_compiled_on_kinect_frames(projection, min_neighbors):
    """640 x 480 frames, also with 200 stray pixels (many unsupported winners: the rounds
    and the filtered fall-back), and as float32 metres with holes of every kind."""
    cam = CameraModel.kinect_v1()
    mount = SensorMount.from_degrees(1.25, 30.0)
    cfg = ScanConfig(projection=projection, min_neighbors=min_neighbors)
    frames = synthetic_frames(cam, mount, 2, seed=3)
    frames += _with_speckle(frames, 3)
    rng = np.random.default_rng(4)
    f = frames[0].astype(np.float32) / 1000
    pick = rng.random(f.shape)
    f[pick < 0.02] = np.nan
    f[(pick > 0.02) & (pick < 0.03)] = np.inf
    f[(pick > 0.03) & (pick < 0.04)] = -np.inf
    frames.append(f)
    for c in (cfg, replace(cfg, obstacle_height_max_m=0.6, floor_only="inf")):
        conv_c = DepthToScan(cam, c, mount, kernels="compiled")
        conv_n = DepthToScan(cam, c, mount, kernels="numpy")
        for frame in frames:
            _assert_same(conv_c, conv_n, frame)


def test_numpy_kernels_equal_compiled_on_the_tum_frame():
    if not TUM.exists():
        pytest.skip(f"shared data not found: {TUM}")
    from depthnav.io.depth_image import read_depth_file

    depth = read_depth_file(TUM)
    cam = CameraModel(640, 480, 525.0, 525.0, 319.5, 239.5)
    mount = SensorMount.from_degrees(1.7, 27.0)
    for projection in ("exact", "column"):
        cfg = ScanConfig(projection=projection)
        _assert_same(DepthToScan(cam, cfg, mount, kernels="compiled"),
                     DepthToScan(cam, cfg, mount, kernels="numpy"), depth, depth_scale=5000)


def test_auto_takes_numpy_for_the_first_frame_then_compiled():
    cam = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5)
    conv = DepthToScan(cam, ScanConfig(), SensorMount.from_degrees(0.5, 10.0))
    assert conv.with_mount(SensorMount.from_degrees(0.6, 10.0)).kernels == "auto"
    assert DepthToScan(cam, ScanConfig(), conv.mount, "numpy").with_mount(
        conv.mount).kernels == "numpy"
    # _scan_kernels is imported by this test module: "auto" goes straight to it
    assert conv._kernel_module() is _scan_kernels
    with pytest.raises(ConfigError, match="kernels"):
        DepthToScan(cam, ScanConfig(), conv.mount, kernels="fast")


_PROBE = """
import sys
import numpy as np
import depthnav, depthnav.perception
from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount
heavy = [m for m in ("numba", "llvmlite", "scipy") if m in sys.modules]
conv = DepthToScan(CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5), ScanConfig(),
                   SensorMount.from_degrees(0.5, 10.0))
depth = np.full((12, 16), 2000, np.uint16)
first = conv.convert(depth).ranges
after_first = "numba" in sys.modules
second = conv.convert(depth).ranges
print(heavy, after_first, "numba" in sys.modules,
      np.array_equal(first.view(np.uint32), second.view(np.uint32)))
"""


def test_import_and_first_scan_need_no_numba():
    """``import depthnav`` / ``depthnav.perception`` import neither numba nor scipy; the
    first frame of a converter (``kernels="auto"``) does not either, the second does."""
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         check=True, timeout=300)
    assert out.stdout.split() == ["[]", "False", "True", "True"]


def test_filtered_pass_keeps_the_raw_unit_support_test():
    """The compiled filtered pass tests an interior pixel's support in raw units
    (|400 - 420| <= 0.05 * 400 holds) and a winner's in metres (it fails: 0.05 * 0.4 m
    rounds below 0.02 m): a checkerboard of 400 / 420 mm with min_neighbors 5 separates the
    two, and the NumPy kernels follow both."""
    assert np.abs(np.float32(420) - np.float32(400)) <= np.float32(0.05) * np.float32(400)
    s = np.float32(0.001)
    assert not (np.abs(np.float32(420) * s - np.float32(400) * s)
                <= np.float32(0.05) * (np.float32(400) * s))
    cam = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5)
    vv, uu = np.mgrid[0:12, 0:16]
    depth = np.where((vv + uu) % 2 == 0, 400, 420).astype(np.uint16)
    cfg = ScanConfig(range_min_m=0.0, min_neighbors=5, neighbor_tolerance=0.05)
    mount = SensorMount.from_degrees(0.5, 0.0)
    conv_c = DepthToScan(cam, cfg, mount, kernels="compiled")
    conv_n = DepthToScan(cam, cfg, mount, kernels="numpy")
    kc = conv_c._run_kernels(_scan_kernels, depth, s, None, filter_support=True)[0]
    kn = conv_n._run_kernels(_scan_numpy, depth, s, None, filter_support=True)[0]
    # the 400 mm pixels (nearer) survive the raw test inside the image: some bin holds one
    assert (np.sqrt(kc[kc < 1e30]) * s < 0.405).any()
    np.testing.assert_array_equal(_bits(kn), _bits(kc))
    _assert_same(conv_c, conv_n, depth)
