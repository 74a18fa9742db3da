"""Correlative multi-resolution scan-to-map matching (karto / slam_toolbox / Cartographer style).

A *likelihood field* is built from map points (m, map frame): every cell holds
``exp(-d^2 / 2 sigma^2)`` of the distance ``d`` from its centre to the nearest point within a
few sigma (karto's "smear"). A scan (points in the sensor frame, REP 103) is matched by
scoring candidate poses on a regular grid of angles and cell offsets around a guess; a
low-resolution max-pooled copy of the field bounds the scores of whole blocks, so that blocks
are searched best first and pruned (a two-level branch and bound, exact: it returns the
exhaustive search's best). The best candidate is then refined below the cell and angle step
by point-to-point ICP against the map point nearest to each cell (kept with the field):
Gauss-Newton on the interpolated field itself locks onto cell centres (the maximum of a
bilinear interpolant is always at a node), ICP on the densified surface points does not.
The *response* is the mean (bilinear) field value over the scan's points (0..1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import InputError
from depthnav.core.validate import require_int_range, require_positive

__all__ = ["LikelihoodField", "MatchResult", "densify", "match_scan", "refine_icp",
           "response_at"]


@dataclass(frozen=True)
class MatchResult:
    """Best pose ``(x_m, y_m, yaw_rad)`` found and its response (mean field value, 0..1)."""

    pose: NDArray[np.float64]
    response: float
    grid_pose: NDArray[np.float64]
    grid_response: float


class LikelihoodField:
    """A likelihood field over a window, with its max-pooled coarse copy.

    ``field[iy, ix]`` covers ``[ox + ix res, ox + (ix + 1) res) x [oy + iy res, ...)``.
    """

    def __init__(self, field: NDArray[np.float32], origin_xy: tuple[float, float],
                 resolution_m: float, coarse_factor: int = 4,
                 nearest: NDArray[np.float32] | None = None, sigma_m: float = 0.05) -> None:
        self.field = np.ascontiguousarray(field, np.float32)
        self.nearest = nearest  #: (H, W, 2): the map point nearest to each cell centre
        self.sigma_m = float(sigma_m)
        self.origin_xy = (float(origin_xy[0]), float(origin_xy[1]))
        self.resolution_m = require_positive("resolution_m", resolution_m)
        self.coarse_factor = require_int_range("coarse_factor", coarse_factor, 1, 64)
        self.coarse = _block_max(self.field, self.coarse_factor)

    @classmethod
    def from_points(cls, points_xy: ArrayLike, resolution_m: float, sigma_m: float,
                    margin_m: float, coarse_factor: int = 4,
                    max_cells: int = 40_000_000) -> LikelihoodField:
        """Field of ``points_xy (N, 2)`` (m) over their bounding box grown by ``margin_m``."""
        from depthnav.mapping._kernels import smear_points  # numba: compiled on first use

        pts = np.asarray(points_xy, np.float64).reshape(-1, 2)
        if len(pts) == 0:
            raise InputError("a likelihood field needs at least one point")
        require_positive("sigma_m", sigma_m)
        lo = pts.min(axis=0) - margin_m
        hi = pts.max(axis=0) + margin_m
        w = int(math.ceil((hi[0] - lo[0]) / resolution_m)) + 1
        h = int(math.ceil((hi[1] - lo[1]) / resolution_m)) + 1
        if w * h > max_cells:
            raise InputError(f"likelihood field of {w} x {h} cells exceeds {max_cells}")
        field = np.zeros((h, w), np.float32)
        nearest = np.zeros((h, w, 2), np.float32)
        radius = max(1, int(math.ceil(3.0 * sigma_m / resolution_m)))
        smear_points(field, nearest, pts, float(lo[0]), float(lo[1]), float(resolution_m),
                     float(sigma_m), radius)
        return cls(field, (float(lo[0]), float(lo[1])), resolution_m, coarse_factor, nearest,
                   sigma_m)

    def sample(self, xy: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """Bilinear value and gradient (per m) of the field at points ``(N, 2)``."""
        res = self.resolution_m
        gx = (xy[:, 0] - self.origin_xy[0]) / res - 0.5
        gy = (xy[:, 1] - self.origin_xy[1]) / res - 0.5
        h, w = self.field.shape
        x0 = np.floor(gx).astype(np.int64)
        y0 = np.floor(gy).astype(np.int64)
        fx = gx - x0
        fy = gy - y0
        ok = (x0 >= 0) & (x0 < w - 1) & (y0 >= 0) & (y0 < h - 1)
        x0c = np.where(ok, x0, 0)
        y0c = np.where(ok, y0, 0)
        f = self.field
        v00 = f[y0c, x0c]
        v10 = f[y0c, x0c + 1]
        v01 = f[y0c + 1, x0c]
        v11 = f[y0c + 1, x0c + 1]
        val = (v00 * (1 - fx) * (1 - fy) + v10 * fx * (1 - fy) + v01 * (1 - fx) * fy
               + v11 * fx * fy)
        dvx = ((v10 - v00) * (1 - fy) + (v11 - v01) * fy) / res
        dvy = ((v01 - v00) * (1 - fx) + (v11 - v10) * fx) / res
        return np.where(ok, val, 0.0), np.where(ok, dvx, 0.0), np.where(ok, dvy, 0.0)


def densify(points: NDArray[np.float64], max_gap_m: float, step_m: float,
            angle_step_rad: float = 0.0, gap_factor: float = 0.0) -> NDArray[np.float64]:
    """Points ``(M, 2)`` in beam order plus points every ``step_m`` on the segments joining
    neighbours closer than ``max(max_gap_m, gap_factor * r * angle_step_rad)`` (``r`` the
    nearer return's range from the sensor origin: the surface between two returns), so that
    a field built from them has no dips between sparse far returns."""
    p = np.asarray(points, np.float64).reshape(-1, 2)
    if len(p) < 2 or max_gap_m <= 0:
        return p
    d = np.diff(p, axis=0)
    gap = np.hypot(d[:, 0], d[:, 1])
    limit = np.full(len(gap), max_gap_m)
    if gap_factor > 0 and angle_step_rad > 0:
        r = np.hypot(p[:, 0], p[:, 1])
        limit = np.maximum(limit, gap_factor * angle_step_rad * np.minimum(r[:-1], r[1:]))
    k = np.where(gap < limit, np.floor(gap / step_m).astype(np.int64), 0)
    if not np.any(k > 0):
        return p
    seg = np.repeat(np.arange(len(gap)), k)
    start = np.repeat(np.cumsum(k) - k, k)
    f = (np.arange(len(seg)) - start + 1) / (k[seg] + 1)
    extra = p[seg] + f[:, None] * d[seg]
    return np.concatenate([p, extra])


def _block_max(field: NDArray[np.float32], factor: int) -> NDArray[np.float32]:
    """``out[iy, ix] = max(field[iy:iy + f, ix:ix + f])`` (zero beyond the edge)."""
    if factor == 1:
        return field.copy()
    h, w = field.shape
    pad = np.zeros((h + factor - 1, w + factor - 1), np.float32)
    pad[:h, :w] = field
    rows = pad[:h].copy()
    for d in range(1, factor):
        np.maximum(rows, pad[d:d + h], out=rows)
    out = rows[:, :w].copy()
    for d in range(1, factor):
        np.maximum(out, rows[:, d:d + w], out=out)
    return out


def _transform(pose: NDArray[np.float64], pts: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * pts[:, 0] - s * pts[:, 1],
                            pose[1] + s * pts[:, 0] + c * pts[:, 1]])


def response_at(field: LikelihoodField, points: NDArray[np.float64],
                pose: ArrayLike) -> float:
    """Mean bilinear field value of ``points`` (sensor frame) placed at ``pose``."""
    p = np.asarray(pose, np.float64)
    v, _, _ = field.sample(_transform(p, points))
    return float(v.mean()) if len(v) else 0.0


def refine_icp(field: LikelihoodField, points: NDArray[np.float64], pose: ArrayLike,
               iterations: int = 8, max_distance_m: float | None = None) -> NDArray[np.float64]:
    """Point-to-point ICP against the field's nearest-point table, from ``pose``.

    Each scan point is paired with the map point nearest to the centre of the cell it falls
    in (a densified surface point); pairs farther than ``max_distance_m`` (default two
    sigma) are dropped; the rigid motion of the pairs is solved in closed form (2D
    Procrustes). Directions the pairs leave free (along a corridor) do not move.
    """
    p = np.asarray(pose, np.float64).copy()
    if field.nearest is None or len(points) < 3:
        return p
    dmax = 2.0 * field.sigma_m if max_distance_m is None else max_distance_m
    h, w = field.field.shape
    res = field.resolution_m
    for _ in range(iterations):
        q = _transform(p, points)
        ix = np.floor((q[:, 0] - field.origin_xy[0]) / res).astype(np.int64)
        iy = np.floor((q[:, 1] - field.origin_xy[1]) / res).astype(np.int64)
        ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        ok[ok] &= field.field[iy[ok], ix[ok]] > 0
        if ok.sum() < 3:
            break
        m = field.nearest[iy[ok], ix[ok]].astype(np.float64)
        qs = q[ok]
        keep = np.hypot(*(qs - m).T) <= dmax
        if keep.sum() < 3:
            break
        qs, m = qs[keep], m[keep]
        mq, mm = qs.mean(0), m.mean(0)
        a, b = qs - mq, m - mm
        dth = math.atan2(float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()),
                         float((a * b).sum()))
        c, s_ = math.cos(dth), math.sin(dth)
        t = mm - np.array([c * mq[0] - s_ * mq[1], s_ * mq[0] + c * mq[1]])
        # compose the increment (rotate about the map origin, then translate) onto p
        nx = c * p[0] - s_ * p[1] + t[0]
        ny = s_ * p[0] + c * p[1] + t[1]
        p = np.array([nx, ny, (p[2] + dth + math.pi) % (2 * math.pi) - math.pi])
        if abs(dth) < 1e-6 and math.hypot(t[0] + (c - 1) * 0, t[1]) < 1e-5:
            break
    return p


def match_scan(field: LikelihoodField, points: NDArray[np.float64], guess: ArrayLike,
               linear_half_m: float, angle_half_rad: float, angle_step_rad: float,
               refine: bool = True, distance_variance_penalty: float = 0.0,
               angle_variance_penalty: float = 0.0,
               minimum_penalty: float = 0.5) -> MatchResult:
    """Best pose of ``points (M, 2)`` (sensor frame, m) within the windows around ``guess``.

    Candidates: translations on the field's cells within ``+-linear_half_m`` in x and y,
    angles ``+-angle_half_rad`` in steps of ``angle_step_rad``. A positive
    ``distance_variance_penalty`` (m^2) / ``angle_variance_penalty`` (rad^2) scales a
    candidate's score by karto's penalty of its offset from the guess (floored at
    ``minimum_penalty``). The best grid candidate is refined by :func:`refine_icp`.
    """
    from depthnav.mapping._kernels import correlative_search  # numba: compiled on first use

    g = np.asarray(guess, np.float64)
    pts = np.ascontiguousarray(points, np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return MatchResult(g.copy(), 0.0, g.copy(), 0.0)
    res = field.resolution_m
    n_lin = max(0, int(round(linear_half_m / res)))
    n_ang = max(0, int(round(angle_half_rad / angle_step_rad))) if angle_step_rad > 0 else 0
    angles = np.arange(-n_ang, n_ang + 1, dtype=np.float64) * angle_step_rad
    score, a, i, j = correlative_search(field.field, field.coarse, field.coarse_factor, pts,
                                        g[0], g[1], g[2], field.origin_xy[0],
                                        field.origin_xy[1], res, n_lin, angles,
                                        _inv(distance_variance_penalty),
                                        _inv(angle_variance_penalty), float(minimum_penalty))
    gp = np.array([g[0] + i * res, g[1] + j * res, g[2] + angles[a]])
    grid_resp = float(score) / len(pts)
    if not refine:
        return MatchResult(gp, grid_resp, gp, grid_resp)
    rp = refine_icp(field, pts, gp)
    # the refinement may only move within the grid step it refines (else keep the grid pose)
    if (math.hypot(rp[0] - gp[0], rp[1] - gp[1]) > 1.5 * res
            or abs(rp[2] - gp[2]) > max(1.5 * angle_step_rad, 1e-3)):
        rp = gp
    return MatchResult(rp, response_at(field, pts, rp), gp, grid_resp)


def _inv(v: float) -> float:
    return 1.0 / v if v > 0 else 0.0
