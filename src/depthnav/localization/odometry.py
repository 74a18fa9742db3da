"""Wheel odometry for differential and skid-steer drives, with covariance growth.

Frames (REP 105): the odometry pose is ``base_link`` in ``odom`` (x forward, y left, yaw
counter-clockwise, m / rad), starting at the origin unless a start pose is given.

Model (thesis ch. 3.4 / digest section 6): per step the left and right wheel travels
``ds_l``, ``ds_r`` (m) give ``ds = (ds_r + ds_l) / 2`` and ``dtheta = (ds_r - ds_l) / b``,
with ``b`` the (effective) track width; a skid-steer platform averages the wheels of each
side and uses a larger, calibrated effective track.  The pose integrates the step along the
mid-point heading (second-order Runge-Kutta, exact for straight lines, O(dtheta^3) on arcs)
or exactly along the arc (``exact_arc=True``).

Covariance: the wheel travels get independent variances ``k_r * |ds_r|`` and
``k_l * |ds_l|`` (m^2; the Siegwart-Nourbakhsh error model) and are propagated with the
step's Jacobians: ``P' = Fp P Fp^T + Fw diag(k_r|ds_r|, k_l|ds_l|) Fw^T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError

__all__ = [
    "OdometryConfig",
    "WheelOdometry",
    "integrate_wheel_travel",
    "ticks_to_travel",
    "wheel_speeds_to_travel",
]

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class OdometryConfig:
    """Drive geometry (nominal figures the odometry assumes).

    Attributes
    ----------
    drive : {"differential", "skid_steer"}
    wheel_radius_m : float
        Nominal wheel radius (both sides); ``wheel_radius_left_scale`` /
        ``wheel_radius_right_scale`` multiply it (calibration output).
    track_width_m : float
        Effective track ``b`` (skid steer: the calibrated effective track, larger than the
        geometric one).
    ticks_per_rev : int
        Encoder ticks per wheel revolution.
    k_left_m, k_right_m : float
        Wheel-travel variance per metre travelled (m^2 / m).
    exact_arc : bool
        Integrate along the exact arc instead of the mid-point heading.
    """

    drive: str = "differential"
    wheel_radius_m: float = 0.1
    track_width_m: float = 0.5
    ticks_per_rev: int = 4096
    wheel_radius_left_scale: float = 1.0
    wheel_radius_right_scale: float = 1.0
    k_left_m: float = 1e-4
    k_right_m: float = 1e-4
    exact_arc: bool = False

    def __post_init__(self) -> None:
        if self.drive not in ("differential", "skid_steer"):
            raise ConfigError(f"drive must be 'differential' or 'skid_steer', got {self.drive!r}")
        for name in ("wheel_radius_m", "track_width_m", "wheel_radius_left_scale",
                     "wheel_radius_right_scale"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a finite number > 0, got {v!r}")
        for name in ("k_left_m", "k_right_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {v!r}")
        if isinstance(self.ticks_per_rev, bool) or not isinstance(self.ticks_per_rev, int) \
                or self.ticks_per_rev < 1:
            raise ConfigError(f"ticks_per_rev must be an integer >= 1, got {self.ticks_per_rev!r}")

    @classmethod
    def from_robot(cls, spec: object) -> OdometryConfig:
        """Nominal odometry of a :class:`depthnav.sim.RobotSpec` (what its encoders assume)."""
        return cls(drive=spec.drive, wheel_radius_m=spec.wheel_radius_m,  # type: ignore[attr-defined]
                   track_width_m=spec.odom_track_width_m,  # type: ignore[attr-defined]
                   ticks_per_rev=spec.ticks_per_rev)  # type: ignore[attr-defined]

    @property
    def m_per_tick_left(self) -> float:
        r = self.wheel_radius_m * self.wheel_radius_left_scale
        return 2 * math.pi * r / self.ticks_per_rev

    @property
    def m_per_tick_right(self) -> float:
        r = self.wheel_radius_m * self.wheel_radius_right_scale
        return 2 * math.pi * r / self.ticks_per_rev


def ticks_to_travel(ticks_left: ArrayLike, ticks_right: ArrayLike, cfg: OdometryConfig
                    ) -> tuple[F64, F64]:
    """Cumulative encoder counts ``(N,)`` (a skid steer: each side's mean) -> per-step
    wheel travels ``(N-1,)`` in metres.  Counter wrap-around is not undone here.

    Parameters
    ----------
    ticks_left, ticks_right : array (N,)
        Cumulative encoder counts of the left and right wheel (side).
    cfg : OdometryConfig
        Gives the metres per tick of each side.

    Raises
    ------
    InputError
        The two arrays differ in shape.
    """
    tl = np.asarray(ticks_left, dtype=np.float64).reshape(-1)
    tr = np.asarray(ticks_right, dtype=np.float64).reshape(-1)
    if tl.shape != tr.shape:
        raise InputError(f"left and right tick arrays differ in shape: {tl.shape} vs {tr.shape}")
    return np.diff(tl) * cfg.m_per_tick_left, np.diff(tr) * cfg.m_per_tick_right


def wheel_speeds_to_travel(stamps_s: ArrayLike, omega_left_radps: ArrayLike,
                           omega_right_radps: ArrayLike, cfg: OdometryConfig
                           ) -> tuple[F64, F64]:
    """Wheel angular speeds ``(N,)`` (rad/s) at ``stamps_s`` -> per-step travels ``(N-1,)``
    (trapezoidal rule over each interval).

    Parameters
    ----------
    stamps_s : array (N,)
        Sample times, s, not decreasing.
    omega_left_radps, omega_right_radps : array (N,)
        Angular speeds of the left and right wheel, rad/s (positive: forward).
    cfg : OdometryConfig
        Gives the (scaled) wheel radii.

    Raises
    ------
    InputError
        Lengths differ or the stamps decrease.
    """
    t = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
    wl = np.asarray(omega_left_radps, dtype=np.float64).reshape(-1)
    wr = np.asarray(omega_right_radps, dtype=np.float64).reshape(-1)
    if not (t.shape == wl.shape == wr.shape):
        raise InputError("stamps and wheel speeds must have the same length")
    dt = np.diff(t)
    if np.any(dt < 0):
        raise InputError("wheel speed stamps must not decrease")
    rl = cfg.wheel_radius_m * cfg.wheel_radius_left_scale
    rr = cfg.wheel_radius_m * cfg.wheel_radius_right_scale
    return (0.5 * (wl[1:] + wl[:-1]) * dt * rl, 0.5 * (wr[1:] + wr[:-1]) * dt * rr)


def integrate_wheel_travel(ds_left_m: ArrayLike, ds_right_m: ArrayLike, cfg: OdometryConfig,
                           start: ArrayLike = (0.0, 0.0, 0.0), with_covariance: bool = False
                           ) -> F64 | tuple[F64, F64]:
    """Integrate per-step wheel travels ``(N,)`` into poses ``(N+1, 3)`` (start included).

    With ``with_covariance`` also returns the pose covariances ``(N+1, 3, 3)`` (start: 0).
    The headings are a cumulative sum (vectorised); positions follow in one pass.

    Parameters
    ----------
    ds_left_m, ds_right_m : array (N,)
        Per-step travel of the left and right wheel, m.
    cfg : OdometryConfig
        Track width, arc model and the wheel error coefficients.
    start : (x_m, y_m, yaw_rad)
        The start pose of base_link in odom.
    with_covariance : bool
        Also propagate the pose covariance.

    Raises
    ------
    InputError
        The arrays differ in shape or hold non-finite values.
    """
    dl = np.asarray(ds_left_m, dtype=np.float64).reshape(-1)
    dr = np.asarray(ds_right_m, dtype=np.float64).reshape(-1)
    if dl.shape != dr.shape:
        raise InputError(f"left and right travel arrays differ in shape: {dl.shape} vs {dr.shape}")
    if not (np.all(np.isfinite(dl)) and np.all(np.isfinite(dr))):
        raise InputError("wheel travels hold NaN or infinite values")
    s0 = np.asarray(start, dtype=np.float64).reshape(3)
    b = cfg.track_width_m
    ds = 0.5 * (dr + dl)
    dth = (dr - dl) / b
    th = s0[2] + np.concatenate([[0.0], np.cumsum(dth)])
    th_mid = th[:-1] + 0.5 * dth
    if cfg.exact_arc:
        # chord length of the arc: ds * sinc(dth / 2)
        chord = ds * np.sinc(dth / (2 * np.pi))
        dx, dy = chord * np.cos(th_mid), chord * np.sin(th_mid)
    else:
        dx, dy = ds * np.cos(th_mid), ds * np.sin(th_mid)
    poses = np.empty((dl.size + 1, 3))
    poses[:, 0] = s0[0] + np.concatenate([[0.0], np.cumsum(dx)])
    poses[:, 1] = s0[1] + np.concatenate([[0.0], np.cumsum(dy)])
    poses[:, 2] = th
    if not with_covariance:
        return poses
    cov = np.zeros((dl.size + 1, 3, 3))
    P = np.zeros((3, 3))
    c, s = np.cos(th_mid), np.sin(th_mid)
    for i in range(dl.size):
        Fp = np.array([[1.0, 0.0, -ds[i] * s[i]], [0.0, 1.0, ds[i] * c[i]], [0.0, 0.0, 1.0]])
        # d(dx, dy, dth) / d(ds_r, ds_l)
        a = 0.5 * c[i] - ds[i] * s[i] / (2 * b)
        a2 = 0.5 * c[i] + ds[i] * s[i] / (2 * b)
        e = 0.5 * s[i] + ds[i] * c[i] / (2 * b)
        e2 = 0.5 * s[i] - ds[i] * c[i] / (2 * b)
        Fw = np.array([[a, a2], [e, e2], [1.0 / b, -1.0 / b]])
        Q = np.diag([cfg.k_right_m * abs(dr[i]), cfg.k_left_m * abs(dl[i])])
        P = Fp @ P @ Fp.T + Fw @ Q @ Fw.T
        P = 0.5 * (P + P.T)
        cov[i + 1] = P
    return poses, cov


class WheelOdometry:
    """Incremental wheel odometry: feed cumulative ticks (or wheel speeds), read the pose.

    ``pose(t_s)`` returns the latest ``(x_m, y_m, yaw_rad)`` of base_link in ``odom``
    (composed onto ``start``), ``covariance`` the 3 x 3 pose covariance, ``velocity(t_s)``
    the body twist ``(vx_mps, vy_mps, wz_radps)`` of the last step.
    """

    def __init__(self, cfg: OdometryConfig, start: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        self.cfg = cfg
        self._pose = np.asarray(start, dtype=np.float64).reshape(3).copy()
        self.covariance = np.zeros((3, 3))
        self._ticks: tuple[float, float] | None = None
        self._t: float | None = None
        self._vel = np.zeros(3)

    def update_travel(self, t_s: float, ds_left_m: float, ds_right_m: float) -> np.ndarray:
        """Advance by one step of wheel travels ``ds_left_m``, ``ds_right_m`` (m) at time
        ``t_s`` (s, for the velocity); returns the new pose."""
        poses, cov = integrate_wheel_travel([ds_left_m], [ds_right_m], self.cfg, self._pose,
                                            with_covariance=True)
        th = self._pose[2]
        Fp = np.eye(3)
        ds = 0.5 * (ds_left_m + ds_right_m)
        dth = (ds_right_m - ds_left_m) / self.cfg.track_width_m
        Fp[0, 2] = -ds * math.sin(th + dth / 2)
        Fp[1, 2] = ds * math.cos(th + dth / 2)
        self.covariance = Fp @ self.covariance @ Fp.T + cov[1]
        self.covariance = 0.5 * (self.covariance + self.covariance.T)
        if self._t is not None and t_s > self._t:
            dt = t_s - self._t
            self._vel = np.array([ds / dt, 0.0, dth / dt])
        self._t = float(t_s)
        self._pose = poses[1]
        return self._pose.copy()

    def update_ticks(self, t_s: float, ticks_left: int, ticks_right: int) -> np.ndarray:
        """Cumulative encoder counts ``ticks_left``, ``ticks_right`` at ``t_s`` (s); the first
        call only sets the reference.  Returns the new pose."""
        if self._ticks is None:
            self._ticks = (float(ticks_left), float(ticks_right))
            self._t = float(t_s)
            return self._pose.copy()
        dl = (ticks_left - self._ticks[0]) * self.cfg.m_per_tick_left
        dr = (ticks_right - self._ticks[1]) * self.cfg.m_per_tick_right
        self._ticks = (float(ticks_left), float(ticks_right))
        return self.update_travel(t_s, dl, dr)

    def pose(self, t_s: float | None = None) -> np.ndarray:
        """The latest pose ``(x_m, y_m, yaw_rad)`` of base_link in odom (``t_s`` unused)."""
        return self._pose.copy()

    def velocity(self, t_s: float | None = None) -> np.ndarray:
        """The last step's body twist ``(vx_mps, vy_mps, wz_radps)`` (``t_s`` unused)."""
        return self._vel.copy()
