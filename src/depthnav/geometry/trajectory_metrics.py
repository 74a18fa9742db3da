"""Trajectory error metrics: Kümmerle's relations metric, evo-compatible APE and RPE.

* :func:`relations_error` - Kümmerle et al. 2009 ("On measuring the accuracy of SLAM
  algorithms"): for every relation ``d`` between stamps ``t1``, ``t2``, the error is
  ``e = d^-1 ⊕ (x(t1)^-1 ⊕ x(t2))``; reported are the mean and standard deviation of
  ``|e_t|`` (m) and ``|e_theta|`` (deg), and of their squares (m^2, deg^2).
* :func:`ape` - absolute pose error (translation, m) after an optional Umeyama alignment
  (SE(3), or Sim(3) with ``correct_scale``; ``align_origin`` aligns the first poses), the
  statistics evo's ``evo_ape tum ... -a [-s]`` prints (rmse, mean, median, std, min, max, sse).
* :func:`rpe` - relative pose error between poses ``delta`` frames apart (evo's
  ``evo_rpe ... --delta N --delta_unit f``), translation (m) or rotation angle (deg).

Stamps are matched to the nearest trajectory stamp within ``max_diff_s`` (evo's
``--t_max_diff``, default 0.01 s). Poses are planar ``(x_m, y_m, yaw_rad)`` or full TUM
trajectories (positions (N, 3) and quaternions) where stated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import InputError
from depthnav.geometry.se2 import between, wrap_angle

__all__ = [
    "ErrorStats",
    "RelationsError",
    "ape",
    "ape_series",
    "associate",
    "relations_error",
    "rpe",
    "rpe_series",
    "umeyama",
]


@dataclass(frozen=True)
class ErrorStats:
    """evo's statistics of an error series."""

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    sse: float
    count: int

    @classmethod
    def of(cls, e: ArrayLike) -> ErrorStats:
        """Statistics of the error series ``e`` (InputError when it is empty)."""
        a = np.asarray(e, np.float64).reshape(-1)
        if a.size == 0:
            raise InputError("no matched poses to compute an error over")
        return cls(float(np.sqrt(np.mean(a * a))), float(a.mean()), float(np.median(a)),
                   float(a.std()), float(a.min()), float(a.max()), float(np.sum(a * a)),
                   int(a.size))


@dataclass(frozen=True)
class RelationsError:
    """Kümmerle metric: per-relation errors and their mean / std (m, deg; m^2, deg^2)."""

    trans_m: NDArray[np.float64]
    rot_deg: NDArray[np.float64]
    used: int
    skipped: int

    @property
    def trans_mean_m(self) -> float:
        return float(self.trans_m.mean())

    @property
    def trans_std_m(self) -> float:
        return float(self.trans_m.std())

    @property
    def rot_mean_deg(self) -> float:
        return float(self.rot_deg.mean())

    @property
    def rot_std_deg(self) -> float:
        return float(self.rot_deg.std())

    @property
    def trans2_mean(self) -> float:
        return float((self.trans_m**2).mean())

    @property
    def trans2_std(self) -> float:
        return float((self.trans_m**2).std())

    @property
    def rot2_mean(self) -> float:
        return float((self.rot_deg**2).mean())

    @property
    def rot2_std(self) -> float:
        return float((self.rot_deg**2).std())

    def format(self) -> str:
        """The statistics as the text block ``depthnav evaluate`` prints."""
        return (f"relations: {self.used} used, {self.skipped} without a matching pose\n"
                f"translational error  {self.trans_mean_m:.4f} +- {self.trans_std_m:.4f} m\n"
                f"rotational error     {self.rot_mean_deg:.4f} +- {self.rot_std_deg:.4f} deg\n"
                f"translational sq.    {self.trans2_mean:.5f} +- {self.trans2_std:.5f} m^2\n"
                f"rotational sq.       {self.rot2_mean:.4f} +- {self.rot2_std:.4f} deg^2")


def associate(stamps_s: ArrayLike, query_s: ArrayLike,
              max_diff_s: float = 0.01) -> NDArray[np.int64]:
    """Index of the nearest of sorted-or-not ``stamps_s`` for every stamp of ``query_s``;
    -1 when farther than ``max_diff_s``."""
    t = np.asarray(stamps_s, np.float64).reshape(-1)
    q = np.asarray(query_s, np.float64).reshape(-1)
    if t.size == 0:
        return np.full(q.shape, -1, np.int64)
    order = np.argsort(t, kind="stable")
    ts = t[order]
    k = np.clip(np.searchsorted(ts, q), 1, max(len(ts) - 1, 1))
    lo = np.clip(k - 1, 0, len(ts) - 1)
    hi = np.clip(k, 0, len(ts) - 1)
    pick = np.where(np.abs(ts[lo] - q) <= np.abs(ts[hi] - q), lo, hi)
    idx = order[pick]
    return np.where(np.abs(t[idx] - q) <= max_diff_s, idx, -1).astype(np.int64)


