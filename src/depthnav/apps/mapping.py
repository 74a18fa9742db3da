"""Map a recorded log: bag (or simulator run) -> SLAM -> map, trajectory, picture.

The walk: :func:`depthnav.io.laser_log.read_laser_log` (scans + odometry *pose* + mount) ->
odometry interpolated at the scan stamps -> :func:`depthnav.mapping.slam.run_slam` ->
:func:`depthnav.mapping.occupancy.map_from_poses` over every scan at its optimised pose ->
map_server files, a TUM trajectory (a pose per scan, header stamps) and a picture.
"""

from __future__ import annotations

import logging
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from depthnav.apps.sim_bag import run_folder_to_bag
from depthnav.core.errors import InputError
from depthnav.core.grid import OccupancyGrid
from depthnav.geometry.se2 import compose, wrap_angle
from depthnav.io.atomic import atomic_write_text
from depthnav.io.laser_log import LaserLog, read_laser_log
from depthnav.io.map_server import save_map
from depthnav.io.params import flatten_ros_params, read_yaml_mapping
from depthnav.io.ros.reader import is_bag_path
from depthnav.io.trajectory import Trajectory, format_tum
from depthnav.mapping.occupancy import OccupancyConfig, ScanSource, map_from_poses
from depthnav.mapping.slam import ScanLog, SlamConfig, SlamResult, run_slam

__all__ = ["MappingRun", "interpolate_poses", "map_log", "scan_log_from", "write_outputs"]

log = logging.getLogger(__name__)


