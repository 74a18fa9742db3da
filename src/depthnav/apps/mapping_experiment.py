"""The thesis' mapping experiment (ch. 6.4) in the simulator: laser vs converted depth scan,
with and without loop closure, against the true map.

The ReMeDi robot drives a little more than one lap (so the loop closes) of a corridor loop
around the core of a small building (18 x 13 m, 1.8 m corridors, door niches, pillars and
boxes so that the walls are not featureless), steered by pure pursuit on its true pose.  It
records the laser (URG-04LX: 4 m, 240 deg), the converted depth scan (the thesis' /scan2:
tilted camera, 5 m, 81 deg) and the wheel odometry.  The SLAM (:func:`run_slam`) then runs
four ways - laser / depth scan x loop closure on / off - plus the odometry alone as a baseline,
and each map is built from its scans at the estimated poses.  The depth scan's bins that saw
only the floor report NaN (``ScanConfig.floor_only = "nan"``) and carry their free range
(:meth:`DepthToScan.free_ranges`): the map clears them up to the floor the camera saw.

Measures (per way, mean over seeds):

* ``recall`` - share of the *observable* true occupied cells (the rasterised scene at the
  laser's height, restricted to the cells a noise-free laser at the true poses hits, within one
  cell) with an estimated occupied cell within one cell (Chebyshev distance 1);
* ``precision`` - share of the estimated occupied cells with a true occupied cell within one
  cell;
* ``ape`` - rmse of the trajectory's position error (m) after a rigid Umeyama alignment
  (evo ``-a``), a pose per scan against the true pose.

Every estimate starts at the true start pose (the odometry is anchored there); the estimated
poses are then moved by the same rigid alignment as the APE before the map is built, so the map
is compared in the simulator's world frame and a global rotation from the first metres does not
count against every wall, but the map's bends (drift within the run) do.  Poses are the base's
``(x_m, y_m, yaw_rad)`` in the world frame (REP 105 ``map``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from depthnav.apps.localization_experiment import _pursuit, _scaled_camera_config
from depthnav.core.errors import ConfigError, InputError
from depthnav.core.grid import OccupancyGrid
from depthnav.geometry.se2 import compose, wrap_angle
from depthnav.geometry.trajectory_metrics import ape, umeyama
from depthnav.io.atomic import check_writable
from depthnav.mapping.occupancy import OccupancyConfig, ScanSource, map_from_poses
from depthnav.mapping.slam import ScanLog, SlamConfig, run_slam
from depthnav.perception.scan import DepthToScan, ScanConfig
from depthnav.sim import DepthCamera, Laser, LaserConfig, RobotSim, rasterize_scene, robot_preset
from depthnav.sim.map_scene import scene_from_grid

__all__ = ["SCAN_BUFFER_SIZE", "WAYS", "MappingExperimentRun", "WayResult", "building_grid",
           "building_waypoints", "experiment_slam_config", "format_mapping_table",
           "map_agreement", "run_mapping_experiment", "summarize_mapping"]

RES_M = 0.05
#: (label, scan source, loop closing); None: no SLAM, the laser mapped at the odometry poses
#: ("odometry") or a sensor mapped at the true poses (the ceiling its field of view allows)
WAYS: tuple[tuple[str, str, bool | None], ...] = (
    ("laser@truth", "laser", None),
    ("depth@truth", "depth", None),
    ("odometry", "laser", None),
    ("laser", "laser", False),
    ("laser+loop", "laser", True),
    ("depth", "depth", False),
    ("depth+loop", "depth", True),
)


def building_grid(width_m: float = 18.0, height_m: float = 13.0) -> OccupancyGrid:
    """The experiment's building: outer walls, a hollow core leaving 1.8 m corridors, door
    niches into the core, pillars and boxes on the outer walls (5 cm, origin (0, 0)).

    ``width_m`` x ``height_m``: the outer size, m (at least 8 x 7 m, else ConfigError)."""
    if width_m < 8.0 or height_m < 7.0:
        raise ConfigError(f"building must be >= 8 x 7 m, got {width_m:g} x {height_m:g}")
    w, h = int(round(width_m / RES_M)), int(round(height_m / RES_M))
    occ = np.zeros((h, w), dtype=bool)

    def box(x0: float, y0: float, x1: float, y1: float, value: bool = True) -> None:
        occ[int(round(y0 / RES_M)):int(round(y1 / RES_M)),
            int(round(x0 / RES_M)):int(round(x1 / RES_M))] = value

    t, c = 0.15, 2.0  # wall thickness, corridor width + wall
    W, H = width_m, height_m
    box(0, 0, W, t)
    box(0, H - t, W, H)
    box(0, 0, t, H)
    box(W - t, 0, W, H)
    box(c, c, W - c, H - c)
    box(c + t, c + t, W - c - t, H - c - t, False)
    # door niches (0.9 m wide, 0.45 m deep) at irregular places along the core
    for f in (0.18, 0.47, 0.8):
        x = c + f * (W - 2 * c)
        box(x, c, x + 0.9, c + t, False)
        box(x - 0.1, c + t, x, c + 0.6)
        box(x + 0.9, c + t, x + 1.0, c + 0.6)
    for f in (0.3, 0.66):
        x = c + f * (W - 2 * c)
        box(x, H - c - t, x + 0.9, H - c, False)
        box(x - 0.1, H - c - 0.6, x, H - c - t)
        box(x + 0.9, H - c - 0.6, x + 1.0, H - c - t)
    y = c + 0.4 * (H - 2 * c)
    box(c, y, c + t, y + 0.9, False)
    box(c + t, y - 0.1, c + 0.6, y)
    box(c + t, y + 0.9, c + 0.6, y + 1.0)
    # pillars and boxes against the outer walls
    for fx, top in ((0.35, False), (0.7, False), (0.2, True), (0.55, True), (0.85, True)):
        x = fx * W
        yy = H - t - 0.3 if top else t
        box(x, yy, x + 0.3, yy + 0.3)
    for fy, right in ((0.45, False), (0.3, True), (0.75, True)):
        yy = fy * H
        x = W - t - 0.3 if right else t
        box(x, yy, x + 0.3, yy + 0.3)
    box(t, t, t + 0.45, t + 0.45)
    box(W - t - 0.75, H - t - 0.75, W - t, H - t)
    return OccupancyGrid.from_occupied_mask(occ, RES_M, (0.0, 0.0, 0.0))


def building_waypoints(width_m: float = 18.0, height_m: float = 13.0) -> NDArray[np.float64]:
    """The corridor centre line (counter-clockwise, closed), (K, 2) metres, of the
    ``width_m`` x ``height_m`` building (:func:`building_grid`): 1 m in from the walls."""
    a, bx, by = 1.0, width_m - 1.0, height_m - 1.0
    return np.array([[a, a], [bx, a], [bx, by], [a, by], [a, a]])


#: keyframes in the running scan-matching map per sensor: the laser's 4 m scans match
#: against 20 keyframes (10 m of corridor, so that a door niche or a pillar is usually in it;
#: 3 + 3 seeds: 92.1 -> 93.9 % matched, APE 0.054 -> 0.047 m), the depth scan keeps
#: slam_toolbox's 10 (20 made it worse: 40.9 -> 37.0 % on seeds 0-2)
SCAN_BUFFER_SIZE = {"laser": 20, "depth": 10}


def experiment_slam_config(sensor_range_m: float, do_loop_closing: bool,
                           scan_buffer_size: int = 10) -> SlamConfig:
    """The SLAM parameters of the experiment: defaults with the sensor's range
    (``sensor_range_m``, m), loop closing on or off (``do_loop_closing``) and the small
    motion penalty (0.01) that keeps a short-range scan from drifting along corridors (see
    docs/mapping.md, simulated runs); loop search within 3 m; ``scan_buffer_size`` keyframes
    in the running map (:data:`SCAN_BUFFER_SIZE`)."""
    return replace(SlamConfig(), max_laser_range=sensor_range_m,
                   distance_variance_penalty=0.01, angle_variance_penalty=0.01,
                   loop_search_maximum_distance=3.0, do_loop_closing=do_loop_closing,
                   scan_buffer_size=scan_buffer_size)


@dataclass(frozen=True)
class SensorLog:
    """Recorded scans of one sensor with the true and odometry base poses at their stamps."""

    stamps_s: NDArray[np.float64]
    ranges: NDArray[np.float32]
    angles_rad: NDArray[np.float64]
    range_min: float
    range_max: float
    base_to_sensor: tuple[float, float, float]
    true_poses: NDArray[np.float64]
    odom_poses: NDArray[np.float64]
    free_ranges: NDArray[np.float32] | None = None


@dataclass(frozen=True)
class WayResult:
    """One way of mapping one drive: map agreement and trajectory error."""

    way: str
    recall: float
    precision: float
    ape_rmse_m: float
    ape_max_m: float
    loop_closures: int
    grid: OccupancyGrid
    poses: NDArray[np.float64]


@dataclass
class MappingExperimentRun:
    """One drive (seed) and its ways."""

    seed: int
    distance_m: float
    true_grid: OccupancyGrid
    observable: NDArray[np.bool_]
    true_path: NDArray[np.float64]
    ways: dict[str, WayResult] = field(default_factory=dict)


def _cells_of(grid: OccupancyGrid, x: NDArray, y: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Cell indices of world points in ``grid`` and the mask of those inside it."""
    res = grid.resolution_m
    ix = np.floor((np.asarray(x) - grid.origin[0]) / res).astype(np.int64)
    iy = np.floor((np.asarray(y) - grid.origin[1]) / res).astype(np.int64)
    h, w = np.asarray(grid.data).shape
    ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    return ix, iy, ok


