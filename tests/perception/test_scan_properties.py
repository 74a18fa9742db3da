"""Property tests: kernels equal the NumPy reference; finite ranges within the limits."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount

CAM = CameraModel(16, 12, 14.0, 14.0, 7.5, 5.5)

mounts = st.builds(
    SensorMount,
    height_m=st.floats(0.2, 1.6),
    tilt_rad=st.floats(-0.3, 1.1),
    roll_rad=st.floats(-0.2, 0.2),
)
configs = st.builds(
    ScanConfig,
    range_min_m=st.floats(0.0, 1.0),
    range_max_m=st.floats(1.5, 8.0),
    scan_height=st.one_of(st.none(), st.integers(1, 12)),
    row_step=st.integers(1, 3),
    ground_remove=st.booleans(),
    obstacle_height_max_m=st.one_of(st.none(), st.floats(0.3, 2.0)),
    min_neighbors=st.integers(0, 8),
    neighbor_tolerance=st.floats(0.01, 1.0),
)
random_u16 = hnp.arrays(np.uint16, (12, 16), elements=st.integers(0, 9000))


@st.composite
def speckled_u16(draw):
    """Flat patches (supported pixels) with holes and isolated speckle (unsupported ones)."""
    base = np.full((12, 16), draw(st.integers(500, 6000)), np.uint16)
    base[:, draw(st.integers(0, 15)):] = draw(st.integers(500, 6000))
    holes = draw(hnp.arrays(np.bool_, (12, 16)))
    base[holes] = 0
    speckle = draw(hnp.arrays(np.uint16, (12, 16), elements=st.integers(0, 9000)))
    where = draw(hnp.arrays(np.bool_, (12, 16), elements=st.booleans()))
    return np.where(where & holes, speckle, base).astype(np.uint16)


u16_frames = st.one_of(random_u16, speckled_u16())
f32_frames = hnp.arrays(
    np.float32, (12, 16),
    elements=st.one_of(st.floats(-1.0, 9.0, width=32), st.sampled_from(
        [np.nan, np.inf, -np.inf, 0.0])),
)


@settings(max_examples=80, deadline=None)
@given(mounts, configs, st.one_of(u16_frames, f32_frames))
def test_exact_kernel_matches_reference_and_limits(mount, config, depth):
    conv = DepthToScan(CAM, config, mount)
    scan = conv.convert(depth)
    ref, _ = conv.convert_reference(depth)
    # NaN / inf must match; atol: squaring a depth below 1e-19 m underflows to a 0 range
    np.testing.assert_allclose(scan.ranges, ref.ranges, rtol=2e-6, atol=1e-6)
    fin = scan.ranges[np.isfinite(scan.ranges)]
    assert np.all(fin >= np.float32(config.range_min_m))
    assert np.all(fin <= np.float32(config.range_max_m))
    assert len(scan) == round((scan.angle_max - scan.angle_min) / scan.angle_increment) + 1


@settings(max_examples=60, deadline=None)
@given(st.floats(0.2, 1.6), st.floats(-0.3, 1.1), configs, st.one_of(u16_frames, f32_frames))
def test_column_kernel_matches_reference_and_limits(h, tilt, config, depth):
    from dataclasses import replace

    conv = DepthToScan(CAM, replace(config, projection="column"), SensorMount(h, tilt))
    scan = conv.convert(depth)
    ref, _ = conv.convert_reference(depth)
    np.testing.assert_allclose(scan.ranges, ref.ranges, rtol=2e-6, equal_nan=True)
    fin = scan.ranges[np.isfinite(scan.ranges)]
    assert np.all(fin >= np.float32(config.range_min_m) * (1 - 1e-6))
    assert np.all(fin <= np.float32(config.range_max_m) * (1 + 1e-6))


@st.composite
def floor_scene(draw):
    """A mount and a frame of what it sees: the floor (rows of nothing but floor), a wall at a
    drawn distance, random holes; uint16 mm or float32 m.  Floor-only rows and bins that only
    a late row reaches exercise the kernels' floor-row shortcut."""
    from depthnav.geometry.rays import floor_rays

    mount = SensorMount(draw(st.floats(0.3, 1.6)), draw(st.floats(0.2, 1.1)),
                        draw(st.floats(-0.1, 0.1)))
    rays = floor_rays(CAM, mount)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(rays[..., 2] < 0, mount.height_m / -rays[..., 2], np.inf)
        t_wall = np.where(rays[..., 0] > 0, draw(st.floats(0.8, 6.0)) / rays[..., 0], np.inf)
    t = np.minimum(t_floor, t_wall)
    t = np.where(np.isfinite(t) & (t < 9.0), t, 0.0)
    t[draw(hnp.arrays(np.bool_, t.shape)) & draw(hnp.arrays(np.bool_, t.shape))] = 0.0
    if draw(st.booleans()):
        return mount, np.rint(t * 1000).astype(np.uint16)
    return mount, np.where(t > 0, t, np.nan).astype(np.float32)


@settings(max_examples=80, deadline=None)
@given(floor_scene(), configs)
def test_exact_kernel_matches_reference_on_floor_scenes(scene, config):
    mount, depth = scene
    conv = DepthToScan(CAM, config, mount)
    ref, _ = conv.convert_reference(depth)
    np.testing.assert_allclose(conv.convert(depth).ranges, ref.ranges, rtol=2e-6, atol=1e-6)
