"""The thesis' localization experiment (ch. 6.2) in the simulator.

Both robots drive laps of a corridor loop in a building-like map (a 30 x 22 m block of
corridors with doors, niches and pillars so that the laser sees distinct places; the lap is
96 m, two laps ~190 m, the thesis' size), steered along the loop on their true pose (the
thesis drove them by teleoperation).  Every pose source runs at once on the same drive:

* ``odom`` - wheel odometry from the encoder ticks;
* ``madgwick`` - heading from the Madgwick filter on the IMU (orientation only);
* ``ukf`` - robot_localization's UKF fusing the odometry twist and the gyro;
* ``ukf_dn`` - depthnav's planar UKF on the same inputs, estimating the gyro bias and the
  odometry's yaw-rate scale and speed coupling (:mod:`depthnav.localization.planar`);
* ``ukf_acc`` - the same plus the accelerometer's lateral reading (the centripetal
  ``v w``: a bias-free yaw-rate reference on the simulator's level floor);
* ``amcl`` - AMCL with the laser (ReMeDi only; the skid-steer platform has none), the
  thesis' parameters (:meth:`AmclConfig.thesis`);
* ``amcl_dn`` - the same with depthnav's motion noise (:meth:`AmclConfig.depthnav`);
* ``amcl2`` - AMCL (depthnav preset) on the converted depth scan alone.

Per method it records position and heading error against the simulator's true pose at 5 Hz,
and the episodes with a position error above 0.5 m.  Errors are computed directly (no
trajectory alignment): every method starts at the true start pose in the map frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from depthnav.apps.building_loops import (
    BUILDING_LOOPS,
    check_loop_clearance,
    load_building_loop,
)
from depthnav.core.errors import ConfigError
from depthnav.core.grid import OccupancyGrid
from depthnav.geometry.se2 import yaw_from_quaternion
from depthnav.localization.amcl import AmclConfig
from depthnav.localization.madgwick import MadgwickFilter
from depthnav.localization.sim_localizers import (
    AmclLocalizer,
    FusionLocalizer,
    WheelOdometryLocalizer,
)
from depthnav.perception.scan import DepthToScan, ScanConfig
from depthnav.sim import (
    DepthCamera,
    DepthCameraConfig,
    ImuSpec,
    RobotSim,
    imu_preset,
    robot_preset,
)
from depthnav.sim.map_scene import scene_from_grid

__all__ = ["LocalizationRun", "corridor_loop_grid", "format_localization_table",
           "loop_waypoints", "run_localization", "summarize_localization"]

METHODS = ("odom", "madgwick", "ukf", "ukf_dn", "ukf_acc", "amcl", "amcl_dn", "amcl2")
RES_M = 0.05
EPISODE_M = 0.5


def corridor_loop_grid():
    """The experiment's map: a 30 x 22 m block, 2 m corridors around a 26 x 18 m core, door
    niches, pillars and boxes placed irregularly (an OccupancyGrid at 5 cm, origin (0, 0))."""

    w, h = int(30 / RES_M), int(22 / RES_M)
    occ = np.zeros((h, w), dtype=bool)

    def rect(x0: float, y0: float, x1: float, y1: float) -> None:
        occ[int(round(y0 / RES_M)):int(round(y1 / RES_M)),
            int(round(x0 / RES_M)):int(round(x1 / RES_M))] = True

    def clear(x0: float, y0: float, x1: float, y1: float) -> None:
        occ[int(round(y0 / RES_M)):int(round(y1 / RES_M)),
            int(round(x0 / RES_M)):int(round(x1 / RES_M))] = False

    t = 0.15
    rect(0, 0, 30, t)
    rect(0, 22 - t, 30, 22)
    rect(0, 0, t, 22)
    rect(30 - t, 0, 30, 22)
    rect(2, 2, 28, 20)  # the core
    clear(2 + t, 2 + t, 28 - t, 20 - t)  # hollow core: its walls only
    # door niches into the core (0.9 m wide, 0.4 m deep) at irregular places
    for x in (5.0, 9.5, 17.0, 24.5):
        clear(x, 2, x + 0.9, 2 + t)
        rect(x - 0.1, 2 + t, x, 2.6)
        rect(x + 0.9, 2 + t, x + 1.0, 2.6)
    for x in (7.0, 14.0, 21.5):
        clear(x, 20 - t, x + 0.9, 20)
        rect(x - 0.1, 19.4, x, 20 - t)
        rect(x + 0.9, 19.4, x + 1.0, 20 - t)
    for y in (6.0, 13.5):
        clear(2, y, 2 + t, y + 0.9)
        rect(2 + t, y - 0.1, 2.6, y)
        rect(2 + t, y + 0.9, 2.6, y + 1.0)
    clear(28 - t, 10.0, 28, 10.9)
    # pillars and boxes on the outer walls
    for x, y in ((11.0, 0.15), (19.0, 0.15), (4.0, 21.55), (16.5, 21.55), (26.0, 21.55)):
        rect(x, y, x + 0.3, y + 0.3)
    for x, y in ((0.15, 9.0), (0.15, 17.0), (29.55, 5.0), (29.55, 15.5)):
        rect(x, y, x + 0.3, y + 0.3)
    rect(0.15, 0.15, 0.6, 0.6)
    rect(29.1, 21.1, 29.85, 21.85)
    return OccupancyGrid.from_occupied_mask(occ, RES_M, (0.0, 0.0, 0.0))


def loop_waypoints() -> np.ndarray:
    """The corridor centre line (counter-clockwise), (K, 2) metres; 96 m long."""
    return np.array([[1.0, 1.0], [29.0, 1.0], [29.0, 21.0], [1.0, 21.0], [1.0, 1.0]])


WORLDS = ("corridor", *BUILDING_LOOPS)


def _world(world: str, data_dir: str | None, radius_m: float) -> tuple[
        OccupancyGrid, Any, np.ndarray, tuple[float, float, float], int, float]:
    """(AMCL's map, scene, loop, start pose, default laps, pursuit look-ahead m) of
    ``world``; a building loop is checked against the robot's ``radius_m``."""
    if world == "corridor":
        grid = corridor_loop_grid()
        return (grid, scene_from_grid(grid, wall_height_m=2.0, name="corridor_loop"),
                loop_waypoints(), (1.0, 1.0, 0.0), 2, 1.0)
    if world not in BUILDING_LOOPS:
        raise ConfigError(f"unknown world {world!r}; choose from {', '.join(WORLDS)}")
    loop, grid = load_building_loop(world, data_dir)
    check_loop_clearance(grid, loop.waypoints, radius_m, name=f"world {world!r}")
    return (grid, scene_from_grid(grid, wall_height_m=2.0, name=world), loop.waypoints,
            loop.start, loop.laps, 0.6)


@dataclass
class LocalizationRun:
    """One drive: per method, times and (position error m, heading error rad)."""

    robot: str
    seed: int
    t_s: np.ndarray
    errors: dict[str, np.ndarray]  # method -> (T, 2)
    distance_m: float
    jumps: dict[str, int] = field(default_factory=dict)
    collisions: int = 0  # physics steps refused by a footprint contact


def _pursuit(pose: tuple[float, float, float], path: np.ndarray, seg: int,
             v: float, lookahead_m: float = 1.0) -> tuple[float, float, int]:
    """(v, w, segment): pure pursuit on the closed polyline."""
    x, y, th = pose
    k = len(path) - 1
    a, b = path[seg % k], path[seg % k + 1]
    d = b - a
    L = float(np.hypot(*d))
    s = float(np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / L, 0.0, L))
    if L - s < lookahead_m * 0.5:
        seg += 1
        a, b = path[seg % k], path[seg % k + 1]
        d = b - a
        L = float(np.hypot(*d))
        s = float(np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / L, 0.0, L))
    s_t = s + lookahead_m
    if s_t <= L:
        tgt = a + d / L * s_t
    else:
        nb = path[(seg + 1) % k + 1]
        tgt = b + (nb - b) / float(np.hypot(*(nb - b))) * (s_t - L)
    ang = math.atan2(tgt[1] - y, tgt[0] - x)
    err = math.remainder(ang - th, 2 * math.pi)
    w = 2.0 * err
    return v * max(0.2, math.cos(err)), w, seg


