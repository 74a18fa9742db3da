"""Camera height, tilt and roll from the floor seen in one depth frame (RANSAC + LSQ).

Frames and conventions
----------------------
Points are fitted in the camera's optical frame (x right, y down, z forward, metres).  The
floor is the plane ``n . p + d = 0`` with ``n`` the unit floor normal pointing from the
floor toward the camera (up) and ``d = height_m > 0``: exactly
:meth:`SensorMount.floor_plane_optical`.  In terms of the mount (see
:mod:`depthnav.geometry.mount`) ``n = (-sin(roll) cos(tilt), -cos(roll) cos(tilt),
-sin(tilt))``, so ``tilt = asin(-n_z)`` (> 0 looking down) and
``roll = atan2(-n_x, -n_y)`` (> 0 when the image's right side dips); see
:func:`mount_from_plane`.

Algorithm (thesis ch. 4.6, digest section 4, made robust)
--------------------------------------------------------
1. Floor candidates (the thesis' Algorithm 1 with the exact ray angle): on a grid of every
   ``row_step``-th row and ``col_step``-th column, a pixel is a candidate when its depth lies
   within the depths the floor can have on that pixel's ray for some mount inside the prior
   (height, tilt and roll ranges, see :class:`FloorPrior`), widened by a margin and the depth
   noise, and nearer than ``max_depth_m`` (the thesis' d_max).  The per-pixel depth bounds
   come from :func:`depthnav.geometry.rays.floor_rays` and are computed once per camera,
   prior and config.  A rough prior (values with tolerances) is the same test with a narrow
   box; with no roll it is the thesis' band around ``floor_depth_m(ray_angle_rad(v))``.
2. RANSAC (Algorithm 2): 3-point hypotheses drawn in batches and scored together against a
   random subset; hypotheses whose plane is not a floor the prior allows are dropped before
   scoring; the iteration count follows from the wanted confidence and the best inlier ratio;
   early exit at ``early_exit_inlier_ratio``.  Inlier threshold per point:
   ``ransac_dist_m + ransac_sigmas * sigma(z)`` with the depth noise model sigma(z).
3. Wrong-plane guard: up to ``max_planes`` planes are extracted one after the other (inliers
   removed).  The largest plane is taken unless a large parallel plane lies below it (then
   the larger one is a table top or a bed, and the lowest large horizontal plane is the
   floor).  The result is ``"ambiguous"`` when a non-parallel plane of comparable size (less
   than ``rival_max_angle_rad`` away: a ramp) fits the prior too, or when many valid pixels
   lie clearly below the chosen plane (it cannot then be the floor: e.g. a table top
   covering the lower image, the floor seen past it but too little of it, or too far, to be
   fitted).
4. Refit: iteratively re-weighted total least squares on the inliers with weights
   ``1 / (|n . r_i| sigma(z_i))^2`` (the axial depth noise seen along the normal; ``r_i`` the
   pixel's ray); after each round the inliers are re-selected with the tighter threshold
   ``refit_dist_m + refit_sigmas * |n . r_i| sigma(z_i)``, which keeps the foot of walls and
   furniture (within a few cm of the floor, at grazing angles) out of the fit.
5. Uncertainty: covariance of (height, tilt, roll) from the Jacobian of the plane residuals,
   ``(J^T W J)^-1`` scaled by the reduced chi-square of the residuals, and inflated when there
   are more than ``independent_points`` inliers (neighbouring pixels' errors are not
   independent: quantisation steps, correlated noise); or, when larger, the cluster-robust
   (sandwich) covariance over ``uncertainty_block_px`` image blocks.  The working set is at
   most ``work_points`` candidates.  Standard errors above
   ``max_height_std_m`` / ``max_angle_std_rad`` give the status ``"ill_conditioned"``.

Statuses: ``"ok"``, ``"too_few_floor_points"``, ``"ambiguous"``, ``"ill_conditioned"``.  A frame
that cannot be calibrated (all zero, NaN, no floor) returns a status, never raises; only a
frame of the wrong size or dtype raises :class:`InputError`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from enum import StrEnum
from typing import Any

import numpy as np

from depthnav.core.errors import CalibrationError, ConfigError
from depthnav.core.threads import ThreadLimiter
from depthnav.core.validate import (
    require_finite,
    require_int_range,
    require_positive,
    require_range,
)
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_rays
from depthnav.io.depth_image import depth_to_metres, infer_encoding
from depthnav.io.params import ParamKey, dataclass_keys, key_table, read_ros_params
from depthnav.perception import _ransac

__all__ = [
    "STATUSES",
    "CalibrationStatus",
    "FloorCalibration",
    "FloorCalibrationConfig",
    "FloorCalibrator",
    "FloorPrior",
    "PlaneCandidate",
    "calibrate_floor",
    "depth_sigma_m",
    "mount_from_plane",
]

log = logging.getLogger(__name__)

class CalibrationStatus(StrEnum):
    """Outcome of one calibration (a ``str``: compares equal to its value)."""

    OK = "ok"
    TOO_FEW_FLOOR_POINTS = "too_few_floor_points"
    AMBIGUOUS = "ambiguous"
    ILL_CONDITIONED = "ill_conditioned"


STATUSES = tuple(s.value for s in CalibrationStatus)

_HALF_PI = math.pi / 2


# ---------------------------------------------------------------------- geometry helpers
def mount_from_plane(plane: np.ndarray) -> SensorMount:
    """The mount whose :meth:`SensorMount.floor_plane_optical` is ``plane``.

    Parameters
    ----------
    plane : array_like, shape (4,)
        ``[a, b, c, d]`` of ``a x + b y + c z + d = 0`` in the optical frame; any scale and
        sign (it is normalised so that the normal is a unit vector and ``d > 0``).

    Returns
    -------
    SensorMount
        ``height_m = |d| / |n|``, ``tilt_rad = asin(-n_z)``, ``roll_rad = atan2(-n_x, -n_y)``.

    Raises
    ------
    CalibrationError
        When the plane passes through the camera, or implies |tilt| or |roll| >= 90 deg.
    """
    p = np.asarray(plane, dtype=np.float64).ravel()
    if p.size != 4 or not np.all(np.isfinite(p)):
        raise CalibrationError(f"a plane needs 4 finite coefficients, got {p}")
    norm = float(np.linalg.norm(p[:3]))
    if norm <= 0:
        raise CalibrationError("plane normal is zero")
    p = p / norm
    if p[3] < 0:
        p = -p
    if p[3] <= 1e-9:
        raise CalibrationError("the plane passes through the camera (height 0)")
    n = p[:3]
    tilt = math.asin(min(1.0, max(-1.0, -n[2])))
    roll = math.atan2(-n[0], -n[1])
    try:
        return SensorMount(float(p[3]), tilt, roll)
    except ConfigError as err:
        raise CalibrationError(f"plane {p} is not a floor below the camera: {err}") from err


def depth_sigma_m(z_m: np.ndarray | float, sigma0_m: float = 0.0012,
                  quad_per_m: float = 0.0019, z0_m: float = 0.4) -> np.ndarray:
    """Axial depth noise of a Kinect-like sensor, metres: ``sigma0 + quad (z - z0)^2``.

    Defaults: Nguyen, Izadi, Lovell (2012), the simulator's model.

    Parameters
    ----------
    z_m : float or ndarray
        Depth, m.
    sigma0_m : float
        Noise at ``z0_m``, m.
    quad_per_m : float
        Quadratic growth, m per m^2.
    z0_m : float
        Depth of the smallest noise, m.
    """
    z = np.asarray(z_m, dtype=np.float64)
    return sigma0_m + quad_per_m * (z - z0_m) ** 2


# ---------------------------------------------------------------------- prior
@dataclass(frozen=True)
class FloorPrior:
    """What is known about the mount before calibrating: a box of heights and angles.

    Parameters
    ----------
    height_min_m, height_max_m : float
        Range of the optical centre's height above the floor, metres (0 < min <= max).
        depth_sensor_pose: ``mount_height_min`` / ``mount_height_max``.
    tilt_min_rad, tilt_max_rad : float
        Range of the tilt, rad, positive looking down (|tilt| < 90 deg).
        depth_sensor_pose: ``tilt_angle_min`` / ``tilt_angle_max`` (degrees there).
    roll_min_rad, roll_max_rad : float
        Range of the roll, rad, positive when the image's right side dips.
    nominal : SensorMount or None
        The rough mount, when one was given: the tracker's fallback before its first good
        estimate.

    Use :meth:`ranges`, :meth:`rough` or :meth:`none` to build one.
    """

    height_min_m: float = 0.1
    height_max_m: float = 3.0
    tilt_min_rad: float = math.radians(-10.0)
    tilt_max_rad: float = math.radians(70.0)
    roll_min_rad: float = math.radians(-15.0)
    roll_max_rad: float = math.radians(15.0)
    nominal: SensorMount | None = None

    def __post_init__(self) -> None:
        lo = require_positive("height_min_m", self.height_min_m)
        hi = require_positive("height_max_m", self.height_max_m)
        if lo > hi:
            raise ConfigError(f"height_min_m ({lo}) must be <= height_max_m ({hi})")
        object.__setattr__(self, "height_min_m", lo)
        object.__setattr__(self, "height_max_m", hi)
        for a, b in (("tilt_min_rad", "tilt_max_rad"), ("roll_min_rad", "roll_max_rad")):
            va = require_range(a, getattr(self, a), -_HALF_PI, _HALF_PI, lo_open=True,
                               hi_open=True)
            vb = require_range(b, getattr(self, b), -_HALF_PI, _HALF_PI, lo_open=True,
                               hi_open=True)
            if va > vb:
                raise ConfigError(f"{a} ({math.degrees(va):.3g} deg) must be <= {b} "
                                  f"({math.degrees(vb):.3g} deg)")
            object.__setattr__(self, a, va)
            object.__setattr__(self, b, vb)
        if self.nominal is not None and not isinstance(self.nominal, SensorMount):
            raise ConfigError(f"nominal must be a SensorMount or None, got {self.nominal!r}")

    @classmethod
    def ranges(cls, height_min_m: float, height_max_m: float, tilt_min_rad: float,
               tilt_max_rad: float, roll_max_rad: float = math.radians(10.0)) -> FloorPrior:
        """Ranges as depth_sensor_pose takes them (roll symmetric, ``|roll| <= roll_max``).

        Parameters
        ----------
        height_min_m, height_max_m : float
            Camera heights allowed, m.
        tilt_min_rad, tilt_max_rad : float
            Downward tilts allowed, rad.
        roll_max_rad : float
            Largest ``|roll|``, rad.
        """
        r = require_positive("roll_max_rad", roll_max_rad, allow_zero=True)
        return cls(height_min_m, height_max_m, tilt_min_rad, tilt_max_rad, -r, r)

    @classmethod
    def rough(cls, height_m: float, tilt_rad: float, roll_rad: float = 0.0, *,
              height_tol_m: float = 0.1, tilt_tol_rad: float = math.radians(5.0),
              roll_tol_rad: float = math.radians(3.0)) -> FloorPrior:
        """Rough values with tolerances (the thesis' Algorithm 1): ``value +- tol``.

        Parameters
        ----------
        height_m, tilt_rad, roll_rad : float
            The rough mount (m, rad).
        height_tol_m, tilt_tol_rad, roll_tol_rad : float
            Their tolerances (m, rad).
        """
        nominal = SensorMount(height_m, tilt_rad, roll_rad)
        ht = require_positive("height_tol_m", height_tol_m, allow_zero=True)
        tt = require_positive("tilt_tol_rad", tilt_tol_rad, allow_zero=True)
        rt = require_positive("roll_tol_rad", roll_tol_rad, allow_zero=True)
        lim = _HALF_PI - 1e-6
        return cls(
            max(height_m - ht, 1e-3), height_m + ht,
            max(tilt_rad - tt, -lim), min(tilt_rad + tt, lim),
            max(roll_rad - rt, -lim), min(roll_rad + rt, lim),
            nominal=nominal,
        )

    @classmethod
    def none(cls) -> FloorPrior:
        """No prior beyond "above the floor (0.1-3 m), looking forward or down
        (-10..70 deg; a camera facing a wall reads as ~90 deg), roll within +-15 deg"."""
        return cls()

    @classmethod
    def from_ros_params(cls, params: Mapping[str, Any], source: str = ""
                        ) -> tuple[FloorPrior, list[str]]:
        """Prior from depth_sensor_pose parameters (``mount_height_min/max`` in m,
        ``tilt_angle_min/max`` in degrees); ROS 1 flat or ROS 2 layout.

        Returns the prior and the warnings (unknown keys).  Keys missing keep the defaults
        of :meth:`none`.  A key of the wrong type raises ConfigError.

        Parameters
        ----------
        params : mapping
            The depth_sensor_pose parameter mapping.
        source : str
            The file's name, named in warnings and errors.
        """
        values, warnings = _parse_ros(params, source)
        kw = {k: v for k, v in values.items() if k in _PRIOR_FIELDS}
        return cls(**kw), warnings

    def contains(self, mount: SensorMount, slack_m: float = 0.0, slack_rad: float = 0.0
                 ) -> bool:
        """True when ``mount`` lies inside the box widened by the slacks.

        Parameters
        ----------
        mount : SensorMount
            The mount to test.
        slack_m, slack_rad : float
            Widening of the height (m) and angle (rad) ranges.
        """
        return bool(
            self.height_min_m - slack_m <= mount.height_m <= self.height_max_m + slack_m
            and self.tilt_min_rad - slack_rad <= mount.tilt_rad <= self.tilt_max_rad + slack_rad
            and self.roll_min_rad - slack_rad <= mount.roll_rad <= self.roll_max_rad + slack_rad
        )

    def to_dict(self) -> dict[str, Any]:
        """Degrees-free summary (for logs and JSON)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "nominal"}


_PRIOR_FIELDS = {"height_min_m", "height_max_m", "tilt_min_rad", "tilt_max_rad",
                 "roll_min_rad", "roll_max_rad"}


# ---------------------------------------------------------------------- config
@dataclass(frozen=True)
class FloorCalibrationConfig:
    """Parameters of :func:`calibrate_floor` (ROS names of depth_sensor_pose in brackets).

    Parameters
    ----------
    min_depth_m, max_depth_m : float
        Depth readings used for the floor, metres [range_min, range_max].  ``max_depth_m`` is
        the thesis' d_max: the far floor is noisy and grazing.
    row_step, col_step : int
        Use every n-th row / column [depth_img_step_row, depth_img_step_col].
    used_rows : int or None
        Use only this many rows from the image bottom [used_depth_height]; None: all rows the
        prior allows.
    candidate_margin_m : float
        Widening of the per-pixel floor-depth bounds of the prior, metres (plus 3 sigma(z)).
    ransac_dist_m, ransac_sigmas : float
        Inlier threshold ``ransac_dist_m + ransac_sigmas * sigma(z)``, metres
        [ransac_dist_thresh is ransac_dist_m].
    ransac_confidence : float
        Wanted probability of drawing one all-inlier sample (0 < c < 1).
    ransac_max_iter, ransac_min_iter : int
        Bounds of the hypothesis count [ransac_max_iter].
    early_exit_inlier_ratio : float
        Stop as soon as a hypothesis explains this share of the scored points (thesis' tau).
    ransac_sample_points : int
        Size of the random subset the hypotheses are scored on.
    guard_max_iter : int
        Hypotheses for every plane after the first (the wrong-plane guard's search).
    work_points : int
        At most this many candidates (every k-th) enter RANSAC and the refit; the final
        inlier count and mask use all candidates.
    ground_max_points : int
        At most this many inliers enter the least-squares refit (random subset)
        [ground_max_points].
    min_floor_points : int
        Fewer inliers than this (on the grid): ``"too_few_floor_points"``.
    max_planes : int
        Planes extracted for the wrong-plane guard (1 disables the guard).
    parallel_tol_rad : float
        Two planes whose normals differ by more than this are "not parallel".
    plane_separation_m : float
        A parallel plane at least this much below the largest plane replaces it as the floor
        (the larger one is then a table top or a bed) ...
    lower_plane_fraction : float
        ... when it has at least this share of the largest plane's inliers (and at least
        ``min_floor_points``).
    rival_plane_fraction : float
        A non-parallel plane inside the prior with at least this share of the chosen plane's
        inliers makes the result ``"ambiguous"`` (a ramp, a tilted mattress) ...
    rival_max_angle_rad : float
        ... when it is at most this far from the chosen plane's orientation (planes further
        apart cannot both be the floor; RANSAC also finds planes mixing a wall's foot with the
        far floor, which must not veto the floor).
    below_margin_m, below_sigmas : float
        A valid pixel more than ``below_margin_m + below_sigmas * sigma(z)`` below the chosen
        plane counts against it.
    below_max_fraction : float
        More such pixels than this share of the plane's inliers (and at least
        ``below_min_points``): ``"ambiguous"``.
    below_min_points : int
    prior_slack_m, prior_slack_rad : float
        Hypotheses and the result may leave the prior's box by this much.
    refit_iterations : int
        Most re-weighting rounds of the least-squares refit (>= 1); it stops earlier once the
        plane moves less than 0.1 mm / 1e-4 rad.
    refit_dist_m, refit_sigmas : float
        Inliers after each refit round: residual <= ``refit_dist_m + refit_sigmas *
        |n . r| sigma(z)`` (the depth noise seen along the plane's normal; never wider than
        the RANSAC threshold).
    foot_px : int
        Floor pixels with a reading above the floor (an object) within this many image rows
        above them are left out of the final refit (the foot of walls and furniture lies in
        the inlier band); 0 disables it.
    independent_points : int
        The covariance is inflated by ``n / independent_points`` when more inliers are used.
    uncertainty_block_px : int
        Block size (pixels) of the cluster-robust covariance; the larger of both is used.
    systematic_fraction : float
        Model error added to the covariance: each block may lie off the plane by this share
        of its inlier band (independently from block to block); 0 disables it.
    max_height_std_m, max_angle_std_rad : float
        Larger standard errors give the status ``"ill_conditioned"``.
    noise_sigma0_m, noise_quad_per_m, noise_z0_m : float
        Depth noise model ``sigma(z) = sigma0 + quad (z - z0)^2`` (see :func:`depth_sigma_m`).
    threads : int or None
        Threads numpy's BLAS may use during one calibration [1]; ``None``: the CPUs that look
        free (:func:`depthnav.core.threads.free_cpus`, from the 1-minute load average, which
        lags a change of load).  One thread is the default because the per-frame products
        are small: it is as fast on an idle machine (3.6 against 3.9 ms) and keeps its speed
        when every core is busy (4.4 against 7.9 ms with the pool numpy starts), where a
        thread per core waits for cores (``depthnav bench calibrate``).
    """

    min_depth_m: float = 0.4
    max_depth_m: float = 4.0
    row_step: int = 2
    col_step: int = 4
    used_rows: int | None = None
    candidate_margin_m: float = 0.05
    ransac_dist_m: float = 0.01
    ransac_sigmas: float = 3.0
    ransac_confidence: float = 0.999
    ransac_max_iter: int = 400
    ransac_min_iter: int = 32
    early_exit_inlier_ratio: float = 0.95
    ransac_sample_points: int = 1000
    guard_max_iter: int = 96
    work_points: int = 8000
    ground_max_points: int = 6000
    min_floor_points: int = 300
    max_planes: int = 3
    parallel_tol_rad: float = math.radians(5.0)
    plane_separation_m: float = 0.05
    lower_plane_fraction: float = 0.05
    rival_plane_fraction: float = 0.5
    rival_max_angle_rad: float = math.radians(30.0)
    below_margin_m: float = 0.05
    below_sigmas: float = 4.0
    below_max_fraction: float = 0.05
    below_min_points: int = 100
    prior_slack_m: float = 0.02
    prior_slack_rad: float = math.radians(2.0)
    refit_iterations: int = 12
    refit_dist_m: float = 0.003
    foot_px: int = 8
    refit_sigmas: float = 3.5
    independent_points: int = 400
    uncertainty_block_px: int = 32
    systematic_fraction: float = 0.1
    max_height_std_m: float = 0.01
    max_angle_std_rad: float = math.radians(0.5)
    noise_sigma0_m: float = 0.0012
    noise_quad_per_m: float = 0.0019
    noise_z0_m: float = 0.4
    threads: int | None = 1

    def __post_init__(self) -> None:
        if self.threads is not None:
            object.__setattr__(self, "threads", require_int_range("threads", self.threads, 1))
        lo = require_positive("min_depth_m", self.min_depth_m, allow_zero=True)
        hi = require_positive("max_depth_m", self.max_depth_m)
        if lo >= hi:
            raise ConfigError(f"min_depth_m ({lo}) must be < max_depth_m ({hi})")
        for name in ("row_step", "col_step", "ransac_max_iter", "ransac_sample_points",
                     "guard_max_iter", "work_points",
                     "refit_iterations", "independent_points", "max_planes",
                     "uncertainty_block_px"):
            object.__setattr__(self, name, require_int_range(name, getattr(self, name), 1))
        for name in ("ransac_min_iter", "below_min_points", "foot_px"):
            object.__setattr__(self, name, require_int_range(name, getattr(self, name), 0))
        object.__setattr__(self, "min_floor_points",
                           require_int_range("min_floor_points", self.min_floor_points, 3))
        object.__setattr__(self, "ground_max_points",
                           require_int_range("ground_max_points", self.ground_max_points, 3))
        if self.used_rows is not None:
            object.__setattr__(self, "used_rows", require_int_range("used_rows",
                                                                    self.used_rows, 1))
        for name in ("candidate_margin_m", "ransac_dist_m", "ransac_sigmas", "below_margin_m",
                     "below_sigmas", "refit_dist_m", "refit_sigmas", "prior_slack_m",
                     "systematic_fraction", "prior_slack_rad", "noise_sigma0_m",
                     "noise_quad_per_m"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name),
                                                            allow_zero=True))
        for name in ("lower_plane_fraction", "rival_plane_fraction"):
            object.__setattr__(self, name, require_range(name, getattr(self, name), 0.0, 1.0))
        for name in ("max_height_std_m", "max_angle_std_rad", "parallel_tol_rad",
                     "rival_max_angle_rad",
                     "plane_separation_m"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        object.__setattr__(self, "ransac_confidence", require_range(
            "ransac_confidence", self.ransac_confidence, 0.0, 1.0, lo_open=True, hi_open=True))
        object.__setattr__(self, "early_exit_inlier_ratio", require_range(
            "early_exit_inlier_ratio", self.early_exit_inlier_ratio, 0.0, 1.0, lo_open=True))
        object.__setattr__(self, "below_max_fraction", require_range(
            "below_max_fraction", self.below_max_fraction, 0.0, 1.0))
        object.__setattr__(self, "noise_z0_m", require_finite("noise_z0_m", self.noise_z0_m))
        object.__setattr__(self, "min_depth_m", lo)
        object.__setattr__(self, "max_depth_m", hi)

    @classmethod
    def from_ros_params(cls, params: Mapping[str, Any], source: str = ""
                        ) -> tuple[FloorCalibrationConfig, list[str]]:
        """Config from depth_sensor_pose parameters (ROS 1 flat or ROS 2 layout).

        ``range_min``/``range_max`` -> min/max_depth_m, ``depth_img_step_row/col`` -> row/
        col_step, ``used_depth_height`` -> used_rows, ``ransac_dist_thresh`` ->
        ransac_dist_m, ``ransac_max_iter``, ``ground_max_points``; depthnav's own field names
        are accepted too.  Returns the config and warnings (unknown or ineffective keys);
        a wrong type raises ConfigError naming the key.

        Parameters
        ----------
        params : mapping
            The parameter file's mapping.
        source : str
            The file's name, named in warnings and errors.
        """
        values, warnings = _parse_ros(params, source)
        kw = {k: v for k, v in values.items() if k in _CONFIG_FIELDS}
        return cls(**kw), warnings

    def sigma_m(self, z_m: np.ndarray | float) -> np.ndarray:
        """The config's depth noise model at depth ``z_m``, metres."""
        return depth_sigma_m(z_m, self.noise_sigma0_m, self.noise_quad_per_m, self.noise_z0_m)


