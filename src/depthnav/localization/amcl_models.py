"""AMCL's map, motion and laser models in plain, vectorised NumPy.

These are the reference implementations; :mod:`depthnav.localization._amcl_kernels` holds
the compiled versions the filter uses, and the tests hold the two equal.

Frames: particles are ``(N, 3)`` poses ``(x_m, y_m, yaw_rad)`` of base_link in the map
frame (REP 105); the laser pose is given in base_link; beams are ``(B,)`` ranges (m) and
bearings (rad) in the laser frame.  The map is a :class:`AmclMap` built from a
nav_msgs/OccupancyGrid (values ``>= occupied_min`` occupied, ``0 .. free_max`` free, the
rest unknown), with the grid's origin pose honoured (rotated origins included).

Semantics follow ROS 1 amcl / nav2_amcl (``amcl_odom.cpp`` / ``*_motion_model.cpp``,
``amcl_laser.cpp``):

* ``diff`` (ROS 1's legacy model) passes the *variance* expressions to the Gaussian sampler
  as standard deviations; ``diff-corrected`` and nav2's ``differential`` take their square
  root.  ``omni`` (legacy) uses alpha1 / alpha4 where ``omni-corrected`` and nav2's
  ``omnidirectional`` use alpha4 / alpha1, and no square root.
* ``likelihood_field``: per particle ``p = 1 + sum_beams pz^3`` with ``pz = z_hit *
  exp(-d^2 / (2 sigma_hit^2)) + z_rand / range_max`` and ``d`` the distance from the beam
  end point to the nearest obstacle (capped at ``laser_likelihood_max_dist``; outside the
  map: the cap).  Max-range and NaN readings are skipped.
* ``likelihood_field_prob``: ``p = exp(sum log pz)`` with optional beam skipping (a beam is
  used when more than ``beam_skip_threshold`` of the particles see its end point within
  ``beam_skip_distance`` of an obstacle, unless more than ``beam_skip_error_threshold`` of
  the beams would be skipped).
* ``beam``: the expected range is ray cast through the map (samples every half cell until an
  occupied cell, leaving the map or ``range_max``); ``pz`` mixes z_hit, z_short, z_max and
  z_rand as amcl does and ``p = 1 + sum pz^3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from depthnav.core.errors import ConfigError

__all__ = [
    "AmclMap",
    "MOTION_MODELS",
    "beam_model_numpy",
    "beam_select",
    "cluster_labels_numpy",
    "motion_parameters",
    "likelihood_field_numpy",
    "likelihood_field_prob_numpy",
    "sample_motion",
    "sensor_poses_in_grid",
]

F64 = NDArray[np.float64]

#: accepted motion model names -> canonical (nav2 plugin names included)
MOTION_MODELS: dict[str, str] = {
    "differential": "diff-corrected",
    "nav2_amcl::DifferentialMotionModel": "diff-corrected",
    "diff-corrected": "diff-corrected",
    "diff": "diff",
    "omnidirectional": "omni-corrected",
    "nav2_amcl::OmniMotionModel": "omni-corrected",
    "omni-corrected": "omni-corrected",
    "omni": "omni",
}


def _angle_diff(a: F64 | float, b: F64 | float) -> F64:
    """amcl's ``angle_diff(a, b)``: ``a - b`` wrapped to ``[-pi, pi]``."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return np.arctan2(np.sin(d), np.cos(d))


def _angle_diff_scalar(a: float, b: float) -> float:
    """:func:`_angle_diff` on two floats."""
    d = a - b
    return math.atan2(math.sin(d), math.cos(d))