def _scaled_camera_config(scale: int):

    base = DepthCameraConfig()
    if scale == 1:
        return base
    c = base.camera
    cam = replace(c, width=c.width // scale, height=c.height // scale, fx=c.fx / scale,
                  fy=c.fy / scale, cx=(c.cx + 0.5) / scale - 0.5,
                  cy=(c.cy + 0.5) / scale - 0.5)
    return replace(base, camera=cam)


def run_localization(robot: str = "remedi", seed: int = 0, laps: int | None = None,
                     methods: Sequence[str] = METHODS, speed_mps: float = 0.4,
                     physics_hz: float = 50.0, camera_scale: int = 4,
                     depth_rate_hz: float = 5.0,
                     progress: Callable[[float], None] | None = None,
                     imu: str | ImuSpec = "adis16448",
                     world: str = "corridor", data_dir: str | None = None,
                     distance_m: float | None = None) -> LocalizationRun:
    """Drive ``laps`` laps with ``robot`` and localize with every method at once.

    Parameters
    ----------
    robot : str
        A robot preset (:func:`~depthnav.sim.robot_preset`).
    seed : int
        Seed of the simulator's noise and of the particle filters.
    laps : int or None
        Laps of the loop (>= 1); None: the world's own (2 for the corridor, about 190 m for
        a building loop).
    methods : sequence of str
        Localizers to run, from :data:`METHODS`; the AMCL ones on the laser need a robot
        with a laser.
    speed_mps : float
        Forward speed of the pure-pursuit drive, m/s.
    physics_hz : float
        Simulator step rate, Hz.
    camera_scale : int
        Divisor of the depth camera's resolution for ``amcl2`` (intrinsics scaled alike).
    depth_rate_hz : float
        Rate of the depth scans ``amcl2`` updates on, Hz.
    progress : callable, optional
        Called with the share of the drive done, 0 to 1.
    imu : str or ImuSpec
        The robot's IMU: a name of :data:`~depthnav.sim.IMU_PRESETS` (``"adis16448"``, the
        default; ``"poor_gyro"``, depthnav's former default) or an :class:`ImuSpec`.
    world : str
        ``"corridor"`` (the built corridor block, :func:`corridor_loop_grid`) or a building
        map of :data:`~depthnav.apps.building_loops.BUILDING_LOOPS` (``"willow"``,
        ``"mit"``): its loop, its map extruded into 2 m walls and the same map for AMCL.
    data_dir : str, optional
        The shared data folder holding the building maps (default: ``../shared/data``).
    distance_m : float, optional
        Stop after this distance (m) instead of ``laps`` laps (short runs).

    Raises
    ------
    ConfigError
        An unknown method or world, ``laps`` < 1, or a building loop closer to a wall than
        the robot's radius.
    """

    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ConfigError(f"unknown method(s) {bad}; choose from {', '.join(METHODS)}")
    spec = robot_preset(robot)
    grid, scene, path, start, world_laps, lookahead_m = _world(world, data_dir, spec.radius_m)
    laps = world_laps if laps is None else laps
    if laps < 1:
        raise ConfigError(f"laps must be >= 1, got {laps}")
    spec = replace(spec, imu=imu_preset(imu) if isinstance(imu, str) else imu)
    sim = RobotSim(spec, scene, start, seed=seed)
    amcl_cfg = AmclConfig.thesis(seed=seed)
    dn_cfg = AmclConfig.depthnav(seed=seed)
    locs: dict[str, Any] = {}
    if "odom" in methods:
        locs["odom"] = WheelOdometryLocalizer(sim, start)
    if "ukf" in methods:
        locs["ukf"] = FusionLocalizer(sim, start, "ukf", tap_steps=False)
    if "ukf_dn" in methods:
        locs["ukf_dn"] = FusionLocalizer(sim, start, tap_steps=False, model="depthnav")
    if "ukf_acc" in methods:
        locs["ukf_acc"] = FusionLocalizer(sim, start, tap_steps=False, model="depthnav",
                                             lateral_acceleration=True)
    if "amcl" in methods and spec.laser is not None:
        locs["amcl"] = AmclLocalizer(sim, start, grid, amcl_cfg, ("scan",), 10.0, seed=seed)
    if "amcl_dn" in methods and spec.laser is not None:
        locs["amcl_dn"] = AmclLocalizer(sim, start, grid, dn_cfg, ("scan",), 10.0,
                                        seed=seed + 1000)
    if "amcl2" in methods:
        a2 = AmclLocalizer(sim, start, grid, dn_cfg, ("scan2",), depth_rate_hz, seed=seed)

        cc = _scaled_camera_config(camera_scale)
        a2._camera = DepthCamera(scene, cc)
        a2._converter = DepthToScan(cc.camera, ScanConfig(
            range_min_m=0.45, range_max_m=5.0, obstacle_height_max_m=spec.height_m),
            spec.camera.mount)
        locs["amcl2"] = a2
    mad = MadgwickFilter() if "madgwick" in methods else None
    dt = 1.0 / physics_hz
    lap_len = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    total = laps * lap_len if distance_m is None else float(distance_m)
    seg, dist, k, n_coll = 0, 0.0, 0, 0
    times: list[float] = []
    errs: dict[str, list[tuple[float, float]]] = {m: [] for m in methods if
                                                  m in locs or m == "madgwick"}
    sample_every = max(1, int(round(physics_hz / 5.0)))
    prev = np.array(sim.pose)
    max_steps = int(total / (0.3 * speed_mps) * physics_hz)
    while dist < total and k < max_steps:
        v, w, seg = _pursuit(sim.pose, path, seg, speed_mps, lookahead_m)
        r = sim.step(v, w, dt)
        k += 1
        n_coll += sim.last_collision is not None
        t = r.t_s
        cur = np.array(r.pose)
        dist += float(np.hypot(*(cur[:2] - prev[:2])))
        prev = cur
        for m in ("ukf", "ukf_dn", "ukf_acc"):
            if m in locs:
                locs[m].imu(t, r.imu.gyro_z, r.imu.acc_y)
        if mad is not None:
            q = mad.update(t, (0.0, 0.0, r.imu.gyro_z), (r.imu.acc_x, r.imu.acc_y, r.imu.acc_z))
        ests = {m: loc.pose(t) for m, loc in locs.items()}
        if k % sample_every == 0:
            times.append(t)
            for m, p in ests.items():
                errs[m].append((math.hypot(p[0] - cur[0], p[1] - cur[1]),
                                abs(math.remainder(p[2] - cur[2], 2 * math.pi))))
            if mad is not None:

                yaw = float(yaw_from_quaternion(q)) + start[2]
                errs["madgwick"].append((math.nan,
                                         abs(math.remainder(yaw - cur[2], 2 * math.pi))))
            if progress is not None:
                progress(min(dist / total, 1.0))
    jumps = {m: len(loc.jumps) for m, loc in locs.items() if hasattr(loc, "jumps")}
    return LocalizationRun(robot, seed, np.array(times),
                           {m: np.array(v).reshape(-1, 2) for m, v in errs.items()}, dist,
                           jumps, n_coll)


