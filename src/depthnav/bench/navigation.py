"""``depthnav bench nav``: one DWA cycle, a local costmap update, the navigation loop's speed.

Cases:

* **DWA cycle** with the thesis' parameters (listing C.3: vx_samples 3, vtheta_samples 20,
  sim_time 1.7 s, sim_granularity 0.025) on the 6 x 6 m / 0.05 m rolling local costmap of
  ``table_room`` (laser-plane obstacles, inflation 0.8 m), the robot at 0.2 m/s before the
  table: ``compute_command`` end to end (local plan, three MapGrid wavefronts, sampling,
  rollouts, footprint check, scoring).  Twice: sim_granularity as ROS reads it (metres
  between rollout points: 17 steps at 0.25 m/s) and as seconds (``discretize_by_time``: 68
  steps per rollout).
* **local costmap update** with two scans (the laser's and the converted depth scan),
  obstacle marking / ray-trace clearing and inflation, 6 x 6 m at 0.05 m.
* **navigation loop**: the whole ``experiment table`` run with laser + depth (sensors, depth
  conversion, costmaps, planner, DWA, velocity filter, robot) - simulated time over wall
  time, median over runs.

Prints median and p10 (ms) and records the machine.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numpy as np

__all__ = ["add_arguments", "dwa_fixture", "run", "time_dwa"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--cycles", type=int, default=500, help="DWA cycles timed per case (500)")
    p.add_argument("--updates", type=int, default=200, help="local costmap updates timed (200)")
    p.add_argument("--runs", type=int, default=3, help="navigation loop runs (3)")
    p.add_argument("--seed", type=int, default=0)


def _stats(ts: list[float]) -> tuple[float, float]:
    a = np.asarray(ts) * 1e3
    return float(np.median(a)), float(np.percentile(a, 10))


def dwa_fixture(discretize_by_time: bool = False):
    """(planner, pose, velocity, plan, local costmap) before the table in table_room."""
    from dataclasses import replace

    from depthnav.apps.navigation import build_costmap, laser_plane_map
    from depthnav.nav.config import load_preset
    from depthnav.nav.controllers import DWAPlanner
    from depthnav.sim import Laser, LaserConfig, load_scene, robot_preset

    scene = load_scene("table_room")
    spec = robot_preset("remedi")
    cfg = load_preset("remedi_layers")
    local = build_costmap(cfg.local_costmap, None, ("scan",))
    pose = (0.6, 0.05, 0.1)
    laser = Laser(scene, LaserConfig())
    assert spec.laser is not None  # ReMeDi carries a laser
    lx, ly, lyaw = spec.laser.world_pose(pose)
    scan = laser.scan(lx, ly, spec.laser.z_m, lyaw, noise=False)
    for ly_ in local.obstacle_layers:
        for src in ly_.config.observation_sources:
            ly_.add_scan(src.name, scan, (lx, ly, spec.laser.z_m, lyaw), 0.0)
    local.update_map(pose)
    del laser_plane_map
    s = np.linspace(0.0, 1.0, 81)[:, None]
    a, b = np.array([0.6, 0.05]), np.array([4.0, 0.3])
    xy = a + s * (b - a)
    plan = np.column_stack([xy, np.full(len(xy), math.atan2(*(b - a)[::-1]))])
    dwa_cfg = replace(cfg.local_planner, discretize_by_time=discretize_by_time)
    return DWAPlanner(dwa_cfg), np.array(pose), np.array([0.2, 0.0, 0.05]), plan, local.costmap


def time_dwa(n: int, discretize_by_time: bool = False) -> tuple[list[float], int]:
    """Wall time of ``n`` DWA cycles (after two warm-up cycles) and the rollouts per cycle.

    Parameters
    ----------
    n : int
        Timed cycles.
    discretize_by_time : bool
        Read ``sim_granularity`` as seconds between rollout points instead of metres (as ROS
        does by default).

    Returns
    -------
    tuple of (list of float, int)
        Each cycle's wall time, s, and the number of sampled trajectories per cycle.
    """
    planner, pose, vel, plan, costmap = dwa_fixture(discretize_by_time)
    for _ in range(2):
        r = planner.compute_command(pose, vel, plan, costmap)
    ts = []
    for _ in range(n):
        planner.reset()
        t0 = time.perf_counter()
        r = planner.compute_command(pose, vel, plan, costmap)
        ts.append(time.perf_counter() - t0)
    return ts, len(r.extras.get("samples", ()))


def _time_local_costmap(n: int, seed: int) -> list[float]:
    from dataclasses import replace

    from depthnav.apps.navigation import build_costmap
    from depthnav.apps.navigation.loop import _scaled_camera
    from depthnav.nav.config import load_preset
    from depthnav.perception.scan import DepthToScan, ScanConfig
    from depthnav.sim import (
        DepthCamera,
        DepthCameraConfig,
        Laser,
        LaserConfig,
        load_scene,
        robot_preset,
    )

    scene = load_scene("table_room")
    spec = robot_preset("remedi")
    cfg = load_preset("remedi")  # one obstacle layer, both sources (the thesis' layout)
    local = build_costmap(cfg.local_costmap, None, ("scan", "scan2"))
    laser = Laser(scene, LaserConfig())
    base = DepthCameraConfig()
    cam_model = _scaled_camera(base.camera, 1)
    cam = DepthCamera(scene, replace(base, camera=cam_model))
    conv = DepthToScan(cam_model, ScanConfig(range_min_m=0.45, range_max_m=5.0,
                                             obstacle_height_max_m=spec.height_m),
                       spec.camera.mount)
    rng = np.random.default_rng(seed)
    poses = [(0.2 + 0.01 * i, 0.05 * math.sin(i / 10), 0.1) for i in range(n + 2)]
    feeds = []
    assert spec.laser is not None  # ReMeDi carries a laser
    for p in poses:
        lx, ly, lyaw = spec.laser.world_pose(p)
        scan = laser.scan(lx, ly, spec.laser.z_m, lyaw, noise=True, rng=rng)
        cx, cy, cyaw = spec.camera.world_pose(p)
        depth = cam.render(spec.camera.mount, cx, cy, cyaw, noise=True, rng=rng)
        feeds.append((p, scan, (lx, ly, spec.laser.z_m, lyaw), conv.convert(depth),
                      (cx, cy, spec.camera.mount.height_m, cyaw)))
    ts = []
    for i, (p, s1, p1, s2, p2) in enumerate(feeds):
        t0 = time.perf_counter()
        for ly in local.obstacle_layers:
            ly.add_scan("laser_scan_sensor", s1, p1, float(i))
            ly.add_scan("kinect_scan", s2, p2, float(i))
        local.update_map(p)
        dt = time.perf_counter() - t0
        if i >= 2:
            ts.append(dt)
    return ts


def run(args: argparse.Namespace) -> int:
    """Run the navigation bench with the parsed options ``args`` (those of :func:`add_arguments`);
    prints the figures.

    Returns
    -------
    int
        The exit status: 0.
    """
    import numba

    from depthnav.apps.experiment import EXPERIMENTS
    from depthnav.apps.navigation import NavRunConfig, run_navigation

    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs; python {platform.python_version()}, numpy "
          f"{np.__version__}, numba {numba.__version__}")
    print(f"{'case':58s} {'median ms':>10s} {'p10 ms':>8s}")
    from depthnav.nav.config import load_preset

    preset = load_preset("remedi")
    period_ms = 1e3 / preset.move_base.controller_frequency_hz
    update_ms = 1e3 / preset.local_costmap.update_frequency_hz
    dwa_med = []
    for by_time in (False, True):
        ts, k = time_dwa(args.cycles, by_time)
        med, p10 = _stats(ts)
        dwa_med.append(med)
        label = ("DWA cycle, thesis 3 x 20, 1.7 s, 0.025 " + ("s (68 steps)" if by_time
                                                            else "m (ROS)") + f", {k} rollouts")
        print(f"{label:58s} {med:10.3f} {p10:8.3f}")
    ts = _time_local_costmap(args.updates, args.seed)
    med, p10 = _stats(ts)
    print(f"{'local costmap update, 6 x 6 m, laser + depth scan':58s} {med:10.3f} {p10:8.3f}")
    print(f"share of the limit (the period the robot allows, ReMeDi preset): DWA cycle "
          f"{dwa_med[0] / period_ms:.3f} / {dwa_med[1] / period_ms:.3f} of the "
          f"{period_ms:.0f} ms controller period "
          f"({preset.move_base.controller_frequency_hz:g} Hz); "
          f"costmap update {med / update_ms:.3f} of its {update_ms:.0f} ms period")
    spec = EXPERIMENTS["table"]
    rtf, walls, sims, loop_rtf = [], [], [], []
    for i in range(args.runs):
        r = run_navigation(NavRunConfig(
            goal=spec.goal, scene=spec.scene, start=spec.start, sensors="laser+depth",
            seed=args.seed + i, preset=spec.preset, footprint=spec.footprint,
            time_limit_s=spec.time_limit_s))
        rtf.append(r.real_time_factor)
        loop_rtf.append(r.loop_real_time_factor)
        walls.append(r.wall_time_s)
        sims.append(r.sim_time_s)
    print(f"navigation loop (experiment table, laser+depth, {args.runs} runs): "
          f"{np.median(sims):.1f} s simulated in {np.median(walls):.2f} s wall -> "
          f"{np.median(rtf):.1f}x real time (median; min {min(rtf):.1f}x); the closed loop "
          f"alone (no setup / analysis) {np.median(loop_rtf):.1f}x")
    print("  per call [ms] (last run): " + ", ".join(f"{k} {v:.2f}"
                                                   for k, v in r.timings.items()))
    return 0