_CONFIG_FIELDS = {f.name for f in fields(FloorCalibrationConfig)}

#: depth_sensor_pose keys -> FloorCalibrationConfig / FloorPrior fields (degrees become
#: radians here, once); depthnav's own field names are accepted too.
_DEG = math.pi / 180.0
FLOOR_KEYS: dict[str, ParamKey] = key_table(
    dataclass_keys(FloorCalibrationConfig),
    (k for k in dataclass_keys(FloorPrior) if k.field in _PRIOR_FIELDS),
    ParamKey("mount_height_min", "height_min_m", float, "m", lo=0.0),
    ParamKey("mount_height_max", "height_max_m", float, "m", lo=0.0),
    ParamKey("tilt_angle_min", "tilt_min_rad", float, "deg", _DEG, lo=-90.0, hi=90.0),
    ParamKey("tilt_angle_max", "tilt_max_rad", float, "deg", _DEG, lo=-90.0, hi=90.0),
    ParamKey("range_min", "min_depth_m", float, "m"),
    ParamKey("range_max", "max_depth_m", float, "m"),
    ParamKey("depth_img_step_row", "row_step", int),
    ParamKey("depth_img_step_col", "col_step", int),
    ParamKey("used_depth_height", "used_rows", int, nullable=True),
    ParamKey("ransac_dist_thresh", "ransac_dist_m", float, "m"),
    ParamKey("ransac_max_iter", "ransac_max_iter", int),
    ParamKey("ground_max_points", "ground_max_points", int),
)