def _dilate(mask: NDArray[np.bool_], cells: int) -> NDArray[np.bool_]:
    """Chebyshev dilation by ``cells`` (a (2c+1)^2 square)."""
    out = mask.copy()
    h, w = mask.shape
    for dy in range(-cells, cells + 1):
        for dx in range(-cells, cells + 1):
            if dx == 0 and dy == 0:
                continue
            src = mask[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)]
            out[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)] |= src
    return out


def _centres(grid: OccupancyGrid, mask: NDArray[np.bool_]) -> tuple[NDArray, NDArray]:
    iy, ix = np.nonzero(mask)
    res = grid.resolution_m
    return (grid.origin[0] + (ix + 0.5) * res, grid.origin[1] + (iy + 0.5) * res)


def map_agreement(truth: OccupancyGrid, estimate: OccupancyGrid, *,
                  truth_cells: NDArray[np.bool_] | None = None, tolerance_cells: int = 1,
                  occupied_min: int = 65) -> tuple[float, float]:
    """``(recall, precision)`` of an estimated map against the true one (both unrotated
    grids of the same resolution, compared in the world frame).

    ``estimate``: the map under test; a cell is occupied at a value >= ``occupied_min``
    (0-100 scale) in either grid.  recall: share of the true occupied cells (or of
    ``truth_cells``, a mask over ``truth``) with an estimated occupied cell within
    ``tolerance_cells`` (Chebyshev); precision: share of the estimated occupied cells with a
    true occupied cell within that distance.  NaN when a side has no occupied cell.
    """
    if not math.isclose(truth.resolution_m, estimate.resolution_m, rel_tol=1e-9):
        raise InputError(f"resolutions differ: {truth.resolution_m} vs {estimate.resolution_m}")
    if truth.origin[2] != 0.0 or estimate.origin[2] != 0.0:
        raise InputError("map_agreement needs unrotated grids (origin yaw 0)")
    t_occ = np.asarray(truth.data) >= occupied_min
    e_occ = np.asarray(estimate.data) >= occupied_min
    wanted = t_occ if truth_cells is None else (t_occ & truth_cells)
    # recall: true cells -> estimate grid, looked up in the dilated estimate
    x, y = _centres(truth, wanted)
    ix, iy, ok = _cells_of(estimate, x, y)
    e_dil = _dilate(e_occ, tolerance_cells)
    hit = np.zeros(len(x), bool)
    hit[ok] = e_dil[iy[ok], ix[ok]]
    recall = float(hit.mean()) if len(x) else math.nan
    x, y = _centres(estimate, e_occ)
    ix, iy, ok = _cells_of(truth, x, y)
    t_dil = _dilate(t_occ, tolerance_cells)
    good = np.zeros(len(x), bool)
    good[ok] = t_dil[iy[ok], ix[ok]]
    precision = float(good.mean()) if len(x) else math.nan
    return recall, precision