def relations_error(stamps_s: ArrayLike, poses: ArrayLike, stamp1_s: ArrayLike,
                    stamp2_s: ArrayLike, relations: ArrayLike,
                    max_diff_s: float = 0.01) -> RelationsError:
    """Kümmerle's metric of planar ``poses (N, 3)`` at ``stamps_s`` over ``relations (R, 3)``.

    A relation whose either stamp has no pose within ``max_diff_s`` is skipped (counted);
    InputError when none is left.

    Parameters
    ----------
    stamps_s : array_like
        Stamps of ``poses``, s.
    poses : array_like, shape (N, 3)
        Planar poses ``(x_m, y_m, yaw_rad)``.
    stamp1_s, stamp2_s : array_like, shape (R,)
        Stamps of the two ends of each relation, s.
    relations : array_like, shape (R, 3)
        The true relative motion ``(dx_m, dy_m, dyaw_rad)`` of each relation.
    max_diff_s : float
        Largest stamp difference of a match, s.
    """
    p = np.asarray(poses, np.float64).reshape(-1, 3)
    rel = np.asarray(relations, np.float64).reshape(-1, 3)
    i1 = associate(stamps_s, stamp1_s, max_diff_s)
    i2 = associate(stamps_s, stamp2_s, max_diff_s)
    ok = (i1 >= 0) & (i2 >= 0)
    if not np.any(ok):
        raise InputError(f"none of the {len(rel)} relations has poses at both stamps "
                         f"(within {max_diff_s} s)")
    est = between(p[i1[ok]], p[i2[ok]])
    e = between(rel[ok], est)
    return RelationsError(np.hypot(e[:, 0], e[:, 1]), np.degrees(np.abs(wrap_angle(e[:, 2]))),
                          int(ok.sum()), int((~ok).sum()))


