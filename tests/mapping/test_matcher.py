"""Correlative matcher: kernel parity with brute force, recovery of known offsets."""

import math

import numpy as np
import pytest

from depthnav.mapping._kernels import (
    correlative_search,
    correlative_search_ref,
    smear_points,
    smear_points_ref,
)
from depthnav.mapping.matcher import LikelihoodField, _block_max, densify, match_scan

from ._synthetic import cast, loop_world


def test_smear_matches_the_numpy_reference():
    rng = np.random.default_rng(0)
    pts = rng.uniform(0.3, 2.7, (25, 2))
    a = np.zeros((30, 30), np.float32)
    b = np.zeros((30, 30), np.float32)
    smear_points(a, np.zeros((30, 30, 2), np.float32), pts, 0.0, 0.0, 0.1, 0.07, 3)
    smear_points_ref(b, np.zeros((30, 30, 2), np.float32), pts, 0.0, 0.0, 0.1, 0.07, 3)
    np.testing.assert_allclose(a, b, atol=1e-6)
    # a point at a cell centre gives exactly 1 there and exp(-res^2 / 2 s^2) beside it
    c = np.zeros((5, 5), np.float32)
    smear_points(c, np.zeros((5, 5, 2), np.float32), np.array([[0.25, 0.25]]), 0.0, 0.0, 0.1,
                 0.1, 1)
    assert c[2, 2] == pytest.approx(1.0) and c[2, 3] == pytest.approx(math.exp(-0.5), rel=1e-6)


def test_block_max_is_the_max_over_the_block():
    rng = np.random.default_rng(1)
    f = rng.random((7, 9)).astype(np.float32)
    m = _block_max(f, 3)
    assert m[2, 4] == f[2:5, 4:7].max() and m[6, 8] == f[6, 8]


@pytest.mark.parametrize("penalty", [False, True])
def test_branch_and_bound_finds_the_brute_force_best(penalty):
    rng = np.random.default_rng(2)
    fine = rng.random((60, 60)).astype(np.float32) ** 4
    pts = rng.uniform(-1.0, 1.0, (40, 2))
    angles = np.linspace(-0.1, 0.1, 5)
    inv_d, inv_a = (1 / 0.05, 1 / 0.02) if penalty else (0.0, 0.0)
    for factor in (1, 3, 4):
        coarse = _block_max(fine, factor)
        got = correlative_search(fine, coarse, factor, pts, 1.5, 1.5, 0.2, 0.0, 0.0, 0.05, 7,
                                 angles, inv_d, inv_a, 0.5)
        ref = correlative_search_ref(fine, pts, 1.5, 1.5, 0.2, 0.0, 0.0, 0.05, 7, angles,
                                     inv_d, inv_a, 0.5)
        assert got[0] == pytest.approx(ref[0], rel=1e-9)
        assert tuple(got[1:]) == tuple(ref[1:])


def _scan_at(pose, angles, segs):
    r = cast(segs, pose, angles, 12.0)
    ok = np.isfinite(r)
    return np.column_stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])])


@pytest.mark.parametrize("offset", [(0.17, -0.12, 0.06), (-0.2, 0.05, -0.1), (0.0, 0.0, 0.0)])
def test_matcher_recovers_a_known_offset_on_synthetic_scans(offset):
    segs = loop_world()
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    ref_pose = np.array([-5.0, -3.0, 0.3])
    true_pose = np.array([-4.6, -3.2, 0.35])
    # the map: scans from the reference pose and two neighbours, in the world frame
    world = []
    for p in (ref_pose, ref_pose + np.array([0.5, 0.2, 0.1]),
              ref_pose + np.array([0.8, -0.3, -0.2])):
        q = densify(_scan_at(p, angles, segs), 0.3, 0.0125)
        c, s = math.cos(p[2]), math.sin(p[2])
        world.append(np.column_stack([p[0] + c * q[:, 0] - s * q[:, 1],
                                      p[1] + s * q[:, 0] + c * q[:, 1]]))
    field = LikelihoodField.from_points(np.concatenate(world), 0.025, 0.05, 1.0)
    scan = _scan_at(true_pose, angles, segs)
    guess = true_pose + np.array(offset)
    m = match_scan(field, scan, guess, 0.25, 0.175, 0.0087)
    assert np.hypot(*(m.pose[:2] - true_pose[:2])) < 0.015  # 0.6 field cells
    assert abs(m.pose[2] - true_pose[2]) < math.radians(0.3)
    assert m.response > 0.8
