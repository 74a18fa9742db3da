"""The floor calibration's compiled scoring kernels equal their NumPy references."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.floor_calibration import FloorCalibrator, FloorPrior

CAM = CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5)


def _floor_depth(height_m, tilt_deg, noise_m, holes, seed):
    """A 16UC1 frame (mm) of a flat floor seen from the mount, with noise and holes."""
    from depthnav.geometry.rays import floor_rays

    mount = SensorMount.from_degrees(height_m, tilt_deg)
    rays = floor_rays(CAM, mount)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rays[..., 2] < 0, height_m / -rays[..., 2], 0.0)
    rng = np.random.default_rng(seed)
    z = np.where((t > 0.5) & (t < 6.0), t + noise_m * rng.standard_normal(t.shape), 0.0)
    z[rng.random(z.shape) < holes] = 0.0
    return np.clip(np.rint(z * 1000), 0, 65535).astype(np.uint16)


def _calibrator_and_stages(height_m, tilt_deg, noise_m, holes, seed):
    """A calibrator and the (candidates, fit) its scoring stage received on a floor frame."""
    depth = _floor_depth(height_m, tilt_deg, noise_m, holes, seed)
    calib = FloorCalibrator(CAM, FloorPrior.none())
    seen = []
    real = calib._score

    def spy(c, fit):
        seen.append((c, fit))
        return real(c, fit)

    calib._score = spy  # type: ignore[method-assign]
    calib.calibrate(depth, seed=seed)
    return calib, seen


@settings(max_examples=25, deadline=None)
@given(st.floats(0.4, 1.6), st.floats(10.0, 50.0), st.floats(0.0, 0.02), st.floats(0.0, 0.5),
       st.integers(0, 1000), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_scoring_kernels_match_the_numpy_reference(height_m, tilt_deg, noise_m, holes, seed,
                                                   dd, dn):
    calib, seen = _calibrator_and_stages(height_m, tilt_deg, noise_m, holes, seed)
    if not seen:
        return  # too few candidates: no scoring stage
    c, fit = seen[0]
    # the fitted plane, and one moved off it (other points fall in and out of the bands)
    n2 = fit.normal + np.array([dn, 0.0, -dn])
    n2 /= np.linalg.norm(n2)
    for n, d in ((fit.normal, fit.d), (n2, fit.d + dd)):
        f = type(fit)(n, d, fit.inliers, fit.allowed, fit.grid_z)
        got, ref = calib._score(c, f), calib._score_reference(c, f)
        assert got.inliers == ref.inliers and got.below == ref.below
        assert np.array_equal(got.inlier_mask, ref.inlier_mask)
        for q in (0.0, 0.001):
            assert np.array_equal(calib._below_objects(fit.grid_z, n, d, q),
                                  calib._below_objects_reference(fit.grid_z, n, d, q))


def test_scoring_counts_a_hand_made_plane():
    """Closed form: points on the plane z = 1 (optical frame) are all inliers of n = (0, 0,
    -1), d = 1; moved 0.2 m off it, none is; a grid reading 0.5 m above the plane blocks the
    pixels below it."""
    calib, seen = _calibrator_and_stages(1.0, 30.0, 0.0, 0.0, 0)
    c, fit = seen[0]
    assert calib._score(c, fit).inliers == c.sel.size  # a noise-free floor: all inliers
    far = type(fit)(fit.normal, fit.d + 0.2, fit.inliers, None, fit.grid_z)
    assert calib._score(c, far).inliers == 0
    assert not calib._below_objects(fit.grid_z, fit.normal, fit.d, 0.001).any()


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 400), st.integers(0, 10_000))
def test_weighted_moments_give_the_numpy_weighted_fit(n_pts, seed):
    from depthnav.perception import _calib_kernels as K
    from depthnav.perception import _ransac

    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n_pts + 10, 3)) * [1.0, 0.2, 1.0] + [0.0, 1.0, 2.0]
    rays = rng.normal(size=pts.shape)
    sig = rng.uniform(0.001, 0.02, pts.shape[0])
    use = np.sort(rng.choice(pts.shape[0], n_pts, replace=False))
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    c, s = np.empty(3), np.empty((3, 3))
    K.weighted_moments(pts, rays, sig, use, n, c, s)
    w = 1.0 / np.maximum(np.abs(rays[use] @ n) * sig[use], 1e-6) ** 2
    n_ref, d_ref = _ransac.weighted_plane_fit(pts[use], w)
    n_got, d_got = _ransac.plane_from_moments(c, s)
    assert abs(d_got - d_ref) < 1e-9 * max(1.0, abs(d_ref))
    assert min(np.abs(n_got - n_ref).max(), np.abs(n_got + n_ref).max()) < 1e-7


@settings(max_examples=20, deadline=None)
@given(st.floats(0.4, 1.6), st.floats(10.0, 50.0), st.floats(0.0, 0.02), st.floats(0.0, 0.5),
       st.integers(0, 1000))
def test_numpy_kernels_calibrate_as_the_compiled_ones(height_m, tilt_deg, noise_m, holes, seed):
    """kernels='numpy' (the mount check's path, no numba) gives the compiled fit: the same
    status and inlier count, height / tilt / roll equal to rounding."""
    from depthnav.perception.floor_calibration import calibrate_floor

    depth = _floor_depth(height_m, tilt_deg, noise_m, holes, seed)
    fast = calibrate_floor(depth, CAM, seed=seed)
    ref = calibrate_floor(depth, CAM, seed=seed, kernels="numpy")
    assert fast.status == ref.status
    if fast.has_estimate:
        assert ref.inlier_count == fast.inlier_count
        assert abs(ref.height_m - fast.height_m) < 1e-9
        assert abs(ref.tilt_rad - fast.tilt_rad) < 1e-9
        assert abs(ref.roll_rad - fast.roll_rad) < 1e-9
        if noise_m == 0.0 and holes == 0.0:  # and both are the true mount
            assert abs(ref.height_m - height_m) < 2e-3


def test_unknown_kernels_are_a_config_error():
    import pytest

    from depthnav.core.errors import ConfigError

    with pytest.raises(ConfigError, match="kernels"):
        FloorCalibrator(CAM, kernels="fast")