def _episodes(e: np.ndarray, threshold: float = EPISODE_M) -> int:
    above = np.nan_to_num(e, nan=0.0) > threshold
    return int(np.sum(above[1:] & ~above[:-1]) + (1 if above.size and above[0] else 0))


def summarize_localization(runs: Sequence[LocalizationRun]) -> list[dict[str, Any]]:
    """Rows per (robot, method): mean / max / final position error, mean / max heading
    error (deg), episodes above 0.5 m per run, jumps flagged per run, over the seeds."""
    rows = []
    keys = sorted({(r.robot, m) for r in runs for m in r.errors},
                  key=lambda k: (k[0], METHODS.index(k[1])))
    for robot, m in keys:
        es = [r.errors[m] for r in runs if r.robot == robot and m in r.errors]
        pos = np.concatenate([e[:, 0] for e in es])
        head = np.degrees(np.concatenate([e[:, 1] for e in es]))
        finals = [e[-1, 0] for e in es]
        rows.append({
            "robot": robot, "method": m, "runs": len(es),
            "pos_mean_m": float(np.nanmean(pos)) if np.isfinite(pos).any() else math.nan,
            "pos_max_m": float(np.nanmax(pos)) if np.isfinite(pos).any() else math.nan,
            "pos_final_m": float(np.nanmean(finals)) if np.isfinite(finals).any() else math.nan,
            "head_mean_deg": float(np.mean(head)), "head_max_deg": float(np.max(head)),
            "episodes_per_run": float(np.mean([_episodes(e[:, 0]) for e in es])),
            "jumps_per_run": float(np.mean([r.jumps.get(m, 0) for r in runs
                                            if r.robot == robot and m in r.errors])),
        })
    return rows