def drive_building(seed: int = 0, *, laps: float = 1.15, speed_mps: float = 0.45,
                   width_m: float = 18.0, height_m: float = 13.0, physics_hz: float = 50.0,
                   laser_rate_hz: float = 10.0, depth_rate_hz: float = 5.0,
                   camera_scale: int = 4, sensors: Sequence[str] = ("laser", "depth"),
                   progress: Callable[[float], None] | None = None
                   ) -> tuple[dict[str, SensorLog], Any, NDArray[np.bool_], float, NDArray]:
    """Drive ``laps`` of the building; the sensor logs, the scene, the observable true cells
    (a mask over the scene's rasterised map), the distance driven and the true path."""
    if not (0.1 <= laps <= 10):
        raise ConfigError(f"laps must be in [0.1, 10], got {laps}")
    grid = building_grid(width_m, height_m)
    scene = scene_from_grid(grid, wall_height_m=2.0, name="mapping_building")
    spec = robot_preset("remedi")
    assert spec.laser is not None
    path = building_waypoints(width_m, height_m)
    start = (1.0, 1.0, 0.0)
    sim = RobotSim(spec, scene, start, seed=seed)
    rng = np.random.default_rng(seed + 7)
    laser = Laser(scene, LaserConfig())
    lc = laser.config
    true_map = rasterize_scene(scene, RES_M, spec.laser.z_m, spec.laser.z_m)
    seen = np.zeros(np.asarray(true_map.data).shape, bool)
    cam = conv = None
    if "depth" in sensors:
        cc = _scaled_camera_config(camera_scale)
        cam = DepthCamera(scene, cc)
        conv = DepthToScan(cc.camera, ScanConfig(range_min_m=0.45, range_max_m=5.0,
                                                 obstacle_height_max_m=spec.height_m),
                           spec.camera.mount)
    rec: dict[str, dict[str, list]] = {s: {"t": [], "r": [], "p": [], "o": [], "f": []}
                                       for s in sensors}
    dt = 1.0 / physics_hz
    lap_len = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    total = laps * lap_len
    seg, dist, k = 0, 0.0, 0
    every_l = max(1, int(round(physics_hz / laser_rate_hz)))
    every_d = max(1, int(round(physics_hz / depth_rate_hz)))
    prev = np.array(sim.pose)
    trail = [prev.copy()]
    max_steps = int(total / (0.3 * speed_mps) * physics_hz)
    angles2: NDArray[np.float64] | None = None
    r2min = r2max = 0.0
    while dist < total and k < max_steps:
        v, w, seg = _pursuit(sim.pose, path, seg, speed_mps)
        r = sim.step(v, w, dt)
        k += 1
        cur = np.array(r.pose)
        dist += float(np.hypot(*(cur[:2] - prev[:2])))
        prev = cur
        odom = compose(np.asarray(start), np.asarray(r.odom_pose))
        if k % every_l == 0:
            lx, ly, lz, lyaw = sim.laser_pose()
            hits = laser.hits(lx, ly, lz, lyaw)
            if "laser" in rec:
                s = laser.scan_from_hits(hits, noise=True, rng=rng)
                _append(rec["laser"], r.t_s, s.ranges, cur, odom)
            dh = hits.t.astype(np.float64)
            ok = np.isfinite(dh) & (dh <= lc.range_max_m)
            a = lc.angles()[ok] + lyaw
            ix, iy, inside = _cells_of(true_map, lx + dh[ok] * np.cos(a),
                                       ly + dh[ok] * np.sin(a))
            seen[iy[inside], ix[inside]] = True
            trail.append(cur)
        if cam is not None and conv is not None and k % every_d == 0:
            cx, cy, cyaw = spec.camera.world_pose(r.pose)
            depth = cam.render(spec.camera.mount, cx, cy, cyaw, noise=True, rng=rng)
            s2, free2 = conv.convert_with_free_range(depth)
            if angles2 is None:
                angles2, r2min, r2max = s2.angles(), float(s2.range_min), float(s2.range_max)
            _append(rec["depth"], r.t_s, s2.ranges, cur, odom)
            rec["depth"]["f"].append(free2)
        if progress is not None and k % 50 == 0:
            progress(min(dist / total, 1.0))
    observable = _dilate(seen, 1)
    logs: dict[str, SensorLog] = {}
    for name, d in rec.items():
        if not d["t"]:
            raise InputError(f"no {name} scan was recorded (drive too short)")
        if name == "laser":
            ang, lo, hi = lc.angles(), lc.range_min_m, lc.range_max_m
            mount = (spec.laser.x_m, spec.laser.y_m, spec.laser.yaw_rad)
        else:
            assert angles2 is not None
            ang, lo, hi = angles2, r2min, r2max
            mount = (spec.camera.x_m, spec.camera.y_m, spec.camera.yaw_rad)
        ranges = np.vstack(d["r"]).astype(np.float32)
        # the depth scan: +inf only where the camera saw the band free out to range_max;
        # bins that saw only the floor are NaN with their free range (the floor they saw)
        free = np.vstack(d["f"]).astype(np.float32) if d["f"] else None
        logs[name] = SensorLog(np.asarray(d["t"]), ranges, ang,
                               lo, hi, mount, np.vstack(d["p"]), np.vstack(d["o"]), free)
    return logs, true_map, observable, dist, np.vstack(trail)