def umeyama(src: ArrayLike, dst: ArrayLike,
            with_scale: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``R, t, s`` minimising ``sum |dst - (s R src + t)|^2`` (Umeyama 1991) for ``(N, d)``
    point sets; ``s`` is 1 unless ``with_scale``."""
    x = np.asarray(src, np.float64)
    y = np.asarray(dst, np.float64)
    if x.shape != y.shape or x.ndim != 2 or len(x) < 2:
        raise InputError(f"alignment needs two (N >= 2, d) point sets, got {x.shape}, {y.shape}")
    mx, my = x.mean(0), y.mean(0)
    xc, yc = x - mx, y - my
    cov = yc.T @ xc / len(x)
    u, d, vt = np.linalg.svd(cov)
    s_mat = np.eye(x.shape[1])
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s_mat[-1, -1] = -1.0
    r = u @ s_mat @ vt
    var = (xc**2).sum() / len(x)
    scale = float(np.trace(np.diag(d) @ s_mat) / var) if with_scale and var > 0 else 1.0
    t = my - scale * r @ mx
    return r, t, scale


def _match(est_t, ref_t, max_diff_s):
    i_ref = associate(ref_t, est_t, max_diff_s)
    ok = np.flatnonzero(i_ref >= 0)
    if len(ok) < 2:
        raise InputError(f"only {len(ok)} estimated poses have a reference pose within "
                         f"{max_diff_s} s; need >= 2")
    return ok, i_ref[ok]


def ape_series(est_stamps_s: ArrayLike, est_xyz: ArrayLike, ref_stamps_s: ArrayLike,
               ref_xyz: ArrayLike, *, align: bool = False, correct_scale: bool = False,
               align_origin: bool = False,
               max_diff_s: float = 0.01) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stamps and absolute translation errors (m) of the matched estimated poses.

    Parameters
    ----------
    est_stamps_s, ref_stamps_s : array_like
        Stamps of the estimated and the reference poses, s.
    est_xyz, ref_xyz : array_like, shape (N, 3) and (M, 3)
        Their positions, m.
    align, correct_scale, align_origin : bool
        As for :func:`ape`.
    max_diff_s : float
        Largest stamp difference of a match, s.
    """
    e_t = np.asarray(est_stamps_s, np.float64)
    r_t = np.asarray(ref_stamps_s, np.float64)
    ie, ir = _match(e_t, r_t, max_diff_s)
    pe = np.asarray(est_xyz, np.float64)[ie]
    pr = np.asarray(ref_xyz, np.float64)[ir]
    if align or correct_scale:
        r, t, s = umeyama(pe, pr, with_scale=correct_scale)
        pe = (s * (r @ pe.T)).T + t
    elif align_origin:
        pe = pe - pe[0] + pr[0]
    return e_t[ie], np.linalg.norm(pe - pr, axis=1)


def ape(est_stamps_s: ArrayLike, est_xyz: ArrayLike, ref_stamps_s: ArrayLike,
        ref_xyz: ArrayLike, *, align: bool = False, correct_scale: bool = False,
        align_origin: bool = False, max_diff_s: float = 0.01) -> ErrorStats:
    """Absolute translation error (m) of ``est_xyz (N, 3)`` against ``ref_xyz (M, 3)``.

    ``align``: Umeyama rigid alignment (evo ``-a``), ``correct_scale``: with scale (``-s``),
    ``align_origin``: translate the first matched pose onto the reference's.

    Parameters
    ----------
    est_stamps_s, ref_stamps_s : array_like
        Stamps of the estimated and the reference poses, s.
    est_xyz, ref_xyz : array_like, shape (N, 3) and (M, 3)
        Their positions, m.
    align, correct_scale, align_origin : bool
        See above.
    max_diff_s : float
        Largest stamp difference of a match, s.
    """
    return ErrorStats.of(ape_series(est_stamps_s, est_xyz, ref_stamps_s, ref_xyz,
                                    align=align, correct_scale=correct_scale,
                                    align_origin=align_origin, max_diff_s=max_diff_s)[1])


def rpe_series(est_stamps_s: ArrayLike, est_poses: ArrayLike, ref_stamps_s: ArrayLike,
               ref_poses: ArrayLike, *, delta: int = 1, component: str = "trans",
               max_diff_s: float = 0.01) -> NDArray[np.float64]:
    """Relative pose errors over pose pairs ``delta`` matched frames apart (planar poses).

    ``component``: ``"trans"`` (m) or ``"rot"`` (deg), as ``evo_rpe -r trans_part|angle_deg``.

    Parameters
    ----------
    est_stamps_s, ref_stamps_s : array_like
        Stamps of the estimated and the reference poses, s.
    est_poses, ref_poses : array_like, shape (N, 3) and (M, 3)
        Planar poses ``(x_m, y_m, yaw_rad)``.
    delta : int
        Pairs this many matched frames apart (>= 1).
    component : {"trans", "rot"}
        The error reported.
    max_diff_s : float
        Largest stamp difference of a match, s.
    """
    if component not in ("trans", "rot"):
        raise InputError(f"component must be 'trans' or 'rot', got {component!r}")
    if int(delta) < 1:
        raise InputError(f"delta must be >= 1, got {delta!r}")
    ie, ir = _match(np.asarray(est_stamps_s, np.float64), np.asarray(ref_stamps_s, np.float64),
                    max_diff_s)
    pe = np.asarray(est_poses, np.float64).reshape(-1, 3)[ie]
    pr = np.asarray(ref_poses, np.float64).reshape(-1, 3)[ir]
    d = int(delta)
    if len(pe) <= d:
        raise InputError(f"{len(pe)} matched poses are too few for delta {d}")
    e = between(between(pr[:-d], pr[d:]), between(pe[:-d], pe[d:]))
    if component == "trans":
        return np.hypot(e[:, 0], e[:, 1])
    return np.degrees(np.abs(wrap_angle(e[:, 2])))


def rpe(est_stamps_s: ArrayLike, est_poses: ArrayLike, ref_stamps_s: ArrayLike,
        ref_poses: ArrayLike, *, delta: int = 1, component: str = "trans",
        max_diff_s: float = 0.01) -> ErrorStats:
    """Statistics of :func:`rpe_series`.

    Parameters
    ----------
    est_stamps_s, ref_stamps_s : array_like
        Stamps of the estimated and the reference poses, s.
    est_poses, ref_poses : array_like, shape (N, 3) and (M, 3)
        Planar poses ``(x_m, y_m, yaw_rad)``.
    delta : int
        Pairs this many matched frames apart (>= 1).
    component : {"trans", "rot"}
        ``"trans"`` (m) or ``"rot"`` (deg).
    max_diff_s : float
        Largest stamp difference of a match, s.
    """
    return ErrorStats.of(rpe_series(est_stamps_s, est_poses, ref_stamps_s, ref_poses,
                                    delta=delta, component=component, max_diff_s=max_diff_s))