@dataclass(frozen=True, eq=False)
class AmclMap:
    """An occupancy grid prepared for AMCL.

    Attributes
    ----------
    occ : ndarray (H, W) int8
        +1 occupied, -1 free, 0 unknown (amcl's ``occ_state``).
    dist_m : ndarray (H, W) float64
        Distance from each cell centre to the nearest occupied cell centre, capped at
        ``max_dist_m``.
    resolution_m, origin : float, (x_m, y_m, yaw_rad)
    free_xy : ndarray (F, 2)
        Centres of the free cells in the map frame (for global localization / recovery).
    """

    occ: NDArray[np.int8]
    dist_m: F64
    resolution_m: float
    origin: tuple[float, float, float]
    max_dist_m: float
    free_xy: F64

    @classmethod
    def from_grid(cls, grid: Any, max_dist_m: float = 2.0, occupied_min: int = 65,
                  free_max: int = 25) -> AmclMap:
        """From an OccupancyGrid-like object (``data[iy, ix]`` int8, ``resolution_m``,
        ``origin``).

        Parameters
        ----------
        grid : OccupancyGrid-like
            ``data[iy, ix]`` (int8, -1 unknown, 0..100 occupancy), ``resolution_m`` (m per
            cell) and ``origin`` (x_m, y_m, yaw_rad) of cell (0, 0)'s corner in the map frame.
        max_dist_m : float
            Cap of the obstacle distance field, m (amcl's ``laser_likelihood_max_dist``);
            must be finite and > 0.
        occupied_min : int
            Cells with a value ``>= occupied_min`` are occupied.
        free_max : int
            Cells with a value in ``0 .. free_max`` are free; the rest are unknown.

        Raises
        ------
        ConfigError
            ``max_dist_m`` not finite and positive.
        """
        from scipy.ndimage import distance_transform_edt  # scipy: a core dependency

        if not (math.isfinite(max_dist_m) and max_dist_m > 0):
            raise ConfigError(f"laser_likelihood_max_dist must be > 0 m, got {max_dist_m!r}")
        data = np.asarray(grid.data)
        occ = np.zeros(data.shape, dtype=np.int8)
        occ[data >= occupied_min] = 1
        occ[(data >= 0) & (data <= free_max)] = -1
        res = float(grid.resolution_m)
        if (occ == 1).any():
            dist = distance_transform_edt(occ != 1) * res
        else:
            dist = np.full(occ.shape, np.inf)
        dist = np.minimum(dist, max_dist_m)
        iy, ix = np.nonzero(occ == -1)
        ox, oy, oyaw = (float(v) for v in grid.origin)
        org = (ox, oy, oyaw)
        c, s = math.cos(org[2]), math.sin(org[2])
        gx, gy = (ix + 0.5) * res, (iy + 0.5) * res
        free_xy = np.column_stack([org[0] + c * gx - s * gy, org[1] + s * gx + c * gy])
        return cls(occ, dist.astype(np.float64), res, org, float(max_dist_m), free_xy)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.occ.shape[0]), int(self.occ.shape[1]))


def sensor_poses_in_grid(particles: F64, laser_pose_base: tuple[float, float, float],
                         amap: AmclMap) -> F64:
    """Laser poses ``(N, 3)`` in the grid frame (metres from cell (0, 0)'s corner).

    Parameters
    ----------
    particles : ndarray (N, 3)
        Poses (x_m, y_m, yaw_rad) of base_link in the map frame.
    laser_pose_base : (x_m, y_m, yaw_rad)
        The laser's pose in base_link.
    amap : AmclMap
        The map whose origin pose defines the grid frame.
    """
    p = np.asarray(particles, dtype=np.float64).reshape(-1, 3)
    lx, ly, lth = laser_pose_base
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    wx = p[:, 0] + c * lx - s * ly
    wy = p[:, 1] + s * lx + c * ly
    wth = p[:, 2] + lth
    ox, oy, oth = amap.origin
    co, so = math.cos(oth), math.sin(oth)
    dx, dy = wx - ox, wy - oy
    return np.column_stack([co * dx + so * dy, -so * dx + co * dy, wth - oth])