def _append(d: dict[str, list], t: float, ranges: NDArray, pose: NDArray, odom: NDArray) -> None:
    d["t"].append(t)
    d["r"].append(np.asarray(ranges, np.float32))
    d["p"].append(pose)
    d["o"].append(odom)


def align_poses(poses: NDArray[np.float64], truth: NDArray[np.float64]) -> NDArray[np.float64]:
    """``poses (N, 3)`` moved by the rigid motion that best fits their positions onto
    ``truth``'s (Umeyama, as evo ``-a``); headings turned by the same angle."""
    r, t, _ = umeyama(poses[:, :2], truth[:, :2])
    d_yaw = math.atan2(r[1, 0], r[0, 0])
    xy = poses[:, :2] @ r.T + t
    return np.column_stack([xy, wrap_angle(poses[:, 2] + d_yaw)])


def evaluate_way(way: str, log: SensorLog, loop: bool | None, true_map: OccupancyGrid,
                 observable: NDArray[np.bool_], scan_buffer_size: int = 10) -> WayResult:
    """Map ``log`` one way (SLAM with / without loop closure, or the odometry poses) and
    compare the map and the trajectory with the truth."""
    if loop is None:
        poses = log.true_poses if way.endswith("@truth") else log.odom_poses
        closures = 0
    else:
        cfg = experiment_slam_config(log.range_max, loop, scan_buffer_size)
        res = run_slam(ScanLog(log.stamps_s, log.ranges, log.angles_rad, log.range_min,
                               log.range_max, log.odom_poses, log.base_to_sensor), cfg)
        poses, closures = res.poses, res.loop_closures
    poses = align_poses(poses, log.true_poses)
    occ = OccupancyConfig(resolution=RES_M, max_laser_range=log.range_max)
    sensor = compose(poses, np.asarray(log.base_to_sensor)[None, :])
    grid = map_from_poses(occ, [ScanSource(sensor, log.ranges, log.angles_rad, log.range_min,
                                           log.range_max, free_ranges=log.free_ranges)])
    recall, precision = map_agreement(true_map, grid, truth_cells=observable)
    z = np.zeros((len(poses), 1))
    stats = ape(log.stamps_s, np.hstack([poses[:, :2], z]), log.stamps_s,
                np.hstack([log.true_poses[:, :2], z]))  # already aligned
    return WayResult(way, recall, precision, float(stats.rmse), float(stats.max), closures,
                     grid, poses)


