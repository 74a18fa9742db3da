"""robot_localization's ekf / ukf node semantics over the 15-state filters of
:mod:`depthnav.localization.kalman`.

Inputs are named as robot_localization names them: ``odomN`` (nav_msgs/Odometry: pose in
the world frame, twist in the body frame), ``imuN`` (sensor_msgs/Imu: orientation, body
rates, body accelerations), ``poseN`` (PoseWithCovarianceStamped), ``twistN``
(TwistWithCovarianceStamped).  Each has a 15-boolean ``_config`` in state order, and
``_differential`` (consecutive poses become a body velocity), ``_relative`` (poses relative
to the first one), ``_pose_rejection_threshold`` / ``_twist_rejection_threshold`` /
``_angular_velocity_rejection_threshold`` / ``_linear_acceleration_rejection_threshold``
(Mahalanobis distances), ``imuN_remove_gravitational_acceleration``.

A :class:`Measurement` carries the full 15-vector the message provides (NaN where the
message has nothing) and its 15 x 15 covariance; :class:`FusionFilter` selects the
configured entries, predicts to the measurement time, fuses, and outputs the state at
``frequency`` Hz.  Measurements must come in time order (a bag is played in log order);
one older than the filter's time is fused at the filter's time (robot_localization without
``smooth_lagged_data``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError
from depthnav.localization.kalman import (
    DEFAULT_PROCESS_NOISE,
    EKF,
    STATE_SIZE,
    TWO_D_INDICES,
    UKF,
)

__all__ = [
    "PLANAR_PROCESS_NOISE",
    "FilterConfig",
    "FilterOutput",
    "FusionFilter",
    "Measurement",
    "SensorConfig",
    "rpy_from_quaternion",
]

F64 = NDArray[np.float64]
SENSOR_KINDS = ("odom", "imu", "pose", "twist")
GRAVITY_MPS2 = 9.80665
#: process noise for a planar robot whose heading is integrated from a measured yaw rate:
#: robot_localization's defaults on the velocities and accelerations, but small on x, y and
#: yaw.  With the defaults (0.06 rad^2/s on yaw) an unmeasured yaw's variance grows to
#: several rad^2 in a minute, and the unscented transform at alpha 1e-3 (a second-order
#: expansion) then moves the mean *backwards* (E[cos yaw] ~ 1 - var / 2 < 0).
PLANAR_PROCESS_NOISE = tuple(np.diag([1e-3, 1e-3, 0.06, 0.03, 0.03, 1e-4, 0.025, 0.025, 0.04,
                                      0.01, 0.01, 0.02, 0.01, 0.01, 0.015]).ravel())
#: state entries each message kind can provide
PROVIDES: dict[str, tuple[int, ...]] = {
    "odom": tuple(range(12)),
    "imu": (3, 4, 5, 9, 10, 11, 12, 13, 14),
    "pose": tuple(range(6)),
    "twist": tuple(range(6, 12)),
}


def rpy_from_quaternion(q_xyzw: ArrayLike) -> F64:
    """``(..., 3)`` roll, pitch, yaw (rad, ZYX Euler) of unit quaternions ``x, y, z, w``."""
    q = np.asarray(q_xyzw, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


@dataclass(frozen=True)
class SensorConfig:
    """One robot_localization input (``odom0``, ``imu1``...)."""

    name: str
    topic: str
    config: tuple[bool, ...]
    differential: bool = False
    relative: bool = False
    pose_rejection_threshold: float = math.inf
    twist_rejection_threshold: float = math.inf
    remove_gravitational_acceleration: bool = False

    def __post_init__(self) -> None:
        kind = self.kind
        if kind not in SENSOR_KINDS:
            raise ConfigError(f"sensor name {self.name!r} must start with one of "
                              f"{', '.join(SENSOR_KINDS)} and end in a number")
        if len(self.config) != STATE_SIZE or not all(isinstance(b, bool) for b in self.config):
            raise ConfigError(f"{self.name}_config must be 15 booleans, got {list(self.config)!r}")
        for f in ("pose_rejection_threshold", "twist_rejection_threshold"):
            v = getattr(self, f)
            if not (isinstance(v, int | float) and v > 0):
                raise ConfigError(f"{self.name}_{f} must be > 0, got {v!r}")

    @property
    def kind(self) -> str:
        return self.name.rstrip("0123456789")

    def indices(self, two_d_mode: bool) -> np.ndarray:
        """State indices this sensor fuses: those its kind provides and its ``config``
        enables, without the out-of-plane ones (z, roll, pitch, vz, vroll, vpitch, az)
        when ``two_d_mode``."""
        idx = [i for i in PROVIDES.get(self.kind, ()) if self.config[i]]
        if two_d_mode:
            idx = [i for i in idx if i not in TWO_D_INDICES]
        return np.array(idx, dtype=np.int64)


@dataclass(frozen=True)
class FilterConfig:
    """A robot_localization ekf / ukf node's parameters (units: Hz, s)."""

    filter_type: str = "ekf"
    frequency_hz: float = 30.0
    sensor_timeout_s: float | None = None  # default 1 / frequency
    two_d_mode: bool = False
    process_noise_covariance: tuple[float, ...] = tuple(DEFAULT_PROCESS_NOISE.ravel())
    initial_estimate_covariance: tuple[float, ...] = tuple((np.eye(STATE_SIZE) * 1e-9).ravel())
    initial_state: tuple[float, ...] = (0.0,) * STATE_SIZE
    sensors: tuple[SensorConfig, ...] = ()
    alpha: float = 1e-3
    kappa: float = 0.0
    beta: float = 2.0
    map_frame: str = "map"
    odom_frame: str = "odom"
    base_link_frame: str = "base_link"
    world_frame: str = "odom"

    def __post_init__(self) -> None:
        if self.filter_type not in ("ekf", "ukf"):
            raise ConfigError(f"filter_type must be 'ekf' or 'ukf', got {self.filter_type!r}")
        if not (isinstance(self.frequency_hz, int | float) and 0 < self.frequency_hz <= 1e4):
            raise ConfigError(f"frequency must be in (0, 10000] Hz, got {self.frequency_hz!r}")
        if self.sensor_timeout_s is not None and not self.sensor_timeout_s > 0:
            raise ConfigError(f"sensor_timeout must be > 0 s, got {self.sensor_timeout_s!r}")
        for name in ("process_noise_covariance", "initial_estimate_covariance"):
            v = getattr(self, name)
            if len(v) != STATE_SIZE * STATE_SIZE:
                raise ConfigError(f"{name} must have 225 entries (15 x 15), got {len(v)}")
        if len(self.initial_state) != STATE_SIZE:
            raise ConfigError(f"initial_state must have 15 entries, got {len(self.initial_state)}")

    @property
    def timeout_s(self) -> float:
        if self.sensor_timeout_s is not None:
            return self.sensor_timeout_s
        return 1.0 / self.frequency_hz

    def build(self) -> EKF | UKF:
        """The :class:`EKF` or :class:`UKF` (``filter_type``) with these noises and this
        initial state."""
        Q = np.asarray(self.process_noise_covariance, dtype=np.float64).reshape(15, 15)
        P0 = np.asarray(self.initial_estimate_covariance, dtype=np.float64).reshape(15, 15)
        if self.filter_type == "ukf":
            f: EKF | UKF = UKF(Q, P0, self.two_d_mode, alpha=self.alpha, kappa=self.kappa,
                               beta=self.beta)
        else:
            f = EKF(Q, P0, self.two_d_mode)
        f.set_state(self.initial_state)
        return f


