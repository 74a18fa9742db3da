"""Loop-closing 2D graph SLAM over a log of scans (karto / slam_toolbox structure).

Front end: every scan is matched against a *running* likelihood field built from the last
``scan_buffer_size`` keyframes (within ``scan_buffer_maximum_scan_distance``), starting from
the odometry prediction (or the previous pose without odometry). A scan becomes a keyframe
when the robot moved ``minimum_travel_distance`` or turned ``minimum_travel_heading`` since the
last one; keyframes are the pose graph's nodes, linked in sequence by the matched motion.

Loop closure: for every new keyframe, earlier keyframes within
``loop_search_maximum_distance`` that are at least ``loop_match_minimum_travel_distance`` of
path away form candidate chains; a chain of at least ``loop_match_minimum_chain_size``
keyframes is turned into a field and the keyframe matched against it over the large loop
window (coarse, multi-resolution), then refined over the fine window. The closure is kept
when both responses pass ``loop_match_minimum_response_coarse`` / ``_fine`` and the refined
pose agrees with the coarse one; the graph (robust kernel) is then optimised.

Poses are the robot base's ``(x_m, y_m, yaw_rad)`` in the map frame (REP 105, the first
odometry pose's frame); the sensor sits at ``base_to_sensor`` on the base. Every scan gets a
pose: its keyframe's optimised pose composed with the scan's matched offset from it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from depthnav.core.errors import ConfigError, InputError
from depthnav.core.validate import require_int_range, require_positive, require_range
from depthnav.geometry.se2 import between, compose, inverse
from depthnav.mapping.matcher import LikelihoodField, densify, match_scan
from depthnav.mapping.pose_graph import ROBUST_KERNELS, PoseGraph

__all__ = ["SlamConfig", "SlamResult", "ScanLog", "run_slam"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SlamConfig:
    """SLAM parameters; names follow slam_toolbox (m, rad) where the concept exists."""

    resolution: float = 0.05
    max_laser_range: float = 20.0
    minimum_travel_distance: float = 0.5
    minimum_travel_heading: float = 0.5
    use_scan_matching: bool = True
    scan_buffer_size: int = 10
    scan_buffer_maximum_scan_distance: float = 10.0
    correlation_search_space_dimension: float = 0.5
    correlation_search_space_resolution: float = 0.025
    correlation_search_space_smear_deviation: float = 0.05
    coarse_search_angle_offset: float = 0.175
    coarse_angle_resolution: float = 0.00873
    distance_variance_penalty: float = 0.05
    angle_variance_penalty: float = 0.05
    minimum_penalty: float = 0.5
    minimum_match_response: float = 0.15
    do_loop_closing: bool = True
    loop_search_maximum_distance: float = 4.0
    loop_match_minimum_chain_size: int = 5
    loop_match_minimum_travel_distance: float = 8.0
    loop_search_space_dimension: float = 4.0
    loop_search_space_resolution: float = 0.05
    loop_search_space_smear_deviation: float = 0.05
    loop_search_angle_offset: float = 0.175
    loop_angle_resolution: float = 0.0087
    loop_match_minimum_response_coarse: float = 0.45
    loop_match_minimum_response_fine: float = 0.6
    link_sigma_m: float = 0.02
    link_sigma_rad: float = 0.005
    odom_sigma_m: float = 0.1
    odom_sigma_rad: float = 0.05
    loop_sigma_m: float = 0.03
    loop_sigma_rad: float = 0.01
    robust_kernel: str = "cauchy"
    robust_kernel_delta: float = 2.0
    optimize_every_n_loops: int = 1
    loop_outlier_chi2: float = 25.0
    max_beams: int = 360
    densify_maximum_gap: float = 0.3
    densify_gap_factor: float = 4.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("float", float):
                require_positive(f.name, v,
                                 allow_zero=f.name.startswith(("minimum", "densify")))
        for name in ("scan_buffer_size", "loop_match_minimum_chain_size",
                     "optimize_every_n_loops", "max_beams"):
            require_int_range(name, getattr(self, name), 1, 100000)
        for name in ("minimum_penalty", "minimum_match_response",
                     "loop_match_minimum_response_coarse", "loop_match_minimum_response_fine"):
            require_range(name, getattr(self, name), 0.0, 1.0)
        for name in ("use_scan_matching", "do_loop_closing"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if self.robust_kernel not in ROBUST_KERNELS:
            raise ConfigError(f"robust_kernel must be one of {', '.join(ROBUST_KERNELS)}, "
                              f"got {self.robust_kernel!r}")
        if self.max_laser_range / self.resolution > 100000:
            raise ConfigError("max_laser_range / resolution must be <= 100000 cells, got "
                              f"{self.max_laser_range / self.resolution:g}")

    @classmethod
    def from_mapping(cls, params: dict) -> tuple[SlamConfig, list[str]]:
        """Config from a parameter dict; returns the keys it does not know (for a warning)."""
        names = {f.name: f for f in fields(cls)}
        kw, unknown = {}, []
        for k, v in params.items():
            if k in names:
                typ = names[k].type
                if typ in ("bool", bool):
                    if not isinstance(v, bool):
                        raise ConfigError(f"{k} must be true or false, got {v!r}")
                elif typ in ("int", int):
                    if (isinstance(v, bool) or not isinstance(v, int | float)
                            or not math.isfinite(v) or v != int(v)):
                        raise ConfigError(f"{k} must be an integer, got {v!r}")
                    v = int(v)
                elif typ in ("float", float):
                    if isinstance(v, bool) or not isinstance(v, int | float):
                        raise ConfigError(f"{k} must be a number, got {v!r}")
                    v = float(v)
                elif not isinstance(v, str):
                    raise ConfigError(f"{k} must be a string, got {v!r}")
                kw[k] = v
            else:
                unknown.append(k)
        return cls(**kw), unknown


@dataclass(frozen=True)
class ScanLog:
    """Scans in log order: ``stamps_s (S,)``, ``ranges (S, B)`` float32 (REP 117), bearings.

    ``odom_poses (S, 3)`` are the odometry poses of the base at the scan stamps (or None:
    scan matching only). ``base_to_sensor`` is the sensor's pose on the base.
    """

    stamps_s: NDArray[np.float64]
    ranges: NDArray[np.float32]
    angles_rad: NDArray[np.float64]
    range_min: float
    range_max: float
    odom_poses: NDArray[np.float64] | None = None
    base_to_sensor: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        s = len(self.stamps_s)
        if self.ranges.ndim != 2 or self.ranges.shape != (s, len(self.angles_rad)):
            raise InputError(f"ranges must be (S, B) = ({s}, {len(self.angles_rad)}), got "
                             f"{self.ranges.shape}")
        if self.odom_poses is not None and self.odom_poses.shape != (s, 3):
            raise InputError(f"odometry poses must be ({s}, 3), got {self.odom_poses.shape}")

    def __len__(self) -> int:
        return len(self.stamps_s)


@dataclass(frozen=True)
class SlamResult:
    """Base poses for every scan ``(S, 3)``, the keyframes' scan indices and the graph."""

    stamps_s: NDArray[np.float64]
    poses: NDArray[np.float64]
    keyframes: NDArray[np.int64]
    graph: PoseGraph
    loop_closures: int
    loop_attempts: int
    optimizations: int
    loops_rejected: int = 0