def run_mapping_experiment(seed: int = 0, *, ways: Sequence[str] | None = None,
                           laps: float = 1.15, width_m: float = 18.0, height_m: float = 13.0,
                           progress: Callable[[str], None] | None = None,
                           **drive_kw: Any) -> MappingExperimentRun:
    """One drive of the building and every requested way of mapping it.

    Parameters
    ----------
    seed : int
        Seed of the drive's simulator noise.
    ways : sequence of str, optional
        Ways of mapping, names of :data:`WAYS`; None: all of them.
    laps : float
        Laps of the corridor loop to drive.
    width_m, height_m : float
        The building's outer size, m (:func:`building_grid`).
    progress : callable, optional
        Called with the name of each way before it is evaluated.
    **drive_kw
        Passed on to :func:`drive_building`.

    Raises
    ------
    ConfigError
        An unknown way.
    """
    known = [w[0] for w in WAYS]
    chosen = known if ways is None else list(ways)
    bad = [w for w in chosen if w not in known]
    if bad:
        raise ConfigError(f"unknown way(s) {bad}; choose from {', '.join(known)}")
    spec = {w[0]: (w[1], w[2]) for w in WAYS}
    sensors = sorted({spec[w][0] for w in chosen})
    logs, true_map, observable, dist, trail = drive_building(
        seed, laps=laps, width_m=width_m, height_m=height_m, sensors=sensors, **drive_kw)
    run = MappingExperimentRun(seed, dist, true_map, observable, trail)
    for w in chosen:
        src, loop = spec[w]
        if progress is not None:
            progress(w)
        run.ways[w] = evaluate_way(w, logs[src], loop, true_map, observable,
                                   SCAN_BUFFER_SIZE[src])
    return run