def interpolate_poses(stamps_s: NDArray[np.float64], poses: NDArray[np.float64],
                      query_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Planar poses linearly interpolated at ``query_s`` (yaw along the shorter arc);
    held constant beyond the ends.

    ``poses`` (N, 3) ``(x m, y m, yaw rad)`` at increasing ``stamps_s`` (N,) seconds;
    InputError when there is none."""
    t = np.asarray(stamps_s, np.float64)
    p = np.asarray(poses, np.float64).reshape(-1, 3)
    if len(t) == 0:
        raise InputError("no poses to interpolate")
    yaw = np.unwrap(p[:, 2])
    out = np.column_stack([np.interp(query_s, t, p[:, 0]), np.interp(query_s, t, p[:, 1]),
                           np.interp(query_s, t, yaw)])
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def scan_log_from(laser: LaserLog, use_odometry: bool = True) -> ScanLog:
    """The SLAM's input from the ``laser`` log: its scans and, with ``use_odometry`` and
    odometry in the log, the odometry poses interpolated at the scan stamps."""
    odom = None
    if use_odometry and laser.odom_poses is not None and laser.odom_stamps_s is not None:
        odom = interpolate_poses(laser.odom_stamps_s, laser.odom_poses, laser.stamps_s)
    return ScanLog(laser.stamps_s, laser.ranges, laser.angles_rad, laser.range_min,
                   laser.range_max, odom, laser.base_to_sensor)


@dataclass(frozen=True)
class MappingRun:
    """What :func:`map_log` made and how long it took."""

    grid: OccupancyGrid
    slam: SlamResult
    scans: int
    duration_s: float
    read_s: float
    slam_s: float
    map_s: float
    peak_mem_mb: float | None
    odom_source: str

    @property
    def wall_s(self) -> float:
        return self.read_s + self.slam_s + self.map_s

    @property
    def realtime_factor(self) -> float:
        return self.duration_s / self.wall_s if self.wall_s > 0 else float("inf")


def map_log(bag: str | Path, config: SlamConfig, *, scan_topic: str | None = None,
            odom_topic: str | None = None, use_tf: bool = False, no_odometry: bool = False,
            first_scans: int | None = None,
            progress: Callable[[str, int, int], None] | None = None,
            measure_memory: bool = False, free_range_topic: str | None = None) -> MappingRun:
    """Read ``bag``, run the SLAM and build the map of every scan at its optimised pose.

    Parameters
    ----------
    bag : str or Path
        The recorded log (rosbag1, rosbag2 or MCAP).
    config : SlamConfig
        The SLAM parameters; its resolution and laser range also make the map.
    scan_topic, odom_topic : str, optional
        The LaserScan and Odometry topics; None: the bag's only / preferred one.
    use_tf : bool
        Take the odometry from ``/tf`` (``odom -> base_link``) instead of an odometry topic.
    no_odometry : bool
        Map from the scans alone (scan matching only, no odometry prior).
    first_scans : int, optional
        Use only the first that many scans.
    progress : callable, optional
        Called with the stage (``"read"``, ``"slam"``), the items done and the total.
    measure_memory : bool
        Record the peak traced memory (tracemalloc, MB) in the result.
    free_range_topic : str, optional
        LaserScans of per-bin free ranges (``depthnav scan --free-range-topic``), matched to
        the scans by header stamp; the map clears a scan's NaN bins up to them
        (:class:`~depthnav.mapping.occupancy.ScanSource`).
    """
    if measure_memory:
        tracemalloc.start()
    try:
        t0 = time.perf_counter()
        laser = read_laser_log(
            bag, scan_topic=scan_topic, odom_topic=odom_topic, use_tf=use_tf,
            no_odometry=no_odometry,
            progress=None if progress is None else (lambda d, n: progress("read", d, n)))
        if first_scans is not None:
            laser = _head(laser, first_scans)
        scans = scan_log_from(laser, use_odometry=not no_odometry)
        free = (None if free_range_topic is None
                else _free_ranges(bag, free_range_topic, laser))
        t1 = time.perf_counter()
        n = len(scans)
        result = run_slam(scans, config,
                          None if progress is None else (lambda k: progress("slam", k, n)))
        t2 = time.perf_counter()
        occ = OccupancyConfig(resolution=config.resolution,
                              max_laser_range=config.max_laser_range)
        sensor = compose(result.poses, np.asarray(laser.base_to_sensor)[None, :])
        grid = map_from_poses(occ, [ScanSource(sensor, scans.ranges, scans.angles_rad,
                                               scans.range_min, scans.range_max,
                                               free_ranges=free)])
        t3 = time.perf_counter()
        peak = None
        if measure_memory:
            peak = tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        if measure_memory:
            tracemalloc.stop()
    duration = float(scans.stamps_s[-1] - scans.stamps_s[0]) if n > 1 else 0.0
    return MappingRun(grid, result, n, duration, t1 - t0, t2 - t1, t3 - t2, peak,
                      laser.odom_source)


def _free_ranges(bag: str | Path, topic: str, laser: LaserLog) -> NDArray[np.float32]:
    """The free ranges of ``topic`` per scan of ``laser`` (same header stamp, within 1 us;
    NaN for a scan without one); its bins must be the scans'."""
    fr = read_laser_log(bag, scan_topic=topic, no_odometry=True)
    if fr.ranges.shape[1] != laser.ranges.shape[1] or not np.allclose(
            fr.angles_rad, laser.angles_rad, atol=1e-6):
        raise InputError(f"{topic}: its bins ({fr.ranges.shape[1]}) are not the scans' "
                         f"({laser.ranges.shape[1]} on {laser.scan_topic})")
    out = np.full(laser.ranges.shape, np.nan, np.float32)
    k = np.clip(np.searchsorted(fr.stamps_s, laser.stamps_s), 0, len(fr.stamps_s) - 1)
    for cand in (k, np.maximum(k - 1, 0)):
        hit = np.abs(fr.stamps_s[cand] - laser.stamps_s) <= 1e-6
        out[hit] = fr.ranges[cand[hit]]
    if np.isnan(out).all():
        raise InputError(f"{topic}: no message has the stamp of a scan on {laser.scan_topic}")
    return out


def _head(laser: LaserLog, n: int) -> LaserLog:
    from dataclasses import replace

    if n < 1:
        raise InputError(f"first_scans must be >= 1, got {n}")
    return replace(laser, stamps_s=laser.stamps_s[:n], ranges=laser.ranges[:n])


def write_outputs(run: MappingRun, map_yaml: Path, *, trajectory: Path | None = None,
                  picture: Path | None = None, force: bool = False) -> None:
    """Write the map (map_server), the trajectory (TUM, a pose per scan) and the picture.

    ``run``: the :func:`map_log` result; ``map_yaml``: the map's YAML (the image beside it);
    ``trajectory``: the TUM file, None to skip; ``picture``: the map picture (PNG), None to
    skip; ``force``: replace existing files.  Everything is computed before the first file
    is written; each file is written atomically.
    """

    tum_text = None
    if trajectory is not None:
        tum_text = format_tum(Trajectory.from_poses_2d(run.slam.stamps_s, run.slam.poses))
    save_map(run.grid, map_yaml, force=force)
    if tum_text is not None and trajectory is not None:

        atomic_write_text(trajectory, tum_text)
    if picture is not None:
        from depthnav.viz.mapping import plot_slam_map

        plot_slam_map(run.grid, run.slam.poses, picture, keyframes=run.slam.keyframes,
                      title=f"{run.scans} scans, {run.slam.loop_closures} loop closures")


def load_slam_config(path: str | Path | None, no_loop_closing: bool = False) -> SlamConfig:
    """SlamConfig from a slam_toolbox-style YAML (ROS 1 flat or ROS 2 layout; unknown keys
    are logged as warnings naming the file) and the ``--no-loop-closing`` flag."""
    from dataclasses import replace


    cfg = SlamConfig()
    if path:
        flat = flatten_ros_params(read_yaml_mapping(path))
        cfg, unknown = SlamConfig.from_mapping(flat)
        for k in unknown:
            log.warning("%s: parameter %s is not used by depthnav map", path, k)
    if no_loop_closing:
        cfg = replace(cfg, do_loop_closing=False)
    return cfg


def map_input(path: str | Path, config: SlamConfig, **kwargs: Any) -> MappingRun:
    """:func:`map_log` of a bag, or of a simulator run folder (``sim drive`` / ``navigate``
    output, converted to a temporary bag first); ``kwargs`` as :func:`map_log`'s."""
    src = Path(path)
    if src.is_dir() and not is_bag_path(src):
        with tempfile.TemporaryDirectory(prefix=".depthnav-map.") as td:
            bag = Path(td) / "run.bag"
            run_folder_to_bag(src, bag)
            return map_log(bag, config, **kwargs)
    return map_log(src, config, **kwargs)
