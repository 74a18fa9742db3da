"""Relations metric against hand-worked relations; APE / RPE / Umeyama closed-form cases."""

import math

import numpy as np
import pytest

from depthnav.core.errors import InputError
from depthnav.geometry.se2 import compose
from depthnav.geometry.trajectory_metrics import (
    ape,
    associate,
    relations_error,
    rpe,
    umeyama,
)

STAMPS = np.array([0.0, 1.0, 2.0])
POSES = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, math.pi / 2]])


def test_relations_metric_on_hand_worked_relations():
    # 0 -> 1 exactly right; 1 -> 2: the estimate says (0, 1, 90 deg), the relation says
    # (0, 1.1, 90 deg + 0.1 rad): e = rel^-1 (+) est has |t| = 0.1 m and |theta| = 0.1 rad.
    s1 = np.array([0.0, 1.0, 5.0])
    s2 = np.array([1.0, 2.0, 6.0])  # the third has no poses: skipped
    rel = np.array([[1.0, 0.0, 0.0], [0.0, 1.1, math.pi / 2 + 0.1], [0.0, 0.0, 0.0]])
    e = relations_error(STAMPS, POSES, s1, s2, rel)
    assert (e.used, e.skipped) == (2, 1)
    np.testing.assert_allclose(e.trans_m, [0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(e.rot_deg, [0.0, math.degrees(0.1)], atol=1e-10)
    assert e.trans_mean_m == pytest.approx(0.05) and e.trans_std_m == pytest.approx(0.05)
    assert e.rot_mean_deg == pytest.approx(math.degrees(0.1) / 2)
    assert e.trans2_mean == pytest.approx(0.005) and e.trans2_std == pytest.approx(0.005)
    assert e.rot2_mean == pytest.approx(math.degrees(0.1) ** 2 / 2)
    assert "0.0500 +- 0.0500 m" in e.format()


def test_relations_error_is_frame_independent_and_needs_matches():
    shifted = compose([[5.0, -3.0, 1.0]], POSES)  # the same trajectory in another frame
    rel = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, math.pi / 2]])
    e = relations_error(STAMPS, shifted, [0.0, 1.0], [1.0, 2.0], rel)
    np.testing.assert_allclose(e.trans_m, 0.0, atol=1e-12)
    with pytest.raises(InputError, match="none of the 1 relations"):
        relations_error(STAMPS, POSES, [0.5], [1.5], rel[:1], max_diff_s=0.01)


def test_associate_takes_the_nearest_stamp_within_the_tolerance():
    np.testing.assert_array_equal(associate([0.0, 1.0, 2.0], [0.004, 1.6, 1.996, 3.0], 0.01),
                                  [0, -1, 2, -1])


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(30, 3))
    a = 0.7
    r = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    y = 2.5 * x @ r.T + [1.0, -2.0, 0.5]
    rr, t, s = umeyama(x, y, with_scale=True)
    np.testing.assert_allclose(rr, r, atol=1e-10)
    np.testing.assert_allclose(t, [1.0, -2.0, 0.5], atol=1e-10)
    assert s == pytest.approx(2.5)


def test_ape_with_and_without_alignment():
    t = np.arange(5.0)
    ref = np.column_stack([t, np.zeros(5), np.zeros(5)])
    est = ref + np.array([0.0, 0.3, 0.0])  # a constant 0.3 m offset
    assert ape(t, est, t, ref).rmse == pytest.approx(0.3)
    assert ape(t, est, t, ref, align=True).rmse == pytest.approx(0.0, abs=1e-12)
    assert ape(t, est, t, ref, align_origin=True).max == pytest.approx(0.0, abs=1e-12)


def test_rpe_of_a_scaled_step():
    t = np.arange(4.0)
    ref = np.column_stack([t, np.zeros(4), np.zeros(4)])
    est = np.column_stack([1.1 * t, np.zeros(4), np.zeros(4)])  # 10 % too long steps
    r = rpe(t, est, t, ref, delta=1)
    assert r.count == 3 and r.mean == pytest.approx(0.1) and r.std == pytest.approx(0.0)
    assert rpe(t, est, t, ref, delta=2).mean == pytest.approx(0.2)
    rot = ref.copy()
    rot[:, 2] = [0.0, 0.1, 0.2, 0.3]
    assert rpe(t, rot, t, ref, component="rot").mean == pytest.approx(math.degrees(0.1))