def summarize_mapping(runs: Sequence[MappingExperimentRun]) -> list[dict[str, Any]]:
    """Rows per way: mean recall / precision / APE rmse, worst APE max, loop closures."""
    rows = []
    for w, _, _ in WAYS:
        rs = [r.ways[w] for r in runs if w in r.ways]
        if not rs:
            continue
        rows.append({
            "way": w, "runs": len(rs),
            "recall": float(np.mean([x.recall for x in rs])),
            "precision": float(np.mean([x.precision for x in rs])),
            "ape_rmse_m": float(np.mean([x.ape_rmse_m for x in rs])),
            "ape_max_m": float(np.max([x.ape_max_m for x in rs])),
            "loops": float(np.mean([x.loop_closures for x in rs])),
        })
    return rows


def format_mapping_table(rows: Sequence[dict[str, Any]]) -> str:
    """A plain-text table of :func:`summarize_mapping` rows, one line per way of mapping
    (matched and precision in %, APE in m, loop closures per run)."""
    lines = [f"{'way':11s} {'runs':>4s} {'matched %':>9s} {'precision %':>11s} "
             f"{'APE rmse m':>10s} {'APE max m':>9s} {'loops':>5s}"]
    for r in rows:
        lines.append(f"{r['way']:11s} {r['runs']:4d} {100 * r['recall']:9.1f} "
                     f"{100 * r['precision']:11.1f} {r['ape_rmse_m']:10.3f} "
                     f"{r['ape_max_m']:9.3f} {r['loops']:5.1f}")
    return "\n".join(lines)


def run_cli(args: Any) -> int:
    """``depthnav experiment mapping`` (called from the experiment command)."""
    import sys

    if args.plot:
        check_writable(args.plot, force=getattr(args, "force", False))
    show = not getattr(args, "quiet", False) and sys.stderr.isatty()
    runs = []
    for seed in range(args.seeds):

        def progress(way: str, seed: int = seed) -> None:
            if show:
                print(f"  seed {seed}: mapping {way}", file=sys.stderr)

        runs.append(run_mapping_experiment(seed, progress=progress))
    print(f"experiment mapping: ReMeDi, {runs[0].distance_m:.0f} m (1.15 laps) of the "
          f"corridor loop of an 18 x 13 m building, {args.seeds} seed(s); laser 4 m / 240 deg,"
          " depth scan 5 m; maps at 5 cm against the scene, APE after rigid alignment")
    print(format_mapping_table(summarize_mapping(runs)))
    if args.plot:
        from depthnav.viz.mapping import plot_mapping_experiment

        plot_mapping_experiment(runs[0], args.plot)
        print(f"wrote {args.plot}")
    return 0
