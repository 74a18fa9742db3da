"""A tiny 2D world for mapping tests: wall segments and a numpy ray caster (independent of
depthnav.sim), with a robot driving a loop around an inner block."""

from __future__ import annotations

import math

import numpy as np


def loop_world() -> np.ndarray:
    """Segments ``(K, 4)`` (x0, y0, x1, y1), m: a 16 x 12 m room, an 8 x 4 m inner block and
    pillars / niches so that every stretch of the corridor has features."""
    segs = []

    def rect(x0, y0, x1, y1):
        segs.extend([(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)])

    rect(-8, -6, 8, 6)
    rect(-4, -2, 4, 2)
    for cx, cy in ((-7.2, -5.2), (0, -5.2), (5.5, -5.2), (6.5, 0.7), (3, 5.3), (-2.5, 5.2),
                   (-6.6, 1.5), (-1.5, -2.8), (2.2, 2.8)):  # pillars, all off the path
        rect(cx - 0.2, cy - 0.2, cx + 0.2, cy + 0.2)
    return np.array(segs, np.float64)


def cast(segs: np.ndarray, pose, angles: np.ndarray, range_max: float) -> np.ndarray:
    """Ranges (m) from ``pose`` along ``angles`` (sensor frame); +inf when nothing is hit."""
    x, y, th = pose
    d = np.stack([np.cos(th + angles), np.sin(th + angles)], 1)  # (B, 2)
    p = segs[:, :2]
    e = segs[:, 2:] - segs[:, :2]  # (K, 2)
    # solve (x, y) + t d = p + u e for t, u per beam and segment
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    wx = p[None, :, 0] - x
    wy = p[None, :, 1] - y
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * e[None, :, 1] - wy * e[None, :, 0]) / den
        u = (wx * d[:, None, 1] - wy * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 1e-9) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf).min(axis=1)
    return np.where(t <= range_max, t, np.inf).astype(np.float32)


def loop_path(n: int, laps: float = 1.0) -> np.ndarray:
    """``n`` poses equally spaced along a rounded rectangle around the inner block
    (counter-clockwise, heading along the path)."""
    a = np.linspace(0.0, 2 * math.pi * laps, 20000)
    x = 6.0 * np.sign(np.cos(a)) * np.abs(np.cos(a)) ** 0.4
    y = 4.0 * np.sign(np.sin(a)) * np.abs(np.sin(a)) ** 0.4
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    q = np.linspace(0.0, s[-1], n, endpoint=False)
    xq, yq = np.interp(q, s, x), np.interp(q, s, y)
    th = np.unwrap(np.arctan2(np.gradient(yq), np.gradient(xq)))
    return np.column_stack([xq, yq, th])