def scan_points(ranges: NDArray[np.float32], cos_a: NDArray, sin_a: NDArray,
                range_min: float, range_max: float, max_range: float) -> NDArray[np.float64]:
    """End points ``(M, 2)`` (sensor frame, m) of the beams that returned within range."""
    r = ranges.astype(np.float64)
    ok = np.isfinite(r) & (r >= range_min) & (r < range_max) & (r <= max_range)
    return np.column_stack([r[ok] * cos_a[ok], r[ok] * sin_a[ok]])


def _info(sigma_m: float, sigma_rad: float) -> NDArray[np.float64]:
    return np.diag([1.0 / sigma_m**2, 1.0 / sigma_m**2, 1.0 / sigma_rad**2])


def run_slam(scans: ScanLog, config: SlamConfig,
             progress: Callable[[int], None] | None = None) -> SlamResult:
    """Run the SLAM over ``scans``; ``progress(n)`` is called with the scans done so far."""
    c = config
    n_scans = len(scans)
    if n_scans == 0:
        raise InputError("no scans to map")
    step = max(1, int(math.ceil(len(scans.angles_rad) / c.max_beams)))
    ang = scans.angles_rad[::step]
    cos_a, sin_a = np.cos(ang), np.sin(ang)
    t_bs = np.asarray(scans.base_to_sensor, np.float64)
    odom = scans.odom_poses

    def points_of(k: int) -> NDArray[np.float64]:
        p = scan_points(scans.ranges[k, ::step], cos_a, sin_a, scans.range_min,
                        scans.range_max, c.max_laser_range)
        if np.any(t_bs != 0):  # sensor frame -> base frame
            cs, sn = math.cos(t_bs[2]), math.sin(t_bs[2])
            p = np.column_stack([t_bs[0] + cs * p[:, 0] - sn * p[:, 1],
                                 t_bs[1] + sn * p[:, 0] + cs * p[:, 1]])
        return p

    graph = PoseGraph()
    kf_scan: list[int] = []
    kf_points: list[NDArray[np.float64]] = []
    kf_dense: list[NDArray[np.float32]] = []
    kf_path_m: list[float] = []
    scan_kf = np.zeros(n_scans, np.int64)
    scan_rel = np.zeros((n_scans, 3))
    link_z: list[NDArray[np.float64]] = []
    # links from scan matching are tight; without it they are as uncertain as odometry
    link_info = (_info(c.link_sigma_m, c.link_sigma_rad) if c.use_scan_matching
                 else _info(c.odom_sigma_m, c.odom_sigma_rad))
    loop_info = _info(c.loop_sigma_m, c.loop_sigma_rad)

    running: LikelihoodField | None = None
    lin_half = 0.5 * c.correlation_search_space_dimension
    loops = attempts = optimizations = pending_loops = 0
    pose = odom[0].copy() if odom is not None else np.zeros(3)
    path_m = 0.0
    last_kf_pose = pose.copy()
    last_step = np.zeros(3)

    def world_points(k: int) -> NDArray[np.float64]:
        """Keyframe ``k``'s densified returns in the map frame."""
        p = graph.poses[k]
        cs, sn = math.cos(p[2]), math.sin(p[2])
        q = kf_dense[k].astype(np.float64)
        return np.column_stack([p[0] + cs * q[:, 0] - sn * q[:, 1],
                                p[1] + sn * q[:, 0] + cs * q[:, 1]])

    def build_running() -> LikelihoodField | None:
        last = graph.poses[-1]
        pts = []
        for k in range(len(kf_points) - 1, max(-1, len(kf_points) - 1 - c.scan_buffer_size), -1):
            if math.hypot(*(graph.poses[k][:2] - last[:2])) > c.scan_buffer_maximum_scan_distance:
                break
            if len(kf_points[k]):
                pts.append(world_points(k))
        if not pts:
            return None
        return LikelihoodField.from_points(
            np.concatenate(pts), c.correlation_search_space_resolution,
            c.correlation_search_space_smear_deviation, c.max_laser_range * 0 + lin_half + 1.0)

    def try_loop(n: int) -> bool:
        nonlocal attempts
        pn = graph.poses[n]
        cand = [k for k in range(n)
                if kf_path_m[n] - kf_path_m[k] >= c.loop_match_minimum_travel_distance
                and math.hypot(*(graph.poses[k][:2] - pn[:2])) <= c.loop_search_maximum_distance]
        if not cand:
            return False
        chains: list[list[int]] = [[cand[0]]]
        for k in cand[1:]:
            if k == chains[-1][-1] + 1:
                chains[-1].append(k)
            else:
                chains.append([k])
        closed = False
        pts_n = kf_points[n]
        if len(pts_n) < 10:
            return False
        for chain in chains:
            if len(chain) < c.loop_match_minimum_chain_size:
                continue
            attempts += 1
            wp = np.concatenate([world_points(k) for k in chain if len(kf_points[k])])
            fld = LikelihoodField.from_points(
                wp, c.loop_search_space_resolution, c.loop_search_space_smear_deviation,
                0.5 * c.loop_search_space_dimension + 1.0, coarse_factor=8)
            coarse = match_scan(fld, pts_n, pn, 0.5 * c.loop_search_space_dimension,
                                c.loop_search_angle_offset, c.loop_angle_resolution,
                                refine=False)
            if coarse.response < c.loop_match_minimum_response_coarse:
                continue
            fine_fld = LikelihoodField.from_points(
                wp, c.correlation_search_space_resolution,
                c.correlation_search_space_smear_deviation, lin_half + 1.0)
            fine = match_scan(fine_fld, pts_n, coarse.pose, 2 * c.loop_search_space_resolution,
                              2 * c.loop_angle_resolution, c.coarse_angle_resolution)
            if fine.response < c.loop_match_minimum_response_fine:
                continue
            if math.hypot(*(fine.pose[:2] - coarse.pose[:2])) > 2 * c.loop_search_space_resolution:
                continue
            ref = min(chain, key=lambda k: math.hypot(*(graph.poses[k][:2] - fine.pose[:2])))
            graph.add_edge(ref, n, between(graph.poses[ref], fine.pose), loop_info, robust=True)
            closed = True
        return closed

    rejected = 0

    def optimize(iterations: int) -> None:
        nonlocal optimizations, rejected
        graph.optimize(iterations=iterations, kernel=c.robust_kernel,
                       delta=c.robust_kernel_delta)
        optimizations += 1
        robust = np.asarray(graph.edges_robust, bool)
        bad = robust & (graph.chi2() > c.loop_outlier_chi2)
        if np.any(bad):
            rejected += graph.remove_edges(bad)
            graph.optimize(iterations=iterations, kernel=c.robust_kernel,
                           delta=c.robust_kernel_delta)
            optimizations += 1

    for k in range(n_scans):
        pts = points_of(k)
        if k == 0:
            pred = pose
        elif odom is not None:
            pred = compose(pose, between(odom[k - 1], odom[k]))
        else:  # no odometry: constant velocity
            pred = compose(pose, last_step)
        if running is not None and c.use_scan_matching and len(pts) >= 10:
            m = match_scan(running, pts, pred, lin_half, c.coarse_search_angle_offset,
                           c.coarse_angle_resolution,
                           distance_variance_penalty=c.distance_variance_penalty,
                           angle_variance_penalty=c.angle_variance_penalty,
                           minimum_penalty=c.minimum_penalty)
            new_pose = m.pose if m.response >= c.minimum_match_response else pred
        else:
            new_pose = pred
        path_m += math.hypot(*(new_pose[:2] - pose[:2]))
        last_step = between(pose, new_pose)
        pose = new_pose
        d = between(last_kf_pose, pose)
        is_kf = (not kf_scan or math.hypot(d[0], d[1]) >= c.minimum_travel_distance
                 or abs(d[2]) >= c.minimum_travel_heading)
        if is_kf and len(pts) >= 10:
            n = graph.add_node(pose)
            z = between(graph.poses[n - 1], pose) if n > 0 else np.zeros(3)
            link_z.append(z)
            if n > 0:
                graph.add_edge(n - 1, n, z, link_info, robust=False)
            kf_scan.append(k)
            kf_points.append(pts)
            kf_dense.append(densify(pts, c.densify_maximum_gap,
                                    0.5 * c.correlation_search_space_resolution,
                                    abs(float(ang[1] - ang[0])) if len(ang) > 1 else 0.0,
                                    c.densify_gap_factor).astype(np.float32))
            kf_path_m.append(path_m)
            if c.do_loop_closing and n > 0 and try_loop(n):
                loops += 1
                pending_loops += 1
                if pending_loops >= c.optimize_every_n_loops:
                    optimize(10)
                    pending_loops = 0
            pose = graph.poses[n].copy()
            last_kf_pose = pose.copy()
            running = build_running() if c.use_scan_matching else None
        if kf_scan:
            scan_kf[k] = len(kf_scan) - 1
            scan_rel[k] = between(graph.poses[-1], pose)
        if progress is not None:
            progress(k + 1)
    if pending_loops or (c.do_loop_closing and loops):
        optimize(30)
    if not kf_scan:
        raise InputError("no scan had enough valid ranges (>= 10) to map")
    poses = _place_scans(graph.pose_array(), np.asarray(kf_scan, np.int64),
                         np.asarray(link_z).reshape(-1, 3), scan_kf, scan_rel)
    return SlamResult(np.asarray(scans.stamps_s, np.float64), poses,
                      np.asarray(kf_scan, np.int64), graph, loops, attempts, optimizations,
                      rejected)


def _place_scans(kf_poses: NDArray[np.float64], kf_scan: NDArray[np.int64],
                 link_z: NDArray[np.float64], scan_kf: NDArray[np.int64],
                 scan_rel: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pose of every scan from its keyframe ``a`` and the next one ``b``.

    ``scan_rel`` is the scan's matched pose relative to ``a``; seen from ``b`` it is
    ``z_ab^-1 ⊕ scan_rel`` (``z_ab`` the matched motion a -> b). The two placements are
    blended linearly by the scan's position between the keyframes, so that an optimisation
    that strains the link a -> b spreads over the scans between them instead of jumping.
    """
    from_a = compose(kf_poses[scan_kf], scan_rel)
    n_kf = len(kf_poses)
    b = np.minimum(scan_kf + 1, n_kf - 1)
    has_b = scan_kf + 1 < n_kf
    k = np.arange(len(scan_kf))
    span = np.maximum(kf_scan[b] - kf_scan[scan_kf], 1)
    f = np.where(has_b, np.clip((k - kf_scan[scan_kf]) / span, 0.0, 1.0), 0.0)
    from_b = compose(kf_poses[b], compose(inverse(link_z[b]), scan_rel))
    d = between(from_a, from_b)
    return compose(from_a, d * f[:, None])