def _parse_ros(params: Mapping[str, Any], source: str = "") -> tuple[dict[str, Any], list[str]]:
    """depth_sensor_pose (+ depthnav field names) -> {field: value}, warnings."""
    read = read_ros_params(params, FLOOR_KEYS, source=source)
    return read.group("config"), read.warnings


# ---------------------------------------------------------------------- result
@dataclass(frozen=True)
class PlaneCandidate:
    """One plane found by RANSAC: its mount reading and inlier count (grid pixels)."""

    height_m: float
    tilt_rad: float
    roll_rad: float
    inliers: int
    in_prior: bool


@dataclass(frozen=True)
class FloorCalibration:
    """Result of one calibration.

    Attributes
    ----------
    status : CalibrationStatus
        ``"ok"``, ``"too_few_floor_points"``, ``"ambiguous"`` or ``"ill_conditioned"`` (a
        :class:`CalibrationStatus`; plain strings are accepted and converted).
    message : str
        One line explaining the status.
    height_m, tilt_rad, roll_rad : float
        Estimated mount (NaN when nothing was fitted).
    plane : ndarray, shape (4,)
        Floor ``[a, b, c, d]`` in the optical frame, unit normal pointing up, ``d = height``.
    height_std_m, tilt_std_rad, roll_std_rad : float
        Standard errors (1 sigma).
    inlier_count, candidate_count : int
        Inliers of the chosen plane and floor candidates, both on the ``row_step`` x
        ``col_step`` grid.
    inlier_ratio : float
        ``inlier_count / candidate_count``.
    residual_rms_m : float
        RMS distance of the inliers from the plane, metres.
    iterations : int
        RANSAC hypotheses drawn (all planes).
    planes : tuple of PlaneCandidate
        Every plane the wrong-plane guard looked at, the chosen one first.
    below_count : int
        Valid grid pixels clearly below the chosen plane.
    candidate_mask, inlier_mask : ndarray, shape (H, W), bool, or None
        Pixels (grid positions only) that were candidates / inliers, for debug images.
    """

    status: CalibrationStatus
    message: str = ""
    height_m: float = math.nan
    tilt_rad: float = math.nan
    roll_rad: float = math.nan
    plane: np.ndarray = field(default_factory=lambda: np.full(4, np.nan), compare=False)
    height_std_m: float = math.nan
    tilt_std_rad: float = math.nan
    roll_std_rad: float = math.nan
    noise_std: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    consistency_std: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    inlier_count: int = 0
    candidate_count: int = 0
    inlier_ratio: float = 0.0
    residual_rms_m: float = math.nan
    iterations: int = 0
    planes: tuple[PlaneCandidate, ...] = ()
    below_count: int = 0
    candidate_mask: np.ndarray | None = field(default=None, repr=False, compare=False)
    inlier_mask: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "status", CalibrationStatus(self.status))
        except ValueError:
            raise ConfigError(f"status must be one of {', '.join(STATUSES)}, "
                              f"got {self.status!r}") from None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def has_estimate(self) -> bool:
        """True when height, tilt and roll hold numbers (any status but too few points)."""
        return bool(np.isfinite([self.height_m, self.tilt_rad, self.roll_rad]).all())

    @property
    def mount(self) -> SensorMount:
        """The estimate as a SensorMount; CalibrationError when there is none."""
        if not self.has_estimate:
            raise CalibrationError(f"no floor estimate ({self.status}): {self.message}")
        return SensorMount(self.height_m, self.tilt_rad, self.roll_rad)

    @property
    def std(self) -> dict[str, float]:
        """Standard errors keyed ``height_m``, ``tilt_rad``, ``roll_rad``."""
        return {"height_m": self.height_std_m, "tilt_rad": self.tilt_std_rad,
                "roll_rad": self.roll_std_rad}

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (angles in rad and deg)."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "status": self.status.value, "message": self.message,
            "height_m": num(self.height_m), "tilt_rad": num(self.tilt_rad),
            "roll_rad": num(self.roll_rad),
            "tilt_deg": num(math.degrees(self.tilt_rad)),
            "roll_deg": num(math.degrees(self.roll_rad)),
            "height_std_m": num(self.height_std_m), "tilt_std_rad": num(self.tilt_std_rad),
            "roll_std_rad": num(self.roll_std_rad),
            "inlier_count": self.inlier_count, "candidate_count": self.candidate_count,
            "inlier_ratio": self.inlier_ratio, "residual_rms_m": num(self.residual_rms_m),
            "plane": [num(float(x)) for x in self.plane],
            "planes": [vars(p) for p in self.planes],
            "below_count": self.below_count, "iterations": self.iterations,
        }



