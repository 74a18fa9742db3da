"""Planar rigid transforms SE(2), vectorised over leading axes.

A pose is an array ``(..., 3)`` of ``(x_m, y_m, yaw_rad)``: the child frame's origin and
heading in the parent frame (REP 103: x forward, y left, yaw counter-clockwise from x).
``compose(a, b)`` is ``a ⊕ b`` (``b`` expressed in ``a``'s frame, mapped to ``a``'s parent);
``between(a, b)`` is ``a⁻¹ ⊕ b``, the pose of ``b`` seen from ``a`` (the Freiburg relations'
and evo's relative pose). Angles are returned wrapped to ``[-pi, pi)``.

Examples
--------
>>> import numpy as np
>>> a = np.array([1.0, 0.0, np.pi / 2])
>>> b = np.array([1.0, 0.0, 0.0])
>>> np.round(compose(a, b), 6).tolist()
[1.0, 1.0, 1.570796]
>>> np.allclose(between(a, compose(a, b)), b)
True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "between",
    "compose",
    "inverse",
    "quaternion_from_yaw",
    "transform_points",
    "wrap_angle",
    "yaw_from_quaternion",
]

F64 = NDArray[np.float64]


def wrap_angle(angle_rad: ArrayLike) -> F64:
    """Wrap angles (rad) to ``[-pi, pi)``."""
    a = np.asarray(angle_rad, dtype=np.float64)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _pose(p: ArrayLike) -> F64:
    arr = np.asarray(p, dtype=np.float64)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"a pose has 3 components (x_m, y_m, yaw_rad), got shape {arr.shape}")
    return arr


def compose(a: ArrayLike, b: ArrayLike) -> F64:
    """``a ⊕ b``: pose ``b`` (given in ``a``'s frame) expressed in ``a``'s parent frame."""
    pa, pb = _pose(a), _pose(b)
    c, s = np.cos(pa[..., 2]), np.sin(pa[..., 2])
    x = pa[..., 0] + c * pb[..., 0] - s * pb[..., 1]
    y = pa[..., 1] + s * pb[..., 0] + c * pb[..., 1]
    return np.stack([x, y, wrap_angle(pa[..., 2] + pb[..., 2])], axis=-1)


def inverse(a: ArrayLike) -> F64:
    """``a⁻¹``: the parent frame's pose seen from the child frame."""
    pa = _pose(a)
    c, s = np.cos(pa[..., 2]), np.sin(pa[..., 2])
    x = -c * pa[..., 0] - s * pa[..., 1]
    y = s * pa[..., 0] - c * pa[..., 1]
    return np.stack([x, y, wrap_angle(-pa[..., 2])], axis=-1)


def between(a: ArrayLike, b: ArrayLike) -> F64:
    """``a⁻¹ ⊕ b``: the pose of ``b`` in the frame of ``a`` (both given in one parent frame)."""
    pa, pb = _pose(a), _pose(b)
    c, s = np.cos(pa[..., 2]), np.sin(pa[..., 2])
    dx, dy = pb[..., 0] - pa[..., 0], pb[..., 1] - pa[..., 1]
    return np.stack(
        [c * dx + s * dy, -s * dx + c * dy, wrap_angle(pb[..., 2] - pa[..., 2])], axis=-1
    )


def transform_points(pose: ArrayLike, points_xy: ArrayLike) -> F64:
    """Map ``points_xy (N, 2)`` given in the child frame of ``pose`` into its parent frame."""
    p = _pose(pose)
    pts = np.asarray(points_xy, dtype=np.float64)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    x = p[..., 0, None] + c[..., None] * pts[..., 0] - s[..., None] * pts[..., 1]
    y = p[..., 1, None] + s[..., None] * pts[..., 0] + c[..., None] * pts[..., 1]
    return np.stack([x, y], axis=-1)


def yaw_from_quaternion(q_xyzw: ArrayLike) -> F64:
    """Yaw (rad, about z) of unit quaternions ``(..., 4)`` in ROS order ``x, y, z, w``."""
    q = np.asarray(q_xyzw, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw_rad: ArrayLike) -> F64:
    """Unit quaternions ``(..., 4)`` (``x, y, z, w``) of a rotation by ``yaw_rad`` about z."""
    half = 0.5 * np.asarray(yaw_rad, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)
