"""``depthnav bench scaling``: how cost grows with work, with fitted log-log exponents.

Studies (issue 15, item 3), each timed here and fitted as ``t = a * size^k``:

* conversion vs image size: exact projection, full frame, 320x240 .. 1280x960 (Kinect-like
  intrinsics scaled), beside the limit "read the frame once" measured in the same run;
* conversion vs band height: column projection, 20 .. 480 rows of a 640x480 frame;
* floor calibration vs candidate points: the calibration grid's row/column steps;
* global planners vs map size: Dijkstra (full plan) and A* (8-connected) between far
  corners of a random map with 20 % obstacles, 500^2 .. 4000^2 cells (``--max-map``);
* local costmap update vs sensor count: 1 .. 8 laser scans into one obstacle layer.

A user sees what a bigger camera or map costs before buying it. Wall-clock medians on this
machine (``--repeats``); the exponents hold better across machines than the times. Figures
only: nothing here gates a test.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_arguments", "fit_exponent", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--repeats", type=int, default=15, help="timed calls per point (15)")
    p.add_argument("--max-map", type=int, default=4000,
                   help="largest square map for the planners, cells (4000)")
    p.add_argument("--plot", type=Path, default=None, help="write the log-log plot (PNG)")
    p.add_argument("--only", nargs="+", default=None,
                   choices=("image", "band", "calibration", "planners", "costmap"),
                   help="run only these studies")


def fit_exponent(sizes: np.ndarray, times: np.ndarray) -> float:
    """Least-squares slope of log(time) over log(size): the cost's power of the size.

    Parameters
    ----------
    sizes : numpy.ndarray
        The work sizes (positive, any unit: pixels, rows, cells).
    times : numpy.ndarray
        The time at each size (positive, any unit).

    Returns
    -------
    float
        The exponent ``k`` of ``t = a * size^k``.
    """
    x, y = np.log(np.asarray(sizes, float)), np.log(np.asarray(times, float))
    return float(np.polyfit(x, y, 1)[0])


def _median_ms(fn: Callable[[], object], repeats: int, warmup: int = 2) -> float:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e3)


def _cycling(fn: Callable[[Any], object], frames: list[Any]) -> Callable[[], object]:
    """``fn`` called on the frames in turn (no two calls on the same frame in a row)."""
    state = [0]

    def call() -> object:
        state[0] += 1
        return fn(frames[state[0] % len(frames)])

    return call


def _image_study(repeats: int) -> dict:
    from depthnav.bench.scan import synthetic_frames
    from depthnav.geometry.camera import CameraModel
    from depthnav.geometry.mount import SensorMount
    from depthnav.perception.scan import DepthToScan, ScanConfig

    mount = SensorMount.from_degrees(1.25, 30.0)
    rows = []
    for w in (320, 640, 960, 1280):
        h = w * 3 // 4
        f = 570.3 * w / 640
        cam = CameraModel(w, h, f, f, (w - 1) / 2, (h - 1) / 2)
        frames = synthetic_frames(cam, mount, 8)
        conv = DepthToScan(cam, ScanConfig(obstacle_height_max_m=1.5), mount)
        t = _median_ms(_cycling(conv.convert, frames), repeats)
        read = _median_ms(partial(frames[0].sum, dtype=np.uint64), repeats)
        rows.append((w * h, t, read, f"{w}x{h}"))
    return {"name": "exact conversion vs pixels", "unit": "pixels", "rows": rows,
            "limit": "reading the frame once"}


def _band_study(repeats: int) -> dict:
    from depthnav.bench.scan import synthetic_frames
    from depthnav.geometry.camera import CameraModel
    from depthnav.geometry.mount import SensorMount
    from depthnav.perception.scan import DepthToScan, ScanConfig

    cam = CameraModel.kinect_v1()
    mount = SensorMount.from_degrees(1.25, 30.0)
    frames = synthetic_frames(cam, mount, 8)
    rows = []
    for band in (20, 60, 120, 240, 480):
        conv = DepthToScan(cam, ScanConfig(projection="column", scan_height=band), mount)
        t = _median_ms(_cycling(conv.convert, frames), repeats)
        lo = max(int(cam.cy - band / 2), 0)
        read = _median_ms(partial(frames[0][lo:lo + band].sum, dtype=np.uint64), repeats)
        rows.append((band, t, read, f"{band} rows"))
    return {"name": "column conversion vs band rows", "unit": "rows", "rows": rows,
            "limit": "reading the band once"}


def _calibration_study(repeats: int) -> dict:
    from depthnav.bench.scan import synthetic_frames
    from depthnav.geometry.camera import CameraModel
    from depthnav.geometry.mount import SensorMount
    from depthnav.perception.floor_calibration import (
        FloorCalibrationConfig,
        FloorPrior,
        calibrate_floor,
    )

    cam = CameraModel.kinect_v1()
    mount = SensorMount.from_degrees(1.0, 30.0)
    frame = synthetic_frames(cam, mount, 1)[0]
    prior = FloorPrior.ranges(0.3, 2.0, 0.0, math.radians(60))
    rows = []
    for rs, cs in ((8, 16), (4, 8), (4, 4), (2, 4), (2, 2), (1, 2)):
        cfg = FloorCalibrationConfig(row_step=rs, col_step=cs, work_points=10**7,
                                     ground_max_points=10**7)
        res = calibrate_floor(frame, cam, prior, cfg)
        t = _median_ms(partial(calibrate_floor, frame, cam, prior, cfg), max(3, repeats // 3),
                       warmup=1)
        rows.append((max(res.candidate_count, 1), t, math.nan, f"steps {rs}x{cs}"))
    return {"name": "floor calibration vs candidate points", "unit": "points", "rows": rows}


def _random_map(n: int, seed: int = 0):
    from depthnav.core.grid import OccupancyGrid

    rng = np.random.default_rng(seed)
    # 20 % obstacles in 20-cell blocks, as Nav2's planner benchmark map (100by100_20)
    blocks = rng.random((-(-n // 20), -(-n // 20))) < 0.2
    occ = np.kron(blocks, np.ones((20, 20), bool))[:n, :n]
    occ[:40, :40] = False
    occ[-40:, -40:] = False
    return OccupancyGrid(np.where(occ, 100, 0).astype(np.int8), 0.05)


def _planner_study(repeats: int, max_map: int) -> list[dict]:
    from depthnav.nav.costmap import CostmapConfig, InflationLayerConfig, make_costmap
    from depthnav.nav.planners import GlobalPlannerConfig, make_planner

    square = ((0.28, 0.28), (0.28, -0.28), (-0.28, -0.28), (-0.28, 0.28))
    dij, ast = [], []
    for n in (500, 1000, 2000, 4000):
        if n > max_map:
            break
        grid = _random_map(n)
        lc = make_costmap(CostmapConfig(footprint=square, footprint_padding_m=0.0), grid,
                          inflation=InflationLayerConfig(0.55, 10.0))
        lc.update_map((1.0, 1.0, 0.0))
        cm = lc.costmap
        start = (0.5, 0.5, 0.0)
        goal = (n * 0.05 - 0.5, n * 0.05 - 0.5, 0.0)
        d = make_planner("dijkstra", GlobalPlannerConfig())
        a = make_planner("astar", GlobalPlannerConfig())
        reps = max(3, repeats // (1 if n <= 1000 else 3))
        dij.append((n * n, _median_ms(partial(d.plan, cm, start, goal), reps, 1), math.nan,
                    f"{n}^2"))
        ast.append((n * n, _median_ms(partial(a.plan, cm, start, goal), reps, 1), math.nan,
                    f"{n}^2"))
    return [{"name": "Dijkstra plan vs map cells", "unit": "cells", "rows": dij},
            {"name": "A* (8-connected) vs map cells", "unit": "cells", "rows": ast}]


def _costmap_study(repeats: int) -> dict:
    from depthnav.apps.navigation import build_costmap
    from depthnav.nav.config import load_preset
    from depthnav.sim import Laser, LaserConfig, load_scene, robot_preset

    scene = load_scene("table_room")
    spec = robot_preset("remedi")
    cfg = load_preset("remedi_layers").local_costmap
    laser_src = next(s for s in cfg.sources if s.topic == "scan")
    laser = Laser(scene, LaserConfig())
    assert spec.laser is not None  # ReMeDi carries a laser
    rng = np.random.default_rng(0)
    pose = (0.3, 0.0, 0.1)
    lx, ly, lyaw = spec.laser.world_pose(pose)
    scan = laser.scan(lx, ly, spec.laser.z_m, lyaw, noise=True, rng=rng)
    origin = (lx, ly, spec.laser.z_m, lyaw)
    rows = []
    for k in (1, 2, 4, 8):
        sources = tuple(replace(laser_src, name=f"laser{i}") for i in range(k))
        local = build_costmap(replace(cfg, sources=sources), None, ("scan",))
        target = next(ly for ly in local.obstacle_layers
                      if any(s.name == "laser0" for s in ly.config.observation_sources))
        t_s = [0.0]

        def update(local=local, target=target, k=k, t_s=t_s) -> None:
            t_s[0] += 0.1
            for i in range(k):
                target.add_scan(f"laser{i}", scan, origin, t_s[0])
            local.update_map(pose)

        rows.append((k, _median_ms(update, repeats), math.nan, f"{k} scans"))
    return {"name": "local costmap update vs scans", "unit": "scans", "rows": rows}


def run(args: argparse.Namespace) -> int:
    """Run the scaling studies with the parsed options ``args`` (those of :func:`add_arguments`);
    prints the figures and fitted exponents (and the plot with ``--plot``).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    ConfigError
        When ``--repeats`` is below 3.
    """
    import platform

    from depthnav.core.errors import ConfigError

    if args.repeats < 3:
        raise ConfigError(f"--repeats must be >= 3, got {args.repeats}")
    only = set(args.only or ("image", "band", "calibration", "planners", "costmap"))
    studies: list[dict] = []
    if "image" in only:
        studies.append(_image_study(args.repeats))
    if "band" in only:
        studies.append(_band_study(args.repeats))
    if "calibration" in only:
        studies.append(_calibration_study(args.repeats))
    if "planners" in only:
        studies.extend(_planner_study(args.repeats, args.max_map))
    if "costmap" in only:
        studies.append(_costmap_study(args.repeats))
    print(f"depthnav bench scaling: {platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; wall-clock medians of {args.repeats} calls")
    for s in studies:
        rows = s["rows"]
        sizes = np.array([r[0] for r in rows], float)
        times = np.array([r[1] for r in rows], float)
        k = fit_exponent(sizes, times) if len(rows) >= 2 else math.nan
        print(f"\n{s['name']}: time ~ {s['unit']}^{k:.2f}")
        limit = s.get("limit")
        head = f"  {'size':>14s} {s['unit']:>10s} {'median ms':>10s}"
        print(head + (f" {limit + ' ms':>26s} {'ratio':>6s}" if limit else ""))
        for size, t, ref, label in rows:
            line = f"  {label:>14s} {int(size):>10d} {t:>10.3f}"
            if limit:
                line += f" {ref:>26.3f} {t / ref:>6.1f}"
            print(line)
        s["exponent"] = k
    if args.plot:
        from depthnav.viz.scaling import save_scaling_plot

        save_scaling_plot(args.plot, studies)
        print(f"\nwrote {args.plot}")
    return 0