def format_localization_table(rows: Sequence[dict[str, Any]]) -> str:
    """A plain-text table of :func:`summarize_localization` rows, one line per robot and
    method (position errors in m, heading errors in deg; ``-`` where not finite)."""
    head = (f"{'robot':11s} {'method':9s} {'runs':>4s} {'mean m':>7s} {'max m':>7s} "
            f"{'final m':>7s} {'head deg':>8s} {'max deg':>7s} {'>0.5 m':>6s} {'jumps':>5s}")
    lines = [head]
    for r in rows:
        def f(v: float, w: int = 7, d: int = 3) -> str:
            return f"{'-':>{w}s}" if not math.isfinite(v) else f"{v:{w}.{d}f}"
        lines.append(f"{r['robot']:11s} {r['method']:9s} {r['runs']:4d} {f(r['pos_mean_m'])} "
                     f"{f(r['pos_max_m'])} {f(r['pos_final_m'])} {f(r['head_mean_deg'], 8, 2)} "
                     f"{f(r['head_max_deg'], 7, 2)} {f(r['episodes_per_run'], 6, 1)} "
                     f"{f(r['jumps_per_run'], 5, 1)}")
    return "\n".join(lines)


def run_cli(args: Any) -> int:
    """``depthnav experiment localization`` (called from the experiment command)."""
    import sys

    robots = ("remedi", "skid_steer")
    show = not getattr(args, "quiet", False) and sys.stderr.isatty()
    methods: Sequence[str] = METHODS
    if getattr(args, "methods", None):
        methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
        bad = [m for m in methods if m not in METHODS]
        if bad or not methods:
            raise ConfigError(f"--methods: unknown {bad or args.methods!r}; choose from "
                              f"{', '.join(METHODS)}")
    world = getattr(args, "world", None) or "corridor"
    if world not in WORLDS:
        raise ConfigError(f"--world: unknown {world!r}; choose from {', '.join(WORLDS)}")
    runs = []
    for robot in robots:
        for seed in range(args.seeds):
            r = run_localization(robot, seed, laps=None, methods=methods, world=world,
                                 data_dir=getattr(args, "data_dir", None))
            runs.append(r)
            if show:
                print(f"  {robot} seed {seed}: {r.distance_m:.0f} m", file=sys.stderr)
    if world == "corridor":
        print("experiment localization: two laps of a 96 m corridor loop (30 x 22 m block), "
              f"{args.seeds} seed(s) per robot; error against the true pose, 5 Hz samples")
    else:
        loop = BUILDING_LOOPS[world]
        print(f"experiment localization: {loop.laps} laps of a {loop.length_m:.1f} m loop in "
              f"the {world} map ({loop.map_path}), {args.seeds} seed(s) per robot; error "
              "against the true pose, 5 Hz samples")
    print(format_localization_table(summarize_localization(runs)))
    if world != "corridor":
        print("footprint contacts (physics steps refused): " + ", ".join(
            f"{r.robot} seed {r.seed}: {r.collisions}" for r in runs))
    if args.plot:
        from depthnav.viz.localization import plot_localization_errors

        plot_localization_errors(runs, args.plot)
        print(f"wrote {args.plot}")
        if world != "corridor":
            from pathlib import Path

            from depthnav.viz.localization import plot_loop_map

            loop, grid = load_building_loop(world, getattr(args, "data_dir", None))
            out = Path(args.plot)
            out = out.with_name(f"{out.stem}_loop{out.suffix}")
            plot_loop_map(grid, loop.waypoints, out,
                          f"{world}: {loop.map_path} (cropped), {loop.length_m:.1f} m loop")
            print(f"wrote {out}")
    return 0
