"""Log-odds occupancy mapping from known poses (REP 117 ranges, several sources).

Frames: poses are the *sensor* poses ``(x_m, y_m, yaw_rad)`` in the map frame (REP 105), the
beams' bearings are in the sensor frame (REP 103, counter-clockwise). Every beam lowers the
log-odds of the cells it passes (``miss_probability``) and raises the log-odds of the cell
holding its end point (``hit_probability``); values are clamped to
``[clamp_min_probability, clamp_max_probability]`` (Cartographer / OctoMap semantics; the
clamping keeps a cell able to change its mind). Ranges follow REP 117: NaN and -inf are
ignored, +inf (and finite readings >= the scan's ``range_max``) clear up to
``max_laser_range`` without a hit, finite readings beyond ``max_laser_range`` are cut there
and clear without a hit. A source may carry per-beam *free ranges* (a converted depth scan's
:meth:`depthnav.perception.scan.DepthToScan.free_ranges`): a NaN beam then clears up to its
free range (the floor the camera saw) less ``free_range_margin_m``, no farther. Cells no
beam touched stay unknown (-1).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import InputError
from depthnav.core.grid import OccupancyGrid
from depthnav.core.validate import require_positive, require_range
from depthnav.geometry.se2 import compose

__all__ = ["OccupancyConfig", "OccupancyMapper", "ScanSource", "grid_bounds", "logodds"]


def logodds(p: float) -> float:
    """``log(p / (1 - p))``."""
    return math.log(p / (1.0 - p))


@dataclass(frozen=True)
class OccupancyConfig:
    """Occupancy grid parameters (slam_toolbox names where one exists).

    resolution : cell edge (m). max_laser_range : beams are cut here (m).
    hit_probability / miss_probability : per-beam update of the end cell / passed cells.
    clamp_min_probability / clamp_max_probability : log-odds clamping.
    occupied_thresh / free_thresh : map_server thresholds of the written map.
    free_range_margin_m : a NaN beam with a free range (``ScanSource.free_ranges``) clears
    up to this much short of it (m; the floor point a camera saw next to a wall lies in the
    wall's cell, and its bin's bearing is within a bin of the pixel's).
    """

    resolution: float = 0.05
    max_laser_range: float = 20.0
    hit_probability: float = 0.7
    miss_probability: float = 0.4
    clamp_min_probability: float = 0.12
    clamp_max_probability: float = 0.97
    occupied_thresh: float = 0.65
    free_thresh: float = 0.25
    free_range_margin_m: float = 0.1

    def __post_init__(self) -> None:
        require_positive("resolution", self.resolution)
        require_positive("max_laser_range", self.max_laser_range)
        require_range("hit_probability", self.hit_probability, 0.5, 1.0,
                      lo_open=True, hi_open=True)
        require_range("miss_probability", self.miss_probability, 0.0, 0.5,
                      lo_open=True, hi_open=True)
        require_range("clamp_min_probability", self.clamp_min_probability, 0.0, 0.5,
                      lo_open=True, hi_open=True)
        require_range("clamp_max_probability", self.clamp_max_probability, 0.5, 1.0,
                      lo_open=True, hi_open=True)
        require_range("free_thresh", self.free_thresh, 0.0, 1.0)
        require_range("occupied_thresh", self.occupied_thresh, self.free_thresh, 1.0,
                      lo_open=True)
        require_positive("free_range_margin_m", self.free_range_margin_m, allow_zero=True)
        if self.max_laser_range / self.resolution > 1e6:
            raise InputError("max_laser_range / resolution must be <= 1e6 cells, got "
                             f"{self.max_laser_range / self.resolution:g}")


@dataclass(frozen=True)
class ScanSource:
    """One range sensor's scans: ``ranges (S, B)`` float32 at ``sensor_poses (S, 3)``.

    ``angles_rad (B,)`` are the beam bearings in the sensor frame; ``range_min`` /
    ``range_max`` the sensor's limits (sensor_msgs/LaserScan).  ``free_ranges (S, B)``
    (optional, m): how far each beam saw free space; a NaN beam clears up to it (a converted
    depth scan's bins that saw only the floor; NaN or 0: nothing).
    """

    sensor_poses: NDArray[np.float64]
    ranges: NDArray[np.float32]
    angles_rad: NDArray[np.float64]
    range_min: float
    range_max: float
    free_ranges: NDArray[np.float32] | None = None

    def __post_init__(self) -> None:
        p = np.asarray(self.sensor_poses, np.float64).reshape(-1, 3)
        r = np.asarray(self.ranges, np.float32)
        a = np.asarray(self.angles_rad, np.float64).reshape(-1)
        if r.ndim != 2 or r.shape != (p.shape[0], a.shape[0]):
            raise InputError(f"ranges must be (S, B) = ({p.shape[0]}, {a.shape[0]}), "
                             f"got {r.shape}")
        if not np.all(np.isfinite(p)):
            raise InputError("sensor poses hold NaN or infinite values")
        object.__setattr__(self, "sensor_poses", p)
        object.__setattr__(self, "ranges", r)
        object.__setattr__(self, "angles_rad", a)
        if self.free_ranges is not None:
            f = np.asarray(self.free_ranges, np.float32)
            if f.shape != r.shape:
                raise InputError(f"free_ranges must have the shape of ranges {r.shape}, "
                                 f"got {f.shape}")
            object.__setattr__(self, "free_ranges", f)


def grid_bounds(sources: Iterable[ScanSource], max_laser_range: float,
                margin_m: float = 1.0) -> tuple[float, float, float, float]:
    """``(xmin, ymin, xmax, ymax)`` (m) holding every beam end point cut at the max range."""
    lo = np.array([np.inf, np.inf])
    hi = -lo
    for s in sources:
        if len(s.sensor_poses) == 0:
            continue
        r = s.ranges.astype(np.float64)
        ok = ~np.isnan(r) & (r != -np.inf)
        r = np.where(ok, np.minimum(np.where(np.isfinite(r), r, max_laser_range),
                                    max_laser_range), 0.0)
        if s.free_ranges is not None:  # (a bound: the margin is not taken off)
            f = np.nan_to_num(s.free_ranges.astype(np.float64), nan=0.0, posinf=0.0)
            r = np.where(np.isnan(s.ranges), np.clip(f, 0.0, max_laser_range), r)
        a = s.sensor_poses[:, 2:3] + s.angles_rad[None, :]
        x = s.sensor_poses[:, 0:1] + r * np.cos(a)
        y = s.sensor_poses[:, 1:2] + r * np.sin(a)
        lo = np.minimum(lo, [min(x.min(), s.sensor_poses[:, 0].min()),
                             min(y.min(), s.sensor_poses[:, 1].min())])
        hi = np.maximum(hi, [max(x.max(), s.sensor_poses[:, 0].max()),
                             max(y.max(), s.sensor_poses[:, 1].max())])
    if not np.all(np.isfinite(lo)):
        raise InputError("no scans to map")
    return (float(lo[0] - margin_m), float(lo[1] - margin_m),
            float(hi[0] + margin_m), float(hi[1] + margin_m))


class OccupancyMapper:
    """A log-odds grid over a fixed window; integrate scans, read out an OccupancyGrid.

    ``origin_xy`` is the lower-left corner of cell (0, 0) (m); ``shape`` is ``(H, W)``.
    """

    #: refuse grids larger than this many cells (a 50 km^2 map at 5 cm)
    MAX_CELLS = 400_000_000

    def __init__(self, config: OccupancyConfig, origin_xy: tuple[float, float],
                 shape: tuple[int, int]) -> None:
        h, w = int(shape[0]), int(shape[1])
        if h <= 0 or w <= 0 or h * w > self.MAX_CELLS:
            raise InputError(f"grid shape must be positive and <= {self.MAX_CELLS} cells, "
                             f"got {h} x {w}")
        self.config = config
        self.origin_xy = (float(origin_xy[0]), float(origin_xy[1]))
        self.logodds = np.zeros((h, w), np.float32)
        self.touched = np.zeros((h, w), bool)

    @classmethod
    def covering(cls, config: OccupancyConfig, sources: Iterable[ScanSource],
                 margin_m: float = 1.0) -> OccupancyMapper:
        """A mapper whose window holds every beam of ``sources``."""
        xmin, ymin, xmax, ymax = grid_bounds(list(sources), config.max_laser_range, margin_m)
        res = config.resolution
        w = int(math.ceil((xmax - xmin) / res))
        h = int(math.ceil((ymax - ymin) / res))
        return cls(config, (xmin, ymin), (h, w))

    def integrate(self, source: ScanSource) -> None:
        """Ray-cast every scan of ``source`` into the grid."""
        from depthnav.mapping._kernels import integrate_scans  # numba: compiled on first use

        c = self.config
        if len(source.sensor_poses) == 0:
            return
        integrate_scans(self.logodds, self.touched, source.sensor_poses,
                        source.ranges, np.cos(source.angles_rad), np.sin(source.angles_rad),
                        self.origin_xy[0], self.origin_xy[1], c.resolution,
                        float(source.range_min), float(source.range_max),
                        float(c.max_laser_range), logodds(c.hit_probability),
                        logodds(c.miss_probability), logodds(c.clamp_min_probability),
                        logodds(c.clamp_max_probability),
                        np.zeros((0, 0), np.float32) if source.free_ranges is None
                        else source.free_ranges, float(c.free_range_margin_m))

    def probabilities(self) -> NDArray[np.float64]:
        """Occupancy probability per cell (NaN where no beam touched it)."""
        p = 1.0 / (1.0 + np.exp(-self.logodds.astype(np.float64)))
        p[~self.touched] = np.nan
        return p

    def to_grid(self, frame_id: str = "map") -> OccupancyGrid:
        """Trinary OccupancyGrid (0 free, 100 occupied, -1 unknown or undecided)."""
        c = self.config
        p = self.probabilities()
        data = np.full(p.shape, -1, np.int8)
        with np.errstate(invalid="ignore"):
            data[p >= c.occupied_thresh] = 100
            data[p <= c.free_thresh] = 0
        return OccupancyGrid(data, c.resolution, (self.origin_xy[0], self.origin_xy[1], 0.0),
                             frame_id)


def map_from_poses(config: OccupancyConfig, sources: Iterable[ScanSource],
                   frame_id: str = "map") -> OccupancyGrid:
    """Occupancy map of one or several scan sources at known sensor poses."""
    srcs = list(sources)
    m = OccupancyMapper.covering(config, srcs)
    for s in srcs:
        m.integrate(s)
    return m.to_grid(frame_id)


def sensor_poses(base_poses: ArrayLike, base_to_sensor: ArrayLike) -> NDArray[np.float64]:
    """Sensor poses ``base ⊕ T_base_sensor`` (both ``(x_m, y_m, yaw_rad)``)."""

    return compose(np.asarray(base_poses, np.float64).reshape(-1, 3),
                   np.asarray(base_to_sensor, np.float64).reshape(1, 3))


__all__ += ["map_from_poses", "sensor_poses"]
