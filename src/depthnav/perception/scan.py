"""Depth image -> sensor_msgs/LaserScan for a tilted (and rolled) camera.

Two projections:

``"exact"`` (default)
    Every pixel of the band goes through its ray and the mount into the floor frame
    (x forward, y left, z up; origin on the floor below the optical centre).  A pixel is an
    obstacle when its height above the floor lies in ``(ground_margin, obstacle_height_max)``
    (``ground_remove``; without it, anything below ``obstacle_height_max``); its range is the
    horizontal distance from the camera's foot and its bearing ``atan2(y, x)``.  Each pixel
    covers every bin between the bearings of its left and right edges, so no bin between two
    neighbouring columns stays empty, and each bin keeps its nearest obstacle.

``"column"``
    The thesis' method (digest section 2) with the exact ray angle: one bearing per column
    ``atan(-(u - cx) / fx)``; floor removal by the per-row floor depth ``d_g(v) - ground_margin``;
    tilt compensation ``x = z cos(delta + alpha) / cos(delta)``, ``y = (u - cx) x / fx``;
    per-bin minimum.  Exact only for a level camera; kept for comparison with the thesis.

Everything that depends only on the camera, the mount and the config (per-pixel depth
intervals, range factors, bin spans) is computed once in :class:`DepthToScan`; the
per-frame path reads each band pixel once.

Output ranges follow REP 117 (see :mod:`depthnav.core.laserscan`): NaN when a bin had no
valid reading, -Inf when its nearest obstacle is closer than ``range_min`` (or the input
said -Inf) and nothing lies within range.  A bin without an obstacle within range is +Inf
("nothing within range_max") only when its band was seen free out to ``range_max``
(:meth:`DepthToScan.free_ranges`); a bin that saw only the floor nearer than that (a tilted
camera's outer bearings see the floor to ~1 m) is NaN: nothing is known beyond the floor it
saw.  ``ScanConfig.floor_only = "inf"`` restores the earlier behaviour (+Inf for every such
bin, as laserscan_kinect and depthimage_to_laserscan report it).
"""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.laserscan import LaserScan
from depthnav.core.validate import require_int_range, require_positive
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_depth_m, floor_rays
from depthnav.io.depth_image import infer_encoding
from depthnav.perception import _scan_keys as SK
from depthnav.perception._scan_keys import (
    PAIR_SHIFT,
    RUN_BIN_MASK,
    RUN_COL_SHIFT,
    RUN_KEEP_SHIFT,
    RUN_SPAN_SHIFT,
    csr_ptr,
    expand_counts,
)

log = logging.getLogger(__name__)

#: rounds of "drop the unsupported winners, recompute" before every band pixel is checked
_SUPPORT_ROUNDS = 4
#: more unsupported winners than this in a round: filter every candidate pixel instead (one
#: pass with the vectorised support count costs about two rounds; speckle needs 3-4 rounds)
_SUPPORT_RECHECK_MAX = 16
_NO_WIN = np.empty(0, np.int32)
#: no per-pixel ray table (an undistorted camera) / no separable ray axes (a distorted one)
_NO_RAYS = np.empty((0, 0, 3), np.float32)
_NO_RAY_AXES = np.empty((3, 0), np.float32)

__all__ = ["FLOOR_ONLY_POLICIES", "KERNELS", "PROJECTIONS", "DepthToScan", "ScanConfig",
           "ScanTables"]

PROJECTIONS = ("exact", "column")
#: ``DepthToScan(kernels=...)``: which implementation converts a frame (same results)
KERNELS = ("auto", "compiled", "numpy")
_COMPILED_MODULE = "depthnav.perception._scan_kernels"
#: ``ScanConfig.floor_only``: what a bin without an obstacle within range reports
FLOOR_ONLY_POLICIES = ("nan", "inf")
#: relative slack of "free out to range_max" (float32 rounding of the capped distance)
_FREE_SLACK = 1e-5

# pixel classes of DepthToScan.classify()
INVALID, FLOOR, OBSTACLE, ABOVE_BAND, OUT_OF_RANGE, BELOW_FLOOR = 0, 1, 2, 3, 4, 5


@renamed_fields({"range_min": "range_min_m", "range_max": "range_max_m",
                 "ground_margin": "ground_margin_m", "obstacle_height_max": "obstacle_height_max_m",
                 "angle_increment": "angle_increment_rad", "scan_time": "scan_time_s"})
