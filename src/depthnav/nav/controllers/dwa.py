"""Dynamic Window Approach local planner with DWAPlannerROS semantics (thesis 3.3.2).

One cycle (:meth:`DWAPlanner.compute_command`):

1. **Dynamic window** (thesis eq. 3.6): per axis the velocities reachable within one control
   period ``sim_period_s`` (= 1 / controller_frequency, as DWAPlannerROS derives it) under
   ``acc_lim_*``, clipped to ``[min_vel_*, max_vel_*]`` (eq. 3.4).  ``vx_samples`` x
   ``vy_samples`` x ``vth_samples`` evenly spaced samples, a zero inserted where a range crosses
   zero (base_local_planner's VelocityIterator); samples slower than both ``min_vel_trans`` and
   ``min_vel_theta`` or faster than ``max_vel_trans`` are dropped (the minimums are waived
   when the whole window is below them - ROS would never start from rest then).
2. **Forward simulation** at constant velocity for ``sim_time_s``; the step count is
   ``ceil(max(|v| T / sim_granularity_m, |w| T / angular_sim_granularity_rad))`` as in ROS
   (or ``T / sim_granularity`` seconds with ``discretize_by_time``).  All rollouts are
   integrated at once (NumPy cumulative sums).
3. **Collision** (eq. 3.5): the footprint outline (and its centre) is laid on the local costmap
   at every step (numba kernel over all rollouts); a lethal / unknown / off-map cell drops the
   rollout.  With ``stop_time_buffer_s`` the check runs on to the time the robot needs to brake
   at ``acc_lim`` plus the buffer when that exceeds ``sim_time_s``.
4. **Scoring** (eq. 3.8, DWAPlanner's critics): ``path_distance_bias * res * cells`` from the
   rollout's end to the local plan, ``goal_distance_bias * res * cells`` to the local goal,
   ``occdist_scale * max cost`` under the footprint, the same two distance terms for the point
   ``forward_point_distance_m`` ahead of the robot (alignment and goal-front critics); distances
   are base_local_planner MapGrid wavefronts (4-connected), read with bilinear interpolation
   between cell centres (ROS reads the end cell: a deviation, so sub-cell progress counts).
   Oscillation flags forbid reversing the rotation (or the drive direction) until the
   robot moved ``oscillation_reset_dist_m`` or turned ``oscillation_reset_angle_rad``.
   Lowest total cost wins (first in sample order on ties).
5. **Goal** (LatchedStopRotateController): inside ``xy_goal_tolerance_m`` (latched with
   ``latch_xy_goal_tolerance``) the robot brakes at the acceleration limits, then rotates in
   place to the goal yaw; the goal is reached when the yaw error is within
   ``yaw_goal_tolerance_rad`` and the robot is stopped.

Frames: pose, plan and costmap share the local costmap's world frame; velocities are in the
base frame.  Units in names (m, s, rad, m/s, rad/s, m/s^2, rad/s^2).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_int_range, require_positive
from depthnav.nav.controllers._dwa_kernels import bfs_distance, footprint_costs
from depthnav.nav.controllers.base import (
    NO_INFORMATION,
    ControlResult,
    GridView,
    Twist2D,
    as_grid_view,
    as_plan,
    as_pose,
)

__all__ = [
    "DWAConfig",
    "DWAPlanner",
    "Rollouts",
    "dynamic_window",
    "footprint_samples",
    "simulate_rollouts",
    "velocity_samples",
    "velocity_iterator",
]

log = logging.getLogger(__name__)

_THESIS_FOOTPRINT = ((0.28, 0.28), (0.28, -0.28), (-0.28, -0.28), (-0.28, 0.28))


@dataclass(frozen=True)
class DWAConfig:
    """DWAPlannerROS parameters (ROS name -> field: name + unit suffix; see nav.config).

    Defaults are the thesis' ReMeDi values (appendix C, listing C.3) where it sets them and
    DWAPlannerROS' defaults elsewhere.  ``holonomic=False`` forces vy = 0 (a differential or
    skid-steer base ignores ``vy_samples``).
    """

    max_vel_x_mps: float = 0.25
    min_vel_x_mps: float = 0.05
    max_vel_y_mps: float = 0.0
    min_vel_y_mps: float = 0.0
    max_vel_trans_mps: float = 0.25
    min_vel_trans_mps: float = 0.1
    max_vel_theta_radps: float = 0.5
    min_vel_theta_radps: float = 0.2
    acc_lim_x_mps2: float = 0.1
    acc_lim_y_mps2: float = 0.1
    acc_lim_theta_radps2: float = 0.4
    sim_time_s: float = 1.7
    sim_granularity_m: float = 0.025
    angular_sim_granularity_rad: float = 0.1
    discretize_by_time: bool = False
    sim_period_s: float = 0.125
    vx_samples: int = 3
    vy_samples: int = 1
    vth_samples: int = 20
    path_distance_bias: float = 40.0
    goal_distance_bias: float = 20.0
    occdist_scale: float = 0.01
    twirling_scale: float = 0.0
    forward_point_distance_m: float = 0.325
    stop_time_buffer_s: float = 0.2
    scaling_speed_mps: float = 0.25
    max_scaling_factor: float = 0.2
    oscillation_reset_dist_m: float = 0.05
    oscillation_reset_angle_rad: float = 0.2
    xy_goal_tolerance_m: float = 0.2
    yaw_goal_tolerance_rad: float = 0.17
    latch_xy_goal_tolerance: bool = False
    trans_stopped_vel_mps: float = 0.01
    theta_stopped_vel_radps: float = 0.01
    prune_plan: bool = True
    holonomic: bool = False
    footprint: tuple[tuple[float, float], ...] = _THESIS_FOOTPRINT

    def __post_init__(self) -> None:
        for name in (
            "max_vel_trans_mps", "max_vel_theta_radps", "sim_time_s", "sim_granularity_m",
            "angular_sim_granularity_rad", "sim_period_s",
        ):
            require_positive(name, getattr(self, name))
        for name in (
            "acc_lim_x_mps2", "acc_lim_y_mps2", "acc_lim_theta_radps2", "min_vel_trans_mps",
            "min_vel_theta_radps", "path_distance_bias", "goal_distance_bias", "occdist_scale",
            "twirling_scale", "forward_point_distance_m", "stop_time_buffer_s",
            "scaling_speed_mps", "max_scaling_factor", "oscillation_reset_dist_m",
            "oscillation_reset_angle_rad", "xy_goal_tolerance_m", "yaw_goal_tolerance_rad",
            "trans_stopped_vel_mps", "theta_stopped_vel_radps",
        ):
            require_positive(name, getattr(self, name), allow_zero=True)
        for name in ("max_vel_x_mps", "min_vel_x_mps", "max_vel_y_mps", "min_vel_y_mps"):
            require_positive(name, abs(getattr(self, name)), allow_zero=True)
        if self.min_vel_x_mps > self.max_vel_x_mps:
            raise ConfigError(
                f"min_vel_x ({self.min_vel_x_mps}) must be <= max_vel_x ({self.max_vel_x_mps})"
            )
        if self.min_vel_y_mps > self.max_vel_y_mps:
            raise ConfigError(
                f"min_vel_y ({self.min_vel_y_mps}) must be <= max_vel_y ({self.max_vel_y_mps})"
            )
        if self.min_vel_theta_radps > self.max_vel_theta_radps:
            raise ConfigError(
                f"min_vel_theta ({self.min_vel_theta_radps}) must be <= max_vel_theta "
                f"({self.max_vel_theta_radps})"
            )
        require_int_range("vx_samples", self.vx_samples, 1, 1000)
        require_int_range("vy_samples", self.vy_samples, 1, 1000)
        require_int_range("vth_samples", self.vth_samples, 1, 1000)
        fp = tuple(tuple(float(c) for c in p) for p in self.footprint)
        if len(fp) < 3 or any(len(p) != 2 for p in fp):
            raise ConfigError(
                f"footprint must be a polygon of at least 3 [x, y] points, got {self.footprint!r}"
            )
        if not all(math.isfinite(c) for p in fp for c in p):
            raise ConfigError(f"footprint has a non-finite coordinate: {self.footprint!r}")
        object.__setattr__(self, "footprint", fp)

    @property
    def inscribed_radius_m(self) -> float:
        """Smallest distance from the base origin to the footprint's edges."""
        fp = np.asarray(self.footprint)
        a, b = fp, np.roll(fp, -1, axis=0)
        d = b - a
        t = np.clip(-(a * d).sum(1) / np.maximum((d * d).sum(1), 1e-12), 0.0, 1.0)
        return float(np.hypot(*(a + t[:, None] * d).T).min())

    @property
    def circumscribed_radius_m(self) -> float:
        return float(np.hypot(*np.asarray(self.footprint).T).max())