@dataclass
class Measurement:
    """One message as the filter sees it: ``values`` (15,) with NaN where the message has
    no data, ``covariance`` (15, 15), ``t_s`` the header stamp, ``sensor`` the input name
    (``odom0``...)."""

    t_s: float
    sensor: str
    values: F64
    covariance: F64

    @classmethod
    def from_odometry(cls, t_s: float, sensor: str, xyz: ArrayLike, q_xyzw: ArrayLike,
                      lin: ArrayLike, ang: ArrayLike, pose_cov: ArrayLike | None = None,
                      twist_cov: ArrayLike | None = None) -> Measurement:
        """From a nav_msgs/Odometry's fields.

        Parameters
        ----------
        t_s : float
            The header stamp, s.
        sensor : str
            The input name (``odom0``...).
        xyz : array (3,)
            Position, m, in the message's world frame (REP 105: odom or map).
        q_xyzw : array (4,)
            Orientation quaternion ``(x, y, z, w)``, converted to roll, pitch, yaw.
        lin : array (3,)
            Linear velocity, m/s, body frame (child_frame_id).
        ang : array (3,)
            Angular velocity, rad/s, body frame.
        pose_cov, twist_cov : array (36,) or (6, 6), optional
            The pose and twist covariances (row-major, ROS order); zero when absent.
        """
        v = np.full(STATE_SIZE, np.nan)
        v[0:3] = np.asarray(xyz, dtype=np.float64)
        v[3:6] = rpy_from_quaternion(q_xyzw)
        v[6:9] = np.asarray(lin, dtype=np.float64)
        v[9:12] = np.asarray(ang, dtype=np.float64)
        C = np.zeros((STATE_SIZE, STATE_SIZE))
        if pose_cov is not None:
            C[0:6, 0:6] = np.asarray(pose_cov, dtype=np.float64).reshape(6, 6)
        if twist_cov is not None:
            C[6:12, 6:12] = np.asarray(twist_cov, dtype=np.float64).reshape(6, 6)
        return cls(float(t_s), sensor, v, C)

    @classmethod
    def from_imu(cls, t_s: float, sensor: str, q_xyzw: ArrayLike | None, ang: ArrayLike,
                 acc: ArrayLike, orientation_cov: ArrayLike | None = None,
                 ang_cov: ArrayLike | None = None, acc_cov: ArrayLike | None = None
                 ) -> Measurement:
        """From a sensor_msgs/Imu's fields.

        Parameters
        ----------
        t_s : float
            The header stamp, s.
        sensor : str
            The input name (``imu0``...).
        q_xyzw : array (4,) or None
            Orientation quaternion ``(x, y, z, w)`` in the world frame; None when the IMU
            gives none.
        ang : array (3,)
            Angular velocity, rad/s, body frame.
        acc : array (3,)
            Linear acceleration, m/s^2, body frame.
        orientation_cov, ang_cov, acc_cov : array (9,) or (3, 3), optional
            The three covariances (row-major); zero when absent.
        """
        v = np.full(STATE_SIZE, np.nan)
        C = np.zeros((STATE_SIZE, STATE_SIZE))
        if q_xyzw is not None:
            v[3:6] = rpy_from_quaternion(q_xyzw)
            if orientation_cov is not None:
                C[3:6, 3:6] = np.asarray(orientation_cov, dtype=np.float64).reshape(3, 3)
        v[9:12] = np.asarray(ang, dtype=np.float64)
        v[12:15] = np.asarray(acc, dtype=np.float64)
        if ang_cov is not None:
            C[9:12, 9:12] = np.asarray(ang_cov, dtype=np.float64).reshape(3, 3)
        if acc_cov is not None:
            C[12:15, 12:15] = np.asarray(acc_cov, dtype=np.float64).reshape(3, 3)
        return cls(float(t_s), sensor, v, C)