@dataclass(frozen=True)
class ScanConfig:
    """Parameters of the conversion, named as in the thesis' ROS package (laserscan_kinect).

    Parameters
    ----------
    range_min, range_max : float
        Limits of the output ranges, metres (0 <= range_min < range_max).
    scan_height : int or None
        Number of image rows of the band, centred on ``cy``: rows ``int(cy - scan_height/2)``
        to that plus ``scan_height - 1``, clipped to the image.  None: every row.
    row_step : int
        Use every ``row_step``-th row of the band (>= 1).
    ground_remove : bool
        Drop floor pixels (height within ``ground_margin`` of the floor, or below it).
    ground_margin_m : float
        Height above the floor (exact) or depth before the floor (column), metres, under
        which a pixel counts as floor.
    tilt_compensation : bool
        Column projection only: project distances with the tilt (4.5).  The exact projection
        always uses the whole mount.
    obstacle_height_max_m : float or None
        Ignore points higher than this above the floor, metres (None: no limit).
    projection : {"exact", "column"}
    angle_increment_rad : float or None
        Bin width, rad.  None: exact -> the camera's angular pitch at the image centre
        ``2 atan(1 / (2 fx))``; column -> depthimage_to_laserscan's one bin per column.
    output_frame_id : str
        ``header.frame_id`` of the scans.
    scan_time_s : float
        Seconds between scans written into the message (1/30 for a Kinect).
    min_neighbors : int
        Minimum support (0..8; 0 = off): a pixel counts only when at least this many of its
        8 neighbours hold a depth within ``neighbor_tolerance`` of its own.  Removes the
        isolated "flying" pixels of real sensors (one such pixel would be the scan's nearest
        obstacle) while a thin real obstacle (a 2 cm table leg at 3 m is 3-4 pixels wide) keeps
        its vertical neighbours.  Checked only on the pixels that win a bin: its cost is
        small (``depthnav bench scan``).
    neighbor_tolerance : float
        Relative depth difference (fraction of the pixel's depth, 0 < t <= 1) under which a
        neighbour supports a pixel; 0.05 = 5 cm at 1 m, 15 cm at 3 m.
    floor_only : {"nan", "inf"}
        What a bin without an obstacle within range reports.  ``"nan"`` (default): +Inf
        (REP 117 "nothing within range_max") only when its band was seen free out to
        ``range_max`` (its free range, :meth:`DepthToScan.free_ranges`, reaches it), else NaN
        (no valid reading: a tilted camera's outer bins see only the floor to ~1 m, and a
        mapper or costmap taking their +Inf as free space would clear through walls it never
        saw).  ``"inf"``: +Inf for every such bin (depthnav 0.1.0's behaviour and that of
        laserscan_kinect / depthimage_to_laserscan).

    The names without units (``range_min``, ``range_max``, ``ground_margin``,
    ``obstacle_height_max``, ``angle_increment``, ``scan_time``) are deprecated aliases
    (keywords and attributes) kept for one release.
    """

    range_min_m: float = 0.4
    range_max_m: float = 5.0
    scan_height: int | None = None
    row_step: int = 1
    ground_remove: bool = True
    ground_margin_m: float = 0.05
    tilt_compensation: bool = True
    obstacle_height_max_m: float | None = None
    projection: str = "exact"
    angle_increment_rad: float | None = None
    output_frame_id: str = "camera_depth_frame"
    scan_time_s: float = 1.0 / 30.0
    min_neighbors: int = 2
    neighbor_tolerance: float = 0.05
    floor_only: str = "nan"

    def __post_init__(self) -> None:
        rmin = require_positive("range_min_m", self.range_min_m, allow_zero=True)
        rmax = require_positive("range_max_m", self.range_max_m)
        if rmin >= rmax:
            raise ConfigError(f"range_min_m ({rmin:g}) must be < range_max_m ({rmax:g})")
        object.__setattr__(self, "range_min_m", rmin)
        object.__setattr__(self, "range_max_m", rmax)
        if self.scan_height is not None:
            object.__setattr__(
                self, "scan_height", require_int_range("scan_height", self.scan_height, 1)
            )
        object.__setattr__(self, "row_step", require_int_range("row_step", self.row_step, 1))
        object.__setattr__(
            self, "ground_margin_m",
            require_positive("ground_margin_m", self.ground_margin_m, allow_zero=True),
        )
        if self.obstacle_height_max_m is not None:
            hmax = require_positive("obstacle_height_max_m", self.obstacle_height_max_m)
            if self.ground_remove and hmax <= self.ground_margin_m:
                raise ConfigError(
                    f"obstacle_height_max_m ({hmax:g}) must be above ground_margin_m "
                    f"({self.ground_margin_m:g})"
                )
            object.__setattr__(self, "obstacle_height_max_m", hmax)
        if self.projection not in PROJECTIONS:
            raise ConfigError(f"projection must be one of {PROJECTIONS}, got {self.projection!r}")
        if self.angle_increment_rad is not None:
            inc = require_positive("angle_increment_rad", self.angle_increment_rad)
            if inc > math.pi / 4:
                raise ConfigError(f"angle_increment_rad must be <= pi/4 rad, got {inc}")
            object.__setattr__(self, "angle_increment_rad", inc)
        object.__setattr__(
            self, "scan_time_s", require_positive("scan_time_s", self.scan_time_s, allow_zero=True)
        )
        for name in ("ground_remove", "tilt_compensation"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        object.__setattr__(self, "min_neighbors",
                           require_int_range("min_neighbors", self.min_neighbors, 0, 8))
        tol = require_positive("neighbor_tolerance", self.neighbor_tolerance)
        if tol > 1.0:
            raise ConfigError(f"neighbor_tolerance is a fraction of the depth (0 < t <= 1), "
                              f"got {tol:g}")
        object.__setattr__(self, "neighbor_tolerance", tol)
        if self.floor_only not in FLOOR_ONLY_POLICIES:
            raise ConfigError(f"floor_only must be one of {FLOOR_ONLY_POLICIES}, "
                              f"got {self.floor_only!r}")


@dataclass(frozen=True)
class ScanTables:
    """Per-camera, per-mount, per-config tables of the conversion (computed once).

    Attributes
    ----------
    rows : ndarray, shape (R,), int64
        Image rows of the band.
    b0, b1 : ndarray, int32
        First and last bin of each pixel (exact: shape (R, W)) or column (column: (W,)):
        the bins whose centre bearing lies within the pixel's footprint (left to right
        edge), or the bin of the pixel's centre when its footprint holds no bin centre.
        ``b0 > b1`` marks a pixel that is never used (its ray looks backward).
    bearing : ndarray, float64
        Bearing of each pixel centre (exact, (R, W)) or column (column, (W,)), rad.
    angle_min, angle_increment : float
        Bin ``i`` is centred on ``angle_min + i * angle_increment``.
    n_bins : int
    ray_a, ray_b : ndarray or None
        Exact, undistorted camera: the floor-frame ray per metre of depth of pixel (i, u) is
        ``ray_a[:, u] + ray_b[:, i]``, shapes (3, W) and (3, R), float32 (C-contiguous rows).
    rays : ndarray or None
        Exact, distorted camera: per-pixel rays, shape (R, W, 3), float32.
    own_ptr, own_pair, own_reset_ptr, own_reset_col : ndarray or None
        Exact: flush lists of the own bins (``own_lo`` / ``own_hi``; one pair per run, see
        :func:`_own_flush_tables`), where the kernel hands each column's free distance to
        the bins.
    flush_ptr, flush_pair, reset_ptr, reset_col : ndarray or None
        Exact: where each column's bin span changes from one band row to the next (CSR per
        row, see :func:`_flush_tables`): the kernel's running per-column minima are handed
        to the bins there.
    run_ptr, run_end, own_run_ptr, own_run_end : ndarray or None
        Exact: the same changes as one entry per finished run, for the one-pass kernel
        (CSR per row, see :func:`_run_tables`); None when the image is 8192 pixels wide or
        more (the two-pass kernels then convert).
    height_lo_m, height_hi_m : float
        Exact: a pixel is an obstacle when its height lies in (lo, hi).  Column: ``hi`` is
        the band's top (a point above it gives no free range).
    zlo, zhi, rowf : ndarray or None
        Column: per-row open depth interval of obstacles (m) and tilt-compensation factor.
    row_rz : ndarray or None
        Column: per-row height gain per metre of depth (a point at depth ``z`` of row ``i``
        lies ``height_m + z row_rz[i]`` above the floor).
    colf, xmin, xmax : ndarray or None
        Column: range per unit forward distance, and the forward-distance limits that
        correspond to range_min / range_max, per column.
    own_lo, own_hi : ndarray or None, int32
        The two bins whose centres bracket each pixel's (exact, (R, W)) or column's
        (column, (W,)) centre bearing (equal at the scan's ends; ``own_lo > own_hi`` for an
        unused one): where its free-space evidence goes
        (:meth:`DepthToScan.free_ranges`).
    """

    rows: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    bearing: np.ndarray
    angle_min: float
    angle_increment: float
    n_bins: int
    ray_a: np.ndarray | None = None
    ray_b: np.ndarray | None = None
    rays: np.ndarray | None = None
    flush_ptr: np.ndarray | None = None
    flush_pair: np.ndarray | None = None
    own_ptr: np.ndarray | None = None
    own_pair: np.ndarray | None = None
    own_reset_ptr: np.ndarray | None = None
    own_reset_col: np.ndarray | None = None
    reset_ptr: np.ndarray | None = None
    reset_col: np.ndarray | None = None
    run_ptr: np.ndarray | None = None
    run_end: np.ndarray | None = None
    own_run_ptr: np.ndarray | None = None
    own_run_end: np.ndarray | None = None
    height_lo_m: float = 0.0
    height_hi_m: float = np.inf
    zlo: np.ndarray | None = None
    zhi: np.ndarray | None = None
    rowf: np.ndarray | None = None
    colf: np.ndarray | None = None
    xmin: np.ndarray | None = None
    xmax: np.ndarray | None = None
    own_lo: np.ndarray | None = None
    own_hi: np.ndarray | None = None
    row_rz: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.check_indices()

    def check_indices(self) -> None:
        """Raise unless every index the kernels read or write lies in bounds.

        Checked once per table build, so that the compiled kernels (which skip bounds
        checks for speed) can never read or write outside their arrays, whatever the camera.
        """
        n = int(self.n_bins)
        used = self.b0 <= self.b1
        if n < 1 or (used & ((self.b0 < 0) | (self.b1 >= n))).any():
            raise ConfigError(f"scan tables: a pixel's bin span leaves [0, {n}) (internal error)")
        if self.own_lo is not None and self.own_hi is not None:
            own_used = self.own_lo <= self.own_hi
            if self.own_lo.shape != self.b0.shape or self.own_hi.shape != self.b0.shape or (
                    own_used & ((self.own_lo < 0) | (self.own_hi >= n))).any():
                raise ConfigError(f"scan tables: a pixel's own bins leave [0, {n}) "
                                  "(internal error)")
        if self.flush_ptr is not None:
            width = self.b0.shape[-1]
            assert self.flush_pair is not None
            assert self.reset_ptr is not None and self.reset_col is not None
            pair_col = self.flush_pair >> np.uint32(PAIR_SHIFT)
            pair_bin = self.flush_pair & np.uint32((1 << PAIR_SHIFT) - 1)

            def csr_ok(ptr: np.ndarray, size: int) -> bool:
                return (ptr.shape[0] == self.b0.shape[0] + 2 and int(ptr[0]) == 0
                        and not (np.diff(ptr) < 0).any() and int(ptr[-1]) == size)

            def within(a: np.ndarray, hi: int) -> bool:
                return not a.size or (0 <= int(a.min()) and int(a.max()) < hi)

            ok: bool = (csr_ok(self.flush_ptr, self.flush_pair.size)
                        and csr_ok(self.reset_ptr, self.reset_col.size)
                        and within(pair_col, width) and within(self.reset_col, width)
                        and within(pair_bin, n))
            if self.own_pair is not None:
                assert self.own_ptr is not None and self.own_reset_ptr is not None
                assert self.own_reset_col is not None
                own_col = self.own_pair >> np.uint32(PAIR_SHIFT)
                own_bin = self.own_pair & np.uint32((1 << PAIR_SHIFT) - 1)
                ok = ok and (csr_ok(self.own_ptr, self.own_pair.size)
                             and csr_ok(self.own_reset_ptr, self.own_reset_col.size)
                             and within(own_col, width) and within(self.own_reset_col, width)
                             and within(own_bin, n + 1))  # (first bin + 1 of two)
            # keys: n bins + a guard; free: a guard slot each side + the empty runs' two; the
            # kernel writes an own run's first bin and the next, a key run's second on its bit
            for ptr, end, top, always_two in ((self.run_ptr, self.run_end, n + 1, False),
                                              (self.own_run_ptr, self.own_run_end, n + 3, True)):
                if ptr is None or end is None:
                    continue
                first = end & np.uint32(RUN_BIN_MASK)
                last = first + (np.uint32(1) if always_two
                                else (end >> np.uint32(RUN_SPAN_SHIFT)) & np.uint32(1))
                ok = ok and (csr_ok(ptr, end.size) and within(end >> np.uint32(RUN_COL_SHIFT),
                                                               width)
                             and within(last, top))
            if not ok:
                raise ConfigError("scan tables: a flush index is out of bounds (internal error)")

    def band_rays(self) -> np.ndarray:
        """Exact projection: floor-frame ray per metre of every band pixel, (R, W, 3) float32."""
        if self.rays is not None:
            return self.rays
        assert self.ray_a is not None and self.ray_b is not None
        return (self.ray_a.T[None, :, :] + self.ray_b.T[:, None, :]).astype(np.float32)


def band_rows(camera: CameraModel, config: ScanConfig) -> np.ndarray:
    """Rows of the band: ``int(cy - scan_height/2)`` .. ``+ scan_height - 1`` by ``row_step``."""
    if config.scan_height is None:
        first, last = 0, camera.height - 1
    else:
        first = int(camera.cy - config.scan_height / 2)
        last = first + config.scan_height - 1
    first, last = max(first, 0), min(last, camera.height - 1)
    return np.arange(first, last + 1, config.row_step, dtype=np.int64)


def _depth_interval(rz: np.ndarray, height_m: float, lo_h: float, hi_h: float):
    """Open depth interval (zlo, zhi) in which ``lo_h < height_m + z * rz < hi_h``."""
    rz = np.asarray(rz, dtype=np.float64)
    zlo = np.full(rz.shape, -np.inf)
    zhi = np.full(rz.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        neg = rz < 0
        pos = rz > 0
        zhi = np.where(neg, (height_m - lo_h) / -rz, zhi)
        zlo = np.where(neg, (height_m - hi_h) / -rz, zlo)
        zlo = np.where(pos, (lo_h - height_m) / rz, zlo)
        zhi = np.where(pos, (hi_h - height_m) / rz, zhi)
    flat = ~(neg | pos)
    if not lo_h < height_m < hi_h:
        zlo = np.where(flat, np.inf, zlo)
        zhi = np.where(flat, -np.inf, zhi)
    zlo = np.nan_to_num(zlo, nan=-np.inf, posinf=np.inf, neginf=-np.inf)
    zhi = np.nan_to_num(zhi, nan=np.inf, posinf=np.inf, neginf=-np.inf)
    return np.maximum(zlo, 0.0), zhi


#: the most bins a scan may have (0.0036 deg over 360 deg); more is a unit mistake
MAX_BINS = 100_000


def _check_bins(n: int, inc: float) -> int:
    if n > MAX_BINS:
        raise ConfigError(f"angle_increment {inc:.3g} rad gives {n} bins over the field of view; "
                          f"at most {MAX_BINS} (is it in degrees, or far too fine?)")
    return n


def _warn_rayless(n_rayless: int, n_total: int) -> None:
    if n_rayless:
        log.warning("%d of %d band pixels (%.2g %%) have no ray: the camera's lens model has no "
                    "inverse there (strong distortion); they are never used", n_rayless,
                    n_total, 100.0 * n_rayless / max(n_total, 1))


def _f32(x: np.ndarray) -> np.ndarray:
    """float64 -> float32 with magnitudes beyond float32 mapped to +-inf (no overflow warning)."""
    x = np.asarray(x, dtype=np.float64)
    return np.where(np.abs(x) > 1e38, np.copysign(np.inf, x), x).astype(np.float32)


def _footprint_bins(th_lo, th_hi, th_c, angle_min, inc, n):
    """Bins whose centre lies in [th_lo, th_hi); the centre's bin when there is none."""
    # in place (the same operations, fewer temporaries: this runs per converter)
    b0 = np.subtract(th_lo, angle_min)
    b0 /= inc
    np.ceil(b0, out=b0)
    b1 = np.subtract(th_hi, angle_min)
    b1 /= inc
    np.ceil(b1, out=b1)
    b1 -= 1
    own = np.subtract(th_c, angle_min)
    own /= inc
    own += 0.5
    np.floor(own, out=own)
    empty = b1 < b0
    np.copyto(b0, own, where=empty)
    np.copyto(b1, own, where=empty)
    # a pixel without a ray (lens inverse undefined: NaN bearings) covers no bin
    invalid = ~(np.isfinite(b0) & np.isfinite(b1))
    np.clip(b0, 0, n - 1, out=b0)
    np.clip(b1, 0, n - 1, out=b1)
    b0[invalid] = 1
    b1[invalid] = 0
    return b0.astype(np.int32), b1.astype(np.int32)


def _own_bins(bearing: np.ndarray, used: np.ndarray, angle_min: float, inc: float,
              n: int) -> dict[str, np.ndarray]:
    """``own_lo`` / ``own_hi``: the two bins whose centres bracket each centre bearing (both
    within one bin of it; clipped to the scan), an empty span (1, 0) where not ``used``.
    Two bins, so that rows whose pixels are up to two bins apart (the lower rows of a tilted
    camera) leave no bin without evidence."""
    with np.errstate(invalid="ignore"):
        pos = (bearing - angle_min) / inc
    ok = used & np.isfinite(pos)
    lo = np.clip(np.floor(np.nan_to_num(pos)), 0, n - 1)
    hi = np.clip(np.floor(np.nan_to_num(pos)) + 1, 0, n - 1)
    return {"own_lo": np.where(ok, lo, 1).astype(np.int32),
            "own_hi": np.where(ok, hi, 0).astype(np.int32)}


def _run_ends(b0: np.ndarray, b1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the runs of the per-pixel bin spans (R, W) end: ``(row, col)`` of each change,
    the row (1..R, row R = the end of every column) before which column ``col``'s span
    changes, in row-major order (columns increasing within a row)."""
    n_rows, width = b0.shape
    change = np.zeros((n_rows + 1, width), bool)
    change[1:n_rows] = (b0[1:] != b0[:-1]) | (b1[1:] != b1[:-1])
    change[n_rows] = True
    row, col = np.nonzero(change[1:])
    return row + 1, col


def _flush_tables(b0: np.ndarray, b1: np.ndarray) -> dict[str, np.ndarray]:
    """The kernel's flush lists from the per-pixel bin spans (R, W).

    A column's pixels keep the same bin span over runs of rows (the bearing of a column
    drifts slowly with the row); the kernel keeps a running minimum per column and hands it
    to the bins only where the span changes.  Before band row ``i`` (0..R; row ``R`` is the
    end): the pairs ``flush_ptr[i] <= f < flush_ptr[i + 1]`` hand column ``u``'s minimum to
    bin ``b``, packed as ``flush_pair[f] = u << PAIR_SHIFT | b`` (one pair per bin of the
    finished span), then the columns ``reset_col[reset_ptr[i] .. reset_ptr[i + 1]]`` restart.
    """
    n_rows, width = b0.shape
    if width >= 1 << (32 - PAIR_SHIFT) or MAX_BINS > 1 << PAIR_SHIFT:
        raise ConfigError(f"exact projection: images up to {(1 << (32 - PAIR_SHIFT)) - 1} "
                          f"pixels wide, got {width}")
    row, col = _run_ends(b0, b1)
    prev_b0 = b0[row - 1, col].astype(np.int64)
    span = np.maximum(b1[row - 1, col].astype(np.int64) - prev_b0 + 1, 0)
    run, j = expand_counts(span)
    pair_bin = prev_b0[run] + j
    resets = row < n_rows  # the end needs no restart
    return {
        "flush_ptr": csr_ptr(row[run], n_rows),
        "flush_pair": (col[run].astype(np.uint32) << np.uint32(PAIR_SHIFT))
        | pair_bin.astype(np.uint32),
        "reset_ptr": csr_ptr(row[resets], n_rows),
        "reset_col": col[resets].astype(np.int32),
    }


def _run_tables(b0: np.ndarray, b1: np.ndarray, guard: int) -> dict[str, np.ndarray | None]:
    """The one-pass kernel's run ends from the per-pixel bin spans (R, W); None for both
    when the image is too wide for the packing (8192 pixels or more).

    A run is a column's stretch of rows with the same span (as in :func:`_flush_tables`).
    Before band row ``i`` (0..R; row ``R`` is the end) the entries ``run_ptr[i] <= e <
    run_ptr[i + 1]`` each hand column ``u``'s minimum to one or two bins of a finished run
    and restart the column (the last entry of the run), packed as ``u << RUN_COL_SHIFT |
    keep << RUN_KEEP_SHIFT | two << RUN_SPAN_SHIFT | b``: bins ``b`` and, when ``two``,
    ``b + 1``; ``keep`` on every entry of a run but its last (a run over k bins takes
    ceil(k / 2) entries); a run that covers no bin names bin ``guard``, a slot past the
    scan's bins.  One entry per run of at most two bins instead of a flush pair per bin
    plus a restart: the kernel's hand-over loop does a third of the memory operations.
    Within a row the entries come in column order and hand over their bins in increasing
    order, as the flush pairs do, so a tie between two runs' minima goes to the same one.
    """
    n_rows, width = b0.shape
    if width >= 1 << (32 - RUN_COL_SHIFT) or guard > RUN_BIN_MASK:
        return {"run_ptr": None, "run_end": None}
    row, col = _run_ends(b0, b1)
    first = b0[row - 1, col].astype(np.int64)
    n_bins = b1[row - 1, col].astype(np.int64) - first + 1
    empty = n_bins <= 0
    first[empty] = guard
    n_bins[empty] = 1
    n_entries = (n_bins + 1) // 2
    run, j = expand_counts(n_entries)
    b = first[run] + 2 * j
    two = (b + 1 < first[run] + n_bins[run]).astype(np.uint32)
    keep_on = (j < n_entries[run] - 1).astype(np.uint32)
    return {
        "run_ptr": csr_ptr(row[run], n_rows),
        "run_end": (col[run].astype(np.uint32) << np.uint32(RUN_COL_SHIFT))
        | (keep_on << np.uint32(RUN_KEEP_SHIFT)) | (two << np.uint32(RUN_SPAN_SHIFT))
        | b.astype(np.uint32),
    }


def _own_flush_tables(bearing: np.ndarray, used: np.ndarray, angle_min: float, inc: float,
                      n: int) -> dict[str, np.ndarray | None]:
    """The kernel's flush lists of the own bins (see :func:`_own_bins`), one pair per run.

    A pixel's own bins are always ``floor(pos)`` and the next one, clipped to the scan; the
    kernel writes both into a free-distance array with a guard slot at each end, so a run
    needs one pair (its first bin + 1, in ``[0, n]``) instead of two: ``floor(pos)`` clipped
    to ``[-1, n - 1]`` puts the clipped ends' second bin on a guard slot, exactly as
    :func:`_own_bins` clips them.
    """
    with np.errstate(invalid="ignore"):
        pos = (bearing - angle_min) / inc
    ok = used & np.isfinite(pos)
    start = np.clip(np.floor(np.nan_to_num(pos)), -1, n - 1).astype(np.int64) + 1
    lo = np.where(ok, start, 1).astype(np.int32)
    hi = np.where(ok, start, 0).astype(np.int32)
    f = _flush_tables(lo, hi)
    # the one-pass kernel's run ends (:func:`_run_tables`): a run without own bins names
    # guard slot n + 1 (the kernel writes it and n + 2)
    r = _run_tables(lo, hi, n + 1)
    return {"own_ptr": f["flush_ptr"], "own_pair": f["flush_pair"],
            "own_reset_ptr": f["reset_ptr"], "own_reset_col": f["reset_col"],
            "own_run_ptr": r["run_ptr"], "own_run_end": r["run_end"]}


def _grid_rays(camera: CameraModel, mount: SensorMount, u: np.ndarray,
               v: np.ndarray) -> np.ndarray:
    """``floor_rays(camera, mount, *np.meshgrid(u, v))``, the same values: an undistorted
    camera's normalised coordinates computed once per column and row, not per pixel."""
    if camera.distortion is not None:
        uu, vv = np.meshgrid(u, v)
        return floor_rays(camera, mount, uu, vv)
    cam = np.empty((v.size, u.size, 3))
    cam[..., 0] = (u - camera.cx) / camera.fx
    cam[..., 1] = ((v - camera.cy) / camera.fy)[:, None]
    cam[..., 2] = 1.0
    return cam @ mount.rotation_floor_from_optical().T


def build_tables(camera: CameraModel, config: ScanConfig, mount: SensorMount) -> ScanTables:
    """Compute the conversion tables for one camera, mount and config."""
    rows = band_rows(camera, config)
    h = mount.height_m
    lo_h = config.ground_margin_m if config.ground_remove else -np.inf
    hi_h = np.inf if config.obstacle_height_max_m is None else config.obstacle_height_max_m
    w = camera.width
    rv = rows.astype(np.float64)
    if config.projection == "exact":
        R = mount.rotation_floor_from_optical()
        rays = _grid_rays(camera, mount, np.arange(w, dtype=np.float64), rv)
        bearing = np.arctan2(rays[..., 1], rays[..., 0])
        _warn_rayless(int((~np.isfinite(bearing)).sum()), bearing.size)
        edges = _grid_rays(camera, mount, np.arange(w + 1, dtype=np.float64) - 0.5, rv)
        theta_e = np.arctan2(edges[..., 1], edges[..., 0])
        forward = (rays[..., 0] > 1e-6) & (edges[..., :-1, 0] > 1e-6) & (edges[..., 1:, 0] > 1e-6)
        if not forward.any():
            raise ConfigError("no pixel of the band looks forward; check the mount's tilt")
        th_lo = np.minimum(theta_e[:, :-1], theta_e[:, 1:])
        th_hi = np.maximum(theta_e[:, :-1], theta_e[:, 1:])
        inc = config.angle_increment_rad or 2.0 * math.atan(0.5 / camera.fx)
        i_min = round(float(th_lo[forward].min()) / inc)
        i_max = round(float(th_hi[forward].max()) / inc)
        n = _check_bins(i_max - i_min + 1, inc)
        amin = i_min * inc
        b0, b1 = _footprint_bins(th_lo, th_hi, bearing, amin, inc, n)
        b0 = np.where(forward, b0, 1).astype(np.int32)
        b1 = np.where(forward, b1, 0).astype(np.int32)
        own = _own_bins(bearing, b0 <= b1, amin, inc, n)
        common: dict[str, Any] = dict(
            rows=rows, b0=b0, b1=b1, bearing=bearing, angle_min=amin, angle_increment=inc,
            n_bins=n, height_lo_m=float(lo_h), height_hi_m=float(hi_h),
            **own, **_flush_tables(b0, b1), **_run_tables(b0, b1, n),
            **_own_flush_tables(bearing, b0 <= b1, amin, inc, n))
        if camera.distortion is None:
            xn = (np.arange(w, dtype=np.float64) - camera.cx) / camera.fx
            yn = (rv - camera.cy) / camera.fy
            ray_a = xn[:, None] * R[:, 0][None, :]
            ray_b = yn[:, None] * R[:, 1][None, :] + R[:, 2][None, :]
            return ScanTables(ray_a=np.ascontiguousarray(ray_a.T, np.float32),
                              ray_b=np.ascontiguousarray(ray_b.T, np.float32), **common)
        return ScanTables(rays=rays.astype(np.float32), **common)
    # --- column projection (thesis), exact ray angle, no roll
    if mount.roll_rad != 0.0:
        raise ConfigError(
            f"projection='column' assumes no roll (roll is {mount.roll_deg:.3g} deg); "
            "use projection='exact'"
        )
    _, yn = camera.normalized_coords(np.full(rows.shape, camera.cx), rv)
    if not np.isfinite(yn).all():  # rows whose ray does not exist (lens inverse undefined)
        keep = np.isfinite(yn)
        if not keep.any():
            raise ConfigError("no row of the band has a valid ray (lens model not invertible)")
        _warn_rayless(int((~keep).sum()) * w, rows.size * w)
        rows, rv, yn = rows[keep], rv[keep], yn[keep]
    xn_c, _ = camera.normalized_coords(np.arange(w, dtype=np.float64), np.full(w, camera.cy))
    xn_e, _ = camera.normalized_coords(np.arange(w + 1, dtype=np.float64) - 0.5,
                                       np.full(w + 1, camera.cy))
    delta = np.arctan(yn)
    a = mount.tilt_rad
    rowf = np.cos(delta + a) / np.cos(delta) if config.tilt_compensation else np.ones_like(delta)
    colf = np.sqrt(1.0 + xn_c**2)
    # exact height of a point on row v (no roll): h + z * rz(v)
    rz = -yn * math.cos(a) - math.sin(a)
    zlo, zhi = _depth_interval(rz, h, -np.inf, hi_h)
    if config.ground_remove:
        zhi = np.minimum(zhi, floor_depth_m(delta, h, a) - config.ground_margin_m)
    bearing = np.arctan(-xn_c)
    theta_e = np.arctan(-xn_e)
    if not np.isfinite(bearing).any():
        raise ConfigError("no column of the camera has a valid ray (lens model not invertible)")
    amax_c, amin_c = float(np.nanmax(bearing)), float(np.nanmin(bearing))
    _warn_rayless(int((~np.isfinite(bearing)).sum()) * rows.size, rows.size * w)
    if config.angle_increment_rad is None and amax_c > amin_c:
        inc = (amax_c - amin_c) / max(w - 1, 1)
        n = w
    elif config.angle_increment_rad is None:  # a single column with a ray: one pixel's bin
        inc = 2.0 * math.atan(0.5 / camera.fx)
        n = 1
    else:
        inc = config.angle_increment_rad
        n = _check_bins(int(round((amax_c - amin_c) / inc)) + 1, inc)
    th_lo = np.minimum(theta_e[:-1], theta_e[1:])
    th_hi = np.maximum(theta_e[:-1], theta_e[1:])
    b0, b1 = _footprint_bins(th_lo, th_hi, bearing, amin_c, inc, n)
    with np.errstate(divide="ignore"):
        xmin = config.range_min_m / colf
        xmax = config.range_max_m / colf
    own = _own_bins(bearing, b0 <= b1, amin_c, inc, n)
    return ScanTables(
        rows=rows, b0=b0, b1=b1, bearing=bearing, angle_min=amin_c, angle_increment=inc,
        n_bins=n, zlo=_f32(zlo), zhi=_f32(zhi), rowf=rowf.astype(np.float32),
        colf=colf.astype(np.float32), xmin=_f32(xmin), xmax=_f32(xmax),
        own_lo=own["own_lo"], own_hi=own["own_hi"], row_rz=rz.astype(np.float32),
        height_hi_m=float(hi_h),
    )


class DepthToScan:
    """Converter from depth frames to :class:`LaserScan` for one camera, config and mount.

    Parameters
    ----------
    camera : CameraModel
    config : ScanConfig
    mount : SensorMount
    kernels : {"auto", "compiled", "numpy"}
        Which implementation converts a frame; all give the same ranges, bit for bit.
        ``"compiled"``: the numba kernels (~0.3 ms column / ~0.5 ms exact per 640x480
        frame; loading them costs ~0.65 s per process with numba's cache warm, seconds to
        compile them cold).  ``"numpy"``: their NumPy version (~4 / ~14 ms per frame, no
        numba import).
        ``"auto"`` (default): NumPy for this converter's first frame unless the compiled
        kernels are loaded already in the process, compiled from its second frame on: a
        single-frame conversion never imports numba, a stream pays the load on its second
        frame.

    Examples
    --------
    >>> import numpy as np
    >>> from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount
    >>> cam = CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5)
    >>> conv = DepthToScan(cam, ScanConfig(), SensorMount.from_degrees(0.5, 0.0))
    >>> scan = conv.convert(np.full((48, 64), 2000, np.uint16))  # a wall 2 m ahead
    >>> round(float(scan.ranges[len(scan) // 2]), 3)
    2.0
    """

    kernels: str = "auto"
    _converted: bool = False

    def __init__(self, camera: CameraModel, config: ScanConfig, mount: SensorMount,
                 kernels: str = "auto") -> None:
        if kernels not in KERNELS:
            raise ConfigError(f"kernels must be one of {KERNELS}, got {kernels!r}")
        if config.scan_height is not None and config.scan_height > camera.height:
            raise ConfigError(
                f"scan_height ({config.scan_height}) is larger than the image height "
                f"({camera.height})"
            )
        self.camera = camera
        self.config = config
        self.mount = mount
        self.kernels = kernels
        self._converted = False  # "auto": the first frame took the NumPy kernels
        self.tables = build_tables(camera, config, mount)

    # ------------------------------------------------------------------ public API
    @property
    def n_bins(self) -> int:
        return self.tables.n_bins

    def with_mount(self, mount: SensorMount) -> DepthToScan:
        """A converter for the same camera and config with another mount (tables rebuilt)."""
        return DepthToScan(self.camera, self.config, mount, self.kernels)

    def convert(
        self,
        depth: np.ndarray,
        encoding: str | None = None,
        stamp: int | None = None,
        depth_scale: float | None = None,
    ) -> LaserScan:
        """Convert one depth frame.

        Parameters
        ----------
        depth : ndarray, shape (H, W), uint16 or float32
            uint16: ``depth_scale`` units per metre (default 1000, millimetres), 0 = no
            reading.  float32: metres; NaN, 0 and negative = no reading, -Inf = too close.
        encoding : {"16UC1", "mono16", "32FC1"}, optional
            Checked against the dtype; inferred from it when omitted.
        stamp : int, optional
            Header stamp in ns, copied into the scan.
        depth_scale : float, optional
            Units per metre of integer depth (TUM PNGs: 5000).
        """
        if self.config.floor_only == "inf":  # no free ranges needed
            ranges = self._keys_and_free(depth, encoding, depth_scale, decode=True)[0]
            return self._make_scan(ranges, stamp)
        return self.convert_with_free_range(depth, encoding, stamp, depth_scale)[0]

    def convert_with_free_range(
        self,
        depth: np.ndarray,
        encoding: str | None = None,
        stamp: int | None = None,
        depth_scale: float | None = None,
    ) -> tuple[LaserScan, np.ndarray]:
        """:meth:`convert` that also returns the per-bin free range (m, float32, (N,)).

        The free range of a bin (see :meth:`free_ranges`) tells a mapper how far it may
        clear a bin that reports NaN because it saw only the floor: up to there, not to
        ``range_max``.  ``depth``, ``encoding``, ``stamp``, ``depth_scale``: as
        :meth:`convert`.
        """
        ranges, free = self._keys_and_free(depth, encoding, depth_scale, want_free=True,
                                           decode=True)
        assert free is not None
        return self._make_scan(self._apply_floor_only(ranges, free), stamp), free

    def free_ranges(
        self, depth: np.ndarray, encoding: str | None = None, depth_scale: float | None = None
    ) -> np.ndarray:
        """Per bin, the farthest horizontal distance (m) up to which its band was seen free.

        A valid band pixel on the floor (or below it) or an obstacle beyond ``range_max``
        shows its bearing free out to its horizontal distance from the camera's foot, capped
        at ``range_max`` (a point above the band counts for nothing: its ray crossed the band
        only part of the way); a bin's free range is the maximum over the pixels whose
        centre bearing lies within one bin of its centre, between it and a neighbour
        (``ScanTables.own_lo`` /
        ``own_hi``; not the whole footprint: a wide pixel's floor point says nothing about the
        bearings beside its ray), 0 for none.
        Exact projection: the floor-frame geometry of :mod:`depthnav.perception.scan`;
        column projection: the tilt-compensated forward distance times the column's range
        factor (as its ranges), a point above the band counting for nothing too.
        The kernels (``kernels``); :meth:`free_ranges_reference` is the NumPy reference.
        ``depth``, ``encoding``, ``depth_scale``: as :meth:`convert`.
        """
        enc, inv_scale = self._check(depth, encoding, depth_scale)
        if enc == "32FC1":
            inv_scale = np.float32(1.0)
        free = self._run_kernels(self._kernel_module(), depth, inv_scale, None,
                                 want_free=True)[2]
        assert free is not None
        return free

    def free_ranges_reference(
        self, depth: np.ndarray, encoding: str | None = None, depth_scale: float | None = None
    ) -> np.ndarray:
        """Plain-NumPy :meth:`free_ranges` (the kernels' reference); ``depth``,
        ``encoding``, ``depth_scale`` as :meth:`convert`."""
        enc, inv_scale = self._check(depth, encoding, depth_scale)
        z, obst, in_range, _, r, hz = self._band_terms(depth, enc, inv_scale)
        cfg = self.config
        t = self.tables
        rmax = np.float32(cfg.range_max_m)
        valid = z > 0
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            zc = np.minimum(np.where(valid, z, 0), np.float32(1.0e6)).astype(np.float32)
            if cfg.projection == "exact":
                rays = t.band_rays()
                h = np.float32(self.mount.height_m)
                hz = h + zc * rays[..., 2]
                rh = zc * np.sqrt(rays[..., 0] ** 2 + rays[..., 1] ** 2)
                hi = np.float32(t.height_hi_m)
                obst = (hz > np.float32(t.height_lo_m)) & (hz < hi)
                f = np.minimum(rh, rmax)
                f = np.where(hz >= hi, 0.0, f)  # above the band: no evidence
                f = np.where(obst & (rh <= rmax), 0.0, f)
                f = np.where(valid, f, 0.0).astype(np.float32)
                olo, ohi = t.own_lo, t.own_hi
            else:
                assert t.rowf is not None and t.xmax is not None and t.colf is not None
                assert t.row_rz is not None
                x = zc * t.rowf[:, None]
                xmax = t.xmax[None, :]
                f = np.where(obst & (x <= xmax), 0.0, np.minimum(x, xmax) * t.colf[None, :])
                hzc = np.float32(self.mount.height_m) + zc * t.row_rz[:, None]
                f = np.where(~obst & (hzc >= np.float32(t.height_hi_m)), 0.0, f)
                f = np.where(valid, f, 0.0).astype(np.float32)
                assert t.own_lo is not None and t.own_hi is not None
                olo = np.broadcast_to(t.own_lo, f.shape)
                ohi = np.broadcast_to(t.own_hi, f.shape)
        assert olo is not None and ohi is not None
        out = np.zeros(t.n_bins, np.float32)
        use = olo <= ohi
        np.maximum.at(out, olo[use], f[use])
        np.maximum.at(out, ohi[use], f[use])
        return np.minimum(out, rmax)

    def _apply_floor_only(self, ranges: np.ndarray, free: np.ndarray) -> np.ndarray:
        """``floor_only = "nan"``: +Inf bins whose free range falls short of range_max -> NaN."""
        if self.config.floor_only == "inf":
            return ranges
        short = free < np.float32(self.config.range_max_m * (1.0 - _FREE_SLACK))
        ranges[np.isposinf(ranges) & short] = np.nan
        return ranges

    def keys(
        self, depth: np.ndarray, encoding: str | None = None, depth_scale: float | None = None
    ) -> np.ndarray:
        """Per-bin keys (see ``_scan_keys``) of one frame via the kernels (``kernels``);
        ``depth``, ``encoding``, ``depth_scale`` as :meth:`convert`."""
        return self._keys_and_free(depth, encoding, depth_scale)[0]

    def _keys_and_free(
        self, depth: np.ndarray, encoding: str | None = None,
        depth_scale: float | None = None, *, want_free: bool = False, decode: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Keys (``decode``: their REP 117 ranges, see :func:`decode_keys`) and
        (``want_free``) free ranges of one frame.  The free ranges come from the first pass
        over the frame as given: the minimum-support rounds only remove obstacle pixels,
        which are no free-space evidence either."""
        enc, inv_scale = self._check(depth, encoding, depth_scale)
        if enc == "32FC1":
            inv_scale = np.float32(1.0)
        K = self._kernel_module()
        keys, free = self._supported_keys(K, depth, inv_scale, want_free)
        return (_decoded(K, keys) if decode else keys), free

    def _supported_keys(self, K: Any, depth: np.ndarray, inv_scale: np.float32,
                        want_free: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`_keys_and_free` by the kernel module ``K`` (its keys, not decoded)."""
        cfg = self.config
        t = self.tables
        if cfg.min_neighbors == 0:
            keys, _, free = self._run_kernels(K, depth, inv_scale, None, want_free=want_free)
            return keys, free
        # minimum support, checked on the winners only: a bin won by an unsupported pixel is
        # recomputed without it (on a copy), until every winner is supported.  The result is
        # the minimum over the supported pixels, as convert_reference computes it.
        tol = np.float32(cfg.neighbor_tolerance)
        # exact: a slot per bin + the one-pass kernel's guard bin
        win = np.full(t.n_bins + 1 if cfg.projection == "exact" else self.camera.width, -1,
                      np.int32)
        stride = self.camera.width + 1 if cfg.projection == "exact" else 0
        out_v = np.empty(win.size, np.int64)
        out_u = np.empty(win.size, np.int64)
        work = depth
        free = None
        for _ in range(_SUPPORT_ROUNDS):
            win.fill(-1)
            keys, wkeys, f = self._run_kernels(K, work, inv_scale, win,
                                               want_free=want_free and free is None)
            free = f if free is None else free
            assert wkeys is not None
            n = K.unsupported_winners(depth, t.rows, wkeys, win[:wkeys.size], stride, inv_scale,
                                      tol, cfg.min_neighbors, out_v, out_u)
            if n == 0:
                return keys, free
            if n > _SUPPORT_RECHECK_MAX:
                break  # many stray winners (a speckled frame): one filtered pass is cheaper
            if work is depth:
                work = depth.copy()
            work[out_v[:n], out_u[:n]] = 0
        # many unsupported winners (a very noisy frame): check every candidate pixel
        return self._run_kernels(K, depth, inv_scale, None, filter_support=True)[0], free

    def _kernel_module(self) -> Any:
        """The kernels of the next frame: :mod:`._scan_kernels` (numba, imported here on
        first use) or :mod:`._scan_numpy` (see ``kernels`` of :class:`DepthToScan`)."""
        use_numpy = self.kernels == "numpy" or (
            self.kernels == "auto" and not self._converted
            and _COMPILED_MODULE not in sys.modules)
        self._converted = True
        if use_numpy:
            from depthnav.perception import _scan_numpy  # light; only when used

            return _scan_numpy
        from depthnav.perception import _scan_kernels  # numba: compiled / loaded on first use

        return _scan_kernels

    def _run_kernels(self, K: Any, depth: np.ndarray, inv_scale: np.float32,
                     win: np.ndarray | None, *, filter_support: bool = False,
                     want_free: bool = False
                     ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``(keys, keys_of_win, free)`` of one frame: with ``win`` the per-bin (exact) or
        per-column (column) keys the winners were recorded for, else None; with
        ``want_free`` the per-bin free ranges (m, capped at range_max), else None.
        ``filter_support`` checks the minimum support of every candidate pixel.  ``K``:
        the kernel module (:meth:`_kernel_module`)."""

        t = self.tables
        track = _NO_WIN if win is None else win
        n_win = t.n_bins + 1 if self.config.projection == "exact" else self.camera.width
        if win is not None and (win.shape != (n_win,) or win.dtype != np.int32):
            # the kernels skip bounds checks: a short array would be written past its end
            raise ValueError(f"win must be int32 of shape ({n_win},) (exact: a slot per bin "
                             f"and a guard), got {win.dtype} {win.shape}")
        min_n = np.int64(self.config.min_neighbors if filter_support else 0)
        tol = np.float32(self.config.neighbor_tolerance)
        if self.config.projection == "exact":
            # thresholds in raw depth units: the kernel never scales a pixel
            s = np.float64(inv_scale)
            h = self.mount.height_m
            lo = np.float32((t.height_lo_m - h) / s)
            hi = np.float32((t.height_hi_m - h) / s)
            rmin2 = np.float32((self.config.range_min_m / s) ** 2)
            rmax2 = np.float32((self.config.range_max_m / s) ** 2)
            float_input = depth.dtype.kind == "f"
            w = self.camera.width
            n = t.n_bins
            keys_g = np.full(n + 1, SK.KEY_NONE, dtype=np.float32)  # + the runs' guard bin
            keys = keys_g[:n]
            acc = np.empty(w, np.float32)
            accrow = np.zeros(w, np.int32)
            # + a guard slot before and two after (see _own_flush_tables)
            free = np.zeros(n + 3 if want_free else 0, np.float32)
            facc = np.empty(w if want_free else 1, np.float32)  # the free maxima (scratch)
            far = np.float32(SK.FAR_DEPTH_M / s)
            if min_n == 0 and t.run_ptr is not None and t.own_run_ptr is not None:
                # one pass per pixel (the compiled kernels' fast path)
                if t.rays is None:
                    a, b = t.ray_a, t.ray_b
                    assert a is not None and b is not None
                    rays = _NO_RAYS
                else:
                    a = b = _NO_RAY_AXES
                    rays = t.rays
                K.exact_fused(depth, t.rows, lo, hi, a[0], a[1], a[2], b[0], b[1], b[2], rays,
                              t.run_ptr, t.run_end, rmin2, rmax2, keys_g, acc, accrow, track,
                              float_input, want_free, far, t.own_run_ptr, t.own_run_end, free,
                              facc)
            else:  # minimum support on every candidate: keys per row into a buffer first
                g = (t.flush_ptr, t.flush_pair, t.reset_ptr, t.reset_col)
                f = (want_free, far, t.own_ptr, t.own_pair, t.own_reset_ptr, t.own_reset_col,
                     free)
                buf = np.empty(w + 1, np.float32)
                fbuf = np.empty_like(facc)
                if t.rays is None:
                    a, b = t.ray_a, t.ray_b
                    assert a is not None and b is not None
                    K.exact_separable(depth, t.rows, inv_scale, lo, hi, a[0], a[1], a[2],
                                      b[0], b[1], b[2], *g, rmin2, rmax2, keys_g, buf, acc,
                                      accrow, track, min_n, tol, float_input, *f, fbuf, facc)
                else:
                    K.exact_rays(depth, t.rows, inv_scale, lo, hi, t.rays, *g, rmin2, rmax2,
                                 keys_g, buf, acc, accrow, track, min_n, tol, float_input, *f,
                                 fbuf, facc)
            wkeys = keys.copy() if win is not None else None
            K.finish_keys(keys, np.float32(inv_scale))
            if want_free:
                fr = np.sqrt(free[1:n + 1]) * np.float32(inv_scale)
                np.minimum(fr, np.float32(self.config.range_max_m), out=fr)
                return keys, wkeys, fr
            return keys, wkeys, None
        else:
            keys = np.full(t.n_bins, SK.KEY_NONE, dtype=np.float32)
            colkeys = np.full(self.camera.width, SK.KEY_NONE, dtype=np.float32)
            if filter_support:
                K.column_band_filtered(depth, t.rows, inv_scale, t.zlo, t.zhi, t.rowf, t.xmin,
                                       t.xmax, colkeys, min_n, tol)
            elif win is None:
                K.column_band(depth, t.rows, inv_scale, t.zlo, t.zhi, t.rowf, t.xmin, t.xmax,
                              colkeys)
            else:
                K.column_band_win(depth, t.rows, inv_scale, t.zlo, t.zhi, t.rowf, t.xmin,
                                  t.xmax, colkeys, win)
            K.scatter_columns(colkeys, t.colf, t.b0, t.b1, keys)
            free_c = None
            if want_free:
                free_c = np.zeros(t.n_bins, np.float32)
                K.free_columns(depth, t.rows, inv_scale, t.zlo, t.zhi, t.rowf, t.colf, t.xmax,
                               t.row_rz, np.float32(self.mount.height_m),
                               np.float32(t.height_hi_m), t.own_lo, t.own_hi, free_c,
                               np.empty(2 * self.camera.width, np.float32))
                np.minimum(free_c, np.float32(self.config.range_max_m), out=free_c)
            return keys, (colkeys if win is not None else None), free_c

    def convert_reference(
        self,
        depth: np.ndarray,
        encoding: str | None = None,
        stamp: int | None = None,
        depth_scale: float | None = None,
    ) -> tuple[LaserScan, np.ndarray]:
        """Plain-NumPy conversion (the kernels' reference), also returning the winning pixel.

        Returns the scan and ``pixel``: shape (N, 2) int64, the ``(row, col)`` of the pixel
        that set each bin's range (-1 where the bin holds no finite range).  ``depth``,
        ``encoding``, ``stamp``, ``depth_scale``: as :meth:`convert`.
        """
        enc, inv_scale = self._check(depth, encoding, depth_scale)
        key = self._pixel_keys(depth, enc, inv_scale)
        t = self.tables
        width = self.camera.width
        if self.config.projection == "exact":
            b0, b1 = t.b0, t.b1
        else:
            b0 = np.broadcast_to(t.b0, key.shape)
            b1 = np.broadcast_to(t.b1, key.shape)
        # one entry per (pixel, bin it covers)
        span = np.maximum(b1 - b0 + 1, 0).astype(np.int64).ravel()
        pix, rank = expand_counts(span)
        bins = b0.ravel().astype(np.int64)[pix] + rank
        k = key.ravel()[pix]
        keys = np.full(t.n_bins, SK.KEY_NONE, dtype=np.float32)
        np.minimum.at(keys, bins, k)
        # the winner of each bin: the entry with the smallest key (ties: first pixel)
        order = np.lexsort((pix, k, bins))
        sb = bins[order]
        first = np.ones(sb.size, bool)
        first[1:] = sb[1:] != sb[:-1]
        winner = np.full(t.n_bins, -1, dtype=np.int64)
        winner[sb[first]] = pix[order][first]
        ranges = self._apply_floor_only(
            decode_keys(keys), self.free_ranges_reference(depth, encoding, depth_scale))
        winner[~np.isfinite(ranges)] = -1
        pixel = np.full((t.n_bins, 2), -1, dtype=np.int64)
        ok = winner >= 0
        pixel[ok, 0] = t.rows[winner[ok] // width]
        pixel[ok, 1] = winner[ok] % width
        return self._make_scan(ranges, stamp), pixel

    def classify(
        self, depth: np.ndarray, encoding: str | None = None, depth_scale: float | None = None
    ) -> np.ndarray:
        """Label every pixel of the image, shape (H, W), uint8.

        0 invalid / outside the band, 1 floor, 2 obstacle (within range), 3 above the height
        band, 4 obstacle out of range, 5 below the floor (cliff evidence, exact projection).
        ``depth``, ``encoding``, ``depth_scale``: as :meth:`convert`.
        """
        enc, inv_scale = self._check(depth, encoding, depth_scale)
        z, obst, in_range, close, _, hz = self._band_terms(depth, enc, inv_scale)
        cfg = self.config
        valid = (z > 0) | (z == -np.inf)
        lab = np.zeros(z.shape, np.uint8)
        lab[valid] = FLOOR
        with np.errstate(invalid="ignore"):
            if cfg.obstacle_height_max_m is not None:
                lab[valid & (hz >= cfg.obstacle_height_max_m)] = ABOVE_BAND
            if cfg.ground_remove and cfg.projection == "exact":
                lab[valid & (hz < -cfg.ground_margin_m)] = BELOW_FLOOR
        lab[obst & in_range] = OBSTACLE
        lab[(obst & ~in_range) | close] = OUT_OF_RANGE
        labels = np.zeros(self.camera.shape, np.uint8)
        labels[self.tables.rows] = lab
        return labels

    # ------------------------------------------------------------------ internals
    def _check(
        self, depth: np.ndarray, encoding: str | None, depth_scale: float | None
    ) -> tuple[str, np.float32]:
        if not isinstance(depth, np.ndarray):
            raise ConfigError(f"depth must be a numpy array, got {type(depth).__name__}")
        enc = infer_encoding(depth, encoding)
        self.camera.check_frame(depth.shape)
        scale = 1000.0 if depth_scale is None else float(depth_scale)
        if not (scale > 0 and math.isfinite(scale)):
            raise ConfigError(f"depth_scale must be > 0 units per metre, got {depth_scale!r}")
        return enc, np.float32(1.0 / scale)

    def _band_terms(self, depth: np.ndarray, enc: str, inv_scale: np.float32):
        """NumPy per-pixel terms of the band, as the kernels compute them (float32).

        Returns ``z`` (m; NaN = no reading, -Inf kept), ``obst`` (obstacle by height),
        ``in_range``, ``close`` (-Inf input), the finite range ``r`` and the height ``hz``.
        """
        t = self.tables
        band = depth[t.rows]
        if enc == "16UC1":
            z = band.astype(np.float32) * inv_scale
        else:
            z = band.astype(np.float32)
        close = z == -np.inf
        z = np.where((z > 0) | close, z, np.float32(np.nan)).astype(np.float32)
        cfg = self.config
        with np.errstate(invalid="ignore", over="ignore"):
            if cfg.projection == "exact":
                rays = t.band_rays()
                hz = np.float32(self.mount.height_m) + z * rays[..., 2]
                r = z * np.sqrt(rays[..., 0] ** 2 + rays[..., 1] ** 2)
                obst = (hz > np.float32(t.height_lo_m)) & (hz < np.float32(t.height_hi_m))
                in_range = (r >= np.float32(cfg.range_min_m)) & (r <= np.float32(cfg.range_max_m))
                usable = (t.b0 <= t.b1)
                obst &= usable
            else:
                assert t.rowf is not None and t.zlo is not None and t.zhi is not None
                assert t.xmin is not None and t.xmax is not None and t.colf is not None
                x = z * t.rowf[:, None]
                obst = (z > t.zlo[:, None]) & (z < t.zhi[:, None])
                in_range = (x >= t.xmin[None, :]) & (x <= t.xmax[None, :])
                r = x * t.colf[None, :]
                _, yn = self.camera.normalized_coords(np.full(t.rows.shape, self.camera.cx),
                                                      t.rows.astype(np.float64))
                a = self.mount.tilt_rad
                rz = (-yn * math.cos(a) - math.sin(a)).astype(np.float32)
                hz = np.float32(self.mount.height_m) + z * rz[:, None]
        return z, obst, in_range, close, r, hz

    def _pixel_keys(self, depth: np.ndarray, enc: str, inv_scale: np.float32) -> np.ndarray:
        K = SK
        z, obst, in_range, close, r, _ = self._band_terms(depth, enc, inv_scale)
        with np.errstate(invalid="ignore"):
            key = np.where(obst & in_range, r, K.KEY_FAR)
            too_close = r < np.float32(self.config.range_min_m)
            if self.config.projection == "column":
                rowf, xmin = self.tables.rowf, self.tables.xmin
                assert rowf is not None and xmin is not None
                too_close = (z * rowf[:, None]) < xmin[None, :]
            key = np.where(obst & too_close, K.KEY_CLOSE, key)
            key = np.where(close, K.KEY_CLOSE, key)
            key = np.where(np.isnan(z), K.KEY_NONE, key).astype(np.float32)
        if self.config.projection == "exact":
            key = np.where(self.tables.b0 > self.tables.b1, K.KEY_NONE, key).astype(np.float32)
        if self.config.min_neighbors > 0:
            inv = np.float32(1.0) if enc == "32FC1" else inv_scale
            ok = support_mask_reference(depth, self.tables.rows, float(inv),
                                        self.config.neighbor_tolerance, self.config.min_neighbors)
            key = np.where(~ok & (key <= K.KEY_CLOSE), K.KEY_NONE, key).astype(np.float32)
        return key

    def _make_scan(self, ranges: np.ndarray, stamp: int | None) -> LaserScan:
        t = self.tables
        return LaserScan(
            angle_min=t.angle_min,
            angle_max=t.angle_min + (t.n_bins - 1) * t.angle_increment,
            angle_increment=t.angle_increment,
            time_increment=0.0,
            scan_time=self.config.scan_time_s,
            range_min=self.config.range_min_m,
            range_max=self.config.range_max_m,
            ranges=ranges,
            frame_id=self.config.output_frame_id,
            stamp=stamp,
        )


def support_mask_reference(depth: np.ndarray, rows: np.ndarray, inv_scale: float,
                           tolerance: float, min_neighbors: int) -> np.ndarray:
    """NumPy minimum-support test of the band rows, shape (len(rows), W), bool.

    A pixel of depth ``z`` is supported when at least ``min_neighbors`` of its 8 neighbours
    have a finite depth ``> 0`` within ``tolerance * z`` of it (a -Inf pixel: -Inf
    neighbours).  The kernels' reference (see ``ScanConfig.min_neighbors``).
    """
    z = depth.astype(np.float32) * np.float32(inv_scale)
    h, w = z.shape
    pad = np.full((h + 2, w + 2), np.nan, np.float32)
    pad[1:-1, 1:-1] = z
    centre = z[rows]
    count = np.zeros(centre.shape, np.int64)
    with np.errstate(invalid="ignore"):
        for dv in (-1, 0, 1):
            for du in (-1, 0, 1):
                if dv == 0 and du == 0:
                    continue
                nb = pad[rows + 1 + dv, 1 + du: 1 + du + w]
                same = (nb > 0) & np.isfinite(nb) & \
                    (np.abs(nb - centre) <= np.float32(tolerance) * centre)
                same |= (centre == -np.inf) & (nb == -np.inf)
                count += same
    return count >= min_neighbors


def _decoded(K: Any, keys: np.ndarray) -> np.ndarray:
    """:func:`decode_keys` by the kernel module ``K`` that computed ``keys``."""
    out = np.empty(keys.shape[0], np.float32)
    K.decode_ranges(keys, out)
    return out


def decode_keys(keys: np.ndarray) -> np.ndarray:
    """Keys -> REP 117 ranges (float32)."""
    from depthnav.perception import _scan_numpy  # light (no numba)

    return _decoded(_scan_numpy, keys)