# ----------------------------------------------------------------------------- sampling


def velocity_iterator(vmin: float, vmax: float, n: int) -> np.ndarray:
    """base_local_planner VelocityIterator: ``n`` even samples from ``vmin`` to ``vmax``, a
    0 inserted across zero.
    """
    if vmin == vmax:
        return np.array([vmin])
    n = max(2, int(n))
    step = (vmax - vmin) / (n - 1)
    out: list[float] = []
    nxt = vmin
    for _ in range(n - 1):
        cur = nxt
        nxt += step
        out.append(cur)
        if cur < 0.0 < nxt:
            out.append(0.0)
    out.append(vmax)
    return np.array(out)


def dynamic_window(velocity: np.ndarray, cfg: DWAConfig) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of (vx, vy, wz) reachable from ``velocity`` within one sim period of
    ``cfg`` (thesis eq. 3.4 and 3.6).
    """
    v = np.asarray(velocity, dtype=float)
    dt = cfg.sim_period_s
    acc = np.array([cfg.acc_lim_x_mps2, cfg.acc_lim_y_mps2, cfg.acc_lim_theta_radps2])
    lo_lim = np.array([cfg.min_vel_x_mps, cfg.min_vel_y_mps, -cfg.max_vel_theta_radps])
    hi_lim = np.array([cfg.max_vel_x_mps, cfg.max_vel_y_mps, cfg.max_vel_theta_radps])
    if not cfg.holonomic:
        lo_lim[1] = hi_lim[1] = 0.0
    hi = np.maximum(np.minimum(hi_lim, v + acc * dt), lo_lim)
    lo = np.minimum(np.maximum(lo_lim, v - acc * dt), hi_lim)
    return lo, hi


def velocity_samples(velocity: np.ndarray, cfg: DWAConfig) -> np.ndarray:
    """Admissible (vx, vy, wz) samples around ``velocity`` in ROS order (x outer, theta
    inner), shape (K, 3), with the limits and sample counts of ``cfg``.
    """
    lo, hi = dynamic_window(velocity, cfg)
    xs = velocity_iterator(lo[0], hi[0], cfg.vx_samples)
    ys = velocity_iterator(lo[1], hi[1], cfg.vy_samples if cfg.holonomic else 1)
    ts = velocity_iterator(lo[2], hi[2], cfg.vth_samples)
    g = np.stack(np.meshgrid(xs, ys, ts, indexing="ij"), axis=-1).reshape(-1, 3)
    vmag = np.hypot(g[:, 0], g[:, 1])
    eps = 1e-4
    too_slow = (vmag + eps < cfg.min_vel_trans_mps) & (
        np.abs(g[:, 2]) + eps < cfg.min_vel_theta_radps
    )
    too_fast = vmag - eps > cfg.max_vel_trans_mps
    if too_slow[~too_fast].all():
        # Deviation from ROS: when no sample of the window reaches min_vel_trans or
        # min_vel_theta (a robot at rest with the thesis' min_trans_vel 0.1 m/s > acc_lim_x /
        # controller_frequency = 0.0125 m/s), DWAPlannerROS rejects every sample and the robot
        # can never start; here the minimums are waived for that cycle instead.
        too_slow[:] = False
    return g[~too_slow & ~too_fast]


@dataclass(frozen=True)
class Rollouts:
    """Forward-simulated constant-velocity trajectories (world frame).

    ``x, y, yaw`` have shape (K, N); rollout k is valid on steps ``< n_check[k]``, its first
    ``n_score[k]`` steps cover ``sim_time`` (ROS' trajectory points t = 0, dt, ...).
    """

    vel: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    n_score: np.ndarray
    n_check: np.ndarray
    dt: np.ndarray

    def end_index(self) -> np.ndarray:
        """Index of the last scored step of each rollout."""
        return self.n_score - 1


def simulate_rollouts(pose: np.ndarray, vel: np.ndarray, cfg: DWAConfig) -> Rollouts:
    """Integrate all samples at once (ROS' Euler steps), returning :class:`Rollouts`.

    Samples that would not move (zero steps) are dropped, as ROS does.

    Parameters
    ----------
    pose : ndarray, shape (3,)
        Start pose ``(x_m, y_m, yaw_rad)``.
    vel : ndarray, shape (K, 3)
        The velocity samples ``(vx, vy, wz)``.
    cfg : DWAConfig
        Simulation time and granularity.
    """
    vel = np.asarray(vel, dtype=float).reshape(-1, 3)
    T = cfg.sim_time_s
    vmag = np.hypot(vel[:, 0], vel[:, 1])
    if cfg.discretize_by_time:
        n = np.full(len(vel), math.ceil(T / cfg.sim_granularity_m - 1e-9), dtype=np.int64)
    else:
        n = np.ceil(
            np.maximum(vmag * T / cfg.sim_granularity_m,
                       np.abs(vel[:, 2]) * T / cfg.angular_sim_granularity_rad) - 1e-9
        ).astype(np.int64)
    keep = n > 0
    vel, n, vmag = vel[keep], n[keep], vmag[keep]
    dt = T / np.maximum(n, 1)
    # braking horizon: time to stop at the acceleration limits plus the buffer
    t_brake = np.maximum(
        vmag / (2.0 * max(cfg.acc_lim_x_mps2, 1e-9)),
        np.abs(vel[:, 2]) / (2.0 * max(cfg.acc_lim_theta_radps2, 1e-9)),
    )
    t_check = np.maximum(T, t_brake + cfg.stop_time_buffer_s) if cfg.stop_time_buffer_s > 0 else T
    n_check = np.maximum(n, np.ceil(t_check / dt - 1e-9).astype(np.int64))
    N = int(n_check.max()) if len(n_check) else 1
    steps = np.arange(N)
    yaw = pose[2] + vel[:, 2:3] * dt[:, None] * steps[None, :]
    c, s = np.cos(yaw), np.sin(yaw)
    dx = (vel[:, 0:1] * c - vel[:, 1:2] * s) * dt[:, None]
    dy = (vel[:, 0:1] * s + vel[:, 1:2] * c) * dt[:, None]
    x = np.empty_like(yaw)
    y = np.empty_like(yaw)
    x[:, 0] = pose[0]
    y[:, 0] = pose[1]
    np.cumsum(dx[:, :-1], axis=1, out=x[:, 1:])
    np.cumsum(dy[:, :-1], axis=1, out=y[:, 1:])
    x[:, 1:] += pose[0]
    y[:, 1:] += pose[1]
    return Rollouts(vel, x, y, yaw, n, n_check, dt)


def footprint_samples(footprint: Any, resolution_m: float) -> np.ndarray:
    """Points along the outline of ``footprint`` every <= ``resolution_m`` / 2, plus the
    centre, (M, 2).
    """
    fp = np.asarray(footprint, dtype=float)
    pts = [np.zeros((1, 2))]
    for a, b in zip(fp, np.roll(fp, -1, axis=0), strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / (0.5 * resolution_m)))
        t = np.arange(n)[:, None] / n
        pts.append(a + t * (b - a))
    return np.concatenate(pts)


# ----------------------------------------------------------------------------- the planner


def _angle_diff(a: float, b: float) -> float:
    """Shortest signed angle from a to b."""
    return float((b - a + math.pi) % (2.0 * math.pi) - math.pi)


def _adjust_plan_resolution(xy: np.ndarray, resolution_m: float) -> np.ndarray:
    """Insert points so consecutive plan points are at most half a cell apart.

    MapGrid's adjustPlanResolution allows one cell, which can skip a cell when floor()
    rounds two neighbours' coordinates apart; half a cell never does.
    """
    if len(xy) < 2:
        return xy
    seg = np.diff(xy, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / (0.5 * resolution_m)).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.concatenate([xy[idx] + t[:, None] * seg[idx], xy[-1:]])


def _plan_cells(grid: GridView, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cells of the first contiguous in-map, known run of plan points (MapGrid seeds)."""
    ix, iy = grid.world_to_cell(xy[:, 0], xy[:, 1])
    ny, nx = grid.costs.shape
    inside = (ix >= 0) & (iy >= 0) & (ix < nx) & (iy < ny)
    ok = inside.copy()
    ok[inside] = grid.costs[iy[inside], ix[inside]] != NO_INFORMATION
    if not ok.any():
        return ix[:0], iy[:0]
    start = int(np.argmax(ok))
    stop = start + (int(np.argmin(ok[start:])) if not ok[start:].all() else len(ok) - start)
    return ix[start:stop], iy[start:stop]


def _interp_dist(dist: np.ndarray, grid: GridView, x: np.ndarray, y: np.ndarray,
                 n_cells: int) -> np.ndarray:
    """MapGrid distance at world points, bilinear between cell centres.

    ROS reads the value of the cell holding the point; with the thesis' narrow window every
    sample then ends in the same cell and ties decide.  Interpolating makes sub-cell
    differences count.  Where a neighbour is an obstacle / unreachable (>= n_cells) or off
    the grid, the containing cell's value is used (ROS' value, failures included).
    """
    ny, nx = dist.shape
    gx = (np.asarray(x) - grid.origin_x_m) / grid.resolution_m - 0.5
    gy = (np.asarray(y) - grid.origin_y_m) / grid.resolution_m - 0.5
    x0 = np.floor(gx).astype(np.int64)
    y0 = np.floor(gy).astype(np.int64)
    tx, ty = gx - x0, gy - y0
    x0c, x1c = np.clip(x0, 0, nx - 1), np.clip(x0 + 1, 0, nx - 1)
    y0c, y1c = np.clip(y0, 0, ny - 1), np.clip(y0 + 1, 0, ny - 1)
    d00, d10 = dist[y0c, x0c], dist[y0c, x1c]
    d01, d11 = dist[y1c, x0c], dist[y1c, x1c]
    lin = ((1 - tx) * (1 - ty) * d00 + tx * (1 - ty) * d10 + (1 - tx) * ty * d01
           + tx * ty * d11)
    cx = np.clip(np.floor(gx + 0.5).astype(np.int64), 0, nx - 1)
    cy = np.clip(np.floor(gy + 0.5).astype(np.int64), 0, ny - 1)
    cell = dist[cy, cx].astype(float)
    bad = ((np.maximum(np.maximum(d00, d10), np.maximum(d01, d11)) >= n_cells)
           | (x0 < 0) | (y0 < 0) | (x0 + 1 >= nx) | (y0 + 1 >= ny))
    return np.where(bad, cell, lin)


@dataclass
class _OscillationFlags:
    forward_pos: bool = False
    forward_neg: bool = False
    rot_pos: bool = False
    rot_neg: bool = False
    forward_pos_only: bool = False
    forward_neg_only: bool = False
    rot_pos_only: bool = False
    rot_neg_only: bool = False
    prev_pose: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def any_only(self) -> bool:
        return (self.forward_pos_only or self.forward_neg_only or self.rot_pos_only
                or self.rot_neg_only)

    def forbidden(self, vel: np.ndarray) -> np.ndarray:
        bad = np.zeros(len(vel), dtype=bool)
        if self.forward_pos_only:
            bad |= vel[:, 0] < 0
        if self.forward_neg_only:
            bad |= vel[:, 0] > 0
        if self.rot_pos_only:
            bad |= vel[:, 2] < 0
        if self.rot_neg_only:
            bad |= vel[:, 2] > 0
        return bad

    def update(self, pose: np.ndarray, v: np.ndarray, cfg: DWAConfig) -> None:
        """OscillationCostFunction.updateOscillationFlags after a valid choice ``v``."""
        flag_set = False
        if v[0] < 0:
            if self.forward_pos:
                self.forward_neg_only = flag_set = True
            self.forward_pos, self.forward_neg = False, True
        if v[0] > 0:
            if self.forward_neg:
                self.forward_pos_only = flag_set = True
            self.forward_neg, self.forward_pos = False, True
        if abs(v[0]) <= cfg.min_vel_trans_mps:
            if v[2] < 0:
                if self.rot_pos:
                    self.rot_neg_only = flag_set = True
                self.rot_pos, self.rot_neg = False, True
            if v[2] > 0:
                if self.rot_neg:
                    self.rot_pos_only = flag_set = True
                self.rot_neg, self.rot_pos = False, True
        if flag_set:
            self.prev_pose = pose.copy()
        if self.any_only():
            d = pose[:2] - self.prev_pose[:2]
            if (float(d @ d) > cfg.oscillation_reset_dist_m ** 2
                    or abs(pose[2] - self.prev_pose[2]) > cfg.oscillation_reset_angle_rad):
                self.reset_only()

    def reset_only(self) -> None:
        self.forward_pos_only = self.forward_neg_only = False
        self.rot_pos_only = self.rot_neg_only = False


class DWAPlanner:
    """DWAPlannerROS: a :class:`~depthnav.nav.controllers.base.LocalController`.

    Parameters
    ----------
    config : DWAConfig

    Notes
    -----
    Stateful like its ROS counterpart: the pruned plan, the latched xy tolerance, the
    rotate-to-goal flag and the oscillation flags persist between cycles; a plan with a new
    goal (or :meth:`reset`) clears them.
    """

    def __init__(self, config: DWAConfig | None = None) -> None:
        self.config = config or DWAConfig()
        self._fp_cache: tuple[float, np.ndarray] | None = None
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the plan and the per-goal state (latched tolerance, oscillation flags)."""
        self._plan: np.ndarray | None = None
        self._plan_src: np.ndarray | None = None
        self._latched = False
        self._rotating = False
        self._osc = _OscillationFlags()

    def _set_plan(self, plan: np.ndarray) -> None:
        if self._plan_src is not None and self._plan_src.shape == plan.shape and np.array_equal(
            self._plan_src, plan, equal_nan=True
        ):
            return
        new_goal = self._plan_src is None or not np.allclose(
            self._plan_src[-1, :2], plan[-1, :2], atol=1e-9
        )
        if new_goal:
            self._latched = False
            self._rotating = False
            self._osc = _OscillationFlags()
        else:  # ROS setPlan resets the oscillation flags on every new plan
            self._osc.reset_only()
        self._plan_src = plan.copy()
        self._plan = plan.copy()

    def _footprint(self, res: float) -> np.ndarray:
        if self._fp_cache is None or self._fp_cache[0] != res:
            self._fp_cache = (res, footprint_samples(self.config.footprint, res))
        return self._fp_cache[1]

    # ------------------------------------------------------------------ helpers
    def _local_plan(self, pose: np.ndarray, grid: GridView) -> np.ndarray:
        """Prune passed points (first within 1 m, ROS prunePlan) and keep the window part."""
        assert self._plan is not None
        plan = self._plan
        if self.config.prune_plan and len(plan) > 1:
            d2 = ((plan[:, :2] - pose[:2]) ** 2).sum(1)
            near = np.nonzero(d2 < 1.0)[0]
            if len(near):
                plan = plan[near[0]:]
                self._plan = plan
        ny, nx = grid.costs.shape
        thr = max(nx, ny) * grid.resolution_m / 2.0
        d2 = ((plan[:, :2] - pose[:2]) ** 2).sum(1)
        inside = d2 <= thr * thr
        if not inside.any():
            return plan[:0]
        start = int(np.argmax(inside))
        rest = inside[start:]
        stop = start + (int(np.argmin(rest)) if not rest.all() else len(rest))
        return plan[start:stop]

    def scaling_factor(self, vel: np.ndarray) -> np.ndarray:
        """ObstacleCostFunction::getScalingFactor per sample (footprint growth with speed)."""
        cfg = self.config
        vmag = np.hypot(vel[:, 0], vel[:, 1])
        scale = np.ones(len(vel))
        span = cfg.max_vel_trans_mps - cfg.scaling_speed_mps
        if span > 0:
            fast = vmag > cfg.scaling_speed_mps
            scale[fast] = 1.0 + cfg.max_scaling_factor * (vmag[fast] - cfg.scaling_speed_mps) / span
        return scale

    def check_rollouts(self, ro: Rollouts, grid: GridView) -> tuple[np.ndarray, np.ndarray]:
        """Max footprint cost per rollout and whether it collides (within its check horizon).

        Parameters
        ----------
        ro : Rollouts
            The simulated trajectories.
        grid : GridView
            The local costmap.
        """
        fp = self._footprint(grid.resolution_m)
        max_cost, first_hit = footprint_costs(
            ro.x, ro.y, ro.yaw, ro.n_check, ro.n_score, self.scaling_factor(ro.vel),
            np.ascontiguousarray(fp[:, 0]), np.ascontiguousarray(fp[:, 1]),
            np.ascontiguousarray(grid.costs, dtype=np.uint8),
            grid.origin_x_m, grid.origin_y_m, grid.resolution_m,
        )
        return max_cost, first_hit >= 0

    def _command_valid(self, pose: np.ndarray, v: np.ndarray, grid: GridView) -> bool:
        ro = simulate_rollouts(pose, np.asarray([v]), self.config)
        if len(ro.vel) == 0:
            return False
        _, hit = self.check_rollouts(ro, grid)
        return not bool(hit[0])

    @staticmethod
    def _stopped(velocity: np.ndarray, cfg: DWAConfig) -> bool:
        return (abs(velocity[2]) <= cfg.theta_stopped_vel_radps
                and abs(velocity[0]) <= cfg.trans_stopped_vel_mps
                and abs(velocity[1]) <= cfg.trans_stopped_vel_mps)

    # ------------------------------------------------------------------ the cycle
    def compute_command(
        self, pose: Any, velocity: Any, plan: Any, costmap: Any
    ) -> ControlResult:
        """One DWAPlannerROS cycle (see the module docstring).

        Parameters
        ----------
        pose : (x, y, yaw)          robot pose in the costmap's frame, m / rad
        velocity : (vx, vy, wz)     current base velocity (odometry), m/s / rad/s
        plan : ndarray (N, 2|3)     global plan in the costmap's frame; its last point (and
                                    yaw, when given) is the goal
        costmap : local costmap (anything :func:`as_grid_view` understands)
        """
        cfg = self.config
        pose = as_pose(pose)
        vel = np.asarray(velocity, dtype=float).reshape(-1)[:3]
        plan_a = as_plan(plan)
        if len(plan_a) == 0:
            return ControlResult(Twist2D(), ok=False, mode="failed", reason="empty plan")
        self._set_plan(plan_a)
        grid = as_grid_view(costmap)
        goal = plan_a[-1]
        goal_dist = float(np.hypot(*(goal[:2] - pose[:2])))
        if self._latched or goal_dist <= cfg.xy_goal_tolerance_m:
            return self._stop_rotate(pose, vel, goal, grid)
        return self._dwa(pose, vel, grid)

    def _stop_rotate(self, pose, vel, goal, grid) -> ControlResult:
        cfg = self.config
        if cfg.latch_xy_goal_tolerance:
            self._latched = True
        yaw_err = 0.0 if math.isnan(goal[2]) else _angle_diff(pose[2], goal[2])
        if abs(yaw_err) <= cfg.yaw_goal_tolerance_rad:
            self._rotating = False
            if not self._stopped(vel, cfg):  # ROS commands zero and waits to be stopped
                return ControlResult(Twist2D(), ok=True, mode="stop")
            return ControlResult(Twist2D(), ok=True, goal_reached=True, mode="reached")
        if not self._rotating and not self._stopped(vel, cfg):
            return self._brake(pose, vel, grid)
        self._rotating = True
        # LatchedStopRotateController::rotateToGoal
        w = min(cfg.max_vel_theta_radps, max(cfg.min_vel_theta_radps, abs(yaw_err)))
        w = min(max(w, abs(vel[2]) - cfg.acc_lim_theta_radps2 * cfg.sim_period_s),
                abs(vel[2]) + cfg.acc_lim_theta_radps2 * cfg.sim_period_s)
        w = min(w, math.sqrt(2.0 * cfg.acc_lim_theta_radps2 * abs(yaw_err)))
        w = w if yaw_err > 0 else -w
        cmd = np.array([0.0, 0.0, w])
        if not self._command_valid(pose, cmd, grid):
            return ControlResult(Twist2D(), ok=False, mode="failed",
                                 reason="rotating to the goal yaw would collide")
        return ControlResult(Twist2D(0.0, 0.0, float(w)), ok=True, mode="rotate")

    def _brake(self, pose, vel, grid) -> ControlResult:
        cfg = self.config
        dt = cfg.sim_period_s
        vx = math.copysign(max(0.0, abs(vel[0]) - cfg.acc_lim_x_mps2 * dt), vel[0])
        vy = math.copysign(max(0.0, abs(vel[1]) - cfg.acc_lim_y_mps2 * dt), vel[1])
        vth = math.copysign(max(0.0, abs(vel[2]) - cfg.acc_lim_theta_radps2 * dt), vel[2])
        cmd = np.array([vx, vy, vth])
        if np.any(cmd != 0) and not self._command_valid(pose, cmd, grid):
            return ControlResult(Twist2D(), ok=False, mode="failed",
                                 reason="braking inside the goal tolerance would collide")
        return ControlResult(Twist2D(vx, vy, vth), ok=True, mode="stop")

    def _dwa(self, pose: np.ndarray, vel: np.ndarray, grid: GridView) -> ControlResult:
        cfg = self.config
        local = self._local_plan(pose, grid)
        if len(local) == 0:
            return ControlResult(Twist2D(), ok=False, mode="failed",
                                 reason="no part of the global plan lies in the local costmap")
        res = grid.resolution_m
        xy = _adjust_plan_resolution(local[:, :2], res)
        pix, piy = _plan_cells(grid, xy)
        if len(pix) == 0:
            return ControlResult(Twist2D(), ok=False, mode="failed",
                                 reason="the local plan lies on unknown cells only")
        costs = np.ascontiguousarray(grid.costs, dtype=np.uint8)
        path_grid = bfs_distance(costs, pix, piy)
        goal_grid = bfs_distance(costs, pix[-1:], piy[-1:])
        # goal-front critic: the plan's end pushed forward_point_distance beyond the goal
        g = self._plan[-1, :2] if self._plan is not None else local[-1, :2]
        ang = math.atan2(g[1] - pose[1], g[0] - pose[0])
        front_xy = xy.copy()
        if np.allclose(local[-1, :2], g):
            front_xy[-1] = g + cfg.forward_point_distance_m * np.array([math.cos(ang),
                                                                        math.sin(ang)])
        fix, fiy = _plan_cells(grid, front_xy)
        front_grid = bfs_distance(costs, fix[-1:], fiy[-1:]) if len(fix) else goal_grid
        use_alignment = float(np.sum((g - pose[:2]) ** 2)) > cfg.forward_point_distance_m ** 2

        samples = velocity_samples(vel, cfg)
        ro = simulate_rollouts(pose, samples, cfg)
        K = len(ro.vel)
        if K == 0:
            return ControlResult(Twist2D(), ok=False, mode="failed",
                                 reason="no admissible velocity sample")
        valid = ~self._osc.forbidden(ro.vel)
        max_cost, hit = self.check_rollouts(ro, grid)
        valid &= ~hit
        n_cells = costs.size
        ny, nx = costs.shape
        end = ro.n_score - 1
        k = np.arange(K)
        ex, ey, eth = ro.x[k, end], ro.y[k, end], ro.yaw[k, end]
        ix, iy = grid.world_to_cell(ex, ey)
        on_map = (ix >= 0) & (iy >= 0) & (ix < nx) & (iy < ny)
        valid &= on_map
        pd = _interp_dist(path_grid, grid, ex, ey, n_cells)
        gd = _interp_dist(goal_grid, grid, ex, ey, n_cells)
        valid &= (pd < n_cells) & (gd < n_cells)  # path / goal critics stop on failure
        fx = ex + cfg.forward_point_distance_m * np.cos(eth)
        fy = ey + cfg.forward_point_distance_m * np.sin(eth)
        jx, jy = grid.world_to_cell(fx, fy)
        front_on = (jx >= 0) & (jy >= 0) & (jx < nx) & (jy < ny)
        valid &= front_on
        fd = _interp_dist(front_grid, grid, fx, fy, n_cells)
        ad = _interp_dist(path_grid, grid, fx, fy, n_cells)
        pscale = res * cfg.path_distance_bias
        gscale = res * cfg.goal_distance_bias
        total = (cfg.occdist_scale * max_cost + gscale * fd
                 + (pscale * ad if use_alignment else 0.0) + pscale * pd + gscale * gd)
        if cfg.twirling_scale > 0:
            total = total + cfg.twirling_scale * np.abs(ro.vel[:, 2])
        n_valid = int(valid.sum())
        extras = {
            "samples": ro.vel, "costs": np.where(valid, total, -1.0), "valid": valid,
            "path_cells": pd, "goal_cells": gd, "front_cells": fd, "align_cells": ad,
            "max_cost": max_cost, "collides": hit, "pose": pose,
        }
        if n_valid == 0:
            return ControlResult(Twist2D(), ok=False, mode="failed", n_valid=0,
                                 reason="no valid trajectory (all rollouts collide or leave "
                                        "the plan)", extras=extras)
        best = int(np.argmin(np.where(valid, total, np.inf)))
        v = ro.vel[best]
        self._osc.update(pose, v, cfg)
        n = int(ro.n_score[best])
        traj = np.column_stack([ro.x[best, :n], ro.y[best, :n], ro.yaw[best, :n]])
        return ControlResult(Twist2D(float(v[0]), float(v[1]), float(v[2])), ok=True,
                             mode="dwa", trajectory=traj, n_valid=n_valid, extras=extras)
