"""Adaptive Monte Carlo localization with ROS 1 amcl / nav2_amcl semantics.

The filter keeps particles ``(N, 3)`` of base_link in the map frame (REP 105) with
normalised weights.  :meth:`Amcl.update` takes the odometry pose (base_link in odom) and any
number of scans (each with its laser pose in base_link: the laser ``/scan`` and the
converted depth scan ``/scan2`` at once, or one of them); as amcl it

1. updates only when the odometry moved more than ``update_min_d`` in x or y or
   ``update_min_a`` in yaw since the last update (or on the first scan, after a reset, or
   when :meth:`request_nomotion_update` was called);
2. moves the particles with the motion model (``differential`` / ``omnidirectional`` and
   ROS 1's ``diff`` / ``omni`` / ``*-corrected``, see :mod:`amcl_models`);
3. weights them with the laser model of every scan (tempered after global localization
   when ``global_temperature`` > 1) and tracks ``w_slow`` / ``w_fast``
   (``recovery_alpha_slow`` / ``_fast``);
4. every ``resample_interval`` updates (with ``selective_resampling`` only when the
   effective sample size is below N / 2), resamples with KLD sampling (``pf_err``,
   ``pf_z``, ``min_particles`` .. ``max_particles``, histogram bins 0.5 m x 0.5 m x 10 deg),
   drawing a uniform free-space particle with probability ``max(0, 1 - w_fast / w_slow)``
   (multinomial as amcl, or ``systematic``);
5. estimates the pose as the weighted mean of the heaviest cluster of occupied bins.

A :class:`JumpDetector` flags estimates that leap further than the odometry moved (the
thesis' AMCL jumped to wrong places at 50 s and 215 s).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import ConfigError, InputError
from depthnav.geometry.se2 import compose, inverse, wrap_angle
from depthnav.localization import _amcl_kernels as K
from depthnav.localization.amcl_models import (
    MOTION_MODELS,
    AmclMap,
    beam_select,
    motion_parameters,
    sensor_poses_in_grid,
)

__all__ = [
    "Amcl",
    "AmclConfig",
    "AmclEstimate",
    "JumpDetector",
    "JumpEvent",
    "kld_limit",
    "kld_resample_numpy",
]

log = logging.getLogger(__name__)
F64 = NDArray[np.float64]
LASER_MODELS = ("likelihood_field", "likelihood_field_prob", "beam")
RESAMPLE_METHODS = ("multinomial", "systematic")
MAX_BIN_CELLS = 8_000_000
BIN_XY_M = 0.5
BIN_TH_RAD = math.radians(10.0)
N_YAW_BINS = 36
HYP_FAR_M = 1.0  # an alternative hypothesis is this far from the estimate, or
HYP_FAR_RAD = 0.5  # turned this much
HYP_CANDIDATES = 5  # uniform candidates scored per hypothesis refreshed
HYP_ROUGHEN = np.array([0.05, 0.05, 0.02])  # the hypotheses' jitter after resampling


@dataclass(frozen=True)
class AmclConfig:
    """nav2_amcl parameters (ROS 1 names are mapped on reading, see params); SI units.

    ``laser_max_range_m`` / ``laser_min_range_m`` <= 0 use each scan's own
    ``range_max`` / ``range_min``.  ``jump_distance_m`` / ``jump_angle_rad`` configure the
    jump detector (depthnav's own).  ``selective_resampling`` (Beluga AMCL's parameter):
    resample only when the effective sample size ``1 / sum w^2`` falls below half the
    particles.  ``resample_method``: ``multinomial`` (amcl's independent draws) or
    ``systematic`` (low-variance: the same KLD particle count, drawn with one random
    offset; depthnav's own).  ``global_temperature`` (depthnav's own; 1 = amcl): after
    global localization the laser likelihoods are tempered, ``p^(1 / T)``, starting at
    ``T = global_temperature`` and multiplied by ``temperature_decay`` per update down to
    1, so that the sparse uniform cloud is not collapsed onto a look-alike place before
    the evidence has accumulated; the recovery averages ``w_slow`` / ``w_fast`` restart when
    ``T`` reaches 1 (they would otherwise remember the uniform phase's low likelihoods
    and never see a kidnapping).  ``divergence_reset`` (depthnav's own; 0 = off): a
    divergence detector — the filter keeps bias-corrected exponential averages of the
    untempered per-beam (geometric-mean) likelihood ``sum_i w_i p_i^(1/beams)`` with
    ``recovery_alpha_slow`` / ``_fast`` (amcl's ``w_slow`` seeds itself with the first,
    often unrepresentative update, and ``p`` itself swings by orders of magnitude from place
    to place; both make ``w_fast / w_slow`` useless as a detector), and when
    ``1 - fast / slow`` exceeds ``divergence_reset`` (after 10 updates at T = 1) it restarts
    global localization, tempered again (:attr:`Amcl.resets` counts it).

    ``hypothesis_particles`` (depthnav's own; 0 = off): alternative hypotheses kept alive
    while tracking — a second, tempered particle set of this size moved with the same
    odometry and motion model, weighted by ``p^(1 / hypothesis_temperature)``, resampled
    systematically with a small roughening (0.05 m, 0.02 rad) and refreshed every update
    with a share ``hypothesis_random`` of uniform free-space poses (sensor-resetting /
    mixture MCL in the form of a shadow filter: it never weights the main filter).  At each
    update (at T = 1) the best per-beam likelihood ``p^(1/beams)`` of a hypothesis farther
    than 1 m or 0.5 rad from the predicted estimate is compared with the best of the main
    particles (the uniform candidates included: ``5 x`` the refreshed share, the best of them
    refresh the hypotheses); when it is ``hypothesis_ratio`` times higher for
    ``hypothesis_updates`` updates in a row, the main filter takes the hypotheses
    (weights by their untempered ``p``) — :attr:`Amcl.switches` counts it.  A kidnapping
    into a look-alike corridor is seen at the first niche that disagrees, and
    re-localizing takes no search.
    """

    min_particles: int = 500
    max_particles: int = 2000
    pf_err: float = 0.05
    pf_z: float = 0.99
    alpha1: float = 0.2
    alpha2: float = 0.2
    alpha3: float = 0.2
    alpha4: float = 0.2
    alpha5: float = 0.2
    robot_model_type: str = "differential"
    laser_model_type: str = "likelihood_field"
    max_beams: int = 60
    laser_max_range_m: float = 100.0
    laser_min_range_m: float = -1.0
    laser_likelihood_max_dist_m: float = 2.0
    z_hit: float = 0.5
    z_short: float = 0.05
    z_max: float = 0.05
    z_rand: float = 0.5
    sigma_hit_m: float = 0.2
    lambda_short: float = 0.1
    do_beamskip: bool = False
    beam_skip_distance_m: float = 0.5
    beam_skip_threshold: float = 0.3
    beam_skip_error_threshold: float = 0.9
    update_min_d_m: float = 0.25
    update_min_a_rad: float = 0.2
    resample_interval: int = 1
    selective_resampling: bool = False
    resample_method: str = "multinomial"
    recovery_alpha_slow: float = 0.0
    recovery_alpha_fast: float = 0.0
    global_temperature: float = 1.0
    temperature_decay: float = 0.95
    divergence_reset: float = 0.0
    hypothesis_particles: int = 0
    hypothesis_temperature: float = 60.0
    hypothesis_random: float = 0.1
    hypothesis_ratio: float = 1.05
    hypothesis_updates: int = 2
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_cov: tuple[float, float, float] = (0.5 * 0.5, 0.5 * 0.5, (math.pi / 12) ** 2)
    set_initial_pose: bool = False
    jump_distance_m: float = 0.5
    jump_angle_rad: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        def num(name: str, lo: float, hi: float = math.inf, lo_open: bool = False) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or v < lo or v > hi or (lo_open and v == lo):
                rng = f"{'(' if lo_open else '['}{lo}, {hi}]"
                raise ConfigError(f"{name} must be in {rng}, got {v!r}")

        for n in ("min_particles", "max_particles", "max_beams", "resample_interval"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{n} must be an integer >= 1, got {v!r}")
        if self.min_particles > self.max_particles:
            raise ConfigError(f"min_particles ({self.min_particles}) must be <= max_particles "
                              f"({self.max_particles})")
        num("pf_err", 0.0, 1.0, lo_open=True)
        num("pf_z", 0.0, 1.0, lo_open=True)
        for n in ("alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "z_hit", "z_short",
                  "z_max", "z_rand", "lambda_short", "update_min_d_m", "update_min_a_rad",
                  "beam_skip_distance_m"):
            num(n, 0.0)
        for n in ("recovery_alpha_slow", "recovery_alpha_fast", "beam_skip_threshold",
                  "beam_skip_error_threshold"):
            num(n, 0.0, 1.0)
        num("sigma_hit_m", 0.0, lo_open=True)
        num("global_temperature", 1.0)
        num("temperature_decay", 0.0, 1.0, lo_open=True)
        num("divergence_reset", 0.0, 1.0)
        for n, lo in (("hypothesis_particles", 0), ("hypothesis_updates", 1)):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ConfigError(f"{n} must be an integer >= {lo}, got {v!r}")
        num("hypothesis_temperature", 1.0)
        num("hypothesis_random", 0.0, 1.0)
        num("hypothesis_ratio", 1.0)
        num("laser_likelihood_max_dist_m", 0.0, lo_open=True)
        num("jump_distance_m", 0.0, lo_open=True)
        num("jump_angle_rad", 0.0, lo_open=True)
        if self.robot_model_type not in MOTION_MODELS:
            raise ConfigError(f"robot_model_type {self.robot_model_type!r} unknown; one of "
                              f"{', '.join(MOTION_MODELS)}")
        if self.resample_method not in RESAMPLE_METHODS:
            raise ConfigError(f"resample_method {self.resample_method!r} unknown; one of "
                              f"{', '.join(RESAMPLE_METHODS)}")
        if not isinstance(self.selective_resampling, bool):
            raise ConfigError("selective_resampling must be true or false, got "
                              f"{self.selective_resampling!r}")
        if self.laser_model_type not in LASER_MODELS:
            raise ConfigError(f"laser_model_type {self.laser_model_type!r} unknown; one of "
                              f"{', '.join(LASER_MODELS)}")
        if self.z_rand <= 0 and self.laser_model_type != "beam":
            raise ConfigError("z_rand must be > 0 for the likelihood-field models "
                              f"(log of zero otherwise), got {self.z_rand!r}")
        for n in ("initial_pose", "initial_cov"):
            v = tuple(getattr(self, n))
            if len(v) != 3 or not all(math.isfinite(float(x)) for x in v):
                raise ConfigError(f"{n} must be 3 finite numbers, got {v!r}")
        if any(float(c) < 0 for c in self.initial_cov):
            raise ConfigError(f"initial_cov must be >= 0, got {self.initial_cov!r}")

    @property
    def alphas(self) -> tuple[float, float, float, float, float]:
        return (self.alpha1, self.alpha2, self.alpha3, self.alpha4, self.alpha5)

    @classmethod
    def thesis(cls, **overrides: Any) -> AmclConfig:
        """The thesis' AMCL (digest section 6 / appendix C): 500-5000 particles, KLD 0.05 /
        0.99, update after 0.2 m or 0.05 rad, likelihood field with 30 beams, z_hit 0.5,
        z_rand 0.5, sigma_hit 0.2, max distance 2.0, recovery 0.01 / 0.1, odometry alphas
        2.5 with ROS 1's legacy ``diff`` model (where alphas scale standard deviations)."""
        base = cls(min_particles=500, max_particles=5000, pf_err=0.05, pf_z=0.99,
                   alpha1=2.5, alpha2=2.5, alpha3=2.5, alpha4=2.5, alpha5=2.5,
                   robot_model_type="diff", laser_model_type="likelihood_field",
                   max_beams=30, z_hit=0.5, z_rand=0.5, sigma_hit_m=0.2,
                   laser_likelihood_max_dist_m=2.0, update_min_d_m=0.2,
                   update_min_a_rad=0.05, recovery_alpha_slow=0.01, recovery_alpha_fast=0.1)
        return replace(base, **overrides)

    @classmethod
    def depthnav(cls, **overrides: Any) -> AmclConfig:
        """The thesis' AMCL with depthnav's motion and laser models: nav2's ``differential``
        model (ROS 1 ``diff-corrected``) with alphas 0.01, ``likelihood_field_prob`` with
        60 beams.  The thesis' alphas (2.5 on the legacy model, or even 0.05 here) spread the
        cloud far beyond the odometry's real error, and amcl's ``1 + sum pz^3`` weighs the
        few along-corridor features too weakly to pull it back; in the simulated loop this
        preset reaches 0.03 m mean / 0.11 m max error (docs/localization.md).  With 2000
        alternative hypotheses (``hypothesis_particles``; they draw from their own random
        stream, so the filter is the same as without them until they win) that must win
        3 updates in a row (``hypothesis_updates``: on the depth scan a far pose was 1.05x
        better for single updates, never for two, in the simulated loop)."""
        base = cls.thesis(robot_model_type="diff-corrected", alpha1=0.01, alpha2=0.01,
                          alpha3=0.01, alpha4=0.01, alpha5=0.01, max_beams=60,
                          laser_model_type="likelihood_field_prob", hypothesis_particles=2000,
                          hypothesis_updates=3)
        return replace(base, **overrides)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The names of the configuration's fields, in declaration order."""
        return tuple(f.name for f in fields(cls))


def kld_limit(k: int, pf_err: float, pf_z: float, min_particles: int,
              max_particles: int) -> int:
    """amcl's ``pf_resample_limit``: particles needed for ``k`` occupied bins (Fox 2003).

    Parameters
    ----------
    k : int
        Number of histogram bins occupied.
    pf_err : float
        Maximum error between the true and the estimated distribution (amcl's ``kld_err``).
    pf_z : float
        Upper standard-normal quantile for ``1 - p`` (amcl's ``kld_z``).
    min_particles, max_particles : int
        Bounds of the returned count.
    """
    if k <= 1:
        return max_particles
    b = 2.0 / (9.0 * (k - 1))
    c = math.sqrt(b) * pf_z
    x = 1.0 - b + c
    n = int(math.ceil((k - 1) / (2.0 * pf_err) * x * x * x))
    return min(max(n, min_particles), max_particles)


def _kld_limits(k: F64, pf_err: float, pf_z: float, nmin: int, nmax: int) -> F64:
    km1 = np.maximum(k - 1, 1)
    b = 2.0 / (9.0 * km1)
    x = 1.0 - b + np.sqrt(b) * pf_z
    n = np.ceil(km1 / (2.0 * pf_err) * x ** 3)
    n = np.clip(n, nmin, nmax)
    return np.where(k <= 1, nmax, n)


def _bin_keys(poses: F64) -> NDArray[np.int64]:
    keys = np.empty((poses.shape[0], 3), dtype=np.int64)
    keys[:, 0] = np.floor(poses[:, 0] / BIN_XY_M)
    keys[:, 1] = np.floor(poses[:, 1] / BIN_XY_M)
    # yaw bins -18 .. 17, +pi folded onto -pi
    keys[:, 2] = (np.floor(poses[:, 2] / BIN_TH_RAD).astype(np.int64) + N_YAW_BINS // 2) \
        % N_YAW_BINS - N_YAW_BINS // 2
    return keys


def _kld_count_numpy(poses: F64, pf_err: float, pf_z: float, nmin: int, nmax: int) -> int:
    """Particles KLD sampling keeps of ``poses`` drawn in order (NumPy reference)."""
    _, first = np.unique(_bin_codes(poses), return_index=True)
    is_new = np.zeros(poses.shape[0], dtype=bool)
    is_new[first] = True
    k = np.cumsum(is_new)
    counts = np.arange(1, poses.shape[0] + 1)
    lim = _kld_limits(k.astype(np.float64), pf_err, pf_z, nmin, nmax)
    stop = np.flatnonzero(counts > lim)
    return int(stop[0]) + 1 if stop.size else poses.shape[0]


def kld_resample_numpy(particles: F64, cum: F64, u_pick: F64, w_diff: float, u_inj: F64,
                       free_xy: F64, res_m: float, u_rand: F64, pf_err: float, pf_z: float,
                       nmin: int, nmax: int, systematic: bool = False,
                       u_sys: float = 0.0) -> F64:
    """KLD-sampling resampling in NumPy (the reference of the compiled kernel).

    ``nmax`` draws: draw ``i`` is a uniform free-space pose (cell ``u_rand[i, 0]``, jitter
    ``u_rand[i, 1:3]``, yaw ``u_rand[i, 3]``) when ``u_inj[i] < w_diff``, else the
    particle ``searchsorted(cum, u_pick[i], 'right')``; kept are the first ``n`` draws,
    ``n`` the first count above the KLD limit of the bins occupied so far (amcl).  With
    ``systematic`` the non-random slots are refilled by systematic resampling at
    ``(u_sys + j) / slots``.

    Parameters
    ----------
    particles : ndarray (M, 3)
        The current particles (x_m, y_m, yaw_rad) in the map frame.
    cum : ndarray (M,)
        Cumulative normalised weights.
    u_pick : ndarray (nmax,)
        Uniform draws in [0, 1) picking particles.
    w_diff : float
        Probability of a random (injected) particle, amcl's ``1 - w_fast / w_slow``.
    u_inj : ndarray (nmax,)
        Uniform draws compared with ``w_diff``.
    free_xy : ndarray (F, 2)
        Free cell centres in the map frame, m.
    res_m : float
        Map resolution, m (the jitter's span around a cell centre).
    u_rand : ndarray (nmax, 4)
        Uniform draws of the random poses.
    pf_err, pf_z : float
        KLD parameters, as in :func:`kld_limit`.
    nmin, nmax : int
        Bounds of the particle count.
    systematic : bool
        Refill the non-random slots by systematic resampling.
    u_sys : float
        The systematic resampler's offset in [0, 1).
    """
    m = particles.shape[0]
    picks = np.minimum(np.searchsorted(cum, u_pick[:nmax], side="right"), m - 1)
    new = particles[picks].copy()
    rnd = np.zeros(nmax, dtype=bool)
    if w_diff > 0:
        rnd = u_inj[:nmax] < w_diff
        nf = free_xy.shape[0]
        f = np.minimum((u_rand[:nmax, 0] * nf).astype(np.int64), nf - 1)
        rp = np.column_stack([free_xy[f, 0] + (u_rand[:nmax, 1] - 0.5) * res_m,
                              free_xy[f, 1] + (u_rand[:nmax, 2] - 0.5) * res_m,
                              -math.pi + 2.0 * math.pi * u_rand[:nmax, 3]])
        new[rnd] = rp[rnd]
    n = _kld_count_numpy(new, pf_err, pf_z, nmin, nmax)
    new, rnd = new[:n], rnd[:n]
    slots = int(np.count_nonzero(~rnd))
    if systematic and slots:
        pos = (u_sys + np.arange(slots)) / slots
        new[~rnd] = particles[np.minimum(np.searchsorted(cum, pos, side="right"), m - 1)]
    return new


def _bin_codes(poses: F64) -> NDArray[np.int64]:
    """One int64 per histogram bin (21 bits per axis, offset to stay positive)."""
    k = _bin_keys(poses) + (1 << 20)
    return (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]


@dataclass(frozen=True)
class AmclEstimate:
    """The pose estimate: ``pose`` (x_m, y_m, yaw_rad) in the map frame, ``covariance``
    (3, 3), the cluster's total weight, the particle count."""

    pose: F64
    covariance: F64
    weight: float
    particles: int


@dataclass(frozen=True)
class JumpEvent:
    """An estimate that moved ``distance_m`` / ``angle_rad`` more than the odometry did."""

    t_s: float
    before: tuple[float, float, float]
    after: tuple[float, float, float]
    distance_m: float
    angle_rad: float


@dataclass
class JumpDetector:
    """Flags estimate jumps: ``check(t, estimate, odom_pose)`` compares the estimate's change
    with the odometry's change since the previous call; beyond ``distance_m`` or
    ``angle_rad`` it records (and returns) a :class:`JumpEvent`."""

    distance_m: float = 0.5
    angle_rad: float = 0.5
    events: list[JumpEvent] = field(default_factory=list)
    _prev: tuple[F64, F64] | None = None

    def check(self, t_s: float, estimate: ArrayLike, odom_pose: ArrayLike) -> JumpEvent | None:
        """Compare the estimate's change with the odometry's since the previous call.

        Parameters
        ----------
        t_s : float
            Time of the estimate, s (recorded in the event).
        estimate : (x_m, y_m, yaw_rad)
            The pose estimate of base_link in the map frame.
        odom_pose : (x_m, y_m, yaw_rad)
            base_link in the odom frame at the same time.

        Returns
        -------
        JumpEvent or None
            The event when the discrepancy exceeds ``distance_m`` or ``angle_rad`` (the first
            call only records and returns None).
        """
        est = np.asarray(estimate, dtype=np.float64).reshape(3)
        odo = np.asarray(odom_pose, dtype=np.float64).reshape(3)
        prev = self._prev
        self._prev = (est.copy(), odo.copy())
        if prev is None:
            return None
        # predicted = prev_est (+) (prev_odom^-1 (+) odo), in scalar arithmetic
        c0, s0 = math.cos(prev[1][2]), math.sin(prev[1][2])
        ddx, ddy = odo[0] - prev[1][0], odo[1] - prev[1][1]
        rx, ry = c0 * ddx + s0 * ddy, -s0 * ddx + c0 * ddy
        c1, s1 = math.cos(prev[0][2]), math.sin(prev[0][2])
        px, py = prev[0][0] + c1 * rx - s1 * ry, prev[0][1] + s1 * rx + c1 * ry
        pth = prev[0][2] + (odo[2] - prev[1][2])
        cp, sp = math.cos(pth), math.sin(pth)
        ex, ey = est[0] - px, est[1] - py
        dist = float(math.hypot(cp * ex + sp * ey, -sp * ex + cp * ey))
        ang = float(abs(math.remainder(est[2] - pth, 2.0 * math.pi)))
        if dist > self.distance_m or ang > self.angle_rad:
            ev = JumpEvent(float(t_s), tuple(float(v) for v in prev[0]),  # type: ignore[arg-type]
                           tuple(float(v) for v in est), dist, ang)  # type: ignore[arg-type]
            self.events.append(ev)
            return ev
        return None


class Amcl:
    """The particle filter (see the module docstring).

    Parameters
    ----------
    cfg : AmclConfig
    amap : AmclMap or an OccupancyGrid (prepared with ``laser_likelihood_max_dist``)
    initial_pose : (x, y, yaw), optional
        Overrides ``cfg.initial_pose``; ``global_localization=True`` starts uniform instead.
    """

    def __init__(self, cfg: AmclConfig, amap: Any, initial_pose: ArrayLike | None = None,
                 global_localization: bool = False) -> None:
        self.cfg = cfg
        self.map = amap if isinstance(amap, AmclMap) else AmclMap.from_grid(
            amap, cfg.laser_likelihood_max_dist_m)
        if self.map.free_xy.shape[0] == 0:
            raise InputError("the map has no free cell: AMCL cannot place particles")
        self.rng = np.random.default_rng(cfg.seed)
        self._pz_cache: dict[float, tuple[F64, float]] = {}
        self._normals = np.empty((3, 0))
        free = self.map.free_xy
        half = 0.5 * self.map.resolution_m
        self._free_bins = (int(math.floor((free[:, 0].min() - half) / BIN_XY_M)),
                           int(math.floor((free[:, 1].min() - half) / BIN_XY_M)),
                           int(math.floor((free[:, 0].max() + half) / BIN_XY_M)),
                           int(math.floor((free[:, 1].max() + half) / BIN_XY_M)))
        self.w_slow = 0.0
        self.w_fast = 0.0
        self.temperature = 1.0
        self.resets = 0
        self.switches = 0
        self._hyp: F64 | None = None  # the alternative hypotheses (shadow particles)
        self._hyp_normals = np.empty((3, 0))
        self._hyp_count = 0
        self._hyp_lp = np.empty(0)
        self._hyp_nb = 0
        self._main_lp = np.empty(0)
        self._cand = np.empty((0, 3))
        self._cand_lp = np.empty(0)
        self._hc = np.empty((0, 3))
        self._hc_lp = np.empty(0)
        # the hypotheses draw from their own stream: the main filter's particles are those
        # of a filter without them until a switch
        self._hyp_rng = np.random.default_rng([cfg.seed, 1])
        if cfg.hypothesis_particles > 0:
            self._hyp = self._random_poses(cfg.hypothesis_particles, self._hyp_rng)
        self._div = [0.0, 0.0, 0]  # divergence averages: slow, fast (uncorrected), count
        self.updates = 0
        self._resample_count = 0
        self._last_odom: F64 | None = None
        self._force = True
        self.estimate: AmclEstimate | None = None
        self.odom_at_estimate: F64 | None = None
        self.jumps = JumpDetector(cfg.jump_distance_m, cfg.jump_angle_rad)
        if global_localization:
            self.global_localization()
        else:
            self.set_pose(cfg.initial_pose if initial_pose is None else initial_pose,
                          cfg.initial_cov)

    # ------------------------------------------------------------------ initialisation
    def set_pose(self, pose: ArrayLike, cov_diag: ArrayLike | None = None) -> None:
        """Gaussian particles (``max_particles``) about ``pose`` with variances ``cov_diag``
        (xx, yy, aa), as amcl's ``initialpose``."""
        p = np.asarray(pose, dtype=np.float64).reshape(3)
        cov = np.asarray(self.cfg.initial_cov if cov_diag is None else cov_diag,
                         dtype=np.float64).reshape(3)
        n = self.cfg.max_particles
        g = self.rng.standard_normal((n, 3)) * np.sqrt(np.maximum(cov, 0.0))
        self.particles = p + g
        self.particles[:, 2] = wrap_angle(self.particles[:, 2])
        self.weights = np.full(n, 1.0 / n)
        self._reset_filter()

    def global_localization(self) -> None:
        """Uniform particles over the free cells (``max_particles``), random headings."""
        n = self.cfg.max_particles
        self.particles = self._random_poses(n)
        self.weights = np.full(n, 1.0 / n)
        self._reset_filter()
        self.temperature = self.cfg.global_temperature

    def _reset_filter(self) -> None:
        self.w_slow = self.w_fast = 0.0
        self._div = [0.0, 0.0, 0]
        self._hyp_count = 0
        self.temperature = 1.0
        self._force = True
        self._estimate()

    def _random_poses(self, n: int, rng: np.random.Generator | None = None) -> F64:
        rng = self.rng if rng is None else rng
        free = self.map.free_xy
        idx = rng.integers(0, free.shape[0], n)
        jitter = (rng.random((n, 2)) - 0.5) * self.map.resolution_m
        yaw = rng.uniform(-math.pi, math.pi, n)
        return np.column_stack([free[idx] + jitter, yaw])

    def request_nomotion_update(self) -> None:
        """The next :meth:`update` runs the sensor model even without motion."""
        self._force = True

    # ------------------------------------------------------------------ save / restore
    def save_state(self) -> dict[str, Any]:
        """The last estimate and its covariance (what amcl stores as initial_pose_* /
        initial_cov_* for the next start)."""
        est = self.estimate
        if est is None:
            return {}
        return {"initial_pose": [float(v) for v in est.pose],
                "initial_cov": [float(est.covariance[0, 0]), float(est.covariance[1, 1]),
                                float(est.covariance[2, 2])]}

    def restore_state(self, state: dict[str, Any]) -> None:
        """Re-initialise from :meth:`save_state` output."""
        try:
            self.set_pose(state["initial_pose"], state["initial_cov"])
        except (KeyError, TypeError, ValueError) as err:
            raise InputError(f"saved AMCL state is unusable: {err}") from err

    # ------------------------------------------------------------------ update
    def update(self, odom_pose: ArrayLike, scans: Sequence[tuple[Any, Sequence[float]]],
               t_s: float = 0.0) -> bool:
        """One laser callback: ``odom_pose`` (base_link in odom), ``scans`` a list of
        ``(LaserScan, laser pose (x, y, yaw) in base_link)``, ``t_s`` the time of the
        callback, s.  Returns True when the filter updated (moved far enough, or forced)."""
        odo = np.asarray(odom_pose, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(odo)):
            raise InputError(f"odometry pose must be finite, got {odo.tolist()}")
        cfg = self.cfg
        if self._last_odom is None:
            self._last_odom = odo.copy()
            self._force = True
        delta = odo - self._last_odom
        delta[2] = float(wrap_angle(delta[2]))
        moved = (abs(delta[0]) > cfg.update_min_d_m or abs(delta[1]) > cfg.update_min_d_m
                 or abs(delta[2]) > cfg.update_min_a_rad)
        if not (moved or self._force):
            return False
        hyp = self._hyp is not None
        if hyp:  # the estimate predicted by the odometry, before this update moves it
            pred = self.pose_at(odo)
            self._main_lp = np.zeros(self.particles.shape[0])
            self._hyp_nb = 0
        if moved:
            self._move(odo, delta)
        if hyp:  # sensor-resetting candidates: uniform poses scored with this update's scans
            m = int(round(self.cfg.hypothesis_random * self.cfg.hypothesis_particles))
            n = self.cfg.hypothesis_particles
            # hypotheses and candidates scored in one call: the parts are views
            self._hc = np.concatenate([self._hyp, self._random_poses(HYP_CANDIDATES * m,
                                                                     self._hyp_rng)])
            self._hc_lp = np.zeros(self._hc.shape[0])
            self._hyp_lp, self._cand_lp = self._hc_lp[:n], self._hc_lp[n:]
            self._cand = self._hc[n:]
        self._last_odom = odo.copy()
        self._force = False
        weighted = False
        for scan, laser_pose in scans:
            lx, ly, lth = laser_pose
            weighted |= self._sensor_update(scan, (float(lx), float(ly), float(lth)))
        switched = weighted and hyp and self._hypotheses(pred)
        if weighted and self.temperature > 1.0:
            self.temperature = max(1.0, self.temperature * cfg.temperature_decay)
            if self.temperature == 1.0:  # the recovery averages start now
                self.w_slow = self.w_fast = 0.0
                self._div = [0.0, 0.0, 0]
        elif weighted and not switched and self._diverged():
            log.info("AMCL: likelihood fell below %.2f of its average; restarting global "
                     "localization", 1.0 - cfg.divergence_reset)
            self.resets += 1
            self.global_localization()
            weighted = False
        if weighted:
            self._resample_count += 1
            if self._resample_count % cfg.resample_interval == 0 and not (
                    cfg.selective_resampling and self.effective_sample_size()
                    >= 0.5 * self.weights.size):
                self._resample()
        self.updates += 1
        self._estimate()
        self.odom_at_estimate = odo.copy()
        if self.estimate is not None:
            self.jumps.check(t_s, self.estimate.pose, odo)
        return True

    def divergence_ratio(self) -> float:
        """``fast / slow`` of the bias-corrected likelihood averages (1 before any update at
        T = 1; see ``divergence_reset``)."""
        slow, fast, k = self._div
        a_s, a_f = self.cfg.recovery_alpha_slow, self.cfg.recovery_alpha_fast
        if k == 0 or a_s <= 0 or a_f <= 0:
            return 1.0
        slow /= 1.0 - (1.0 - a_s) ** k
        fast /= 1.0 - (1.0 - a_f) ** k
        return fast / slow if slow > 0 else 1.0

    def _diverged(self) -> bool:
        r = self.cfg.divergence_reset
        return r > 0 and self._div[2] >= 10 and 1.0 - self.divergence_ratio() > r

    def effective_sample_size(self) -> float:
        """``1 / sum w^2`` of the normalised weights (N for equal weights, 1 for one)."""
        w = self.weights
        return float(1.0 / np.dot(w, w))

    def _move(self, odo: F64, delta: F64) -> None:
        """The motion model, compiled (same numbers as ``sample_motion`` for the same
        draws); the normals go into a buffer kept between updates."""
        cfg = self.cfg
        kind, prm = motion_parameters(odo, delta, cfg.robot_model_type, cfg.alphas)
        p = self.particles
        if not (p.flags.c_contiguous and p.dtype == np.float64):
            p = self.particles = np.ascontiguousarray(p, dtype=np.float64)
        g = self._normals
        if g.shape[1] != p.shape[0]:
            g = self._normals = np.empty((3, p.shape[0]))
        self.rng.standard_normal(out=g)
        if kind == "diff":
            K.diff_motion_fast_kernel(p, *prm, g)
        else:
            K.omni_motion_kernel(p, *prm, g)
        h = self._hyp
        if h is not None:
            gh = self._hyp_normals
            if gh.shape[1] != h.shape[0]:
                gh = self._hyp_normals = np.empty((3, h.shape[0]))
            self._hyp_rng.standard_normal(out=gh)
            if kind == "diff":
                K.diff_motion_fast_kernel(h, *prm, gh)
            else:
                K.omni_motion_kernel(h, *prm, gh)

    def _hypotheses(self, pred: F64) -> bool:
        """The alternative-hypothesis check and the shadow particles' resampling (see
        ``hypothesis_particles``); True when the main filter took the hypotheses."""
        cfg = self.cfg
        h0, lp0, nb = self._hyp, self._hyp_lp, self._hyp_nb
        assert h0 is not None
        n = h0.shape[0]
        m = int(round(cfg.hypothesis_random * n))
        # the candidates' best m join the hypotheses (Lenser & Veloso's sensor resetting)
        best = np.argsort(-self._cand_lp, kind="stable")[:m]
        h = np.vstack([h0, self._cand[best]])
        lp = np.concatenate([lp0, self._cand_lp[best]])
        switched = False
        top = float(lp.max()) if lp.size else -math.inf
        if self.temperature == 1.0 and nb > 0 and math.isfinite(top):
            far = (np.hypot(h[:, 0] - pred[0], h[:, 1] - pred[1]) > HYP_FAR_M) | (
                np.abs(wrap_angle(h[:, 2] - pred[2])) > HYP_FAR_RAD)
            alt = float(lp[far].max()) if far.any() else -math.inf
            main = float(self._main_lp.max()) if self._main_lp.size else -math.inf
            if alt > -math.inf and alt - main > nb * math.log(cfg.hypothesis_ratio):
                self._hyp_count += 1
            else:
                self._hyp_count = 0
            if self._hyp_count >= cfg.hypothesis_updates:
                log.info("AMCL: a hypothesis %.1f m away explains the scans %.2f times "
                         "better per beam; switching", float(np.hypot(
                             *(h[int(np.argmax(np.where(far, lp, -np.inf))), :2]
                               - pred[:2]))), math.exp((alt - main) / nb))
                w = np.exp(lp - top)
                self.particles = h.copy()
                self.weights = w / w.sum()
                self.w_slow = self.w_fast = 0.0
                self._div = [0.0, 0.0, 0]
                self._hyp_count = 0
                self.switches += 1
                switched = True
        # the shadow's own resampling: tempered weights, systematic, roughened; the best
        # candidates added untouched
        keep = n - m
        if keep > 0:
            if math.isfinite(top):
                w = np.exp((lp0 - top) / cfg.hypothesis_temperature)
                cum = np.cumsum(w)
                cum /= cum[-1]
                pos = (float(self._hyp_rng.random()) + np.arange(keep)) / keep
                kept = h0[np.minimum(np.searchsorted(cum, pos, side="right"), n - 1)]
            else:
                kept = h0[self._hyp_rng.integers(0, n, keep)]
            kept = kept + self._hyp_rng.standard_normal((keep, 3)) * HYP_ROUGHEN
            kept[:, 2] = wrap_angle(kept[:, 2])
            self._hyp = np.ascontiguousarray(np.vstack([kept, self._cand[best]]))
        else:
            self._hyp = np.ascontiguousarray(self._cand[best])
        return switched

    def likelihoods(self, scan: Any, laser_pose: Sequence[float],
                    particles: ArrayLike | None = None) -> F64:
        """The laser model's per-particle ``p`` for ``scan`` (no state change), the laser at
        ``laser_pose`` (x_m, y_m, yaw_rad) in base_link, for ``particles`` (N, 3) in the map
        frame (default: the filter's own)."""
        return self._likelihoods(scan, laser_pose, particles)[0]

    def _likelihoods(self, scan: Any, laser_pose: Sequence[float],
                     particles: ArrayLike | None = None) -> tuple[F64, int]:
        """``p`` per particle and the number of beams used."""
        parts = self.particles if particles is None else np.asarray(particles, np.float64)
        cfg = self.cfg
        r_max = cfg.laser_max_range_m if cfg.laser_max_range_m > 0 else float(scan.range_max)
        r_min = cfg.laser_min_range_m if cfg.laser_min_range_m > 0 else 0.0
        beam = cfg.laser_model_type == "beam"
        ranges, angles = beam_select(np.asarray(scan.ranges, np.float64),
                                     np.asarray(scan.angles(), np.float64), cfg.max_beams,
                                     r_max, skip_max=not beam, range_min=r_min)
        amap = self.map
        if not beam and not (cfg.laser_model_type == "likelihood_field_prob"
                             and cfg.do_beamskip):
            pz_grid, pz_out = self._pz_grid(r_max)
            parts = np.ascontiguousarray(parts, dtype=np.float64).reshape(-1, 3)
            out = np.empty(parts.shape[0])
            lx, ly, lth = (float(v) for v in laser_pose)
            ox, oy, oth = amap.origin
            K.lf_particles_kernel(parts, lx, ly, lth, ox, oy, oth, ranges * np.cos(angles),
                                  ranges * np.sin(angles), pz_grid, 1.0 / amap.resolution_m,
                                  pz_out, cfg.laser_model_type == "likelihood_field_prob",
                                  out)
            return out, int(ranges.size)
        poses_g = sensor_poses_in_grid(parts, tuple(laser_pose), amap)  # type: ignore[arg-type]
        out = np.empty(poses_g.shape[0])
        if beam:
            K.beam_kernel(poses_g, ranges, angles, amap.occ, amap.resolution_m, r_max,
                          cfg.z_hit, cfg.z_short, cfg.z_max, cfg.z_rand, cfg.sigma_hit_m,
                          cfg.lambda_short, out)
            return out, int(ranges.size)
        pz_grid, pz_out = self._pz_grid(r_max)
        bx, by = ranges * np.cos(angles), ranges * np.sin(angles)
        inv_res = 1.0 / amap.resolution_m
        if cfg.laser_model_type == "likelihood_field_prob" and cfg.do_beamskip:
            K.lf_prob_beamskip_kernel(poses_g, bx, by, pz_grid, amap.dist_m, inv_res, pz_out,
                                      amap.max_dist_m, cfg.beam_skip_distance_m,
                                      cfg.beam_skip_threshold,
                                      cfg.beam_skip_error_threshold, out)
        else:  # pragma: no cover - the fused kernel above takes these models
            K.lf_kernel(poses_g, bx, by, pz_grid, inv_res, pz_out,
                        cfg.laser_model_type == "likelihood_field_prob", out)
        return out, int(ranges.size)

    def _pz_grid(self, range_max: float) -> tuple[F64, float]:
        hit = self._pz_cache.get(range_max)
        if hit is None:
            cfg = self.cfg
            den = 2 * cfg.sigma_hit_m ** 2
            d = self.map.dist_m
            grid = cfg.z_hit * np.exp(-(d * d) / den) + cfg.z_rand / range_max
            dm = self.map.max_dist_m
            out = cfg.z_hit * math.exp(-(dm * dm) / den) + cfg.z_rand / range_max
            hit = (np.ascontiguousarray(grid), float(out))
            self._pz_cache[range_max] = hit
        return hit

    def _sensor_update(self, scan: Any, laser_pose: tuple[float, float, float]) -> bool:
        p, beams = self._likelihoods(scan, laser_pose)
        cfg = self.cfg
        if self._hyp is not None:
            with np.errstate(divide="ignore"):
                self._main_lp += np.log(p)
                self._hc_lp += np.log(self._likelihoods(scan, laser_pose, self._hc)[0])
            self._hyp_nb += beams
        if cfg.divergence_reset > 0 and self.temperature == 1.0 and beams > 0:
            x = float(np.dot(self.weights, p ** (1.0 / beams)))
            if math.isfinite(x):
                d = self._div
                d[0] += cfg.recovery_alpha_slow * (x - d[0])
                d[1] += cfg.recovery_alpha_fast * (x - d[1])
                d[2] += 1
        if self.temperature > 1.0:
            p = p ** (1.0 / self.temperature)
        w = self.weights * p
        total = float(w.sum())
        n = w.size
        if total > 0 and math.isfinite(total):
            self.weights = w / total
            w_avg = total / n
            if self.w_slow == 0.0:
                self.w_slow = w_avg
            else:
                self.w_slow += cfg.recovery_alpha_slow * (w_avg - self.w_slow)
            if self.w_fast == 0.0:
                self.w_fast = w_avg
            else:
                self.w_fast += cfg.recovery_alpha_fast * (w_avg - self.w_fast)
        else:
            self.weights = np.full(n, 1.0 / n)
        return True

    def _resample(self) -> None:
        """KLD-sampling resampling with recovery particles (compiled, one pass; the NumPy
        reference :func:`kld_resample_numpy` gives the same particles for the same draws)."""
        cfg = self.cfg
        nmax = cfg.max_particles
        w_diff = 0.0
        if self.w_slow > 0:
            w_diff = max(0.0, 1.0 - self.w_fast / self.w_slow)
        cum = np.cumsum(self.weights)
        cum /= cum[-1]
        u_pick = self.rng.random(nmax)
        if w_diff > 0:
            u_inj, u_rand = self.rng.random(nmax), self.rng.random((nmax, 4))
        else:
            u_inj, u_rand = np.empty(0), np.empty((0, 4))
        u_sys = float(self.rng.random())
        systematic = cfg.resample_method == "systematic"
        p = np.ascontiguousarray(self.particles, dtype=np.float64)
        fb = self._free_bins if w_diff > 0 else (1 << 40, 1 << 40, -(1 << 40), -(1 << 40))
        out = np.empty((nmax, 3))
        n = int(K.kld_resample_kernel(p, cum, u_pick, w_diff, u_inj, self.map.free_xy,
                                      self.map.resolution_m, u_rand, fb[0], fb[1], fb[2],
                                      fb[3], BIN_XY_M, BIN_TH_RAD, N_YAW_BINS, cfg.pf_err,
                                      cfg.pf_z, cfg.min_particles, nmax, systematic, u_sys,
                                      MAX_BIN_CELLS, out))
        if n < 0:  # the bins' bounding box is too large for the dense grid
            new = kld_resample_numpy(p, cum, u_pick, w_diff, u_inj, self.map.free_xy,
                                     self.map.resolution_m, u_rand, cfg.pf_err, cfg.pf_z,
                                     cfg.min_particles, nmax, systematic, u_sys)
        else:
            new = out[:n]  # a C-contiguous view of the draw buffer
        self.particles = new
        self.weights = np.full(new.shape[0], 1.0 / new.shape[0])
        if w_diff > 0:
            self.w_slow = self.w_fast = 0.0

    def _estimate(self) -> None:
        """Weighted mean of the heaviest cluster (compiled; see :meth:`_estimate_reference`)."""
        p = np.ascontiguousarray(self.particles, dtype=np.float64)
        w = np.ascontiguousarray(self.weights, dtype=np.float64)
        o = np.empty(9)
        if not K.cluster_estimate_poses_kernel(p, w, BIN_XY_M, BIN_TH_RAD, N_YAW_BINS, o):
            self._estimate_reference()
            return
        cov = np.zeros((3, 3))
        cov[0, 0], cov[0, 1], cov[1, 0], cov[1, 1] = o[4], o[5], o[5], o[6]
        r = math.hypot(o[2], o[3])
        cov[2, 2] = -2.0 * math.log(r) if r > 0 else math.pi ** 2
        self.estimate = AmclEstimate(np.array([o[0], o[1], math.atan2(o[3], o[2])]), cov,
                                     float(o[7]), int(p.shape[0]))

    def _estimate_reference(self) -> None:
        """Weighted mean of the heaviest cluster (26-connected occupied histogram bins).

        Unlike amcl's kd-tree, the yaw axis wraps: a cloud straddling +-pi stays one cluster
        (amcl splits it and reports half of it, a heading error of about half the spread)."""
        p, w = self.particles, self.weights
        codes = _bin_codes(p)
        uniq, inv = np.unique(codes, return_inverse=True)
        keys = np.column_stack([(uniq >> 42) & 0x1FFFFF, (uniq >> 21) & 0x1FFFFF,
                                uniq & 0x1FFFFF]).astype(np.int64) - (1 << 20)
        lab = np.empty(keys.shape[0], dtype=np.int64)
        lo = keys[:, :2].min(axis=0)
        span = keys[:, :2].max(axis=0) - lo + 1
        if int(span[0]) * int(span[1]) * N_YAW_BINS <= 8_000_000:
            nlab = K.bin_clusters_dense_kernel(keys, int(lo[0]), int(lo[1]), int(span[0]),
                                               int(span[1]), N_YAW_BINS, lab)
        else:
            nlab = K.bin_clusters_kernel(keys, N_YAW_BINS, lab)
        pl = lab[inv.reshape(-1)]
        cw = np.bincount(pl, weights=w, minlength=nlab)
        sel = pl == int(np.argmax(cw))
        ws = w[sel]
        tw = float(ws.sum())
        if tw <= 0:
            ws = np.full(int(sel.sum()), 1.0)
            tw = float(ws.sum())
        ps = p[sel]
        mx = float(np.dot(ws, ps[:, 0]) / tw)
        my = float(np.dot(ws, ps[:, 1]) / tw)
        cs = float(np.dot(ws, np.cos(ps[:, 2])) / tw)
        sn = float(np.dot(ws, np.sin(ps[:, 2])) / tw)
        yaw = math.atan2(sn, cs)
        cov = np.zeros((3, 3))
        dx, dy = ps[:, 0] - mx, ps[:, 1] - my
        cov[0, 0] = float(np.dot(ws, dx * dx) / tw)
        cov[0, 1] = cov[1, 0] = float(np.dot(ws, dx * dy) / tw)
        cov[1, 1] = float(np.dot(ws, dy * dy) / tw)
        r = math.hypot(cs, sn)
        cov[2, 2] = -2.0 * math.log(r) if r > 0 else math.pi ** 2
        self.estimate = AmclEstimate(np.array([mx, my, yaw]), cov, tw, int(p.shape[0]))

    # ------------------------------------------------------------------ frames
    def map_to_odom(self) -> F64:
        """``T_map_odom`` (x, y, yaw): the correction amcl publishes on tf."""
        if self.estimate is None or self.odom_at_estimate is None:
            return np.zeros(3)
        return compose(self.estimate.pose, inverse(self.odom_at_estimate))

    def pose_at(self, odom_pose: ArrayLike) -> F64:
        """base_link in map for a current odometry pose: ``T_map_odom ⊕ odom_pose``."""
        if self.odom_at_estimate is None:
            return self.estimate.pose.copy() if self.estimate is not None else np.zeros(3)
        return compose(self.map_to_odom(), np.asarray(odom_pose, dtype=np.float64))
