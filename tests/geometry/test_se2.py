"""SE(2) helpers: hand-worked compositions and group identities."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from depthnav.geometry.se2 import (
    between,
    compose,
    inverse,
    quaternion_from_yaw,
    transform_points,
    wrap_angle,
    yaw_from_quaternion,
)

finite = st.floats(-50, 50, allow_nan=False)
angle = st.floats(-10, 10, allow_nan=False)
pose = st.tuples(finite, finite, angle).map(np.array)


def test_compose_by_hand():
    # robot at (1, 2) facing +y; a point 3 m ahead and 1 m to its left is at (0, 5)
    out = compose([1.0, 2.0, np.pi / 2], [3.0, 1.0, np.pi / 2])
    np.testing.assert_allclose(out, [0.0, 5.0, -np.pi], atol=1e-12)


def test_inverse_by_hand():
    # the origin, seen from (2, 0) facing +y, lies 2 m to the left (child y = +2)
    np.testing.assert_allclose(inverse([2.0, 0.0, np.pi / 2]), [0.0, 2.0, -np.pi / 2],
                               atol=1e-12)


def test_wrap_angle_range():
    a = wrap_angle(np.array([np.pi, -np.pi, 3 * np.pi, 0.5, -7.0]))
    np.testing.assert_allclose(a, [-np.pi, -np.pi, -np.pi, 0.5, -7.0 + 2 * np.pi], atol=1e-12)


@given(pose, pose)
def test_between_inverts_compose(a, b):
    np.testing.assert_allclose(between(a, compose(a, b))[:2], b[:2], atol=1e-9)
    d = wrap_angle(between(a, compose(a, b))[2] - b[2])
    assert abs(d) < 1e-9


@given(pose)
def test_inverse_composes_to_identity(a):
    ident = compose(a, inverse(a))
    np.testing.assert_allclose(ident[:2], [0.0, 0.0], atol=1e-9)
    assert abs(wrap_angle(ident[2])) < 1e-9


def test_vectorised_over_rows():
    a = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, np.pi]])
    b = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(compose(a, b), [[1.0, 0.0, 0.0], [0.0, 1.0, -np.pi]], atol=1e-12)


def test_transform_points():
    pts = transform_points([1.0, 0.0, np.pi / 2], [[1.0, 0.0], [0.0, 2.0]])
    np.testing.assert_allclose(pts, [[1.0, 1.0], [-1.0, 0.0]], atol=1e-12)


def test_quaternion_round_trip_and_known_value():
    q = quaternion_from_yaw(np.pi / 2)
    np.testing.assert_allclose(q, [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    yaws = np.linspace(-3.1, 3.1, 13)
    np.testing.assert_allclose(yaw_from_quaternion(quaternion_from_yaw(yaws)), yaws, atol=1e-12)


def test_bad_shape():
    with pytest.raises(ValueError, match="3 components"):
        compose([1.0, 2.0], [0.0, 0.0, 0.0])
