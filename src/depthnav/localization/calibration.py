"""Odometry calibration from a run with a reference trajectory (UMBmark-style).

Systematic odometry errors of a differential (or skid-steer) drive are the ratio of the
wheel radii and the effective track width (Borenstein & Feng's UMBmark, ``E_d`` and
``E_b``).  Given the odometry poses a robot reported with its nominal figures and a
reference trajectory of the same run (motion capture, the simulator's truth), this module
recovers the nominal per-step wheel travels, and fits three factors - left and right
wheel-radius scales and the track-width scale - that make the re-integrated odometry match
the reference over short segments (relative poses, so random slip does not pile up).

Frames: both trajectories are planar ``(x_m, y_m, yaw_rad)`` of base_link, odometry in
``odom``, reference in its own fixed frame (only relative motion is compared).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import InputError
from depthnav.geometry.se2 import between, wrap_angle

__all__ = ["OdometryCalibration", "calibrate_odometry", "interpolate_poses",
           "wheel_travel_from_poses"]

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class OdometryCalibration:
    """Fitted factors: multiply the nominal left / right wheel radius and the track width.

    ``rms_before_m`` / ``rms_after_m``: RMS segment end-point error before and after;
    ``rms_*_rad`` the same for the heading.  ``e_d`` is UMBmark's wheel-diameter ratio
    ``r_right / r_left`` and ``e_b`` the track-width factor.
    """

    left_scale: float
    right_scale: float
    track_scale: float
    rms_before_m: float
    rms_after_m: float
    rms_before_rad: float
    rms_after_rad: float
    segments: int

    @property
    def e_d(self) -> float:
        return self.right_scale / self.left_scale

    @property
    def e_b(self) -> float:
        return self.track_scale

    def format(self, track_width_m: float | None = None) -> str:
        """A text report of the fit, one value a line; with the nominal track width (m)
        ``track_width_m`` also the calibrated one."""
        lines = [
            f"segments                 {self.segments}",
            f"wheel_radius_left_scale  {self.left_scale:.6f}",
            f"wheel_radius_right_scale {self.right_scale:.6f}",
            f"track_width_scale        {self.track_scale:.6f}",
            f"E_d (r_right / r_left)   {self.e_d:.6f}",
        ]
        if track_width_m is not None:
            lines.append(f"track_width_m            {track_width_m * self.track_scale:.6f}")
        lines.append(f"segment RMS error        {self.rms_before_m:.4f} m -> "
                     f"{self.rms_after_m:.4f} m, {np.degrees(self.rms_before_rad):.3f} deg -> "
                     f"{np.degrees(self.rms_after_rad):.3f} deg")
        return "\n".join(lines)


def interpolate_poses(stamps_s: ArrayLike, poses: ArrayLike, at_s: ArrayLike) -> F64:
    """Linear interpolation of planar poses ``(N, 3)`` at ``at_s`` (yaw unwrapped first);
    times outside the stamps are clamped to the ends.

    Parameters
    ----------
    stamps_s : array (N,)
        Times of the poses, s, increasing.
    poses : array (N, 3)
        Planar poses (x_m, y_m, yaw_rad).
    at_s : array (M,)
        Query times, s.

    Returns
    -------
    ndarray (M, 3)
        The interpolated poses, yaw wrapped to [-pi, pi).
    """
    t = np.asarray(stamps_s, dtype=np.float64)
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(at_s, dtype=np.float64)
    yaw = np.unwrap(p[:, 2])
    return np.column_stack([np.interp(q, t, p[:, 0]), np.interp(q, t, p[:, 1]),
                            wrap_angle(np.interp(q, t, yaw))])


def wheel_travel_from_poses(poses: ArrayLike, track_width_m: float) -> tuple[F64, F64]:
    """Per-step wheel travels ``(N-1,)`` that a differential drive with track ``b`` needs to
    produce the odometry poses ``(N, 3)`` (mid-point integration inverted).

    Parameters
    ----------
    poses : array (N, 3)
        Odometry poses (x_m, y_m, yaw_rad) of base_link in the odom frame.
    track_width_m : float
        The track width ``b`` (distance between the wheels), m.

    Returns
    -------
    left, right : ndarray (N-1,)
        Signed travel of each wheel per step, m.
    """
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    d = np.diff(p[:, :2], axis=0)
    dth = wrap_angle(np.diff(p[:, 2]))
    th_mid = p[:-1, 2] + dth / 2
    # signed travel along the mid-point heading
    ds = d[:, 0] * np.cos(th_mid) + d[:, 1] * np.sin(th_mid)
    return ds - dth * track_width_m / 2, ds + dth * track_width_m / 2


def _integrate(dl: F64, dr: F64, b: float, start: F64) -> F64:
    ds = 0.5 * (dl + dr)
    dth = (dr - dl) / b
    th = start[2] + np.concatenate([[0.0], np.cumsum(dth)])
    mid = th[:-1] + dth / 2
    x = start[0] + np.concatenate([[0.0], np.cumsum(ds * np.cos(mid))])
    y = start[1] + np.concatenate([[0.0], np.cumsum(ds * np.sin(mid))])
    return np.column_stack([x, y, th])


def calibrate_odometry(odom_stamps_s: ArrayLike, odom_poses: ArrayLike,
                       ref_stamps_s: ArrayLike, ref_poses: ArrayLike, track_width_m: float,
                       segment_s: float = 10.0) -> OdometryCalibration:
    """Fit left / right wheel-radius scales and the track scale (see the module docstring).

    Parameters
    ----------
    odom_stamps_s : array (N,)
        Times of the odometry poses, s.
    odom_poses : array (N, 3)
        Wheel-odometry poses (x_m, y_m, yaw_rad) of base_link in the odom frame.
    ref_stamps_s : array (M,)
        Times of the reference poses, s, increasing.
    ref_poses : array (M, 3)
        Reference (ground-truth) poses (x_m, y_m, yaw_rad), any fixed frame.
    track_width_m : float
        The nominal track width the odometry was computed with, m.
    segment_s : float
        Length of the segments whose relative motions are compared, s.

    Raises
    ------
    InputError
        The run is too short, does not turn or does not overlap the reference in time.
    """
    from scipy.optimize import least_squares  # scipy: a core dependency

    to = np.asarray(odom_stamps_s, dtype=np.float64).reshape(-1)
    po = np.asarray(odom_poses, dtype=np.float64).reshape(-1, 3)
    tr = np.asarray(ref_stamps_s, dtype=np.float64).reshape(-1)
    pr = np.asarray(ref_poses, dtype=np.float64).reshape(-1, 3)
    if to.size < 3 or tr.size < 2:
        raise InputError("odometry calibration needs at least 3 odometry and 2 reference poses")
    inside = (to >= tr[0]) & (to <= tr[-1])
    if inside.sum() < 3:
        raise InputError("the odometry and the reference trajectory do not overlap in time")
    to, po = to[inside], po[inside]
    ref = interpolate_poses(tr, pr, to)
    dl, dr = wheel_travel_from_poses(po, track_width_m)
    if np.abs(np.diff(np.unwrap(ref[:, 2]))).sum() < np.radians(90):
        raise InputError("the run turns less than 90 deg in total: the track width cannot be "
                         "calibrated (drive UMBmark's squares both ways)")
    # segment anchors every segment_s seconds
    anchors = np.searchsorted(to, np.arange(to[0], to[-1], segment_s))
    anchors = np.unique(np.append(anchors, to.size - 1))
    if anchors.size < 2:
        raise InputError(f"the run is shorter than one segment ({segment_s} s)")
    a0, a1 = anchors[:-1], anchors[1:]
    rel_ref = between(ref[a0], ref[a1])

    def residual(theta: F64) -> F64:
        sl, sr, sb = theta
        est = _integrate(sl * dl, sr * dr, sb * track_width_m, np.zeros(3))
        rel = between(est[a0], est[a1])
        e = rel - rel_ref
        e[:, 2] = wrap_angle(e[:, 2])
        return e.ravel()

    def stats(theta: F64) -> tuple[float, float]:
        e = residual(theta).reshape(-1, 3)
        return (float(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1)))),
                float(np.sqrt(np.mean(e[:, 2] ** 2))))

    x0 = np.ones(3)
    sol = least_squares(residual, x0, x_scale=1.0, bounds=([0.5, 0.5, 0.2], [2.0, 2.0, 5.0]))
    b_m, b_rad = stats(x0)
    a_m, a_rad = stats(sol.x)
    return OdometryCalibration(float(sol.x[0]), float(sol.x[1]), float(sol.x[2]),
                               b_m, a_m, b_rad, a_rad, int(a0.size))