# ---------------------------------------------------------------------- stage results
_NO_MASK = np.empty(0, dtype=np.bool_)  # the kernels' "no allowed mask"


@dataclass(frozen=True)
class _Candidates:
    """Stage 1: the frame's floor candidates (grid pixels with a floor-like depth)."""

    encoding: str
    depth_scale: float | None
    quantum: float  # depth step of a 16UC1 frame, metres (0 for 32FC1)
    flat: np.ndarray  # the frame, flattened
    z: np.ndarray  # metres at every candidate-table pixel
    sel: np.ndarray  # indices (into the table) of the candidates
    count: int
    mask: np.ndarray  # (H, W) bool


@dataclass(frozen=True)
class _WorkSet:
    """Stage 2: the candidates RANSAC works on."""

    work: np.ndarray
    scale: float  # candidates per working point
    min_pts: int
    pts: np.ndarray
    rays: np.ndarray
    sig: np.ndarray
    thr: np.ndarray


@dataclass(frozen=True)
class _Fit:
    """Stage 5: the final plane ``n . p + d = 0`` and its working-set inliers."""

    normal: np.ndarray
    d: float
    inliers: np.ndarray
    allowed: np.ndarray | None  # candidates not at the foot of an object (None: all)
    grid_z: np.ndarray


@dataclass(frozen=True)
class _Score:
    """Stage 6: inliers among all candidates, their mask, pixels below the plane."""

    inliers: int
    inlier_mask: np.ndarray
    below: int