@dataclass(frozen=True)
class FilterOutput:
    """The filter's state at ``t_s``: ``state`` (15,), ``covariance`` (15, 15)."""

    t_s: float
    state: F64
    covariance: F64

    @property
    def pose_2d(self) -> F64:
        return self.state[[0, 1, 5]].copy()


def _rel_pose(first: F64, cur: F64) -> F64:
    """``cur`` expressed relative to ``first`` (planar part as SE(2), the rest subtracted)."""
    out = cur - first
    c, s = math.cos(first[5]), math.sin(first[5])
    dx, dy = cur[0] - first[0], cur[1] - first[1]
    out[0], out[1] = c * dx + s * dy, -s * dx + c * dy
    out[3:6] = (out[3:6] + np.pi) % (2 * np.pi) - np.pi
    return out


@dataclass
class _SensorState:
    first_pose: F64 | None = None
    prev_pose: F64 | None = None
    prev_cov: F64 | None = None
    prev_t: float | None = None
    last_t: float | None = None


class FusionFilter:
    """A robot_localization node: ``process(measurement)`` in time order, ``output(t)``.

    The pose it reports is ``base_link`` in ``world_frame`` (``odom`` for a local filter,
    ``map`` when absolute pose inputs are fused), ``(x_m, y_m, yaw_rad)``.
    """

    def __init__(self, cfg: FilterConfig) -> None:
        self.cfg = cfg
        self.filter = cfg.build()
        self.t_s: float | None = None
        self._sensors = {s.name: s for s in cfg.sensors}
        self._state = {s.name: _SensorState() for s in cfg.sensors}
        self.fused = 0
        self.rejected = 0

    # ------------------------------------------------------------------ time
    def predict_to(self, t_s: float) -> None:
        """Advance the filter to ``t_s`` (s); the first call only sets the time, an earlier
        time is a no-op."""
        if self.t_s is None:
            self.t_s = float(t_s)
            return
        dt = float(t_s) - self.t_s
        if dt > 0:
            self.filter.predict(dt)
            self.t_s = float(t_s)

    def output(self, t_s: float | None = None) -> FilterOutput:
        """The state predicted to ``t_s`` (the filter itself is advanced, as the node does
        at every ``frequency`` tick)."""
        if t_s is not None:
            self.predict_to(t_s)
        return FilterOutput(self.t_s if self.t_s is not None else 0.0,
                            self.filter.x.copy(), self.filter.P.copy())

    # ------------------------------------------------------------------ fusion
    def process(self, m: Measurement) -> bool:
        """Fuse one measurement (unknown sensors are ignored); False when rejected."""
        sc = self._sensors.get(m.sensor)
        if sc is None:
            return False
        st = self._state[m.sensor]
        self.predict_to(max(m.t_s, self.t_s if self.t_s is not None else m.t_s))
        values = np.asarray(m.values, dtype=np.float64).copy()
        cov = np.asarray(m.covariance, dtype=np.float64).copy()
        if sc.kind == "imu" and sc.remove_gravitational_acceleration and \
                np.all(np.isfinite(values[12:15])):
            rpy = values[3:6] if np.all(np.isfinite(values[3:6])) else self.filter.x[3:6]
            values[12:15] -= _gravity_in_body(rpy)
        idx = sc.indices(self.cfg.two_d_mode)
        pose_idx = idx[idx < 6]
        other_idx = idx[idx >= 6]
        ok = True
        if pose_idx.size and np.all(np.isfinite(values[pose_idx])):
            pose_vals = values[0:6].copy()
            pose_vals[~np.isfinite(pose_vals)] = 0.0
            if sc.relative:
                if st.first_pose is None:
                    st.first_pose = pose_vals.copy()
                pose_vals = _rel_pose(st.first_pose, pose_vals)
            if sc.differential:
                ok &= self._fuse_differential(sc, st, m.t_s, pose_vals, cov[0:6, 0:6], pose_idx)
            else:
                ok &= self._fuse(pose_idx, pose_vals[pose_idx],
                                 cov[np.ix_(pose_idx, pose_idx)], sc.pose_rejection_threshold)
        if other_idx.size:
            finite = np.isfinite(values[other_idx])
            use = other_idx[finite]
            if use.size:
                ok &= self._fuse(use, values[use], cov[np.ix_(use, use)],
                                 sc.twist_rejection_threshold)
        st.last_t = m.t_s
        return bool(ok)

    def _fuse(self, idx: np.ndarray, z: F64, R: F64, threshold: float) -> bool:
        good = self.filter.update(idx, z, R, threshold)
        if good:
            self.fused += 1
        else:
            self.rejected += 1
        return good

    def _fuse_differential(self, sc: SensorConfig, st: _SensorState, t_s: float, pose: F64,
                           cov: F64, pose_idx: np.ndarray) -> bool:
        """Consecutive poses -> a body-frame velocity of the configured entries (as
        robot_localization's ``_differential``)."""
        prev, prev_cov, prev_t = st.prev_pose, st.prev_cov, st.prev_t
        st.prev_pose, st.prev_cov, st.prev_t = pose.copy(), cov.copy(), t_s
        if prev is None or prev_t is None or prev_cov is None or t_s <= prev_t:
            return True
        dt = t_s - prev_t
        delta = _rel_pose(prev, pose)
        vel = delta / dt
        vidx = pose_idx + 6
        R = (prev_cov + cov)[np.ix_(pose_idx, pose_idx)] / (dt * dt)
        return self._fuse(vidx, vel[pose_idx], R, sc.twist_rejection_threshold)

    # ------------------------------------------------------------------ batch
    def run(self, measurements: Iterable[Measurement], start_s: float | None = None,
            end_s: float | None = None) -> Iterator[FilterOutput]:
        """Fuse time-ordered ``measurements`` (:class:`Measurement`); yield the output at
        every ``frequency`` tick between the first measurement (or ``start_s``, s) and the
        last (or ``end_s``, s)."""
        period = 1.0 / self.cfg.frequency_hz
        next_tick: float | None = start_s
        for m in measurements:
            if next_tick is None:
                next_tick = m.t_s
            while next_tick <= m.t_s:
                if self.t_s is not None:
                    yield self.output(next_tick)
                next_tick += period
            self.process(m)
        if self.t_s is not None and next_tick is not None:
            stop = end_s if end_s is not None else self.t_s
            while next_tick <= stop + 1e-12:
                yield self.output(next_tick)
                next_tick += period


def _gravity_in_body(rpy: F64) -> F64:
    """The accelerometer reading gravity causes in the body frame (ENU, z up: +g on z)."""
    r, p = rpy[0], rpy[1]
    return GRAVITY_MPS2 * np.array([-math.sin(p), math.cos(p) * math.sin(r),
                                    math.cos(p) * math.cos(r)])
