"""ObstacleLayer (costmap_2d): marking and ray-trace clearing from LaserScans.

Each observation source (costmap_2d ``observation_sources``) delivers LaserScans together
with the pose of the scan frame in the costmap's world frame, ``(x_m, y_m, z_m, yaw_rad)``
(the scan plane is horizontal: depthnav's converted scans live in the floor frame under
the camera, lasers are mounted level).  Per update (ROS 1 ObstacleLayer::updateBounds):

1. clearing: for every clearing source, every return is ray-traced from the sensor
   origin and the cells on the way become FREE; rays are truncated to
   ``raytrace_range`` and clipped to the grid (Bresenham, the last cell included);
2. marking: every return of a marking source that lies closer than ``obstacle_range``
   to the sensor and whose height is within ``[min_obstacle_height,
   max_obstacle_height]`` (and below the layer's ``max_obstacle_height``) makes its
   cell LETHAL.

Returns are the finite ranges in ``[range_min, range_max)``; with ``inf_is_valid`` a
``+inf`` reading (nothing within range, REP 117) becomes ``range_max - 1e-4`` first, as
costmap_2d's ``laserScanValidInfCallback`` does, so it clears but (being beyond
obstacle_range in practice) does not mark.  NaN and ``-inf`` are dropped.

The layer keeps its own grid (NO_INFORMATION where never seen when
``track_unknown_space``, else FREE) and writes it into the master with
``combination_method`` 1 = maximum (default) or 0 = overwrite.  With
``footprint_clearing_enabled`` the cells under the robot's footprint are cleared.
With ``observation_persistence`` 0 only the latest scan of each source is used (and
reused every update until a newer one arrives); > 0 keeps scans younger than that many
seconds (their stamps, or the ``time_s`` passed to :meth:`ObstacleLayer.add_scan`).

Currentness (costmap_2d ``ObservationBuffer::isCurrent``, observation_buffer.cpp): a source
with ``expected_update_rate_s`` > 0 is current while its last observation arrived at most
that many seconds ago (``now - last_updated <= expected_update_rate``; 0 = never checked).
The arrival time is the ``time_s`` given to :meth:`ObstacleLayer.add_scan` (ROS: the
receipt time).  ROS starts a buffer's clock when the layer is created or reset; depthnav has
no clock, so the first :meth:`ObstacleLayer.is_current` call (or :meth:`reset`) starts it.
A disabled layer, like a source that neither marks nor clears, is always current.
:meth:`ObstacleLayer.stale_sources` names the sources that are not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.laserscan import LaserScan
from depthnav.core.validate import require_finite, require_int_range, require_positive
from depthnav.nav.costmap import _kernels
from depthnav.nav.costmap.costmap2d import (
    FREE_SPACE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Bounds,
    Costmap2D,
    update_with_max,
    update_with_overwrite,
)
from depthnav.nav.costmap.layer import CellWindow, Pose2D

__all__ = [
    "ObservationSource",
    "ObstacleLayer",
    "ObstacleLayerConfig",
    "SensorPose",
    "StaleSource",
    "scan_to_points",
]

#: (x_m, y_m, z_m, yaw_rad) of a scan frame in the costmap's world frame.
SensorPose = tuple[float, float, float, float]


#: data types an observation source may declare (all arrive here as LaserScans: depthnav
#: converts depth images to scans before the costmap)
DATA_TYPES = ("LaserScan", "PointCloud", "PointCloud2")


@renamed_fields({
    "obstacle_range": "obstacle_range_m", "raytrace_range": "raytrace_range_m",
    "min_obstacle_height": "min_obstacle_height_m", "max_obstacle_height": "max_obstacle_height_m",
    "expected_update_rate": "expected_update_rate_s",
    "observation_persistence": "observation_persistence_s",
})
@dataclass(frozen=True)
class ObservationSource:
    """One costmap_2d observation source, validated (the one class for the concept: the ROS
    parameter reader, :mod:`depthnav.nav.config`, builds it from the file's keys).

    name : str
        Key of the source (ROS: the entry of ``observation_sources``).
    topic, sensor_frame : str
        Informational (no TF here: the pose comes with each scan).
    data_type : str
        ``LaserScan``, ``PointCloud`` or ``PointCloud2`` (all are fed as scans).
    marking, clearing : bool
    obstacle_range_m : float, m, default 2.5
    raytrace_range_m : float, m, default 3.0
    min_obstacle_height_m, max_obstacle_height_m : float, m, defaults 0.0, 2.0
    inf_is_valid : bool, default False
    expected_update_rate_s : float, s (0 = not checked)
    observation_persistence_s : float, s (0 = latest scan only)
    layer : str
        The obstacle plugin it belongs to ("" = any obstacle layer).

    The ROS names without units (``obstacle_range`` ...) are deprecated aliases.
    """

    name: str
    topic: str = ""
    sensor_frame: str = ""
    data_type: str = "LaserScan"
    marking: bool = True
    clearing: bool = False
    obstacle_range_m: float = 2.5
    raytrace_range_m: float = 3.0
    min_obstacle_height_m: float = 0.0
    max_obstacle_height_m: float = 2.0
    inf_is_valid: bool = False
    expected_update_rate_s: float = 0.0
    observation_persistence_s: float = 0.0
    layer: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("observation source name must be a non-empty string")
        if self.data_type not in DATA_TYPES:
            raise ConfigError(
                f"observation source {self.name}: data_type must be one of "
                f"{', '.join(DATA_TYPES)} (depthnav converts depth to scans), "
                f"got {self.data_type!r}"
            )
        for f in ("obstacle_range_m", "raytrace_range_m", "max_obstacle_height_m",
                  "expected_update_rate_s", "observation_persistence_s"):
            object.__setattr__(self, f, require_positive(f"{self.name}.{f}", getattr(self, f),
                                                         allow_zero=True))
        object.__setattr__(self, "min_obstacle_height_m", require_finite(
            f"{self.name}.min_obstacle_height_m", self.min_obstacle_height_m))
        if self.min_obstacle_height_m > self.max_obstacle_height_m:
            raise ConfigError(
                f"observation source {self.name}: min_obstacle_height_m "
                f"{self.min_obstacle_height_m!r} > max_obstacle_height_m "
                f"{self.max_obstacle_height_m!r}"
            )


@renamed_fields({"max_obstacle_height": "max_obstacle_height_m"})
@dataclass(frozen=True)
class ObstacleLayerConfig:
    """costmap_2d ObstacleLayer parameters.

    observation_sources : tuple of ObservationSource
    max_obstacle_height_m : float, m, default 2.0 (``max_obstacle_height``: deprecated alias)
    track_unknown_space : bool, default False
    combination_method : int, 0 overwrite or 1 maximum (default)
    footprint_clearing_enabled : bool, default True
    enabled : bool
    """

    observation_sources: tuple[ObservationSource, ...] = field(default_factory=tuple)
    max_obstacle_height_m: float = 2.0
    track_unknown_space: bool = False
    combination_method: int = 1
    footprint_clearing_enabled: bool = True
    enabled: bool = True

    def __post_init__(self) -> None:
        srcs = tuple(self.observation_sources)
        object.__setattr__(self, "observation_sources", srcs)
        names = [s.name for s in srcs]
        if len(set(names)) != len(names):
            raise ConfigError(f"observation_sources names must be unique, got {names}")
        require_int_range("combination_method", self.combination_method, 0, 1)

    def source(self, name: str) -> ObservationSource:
        """The observation source called ``name`` (ConfigError when there is none)."""
        for s in self.observation_sources:
            if s.name == name:
                return s
        known = ", ".join(s.name for s in self.observation_sources) or "none"
        raise ConfigError(f"unknown observation source {name!r} (configured: {known})")


def scan_to_points(scan: LaserScan, sensor_pose: SensorPose, inf_is_valid: bool = False,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``scan`` -> world-frame returns (x, y) float64 arrays for a sensor at
    ``sensor_pose`` (``inf_is_valid``: +inf ranges become returns at range_max); see the
    module docstring.
    """
    r = scan.ranges.astype(np.float64)
    if inf_is_valid:
        r = np.where(np.isposinf(r), scan.range_max - 1e-4, r)
    ok = np.isfinite(r) & (r >= scan.range_min) & (r < scan.range_max)
    if inf_is_valid:
        # the replaced readings sit at range_max - 1e-4 < range_max: kept
        ok |= np.isposinf(scan.ranges)
    a = scan.angles()[ok] + sensor_pose[3]
    rr = r[ok]
    return sensor_pose[0] + rr * np.cos(a), sensor_pose[1] + rr * np.sin(a)


@dataclass(frozen=True)
class StaleSource:
    """An observation source whose data is out of date: its name and topic, the seconds
    since its last observation (``inf`` when none arrived since the clock started) and the
    ``expected_update_rate_s`` it breaks."""

    name: str
    topic: str
    age_s: float
    expected_update_rate_s: float

    def __str__(self) -> str:
        topic = f" ({self.topic})" if self.topic else ""
        age = "none" if math.isinf(self.age_s) else f"{self.age_s:.2f} s"
        return (f"{self.name}{topic}: last observation {age} ago, expected every "
                f"{self.expected_update_rate_s:g} s")


@dataclass
class _Observation:
    x: np.ndarray
    y: np.ndarray
    origin: SensorPose
    time_s: float


class ObstacleLayer:
    """Marks and clears from LaserScans; see the module docstring.

    Parameters
    ----------
    config : ObstacleLayerConfig
    name : str
    """

    def __init__(self, config: ObstacleLayerConfig | None = None,
                 name: str = "obstacle_layer") -> None:
        self.config = config or ObstacleLayerConfig()
        self.name = name
        self.enabled = self.config.enabled
        self.grid: Costmap2D | None = None
        self._obs: dict[str, list[_Observation]] = {s.name: [] for s in
                                                    self.config.observation_sources}
        self._footprint_world: np.ndarray | None = None
        self.footprint_polygon: np.ndarray | None = None
        self.last_time_s = 0.0
        # arrival time of each source's last observation (None: clock not started)
        self._last_updated: dict[str, float | None] = {
            s.name: None for s in self.config.observation_sources}

    @property
    def default_value(self) -> int:
        return NO_INFORMATION if self.config.track_unknown_space else FREE_SPACE

    # -- observations -----------------------------------------------------------------
    def add_scan(self, source: str, scan: LaserScan, sensor_pose: SensorPose,
                 time_s: float | None = None) -> None:
        """Queue ``scan`` from ``source`` taken at ``sensor_pose`` (world frame).

        ``time_s`` defaults to the scan's stamp (ns -> s) or the last time seen.
        """
        src = self.config.source(source)
        if len(sensor_pose) != 4:
            raise ConfigError(f"sensor_pose must be (x, y, z, yaw), got {sensor_pose!r}")
        pose = (float(sensor_pose[0]), float(sensor_pose[1]), float(sensor_pose[2]),
                float(sensor_pose[3]))
        if time_s is None:
            time_s = scan.stamp * 1e-9 if scan.stamp is not None else self.last_time_s
        self.last_time_s = max(self.last_time_s, float(time_s))
        self._last_updated[source] = float(time_s)
        x, y = scan_to_points(scan, pose, src.inf_is_valid)
        ob = _Observation(x, y, pose, float(time_s))
        buf = self._obs[source]
        if src.observation_persistence_s <= 0.0:
            buf.clear()
            buf.append(ob)
        else:
            buf.append(ob)
            keep = self.last_time_s - src.observation_persistence_s
            self._obs[source] = [o for o in buf if o.time_s >= keep]

    def add_points(self, source: str, x_m: np.ndarray, y_m: np.ndarray, sensor_pose: SensorPose,
                   time_s: float = 0.0) -> None:
        """Queue already-projected world-frame returns (x, y) of ``source``.

        Parameters
        ----------
        source : str
            The observation source's name.
        x_m, y_m : ndarray
            The returns, world metres.
        sensor_pose : SensorPose
            Where the sensor was (ray-trace origin).
        time_s : float
            When they were seen, s.
        """
        self.config.source(source)
        pose = (float(sensor_pose[0]), float(sensor_pose[1]), float(sensor_pose[2]),
                float(sensor_pose[3]))
        self._last_updated[source] = float(time_s)
        self._obs[source] = [_Observation(np.asarray(x_m, np.float64),
                                          np.asarray(y_m, np.float64), pose, float(time_s))]

    def stale_sources(self, now_s: float) -> list[StaleSource]:
        """The sources that are not current at ``now_s`` (see the module docstring)."""
        now = float(now_s)
        if not self.enabled:
            return []
        out = []
        for src in self.config.observation_sources:
            if src.expected_update_rate_s <= 0.0 or not (src.marking or src.clearing):
                continue
            last = self._last_updated[src.name]
            if last is None:  # the clock starts now (ROS: when the buffer is created)
                self._last_updated[src.name] = last = now
            age = now - last
            if age > src.expected_update_rate_s:
                out.append(StaleSource(src.name, src.topic, age, src.expected_update_rate_s))
        return out

    def is_current(self, now_s: float) -> bool:
        """costmap_2d ``ObstacleLayer::isCurrent``: every checked source is current."""
        return not self.stale_sources(now_s)

    def clear_observations(self) -> None:
        """Drop the queued observations of every source (the marks stay)."""
        for k in self._obs:
            self._obs[k] = []

    def set_footprint(self, polygon_world: np.ndarray | None) -> None:
        """The robot footprint in the world frame (M, 2) for footprint clearing."""
        self._footprint_world = None if polygon_world is None else np.asarray(polygon_world,
                                                                              np.float64)

    # -- layer protocol ---------------------------------------------------------------
    def match_size(self, master: Costmap2D) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.match_size`."""
        g = master.geometry
        if self.grid is None or self.grid.size_x != g.width or self.grid.size_y != g.height \
                or self.grid.resolution_m != g.resolution_m \
                or self.grid.origin_yaw_rad != g.origin_yaw_rad:
            self.grid = Costmap2D.from_geometry(g, self.default_value)
        elif self.grid.geometry != g:
            self.grid.update_origin(g.origin_x_m, g.origin_y_m)

    def update_bounds(self, robot_pose: Pose2D, bounds: Bounds) -> Bounds:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_bounds`."""
        if not self.enabled or self.grid is None:
            return bounds
        grid = self.grid
        geom = grid.geometry
        res = geom.resolution_m
        # 1. clearing
        for src in self.config.observation_sources:
            if not src.clearing:
                continue
            for ob in self._obs[src.name]:
                gox, goy = geom.world_to_grid(ob.origin[0], ob.origin[1])
                gx, gy = geom.world_to_grid(ob.x, ob.y)
                _kernels.raytrace_clear(grid.data, float(gox), float(goy), gx, gy,
                                        float(self.cell_raytrace_range(src.raytrace_range_m, res)),
                                        np.uint8(FREE_SPACE))
                r = src.raytrace_range_m
                bounds = bounds.expand(ob.origin[0] - r, ob.origin[1] - r, ob.origin[0] + r,
                                       ob.origin[1] + r)
        # 2. marking
        for src in self.config.observation_sources:
            if not src.marking:
                continue
            zmax = min(src.max_obstacle_height_m, self.config.max_obstacle_height_m)
            for ob in self._obs[src.name]:
                z = ob.origin[2]
                if z < src.min_obstacle_height_m or z > zmax or ob.x.size == 0:
                    continue
                d2 = (ob.x - ob.origin[0]) ** 2 + (ob.y - ob.origin[1]) ** 2
                m = d2 < src.obstacle_range_m ** 2
                if not m.any():
                    continue
                gx, gy = geom.world_to_grid(ob.x[m], ob.y[m])
                _kernels.mark_points(grid.data, gx, gy, np.uint8(LETHAL_OBSTACLE))
                bounds = bounds.expand_points(ob.x[m], ob.y[m])
        # 3. footprint clearing
        if self.config.footprint_clearing_enabled and self._footprint_world is not None:
            fp = self._footprint_world
            gx, gy = geom.world_to_grid(fp[:, 0], fp[:, 1])
            _kernels.fill_polygon(grid.data, np.ascontiguousarray(gx), np.ascontiguousarray(gy),
                                  np.uint8(FREE_SPACE))
            bounds = bounds.expand_points(fp[:, 0], fp[:, 1])
        return bounds

    def update_costs(self, master: Costmap2D, window: CellWindow) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_costs`."""
        if not self.enabled or self.grid is None:
            return
        if self.config.combination_method == 1:
            update_with_max(master, self.grid.data, window)
        else:
            update_with_overwrite(master, self.grid.data, window)

    def reset(self) -> None:
        """Forget every mark and observation."""
        if self.grid is not None:
            self.grid.reset()
        self.clear_observations()
        # ROS' reset() re-activates the layer: the buffers' clocks restart
        for k in self._last_updated:
            self._last_updated[k] = None

    def clear_outside(self, x_m: float, y_m: float, reset_distance: float) -> None:
        """ClearCostmapRecovery: reset the cells outside the axis-aligned square of side
        ``reset_distance`` centred on (x, y) (world frame).  The latest observations are
        kept (as costmap_2d's buffers): the next update marks what the sensors see now.

        Parameters
        ----------
        x_m, y_m : float
            Centre of the square, world metres.
        reset_distance : float
            Side of the square, m.
        """
        if self.grid is None:
            return
        h = reset_distance / 2.0
        keep = self.grid.world_bounds_to_cells(Bounds(x_m - h, y_m - h, x_m + h, y_m + h))
        saved = self.grid.data[keep[1]:keep[3], keep[0]:keep[2]].copy()
        self.grid.reset()
        self.grid.data[keep[1]:keep[3], keep[0]:keep[2]] = saved

    @staticmethod
    def cell_raytrace_range(raytrace_range: float, resolution_m: float) -> int:
        """costmap_2d cellDistance(``raytrace_range``): ceil(range / ``resolution_m``) cells."""
        return int(max(0.0, math.ceil(raytrace_range / resolution_m - 1e-9)))