def beam_select(ranges: F64, angles: F64, max_beams: int, range_max: float,
                skip_max: bool = True, range_min: float = 0.0) -> tuple[F64, F64]:
    """amcl's beam subsampling: ``step = (n - 1) / (max_beams - 1)`` (integer), every
    ``step``-th beam; NaN readings dropped, readings ``>= range_max`` dropped when
    ``skip_max`` (the likelihood-field models) and kept as ``range_max`` otherwise; +inf
    (REP 117: nothing within range) counts as ``range_max``, -inf (too close) is dropped.

    Parameters
    ----------
    ranges : ndarray (n,)
        The scan's ranges, m.
    angles : ndarray (n,)
        The beams' bearings in the laser frame, rad.
    max_beams : int
        How many beams to keep at most (amcl's ``laser_max_beams``).
    range_max : float
        The sensor's maximum range, m.
    skip_max : bool
        Drop readings at or beyond ``range_max`` (else clip them to it).
    range_min : float
        Readings below it are dropped, m (0: none).

    Returns
    -------
    ranges, angles : ndarray
        The selected beams.
    """
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    n = r.size
    if n == 0:
        return r, a
    step = max(1, (n - 1) // max(1, max_beams - 1)) if max_beams > 1 else max(n, 1)
    r, a = r[::step], a[::step]
    keep = ~np.isnan(r) & (r != -np.inf)
    r, a = r[keep], a[keep]
    r = np.where(r >= range_max, range_max, r)
    if skip_max:
        keep = r < range_max
        r, a = r[keep], a[keep]
    if range_min > 0:
        keep = r >= range_min
        r, a = r[keep], a[keep]
    return r, a


def _endpoint_dist(poses_g: F64, ranges: F64, angles: F64, amap: AmclMap) -> F64:
    """``(N, B)`` distance-field value at each beam end point (the cap outside the map).

    End points: the beam's point ``(r cos a, r sin a)`` in the laser frame rotated by the
    laser heading (the compiled kernels compute the same expression)."""
    bx, by = ranges * np.cos(angles), ranges * np.sin(angles)
    c, s = np.cos(poses_g[:, 2:3]), np.sin(poses_g[:, 2:3])
    ex = poses_g[:, 0:1] + c * bx[None, :] - s * by[None, :]
    ey = poses_g[:, 1:2] + s * bx[None, :] + c * by[None, :]
    inv = 1.0 / amap.resolution_m
    ix = np.floor(ex * inv).astype(np.int64)
    iy = np.floor(ey * inv).astype(np.int64)
    h, w = amap.shape
    inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    d = np.full(ex.shape, amap.max_dist_m)
    d[inside] = amap.dist_m[iy[inside], ix[inside]]
    return d


def likelihood_field_numpy(poses_g: F64, ranges: F64, angles: F64, amap: AmclMap,
                           z_hit: float, z_rand: float, sigma_hit: float,
                           range_max: float) -> F64:
    """Per-particle ``p`` of amcl's likelihood-field model (see the module docstring).

    Parameters
    ----------
    poses_g : ndarray (N, 3)
        Laser poses in the grid frame (:func:`sensor_poses_in_grid`), m and rad.
    ranges, angles : ndarray (B,)
        The selected beams (:func:`beam_select`): ranges in m, bearings in the laser frame
        in rad.
    amap : AmclMap
        The map and its distance field.
    z_hit, z_rand : float
        Mixture weights of the Gaussian hit and uniform random components.
    sigma_hit : float
        Standard deviation of the hit component, m.
    range_max : float
        Maximum range, m (the random component's ``1 / range_max`` density).
    """
    d = _endpoint_dist(poses_g, ranges, angles, amap)
    pz = z_hit * np.exp(-(d * d) / (2 * sigma_hit * sigma_hit)) + z_rand / range_max
    return 1.0 + np.sum(pz ** 3, axis=1)


def likelihood_field_prob_numpy(poses_g: F64, ranges: F64, angles: F64, amap: AmclMap,
                                z_hit: float, z_rand: float, sigma_hit: float,
                                range_max: float, do_beamskip: bool = False,
                                beam_skip_distance: float = 0.5,
                                beam_skip_threshold: float = 0.3,
                                beam_skip_error_threshold: float = 0.9) -> F64:
    """Per-particle ``p = exp(sum log pz)`` of amcl's ``likelihood_field_prob`` model.

    Parameters
    ----------
    poses_g, ranges, angles, amap, z_hit, z_rand, sigma_hit, range_max
        As in :func:`likelihood_field_numpy`.
    do_beamskip : bool
        Skip the beams few particles agree on (see the module docstring).
    beam_skip_distance : float
        End point within this distance of an obstacle counts as agreeing, m.
    beam_skip_threshold : float
        A beam is used when more than this fraction of the particles agree on it.
    beam_skip_error_threshold : float
        When more than this fraction of the beams would be skipped, all are used.
    """
    d = _endpoint_dist(poses_g, ranges, angles, amap)
    pz = z_hit * np.exp(-(d * d) / (2 * sigma_hit * sigma_hit)) + z_rand / range_max
    use = np.ones(ranges.size, dtype=bool)
    if do_beamskip and ranges.size:
        frac = np.mean(d < beam_skip_distance, axis=0)
        use = frac > beam_skip_threshold
        if np.mean(~use) > beam_skip_error_threshold:
            use[:] = True
    return np.exp(np.sum(np.log(pz[:, use]), axis=1))


def expected_ranges_numpy(poses_g: F64, angles: F64, amap: AmclMap, range_max: float
                          ) -> F64:
    """``(N, B)`` ray-cast ranges: samples every half cell, first occupied or off-map cell
    ends the ray (its sample distance); nothing until ``range_max`` gives ``range_max``."""
    step = amap.resolution_m / 2
    k = np.arange(1, int(math.floor(range_max / step)) + 1) * step  # (K,)
    th = poses_g[:, 2:3] + angles[None, :]
    ex = poses_g[:, 0:1, None] + k[None, None, :] * np.cos(th)[:, :, None]
    ey = poses_g[:, 1:2, None] + k[None, None, :] * np.sin(th)[:, :, None]
    ix = np.floor(ex / amap.resolution_m).astype(np.int64)
    iy = np.floor(ey / amap.resolution_m).astype(np.int64)
    h, w = amap.shape
    inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    hit = ~inside
    hit[inside] = amap.occ[iy[inside], ix[inside]] == 1
    any_hit = hit.any(axis=2)
    first = np.argmax(hit, axis=2)
    return np.where(any_hit, k[first], range_max)


def beam_model_numpy(poses_g: F64, ranges: F64, angles: F64, amap: AmclMap, z_hit: float,
                     z_short: float, z_max: float, z_rand: float, sigma_hit: float,
                     lambda_short: float, range_max: float) -> F64:
    """Per-particle ``p`` of amcl's beam model (``ranges`` already clipped to range_max).

    Parameters
    ----------
    poses_g : ndarray (N, 3)
        Laser poses in the grid frame (:func:`sensor_poses_in_grid`), m and rad.
    ranges, angles : ndarray (B,)
        Observed ranges (m) and bearings in the laser frame (rad).
    amap : AmclMap
        The map the expected ranges are ray cast through.
    z_hit, z_short, z_max, z_rand : float
        Mixture weights: Gaussian hit, exponential short reading, max-range, uniform.
    sigma_hit : float
        Standard deviation of the hit component, m.
    lambda_short : float
        Rate of the short-reading exponential, 1/m.
    range_max : float
        Maximum range, m.
    """
    mr = expected_ranges_numpy(poses_g, angles, amap, range_max)
    obs = ranges[None, :]
    z = obs - mr
    pz = z_hit * np.exp(-(z * z) / (2 * sigma_hit * sigma_hit))
    pz = pz + np.where(z < 0, z_short * lambda_short * np.exp(-lambda_short * obs), 0.0)
    pz = pz + np.where(obs >= range_max, z_max, 0.0)
    pz = pz + np.where(obs < range_max, z_rand / range_max, 0.0)
    return 1.0 + np.sum(pz ** 3, axis=1)


def motion_parameters(odom_pose: F64, delta: F64, model: str,
                      alphas: tuple[float, float, float, float, float]
                      ) -> tuple[str, tuple[float, float, float, float, float, float]]:
    """The per-update numbers of a motion model: ``("diff", (rot1, trans, rot2, sd_rot1,
    sd_trans, sd_rot2))`` or ``("omni", (bearing0, trans, rot, sd_trans, sd_rot,
    sd_strafe))`` (bearing0: the odometry's bearing of motion relative to its old heading).

    Parameters
    ----------
    odom_pose : ndarray (3,)
        The new odometry pose (x_m, y_m, yaw_rad) of base_link in the odom frame.
    delta : ndarray (3,)
        ``odom_pose`` minus the previous odometry pose, yaw as a wrapped angle difference.
    model : str
        The motion model, a key of ``MOTION_MODELS`` (amcl's ``robot_model_type``).
    alphas : (alpha1, .., alpha5)
        amcl's odometry noise parameters.

    Raises
    ------
    ConfigError
        ``model`` unknown.
    """
    kind = MOTION_MODELS.get(model)
    if kind is None:
        raise ConfigError(f"robot_model_type {model!r} unknown; one of {', '.join(MOTION_MODELS)}")
    a1, a2, a3, a4, a5 = alphas
    old_yaw = float(odom_pose[2]) - float(delta[2])
    dx, dy, dth = float(delta[0]), float(delta[1]), float(delta[2])
    trans = math.hypot(dx, dy)
    if kind in ("diff", "diff-corrected"):
        rot1 = 0.0 if trans < 0.01 else _angle_diff_scalar(math.atan2(dy, dx), old_yaw)
        rot2 = _angle_diff_scalar(dth, rot1)
        n1 = min(abs(_angle_diff_scalar(rot1, 0.0)), abs(_angle_diff_scalar(rot1, math.pi)))
        n2 = min(abs(_angle_diff_scalar(rot2, 0.0)), abs(_angle_diff_scalar(rot2, math.pi)))
        v1 = a1 * n1 * n1 + a2 * trans * trans
        vt = a3 * trans * trans + a4 * n1 * n1 + a4 * n2 * n2
        v2 = a1 * n2 * n2 + a2 * trans * trans
        if kind == "diff-corrected":
            v1, vt, v2 = math.sqrt(v1), math.sqrt(vt), math.sqrt(v2)
        return "diff", (rot1, trans, rot2, v1, vt, v2)
    if kind == "omni-corrected":
        sd_t = math.sqrt(a3 * trans * trans + a4 * dth * dth)
        sd_r = math.sqrt(a1 * dth * dth + a2 * trans * trans)
        sd_s = math.sqrt(a4 * dth * dth + a5 * trans * trans)
    else:
        sd_t = a3 * trans * trans + a1 * dth * dth
        sd_r = a4 * dth * dth + a2 * trans * trans
        sd_s = a1 * dth * dth + a5 * trans * trans
    bearing0 = _angle_diff_scalar(math.atan2(dy, dx), old_yaw)
    return "omni", (bearing0, trans, dth, sd_t, sd_r, sd_s)


def sample_motion(particles: F64, odom_pose: F64, delta: F64, model: str,
                  alphas: tuple[float, float, float, float, float],
                  rng: np.random.Generator, normals: F64 | None = None) -> F64:
    """Move particles ``(N, 3)`` by the odometry ``delta = odom_pose - old_odom_pose``
    (odom frame, yaw as an angle difference) under ``model`` (see MOTION_MODELS); NumPy
    reference.  ``normals`` (3, N): the standard-normal draws (else drawn from ``rng``).

    Parameters
    ----------
    particles : ndarray (N, 3)
        Poses (x_m, y_m, yaw_rad) of base_link in the map frame.
    odom_pose, delta, model
        As in :func:`motion_parameters`.
    alphas : (alpha1, .., alpha5)
        amcl's odometry noise parameters.
    rng : numpy.random.Generator
        Source of the normal draws when ``normals`` is None.
    normals : ndarray (3, N), optional
        Pre-drawn standard-normal samples.

    Returns
    -------
    ndarray (N, 3)
        The moved particles, yaw wrapped to [-pi, pi].
    """
    kind, prm = motion_parameters(odom_pose, delta, model, alphas)
    p = np.array(particles, dtype=np.float64, copy=True).reshape(-1, 3)
    n = p.shape[0]
    g = rng.standard_normal((3, n)) if normals is None else normals
    if kind == "diff":
        rot1, trans, rot2, v1, vt, v2 = prm
        r1 = _angle_diff(rot1, v1 * g[0])
        tr = trans - vt * g[1]
        r2 = _angle_diff(rot2, v2 * g[2])
        p[:, 0] += tr * np.cos(p[:, 2] + r1)
        p[:, 1] += tr * np.sin(p[:, 2] + r1)
        p[:, 2] += r1 + r2
    else:
        bearing0, trans, dth, sd_t, sd_r, sd_s = prm
        bearing = bearing0 + p[:, 2]
        cb, sb = np.cos(bearing), np.sin(bearing)
        t_hat = trans + sd_t * g[0]
        r_hat = dth + sd_r * g[1]
        s_hat = sd_s * g[2]
        p[:, 0] += t_hat * cb + s_hat * sb
        p[:, 1] += t_hat * sb - s_hat * cb
        p[:, 2] += r_hat
    p[:, 2] = _angle_diff(p[:, 2], 0.0)
    return p


def cluster_labels_numpy(keys: NDArray[np.int64], n_yaw: int = 36) -> NDArray[np.int64]:
    """Connected components of distinct bins ``keys`` (K, 3): neighbours differ by at most
    one bin on each axis, the yaw axis periodic with ``n_yaw`` bins; labels 0.. in order of
    the first bin (brute force over all pairs, O(K^2))."""
    k = np.asarray(keys, dtype=np.int64).reshape(-1, 3)
    d = np.abs(k[:, None, :] - k[None, :, :])
    d[..., 2] = np.minimum(d[..., 2], n_yaw - d[..., 2])
    adj = np.all(d <= 1, axis=2)
    lab = np.full(k.shape[0], -1, dtype=np.int64)
    n = 0
    for i in range(k.shape[0]):
        if lab[i] >= 0:
            continue
        stack = [i]
        lab[i] = n
        while stack:
            j = stack.pop()
            for m in np.flatnonzero(adj[j] & (lab < 0)):
                lab[m] = n
                stack.append(int(m))
        n += 1
    return lab