# ---------------------------------------------------------------------- calibrator
class FloorCalibrator:
    """Single-frame floor calibration for one camera, prior and config.

    The per-pixel candidate bounds are computed once here; :meth:`calibrate` is the
    per-frame path.  See the module docstring for the algorithm.

    Parameters
    ----------
    camera : CameraModel
    prior : FloorPrior, optional
        Default :meth:`FloorPrior.none`.
    config : FloorCalibrationConfig, optional
    kernels : {"compiled", "numpy"}
        numba's kernels (default) or their plain-NumPy references (no numba import; see
        :func:`calibrate_floor`).
    """

    def __init__(self, camera: CameraModel, prior: FloorPrior | None = None,
                 config: FloorCalibrationConfig | None = None, *,
                 kernels: str = "compiled") -> None:
        if kernels not in _CALIB_KERNELS:
            raise ConfigError(f"kernels must be one of {', '.join(_CALIB_KERNELS)}, "
                              f"got {kernels!r}")
        self.camera = camera
        self.prior = prior if prior is not None else FloorPrior.none()
        self.config = config if config is not None else FloorCalibrationConfig()
        self.kernels = kernels
        self._threads = ThreadLimiter(self.config.threads)
        self._build_tables()

    def with_prior(self, prior: FloorPrior) -> FloorCalibrator:
        """The same calibrator with another ``prior``."""
        return FloorCalibrator(self.camera, prior, self.config, kernels=self.kernels)

    # -------------------------------------------------------------- tables
    def _build_tables(self) -> None:
        cam, pr, cfg = self.camera, self.prior, self.config
        h, w = cam.shape
        r0 = 0 if cfg.used_rows is None else max(0, h - cfg.used_rows)
        # the grid ends on the last row (the floor's nearest, best-conditioned part)
        rows = np.arange(h - 1, r0 - 1, -cfg.row_step)[::-1]
        cols = np.arange(0, w, cfg.col_step)
        vv, uu = np.meshgrid(rows.astype(np.float64), cols.astype(np.float64), indexing="ij")
        self._grid_shape = vv.shape
        self._grid_flat = (vv.astype(np.int64) * w + uu.astype(np.int64)).ravel()
        self._grid_rays = cam.pixel_rays.reshape(-1, 3)[self._grid_flat]
        # -rz of floor_rays = depth-to-floor rate g; floor depth on that ray = height / g
        n_t = 17 if pr.tilt_max_rad > pr.tilt_min_rad else 1
        n_r = 7 if pr.roll_max_rad > pr.roll_min_rad else 1
        g_min = np.full(vv.size, np.inf)
        g_max = np.full(vv.size, -np.inf)
        for t in np.linspace(pr.tilt_min_rad, pr.tilt_max_rad, n_t):
            for r in np.linspace(pr.roll_min_rad, pr.roll_max_rad, n_r):
                rz = floor_rays(cam, SensorMount(1.0, float(t), float(r)), uu, vv)[..., 2]
                g = -rz.ravel()
                np.minimum(g_min, g, out=g_min)
                np.maximum(g_max, g, out=g_max)
        with np.errstate(divide="ignore", invalid="ignore"):
            z_lo = np.where(g_max > 0, pr.height_min_m / g_max, np.inf)
            z_hi = np.where(g_min > 0, pr.height_max_m / g_min, np.inf)
        pad_lo = cfg.candidate_margin_m + 3.0 * cfg.sigma_m(np.minimum(z_lo, cfg.max_depth_m))
        pad_hi = cfg.candidate_margin_m + 3.0 * cfg.sigma_m(np.minimum(z_hi, cfg.max_depth_m))
        z_lo = np.maximum(z_lo * 0.99 - pad_lo, cfg.min_depth_m)
        z_hi = np.minimum(z_hi * 1.01 + pad_hi, cfg.max_depth_m)
        keep = z_lo <= z_hi
        self._cand = np.flatnonzero(keep)
        self._cand_flat = self._grid_flat[self._cand]
        self._cand_rays = self._grid_rays[self._cand]
        self._cand_zlo = z_lo[keep].astype(np.float32)
        self._cand_zhi = z_hi[keep].astype(np.float32)

    @property
    def candidate_region(self) -> np.ndarray:
        """Bool image (H, W) of the grid pixels that can hold floor under the prior."""
        m = np.zeros(self.camera.height * self.camera.width, dtype=bool)
        m[self._cand_flat] = True
        return m.reshape(self.camera.shape)

    # -------------------------------------------------------------- per frame
    def calibrate(self, depth: np.ndarray, depth_scale: float | None = None, *,
                  encoding: str | None = None, rng: np.random.Generator | None = None,
                  seed: int | None = 0) -> FloorCalibration:
        """Calibrate from one depth frame.

        Parameters
        ----------
        depth : ndarray, shape (H, W), uint16 or float32
            16UC1 in ``depth_scale`` units per metre (default 1000), 0 = no reading; or 32FC1
            metres, NaN / Inf / 0 = no reading.
        depth_scale : float, optional
        encoding : str, optional
        rng : numpy Generator, optional
            Random source of RANSAC; default ``np.random.default_rng(seed)``.
        seed : int or None

        Returns
        -------
        FloorCalibration

        Raises
        ------
        InputError
            When the frame's shape or dtype does not fit the camera.
        """
        depth = np.asarray(depth)
        self.camera.check_frame(depth.shape)
        if rng is None:
            rng = np.random.default_rng(seed)
        with self._threads.limit():  # no BLAS threads beyond what is free (config.threads)
            return self._calibrate(depth, depth_scale, encoding, rng)

    def _calibrate(self, depth: np.ndarray, depth_scale: float | None, encoding: str | None,
                   rng: np.random.Generator) -> FloorCalibration:
        c = self._candidates(depth, depth_scale, encoding)
        base: dict[str, Any] = {"candidate_count": c.count, "candidate_mask": c.mask}
        empty = np.zeros(self.camera.shape, dtype=bool)
        if c.count < self.config.min_floor_points:
            return FloorCalibration(
                status=CalibrationStatus.TOO_FEW_FLOOR_POINTS,
                message=f"{c.count} floor candidates "
                        f"(< min_floor_points {self.config.min_floor_points})",
                inlier_mask=empty, **base)
        ws = self._working_set(c)
        found, iterations = self._extract_planes(ws, rng)
        if not found:
            return FloorCalibration(
                status=CalibrationStatus.TOO_FEW_FLOOR_POINTS,
                message=f"no floor-like plane with >= {self.config.min_floor_points} inliers "
                        f"among {c.count} floor candidates", iterations=iterations,
                inlier_mask=empty, **base)
        # refine every plane once so the guard compares good planes
        refined = [self._refine(ws.pts, ws.rays, ws.sig, ws.thr, n, d, inl, rng, rounds=1)
                   for n, d, inl in found]
        refined.sort(key=lambda t: -t[2].size)
        choice = self._choose_plane(refined, ws.min_pts)
        cands = [self._plane_candidate(n2, d2, inl2, ws.scale) for n2, d2, inl2 in refined]
        fit = self._final_fit(c, ws, refined[choice], rng)
        mount = mount_from_plane(np.append(fit.normal, fit.d))
        inl = fit.inliers
        cfg = self.config
        use = inl if inl.size <= cfg.ground_max_points else inl[
            :: math.ceil(inl.size / cfg.ground_max_points)]
        std, sys_std, rms = self._uncertainty(ws.pts[use], ws.rays[use], ws.sig[use], mount,
                                              fit.normal, fit.d, self._cand_flat[ws.work[use]])
        score = self._score(c, fit)
        status, message, cands = self._judge(refined, cands, choice, fit, ws, mount, std,
                                             score, c.count)
        return FloorCalibration(
            status=status, message=message, height_m=mount.height_m, tilt_rad=mount.tilt_rad,
            roll_rad=mount.roll_rad, plane=np.append(fit.normal, fit.d),
            height_std_m=math.hypot(std[0], sys_std[0]),
            tilt_std_rad=math.hypot(std[1], sys_std[1]),
            roll_std_rad=math.hypot(std[2], sys_std[2]),
            noise_std=std, consistency_std=sys_std, inlier_count=score.inliers,
            inlier_ratio=score.inliers / c.count, residual_rms_m=rms, iterations=iterations,
            planes=tuple(cands), below_count=score.below, inlier_mask=score.inlier_mask, **base)

    # -------------------------------------------------------------- stages
    def _candidates(self, depth: np.ndarray, depth_scale: float | None,
                    encoding: str | None) -> _Candidates:
        """Stage 1: grid pixels whose depth fits a floor inside the prior."""
        enc = infer_encoding(depth, encoding)
        quantum = 0.0
        if enc == "16UC1":
            quantum = 1.0 / (1000.0 if depth_scale is None else float(depth_scale))
        flat = depth.reshape(-1)
        z = depth_to_metres(flat[self._cand_flat], enc, depth_scale)
        sel = np.flatnonzero((z >= self._cand_zlo) & (z <= self._cand_zhi))
        mask = np.zeros(flat.size, dtype=bool)
        mask[self._cand_flat[sel]] = True
        return _Candidates(enc, depth_scale, quantum, flat, z, sel, int(sel.size),
                           mask.reshape(self.camera.shape))

    def _working_set(self, c: _Candidates) -> _WorkSet:
        """Stage 2: at most ``work_points`` candidates, evenly spread over the image, with
        their points, noise and RANSAC thresholds."""
        cfg = self.config
        step = max(1, math.ceil(c.count / cfg.work_points))
        work = c.sel[::step]
        scale = c.count / work.size  # candidates per working point
        min_pts = max(3, math.ceil(cfg.min_floor_points / scale))
        zc = c.z[work].astype(np.float64)
        rays = self._cand_rays[work]
        sig = np.sqrt(cfg.sigma_m(zc) ** 2 + c.quantum**2 / 12.0)
        return _WorkSet(work, scale, min_pts, rays * zc[:, None], rays, sig,
                        cfg.ransac_dist_m + cfg.ransac_sigmas * sig)

    def _extract_planes(self, ws: _WorkSet, rng: np.random.Generator
                        ) -> tuple[list[tuple[np.ndarray, float, np.ndarray]], int]:
        """Stage 3: planes one after the other (the first: the largest floor-like one)."""
        cfg = self.config
        pts, thr = ws.pts, ws.thr
        remaining = np.arange(ws.work.size)
        found: list[tuple[np.ndarray, float, np.ndarray]] = []
        iterations = 0
        for k in range(cfg.max_planes):
            if remaining.size < ws.min_pts:
                break
            m = min(cfg.ransac_sample_points, remaining.size)
            sub = remaining if m == remaining.size else rng.choice(remaining, m, replace=False)
            n, d, count, its = _ransac.ransac_plane(
                pts[sub], thr[sub], rng, self._accept, confidence=cfg.ransac_confidence,
                max_iter=cfg.ransac_max_iter if k == 0 else cfg.guard_max_iter,
                min_iter=cfg.ransac_min_iter, early_exit_ratio=cfg.early_exit_inlier_ratio)
            iterations += its
            if count < 3:
                break
            res = np.abs(pts[remaining] @ n + d)
            inl = remaining[res <= thr[remaining]]
            if inl.size < ws.min_pts:
                break
            found.append((n, d, inl))
            keep = np.ones(ws.work.size, dtype=bool)
            keep[inl] = False
            remaining = remaining[keep[remaining]]
        return found, iterations

    def _choose_plane(self, refined: list[tuple[np.ndarray, float, np.ndarray]],
                      min_pts: int) -> int:
        """Stage 4, the wrong-plane guard: the largest plane, unless a large parallel plane
        lies below it (the larger one is then a table top or a bed)."""
        cfg = self.config
        n0, d0, inl0 = refined[0]
        choice = 0
        for j, (n2, d2, inl2) in enumerate(refined[1:], start=1):
            ang = math.acos(min(1.0, abs(float(n0 @ n2))))
            big = inl2.size >= max(min_pts, cfg.lower_plane_fraction * inl0.size)
            if (ang <= cfg.parallel_tol_rad and big and d2 > d0 + cfg.plane_separation_m
                    and d2 > refined[choice][1]):
                choice = j
        return choice

    def _plane_candidate(self, n: np.ndarray, d: float, inl: np.ndarray,
                         scale: float) -> PlaneCandidate:
        cfg = self.config
        mt = mount_from_plane(np.append(n, d))
        return PlaneCandidate(mt.height_m, mt.tilt_rad, mt.roll_rad, round(inl.size * scale),
                              self.prior.contains(mt, cfg.prior_slack_m, cfg.prior_slack_rad))

    def _final_fit(self, c: _Candidates, ws: _WorkSet,
                   plane: tuple[np.ndarray, float, np.ndarray],
                   rng: np.random.Generator) -> _Fit:
        """Stage 5: refit the chosen plane; drop floor pixels just below something standing
        on the floor (the foot of a wall, a cabinet, a chair leg), then refit again."""
        cfg = self.config
        n, d, inl = self._refine(ws.pts, ws.rays, ws.sig, ws.thr, *plane, rng,
                                 rounds=cfg.refit_iterations)
        zg = depth_to_metres(c.flat[self._grid_flat], c.encoding, c.depth_scale)
        allowed_all = None
        if cfg.foot_px > 0:
            blocked = self._below_objects(zg, n, d, c.quantum)
            allowed = ~blocked[self._cand[ws.work]]
            if np.count_nonzero(allowed[inl]) >= ws.min_pts:
                n, d, inl = self._refine(ws.pts, ws.rays, ws.sig, ws.thr, n, d,
                                         inl[allowed[inl]], rng,
                                         rounds=cfg.refit_iterations, allowed=allowed)
                blocked = self._below_objects(zg, n, d, c.quantum)
                allowed_all = ~blocked[self._cand[c.sel]]
        return _Fit(n, d, inl, allowed_all, zg)

    def _score(self, c: _Candidates, fit: _Fit) -> _Score:
        """Stage 6: every candidate against the final plane (counts, the debug mask) and
        the valid grid pixels clearly below it (compiled; :meth:`_score_reference`)."""
        if self.kernels == "numpy":
            return self._score_reference(c, fit)
        from depthnav.perception import _calib_kernels as K  # numba: compiled on first use

        cfg, n, d = self.config, np.ascontiguousarray(fit.normal, np.float64), float(fit.d)
        is_inl = np.empty(c.sel.size, dtype=np.bool_)
        allowed = fit.allowed if fit.allowed is not None else _NO_MASK
        n_inl = K.score_inliers(c.z, c.sel, self._cand_rays, n, d, cfg.noise_sigma0_m,
                                cfg.noise_quad_per_m, cfg.noise_z0_m, c.quantum**2 / 12.0,
                                cfg.ransac_dist_m, cfg.ransac_sigmas, cfg.refit_dist_m,
                                cfg.refit_sigmas, allowed, is_inl)
        inl_mask = np.zeros(c.flat.size, dtype=bool)
        inl_mask[self._cand_flat[c.sel[is_inl]]] = True
        below = K.count_below(fit.grid_z, self._grid_rays, n, d, cfg.noise_sigma0_m,
                              cfg.noise_quad_per_m, cfg.noise_z0_m, cfg.below_margin_m,
                              cfg.below_sigmas)
        return _Score(int(n_inl), inl_mask.reshape(self.camera.shape), int(below))

    def _score_reference(self, c: _Candidates, fit: _Fit) -> _Score:
        """Plain-NumPy :meth:`_score` (the kernels' reference)."""
        cfg, n, d = self.config, fit.normal, fit.d
        z_all = c.z[c.sel].astype(np.float64)
        nr_all = self._cand_rays[c.sel] @ n
        res_all = np.abs(z_all * nr_all + d)
        sig_all = np.sqrt(cfg.sigma_m(z_all) ** 2 + c.quantum**2 / 12.0)
        tight = np.minimum(cfg.ransac_dist_m + cfg.ransac_sigmas * sig_all,
                           cfg.refit_dist_m + cfg.refit_sigmas * np.abs(nr_all) * sig_all)
        is_inl = res_all <= tight
        if fit.allowed is not None:
            is_inl &= fit.allowed
        inl_mask = np.zeros(c.flat.size, dtype=bool)
        inl_mask[self._cand_flat[c.sel[is_inl]]] = True
        ok_g = np.flatnonzero(np.isfinite(fit.grid_z))
        zg_ok = fit.grid_z[ok_g].astype(np.float64)
        dist = zg_ok * (self._grid_rays[ok_g] @ n) + d
        below = dist < -(cfg.below_margin_m + cfg.below_sigmas * cfg.sigma_m(zg_ok))
        return _Score(int(np.count_nonzero(is_inl)), inl_mask.reshape(self.camera.shape),
                      int(np.count_nonzero(below)))

    def _judge(self, refined: list[tuple[np.ndarray, float, np.ndarray]],
               cands: list[PlaneCandidate], choice: int, fit: _Fit, ws: _WorkSet,
               mount: SensorMount, std: tuple[float, float, float], score: _Score, n_cand: int
               ) -> tuple[CalibrationStatus, str, list[PlaneCandidate]]:
        """Stage 7: the status and its one-line message; the chosen candidate first."""
        cfg, n, inl = self.config, fit.normal, fit.inliers
        status = CalibrationStatus.OK
        message = f"floor plane from {score.inliers} of {n_cand} candidates"
        if choice != 0:
            message += (f"; a larger plane {cands[0].height_m - mount.height_m:+.2f} m above "
                        "it (table top?) was not taken")
        for j, ((n2, _, inl2), pc) in enumerate(zip(refined, cands, strict=True)):
            if j == choice:
                continue
            ang = math.acos(min(1.0, abs(float(n @ n2))))
            if pc.in_prior and cfg.parallel_tol_rad < ang <= cfg.rival_max_angle_rad and \
                    inl2.size >= cfg.rival_plane_fraction * inl.size:
                status = CalibrationStatus.AMBIGUOUS
                message = (f"two non-parallel planes fit the prior ({math.degrees(ang):.1f} deg "
                           f"apart, {round(inl.size * ws.scale)} and {pc.inliers} inliers)")
                break
        cands = [cands[choice]] + [c for j, c in enumerate(cands) if j != choice]
        if status == "ok" and score.below > max(cfg.below_min_points,
                                                cfg.below_max_fraction * score.inliers):
            status = CalibrationStatus.AMBIGUOUS
            message = (f"{score.below} valid pixels lie below the lowest plane found "
                       f"({score.inliers} inliers): it may be a table top, not the floor")
        if status == "ok" and not self.prior.contains(mount, cfg.prior_slack_m,
                                                      cfg.prior_slack_rad):
            status = CalibrationStatus.AMBIGUOUS
            message = "the refitted plane left the prior's range"
        if status == "ok" and not (std[0] <= cfg.max_height_std_m
                                   and max(std[1], std[2]) <= cfg.max_angle_std_rad):
            status = CalibrationStatus.ILL_CONDITIONED
            message = (f"floor seen too little or too far: std height {std[0] * 1000:.1f} mm, "
                       f"tilt {math.degrees(std[1]):.2f} deg, roll {math.degrees(std[2]):.2f} deg")
        return status, message, cands

    # -------------------------------------------------------------- pieces
    def _accept(self, normals: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Hypotheses whose plane is a floor the prior allows (with slack)."""
        pr, cfg = self.prior, self.config
        sm, sr = cfg.prior_slack_m, cfg.prior_slack_rad
        ok = (d >= pr.height_min_m - sm) & (d <= pr.height_max_m + sm)
        tilt = np.arcsin(np.clip(-normals[:, 2], -1.0, 1.0))
        roll = np.arctan2(-normals[:, 0], -normals[:, 1])
        ok &= (tilt >= pr.tilt_min_rad - sr) & (tilt <= pr.tilt_max_rad + sr)
        ok &= (roll >= pr.roll_min_rad - sr) & (roll <= pr.roll_max_rad + sr)
        return ok

    def _refine(self, pts: np.ndarray, rays: np.ndarray, sig: np.ndarray, thr: np.ndarray,
                n: np.ndarray, d: float, inl: np.ndarray, rng: np.random.Generator,
                rounds: int, allowed: np.ndarray | None = None
                ) -> tuple[np.ndarray, float, np.ndarray]:
        """Noise-weighted TLS refit on the inliers, inliers re-selected between rounds
        (among ``allowed`` points only, when given); stops early once the plane moves less
        than 0.1 mm and 1e-4 rad."""
        cfg = self.config
        numpy_kernels = self.kernels == "numpy"
        if not numpy_kernels:
            from depthnav.perception import _calib_kernels as K  # numba: compiled on first use
        idx = np.empty(pts.shape[0], dtype=np.int64)
        centroid = np.empty(3)
        scatter = np.empty((3, 3))
        for _ in range(rounds):
            use = inl
            if use.size > cfg.ground_max_points:  # an even, deterministic subset
                use = use[:: math.ceil(use.size / cfg.ground_max_points)]
            nc = np.ascontiguousarray(n, np.float64)
            if numpy_kernels:
                centroid, scatter = _weighted_moments_reference(pts, rays, sig, use, nc)
            else:
                K.weighted_moments(pts, rays, sig, use, nc, centroid, scatter)
            n_new, d_new = _ransac.plane_from_moments(centroid, scatter)
            if not self._accept(n_new[None, :], np.array([d_new]))[0]:
                break  # the refit left the prior (degenerate inlier set): keep the plane
            # re-select the inliers with the refitted plane and the noise expected along its
            # normal: keeps the bottom of vertical faces (chair legs, cabinet fronts) out
            nn = np.ascontiguousarray(n_new, np.float64)
            if numpy_kernels:
                inl_new = _reselect_reference(pts, rays, sig, thr, nn, float(d_new),
                                              cfg.refit_dist_m, cfg.refit_sigmas, allowed)
            else:
                m = K.reselect(pts, rays, sig, thr, nn, float(d_new), cfg.refit_dist_m,
                               cfg.refit_sigmas, allowed if allowed is not None else _NO_MASK,
                               idx)
                inl_new = idx[:m].copy()
            if inl_new.size < 3:
                break
            moved = abs(d_new - d) < 1e-4 and float(np.linalg.norm(n_new - n)) < 1e-4
            n, d, inl = n_new, d_new, inl_new
            if moved:
                break
        return n, d, inl

    def _below_objects(self, zg: np.ndarray, n: np.ndarray, d: float, quantum: float
                       ) -> np.ndarray:
        """Grid pixels (flat grid index) with a reading above the plane (beyond its inlier
        band) within ``foot_px`` image rows above them, bool (G,) (compiled;
        :meth:`_below_objects_reference`)."""
        if self.kernels == "numpy":
            return self._below_objects_reference(zg, n, d, quantum)
        from depthnav.perception import _calib_kernels as K  # numba: compiled on first use

        cfg = self.config
        gh, gw = self._grid_shape
        blocked = np.empty(gh * gw, dtype=np.bool_)
        K.objects_above(zg, self._grid_rays, np.ascontiguousarray(n, np.float64), float(d),
                        cfg.noise_sigma0_m, cfg.noise_quad_per_m, cfg.noise_z0_m,
                        quantum**2 / 12.0, cfg.ransac_dist_m, cfg.ransac_sigmas,
                        cfg.refit_dist_m, cfg.refit_sigmas, gh, gw,
                        max(1, math.ceil(cfg.foot_px / cfg.row_step)), blocked)
        return blocked

    def _below_objects_reference(self, zg: np.ndarray, n: np.ndarray, d: float,
                                 quantum: float) -> np.ndarray:
        """Plain-NumPy :meth:`_below_objects` (the kernel's reference)."""
        cfg = self.config
        gh, gw = self._grid_shape
        z = zg.astype(np.float64)
        ok = np.isfinite(z)
        zz = np.where(ok, z, 0.0)
        nr = self._grid_rays @ n
        dist = zz * nr + d
        sig = np.sqrt(cfg.sigma_m(zz) ** 2 + quantum**2 / 12.0)
        band = np.minimum(cfg.ransac_dist_m + cfg.ransac_sigmas * sig,
                          cfg.refit_dist_m + cfg.refit_sigmas * np.abs(nr) * sig)
        obj = (ok & (dist > band)).reshape(gh, gw)
        k = max(1, math.ceil(cfg.foot_px / cfg.row_step))
        blocked = np.zeros_like(obj)
        for j in range(1, min(k, gh - 1) + 1):
            blocked[j:] |= obj[:-j]
        return blocked.ravel()

    def _uncertainty(self, pts: np.ndarray, rays: np.ndarray, sig: np.ndarray,
                     mount: SensorMount, n: np.ndarray, d: float, pix_flat: np.ndarray
                     ) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
        """Standard errors of (height, tilt, roll) from the noise, the across-image
        consistency part (:meth:`_consistency_std`) and the RMS residual (metres).

        The larger of two estimates: the classical ``(J^T W J)^-1`` scaled by the reduced
        chi-square and by ``n / independent_points``, and a cluster-robust (sandwich)
        covariance over image blocks of ``uncertainty_block_px`` pixels, which sees
        residuals that share a sign over a region (the foot of a wall within the inlier
        band, quantisation steps) that an independent-noise model cannot.
        """
        cfg = self.config
        t, r = mount.tilt_rad, mount.roll_rad
        ct, st, cr, sr = math.cos(t), math.sin(t), math.cos(r), math.sin(r)
        dn_dt = np.array([sr * st, cr * st, -ct])
        dn_dr = np.array([-cr * ct, sr * ct, 0.0])
        res = pts @ n + d
        rms = float(np.sqrt(np.mean(res**2)))
        s = np.maximum(np.abs(rays @ n) * sig, 1e-6)
        jac = np.stack([np.ones(len(pts)), pts @ dn_dt, pts @ dn_dr], axis=1) / s[:, None]
        e = res / s
        npts = len(pts)
        dof = max(npts - 3, 1)
        chi2 = float(e @ e) / dof
        try:
            a_inv = np.linalg.inv(jac.T @ jac)
        except np.linalg.LinAlgError:
            return (math.inf, math.inf, math.inf), (math.inf, math.inf, math.inf), rms
        cov = a_inv * chi2 * max(1.0, npts / cfg.independent_points)
        # cluster-robust: per-block sums of the score J_i e_i
        w = self.camera.width
        bpx = cfg.uncertainty_block_px
        nbx = -(-w // bpx)
        block = (pix_flat // w // bpx) * nbx + (pix_flat % w) // bpx
        _, inv = np.unique(block, return_inverse=True)
        g = inv.max() + 1
        if g >= 2:
            score = jac * e[:, None]
            sums = np.stack([np.bincount(inv, weights=score[:, k], minlength=g)
                             for k in range(3)], axis=1)
            meat = sums.T @ sums * (g / (g - 1))
            cov_cl = a_inv @ meat @ a_inv
            cov = np.maximum(cov, cov_cl) if np.all(np.isfinite(cov_cl)) else cov
        if cfg.systematic_fraction > 0:
            # model error: every block may sit off the plane by a share of its inlier band
            # (the foot of a wall inside the band, a warped floor tile), independently
            band = cfg.refit_dist_m + cfg.refit_sigmas * np.abs(rays @ n) * sig
            u = jac / s[:, None]
            ub = np.stack([np.bincount(inv, weights=u[:, k], minlength=g) for k in range(3)],
                          axis=1)
            cnt = np.bincount(inv, minlength=g)
            off = cfg.systematic_fraction * np.bincount(inv, weights=band, minlength=g) / \
                np.maximum(cnt, 1)
            meat_sys = (ub * off[:, None] ** 2).T @ ub
            cov = cov + a_inv @ meat_sys @ a_inv
        diag = np.diag(cov)
        if not np.all(np.isfinite(diag)) or np.any(diag < 0):
            return (math.inf, math.inf, math.inf), (math.inf, math.inf, math.inf), rms
        sd = np.sqrt(diag)
        sys_sd = self._consistency_std(jac, e, pix_flat)
        return (float(sd[0]), float(sd[1]), float(sd[2])), sys_sd, rms

    def _consistency_std(self, jac: np.ndarray, e: np.ndarray, pix_flat: np.ndarray
                         ) -> tuple[float, float, float]:
        """Across-image consistency: the spread of (height, tilt, roll) between the plane
        fitted to each image quadrant alone (left / right of the principal point, near / far
        half of the inliers).  A real floor seen through a real lens is not one plane to the
        noise level (depth bias grows toward the corners); this term carries that
        systematic part, which the noise model cannot see.  Zero when a quadrant has too
        few points."""
        w = self.camera.width
        u = pix_flat % w
        v = pix_flat // w
        groups = (u >= self.camera.cx).astype(np.int64) * 2 + (v >= np.median(v))
        deltas, noise_var = [], []
        for g in range(4):
            sel = groups == g
            ng = int(np.count_nonzero(sel))
            if ng < 30:
                return (0.0, 0.0, 0.0)
            jg, eg = jac[sel], e[sel]
            try:
                a_inv = np.linalg.inv(jg.T @ jg)
            except np.linalg.LinAlgError:
                return (0.0, 0.0, 0.0)
            delta = a_inv @ (jg.T @ eg)
            chi2 = float(np.sum((eg - jg @ delta) ** 2)) / max(ng - 3, 1)
            deltas.append(delta)
            noise_var.append(np.diag(a_inv) * chi2
                             * max(1.0, ng / self.config.independent_points))
        # the quadrants' spread beyond what their own noise explains
        extra = np.var(np.asarray(deltas), axis=0, ddof=1) - np.mean(noise_var, axis=0)
        sd = np.sqrt(np.maximum(extra, 0.0))
        return (float(sd[0]), float(sd[1]), float(sd[2]))


#: the kernels a :class:`FloorCalibrator` runs: numba's (fast; loading numba costs ~0.5 s
#: once per process) or their plain-NumPy references (no numba; a few times slower)
_CALIB_KERNELS = ("compiled", "numpy")


def _weighted_moments_reference(pts: np.ndarray, rays: np.ndarray, sig: np.ndarray,
                                use: np.ndarray, n: np.ndarray
                                ) -> tuple[np.ndarray, np.ndarray]:
    """Plain-NumPy ``_calib_kernels.weighted_moments``: the weighted centroid (3,) and
    scatter (3, 3) of ``pts[use]``, weights ``1 / max(|n . rays| sig, 1e-6)^2``."""
    w = 1.0 / np.maximum(np.abs(rays[use] @ n) * sig[use], 1e-6) ** 2
    return _ransac.weighted_moments(pts[use], w)


def _reselect_reference(pts: np.ndarray, rays: np.ndarray, sig: np.ndarray, thr: np.ndarray,
                        n: np.ndarray, d: float, refit_dist_m: float, refit_sigmas: float,
                        allowed: np.ndarray | None) -> np.ndarray:
    """Plain-NumPy ``_calib_kernels.reselect``: the indices (int64, ascending) of the points
    within ``min(thr, refit_dist_m + refit_sigmas |n . rays| sig)`` of the plane."""
    res = np.abs(pts @ n + d)
    tight = refit_dist_m + refit_sigmas * np.abs(rays @ n) * sig
    ok = res <= np.minimum(thr, tight)
    if allowed is not None:
        ok &= allowed
    return np.flatnonzero(ok).astype(np.int64)


def calibrate_floor(
    depth: np.ndarray,
    camera: CameraModel,
    prior: FloorPrior | None = None,
    config: FloorCalibrationConfig | None = None,
    depth_scale: float | None = None,
    *,
    encoding: str | None = None,
    rng: np.random.Generator | None = None,
    seed: int | None = 0,
    kernels: str = "compiled",
) -> FloorCalibration:
    """Estimate the camera's height, tilt and roll from the floor in one depth frame.

    Parameters
    ----------
    depth : ndarray, shape (H, W), uint16 or float32
        Depth frame (16UC1 in ``depth_scale`` units per metre, default 1000; or 32FC1
        metres).  No reading: 0 / NaN / Inf.
    camera : CameraModel
    prior : FloorPrior, optional
        Ranges or rough values; default :meth:`FloorPrior.none`.
    config : FloorCalibrationConfig, optional
    depth_scale : float, optional
    encoding : str, optional
    rng : numpy Generator, optional
    seed : int or None
        Seed of RANSAC's generator when ``rng`` is not given (default 0: reproducible).
    kernels : {"compiled", "numpy"}
        numba's kernels (the default) or their plain-NumPy references: no numba import
        (~0.5 s once per process) for a one-off fit, a few times slower per frame, and
        equal to the compiled fit up to floating-point rounding.

    Returns
    -------
    FloorCalibration
        See its attributes; ``result.mount`` is the SensorMount when ``result.has_estimate``.

    Examples
    --------
    >>> import numpy as np
    >>> from depthnav import CameraModel, SensorMount
    >>> from depthnav.geometry.rays import floor_rays
    >>> cam = CameraModel(160, 120, 142.6, 142.6, 79.5, 59.5)
    >>> true = SensorMount.from_degrees(0.8, 25.0, 2.0)
    >>> rz = floor_rays(cam, true)[..., 2]
    >>> depth = np.where(rz < 0, 0.8 / -rz, np.nan).astype(np.float32)
    >>> res = calibrate_floor(depth, cam)
    >>> str(res.status), round(res.height_m, 4), round(res.mount.tilt_deg, 3)
    ('ok', 0.8, 25.0)
    """
    pr = prior if prior is not None else FloorPrior.none()
    cfg = config if config is not None else FloorCalibrationConfig()
    # a new calibrator per call (no cached shared instance); reuse a FloorCalibrator for
    # many frames of one camera
    return FloorCalibrator(camera, pr, cfg, kernels=kernels).calibrate(
        depth, depth_scale, encoding=encoding, rng=rng, seed=seed)

