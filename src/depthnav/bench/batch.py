"""``depthnav bench batch``: batch throughput on 1 vs 2 (or more) Dask workers.

Simulator-made bags (ReMeDi driving in ``table_room``, Kinect v1 640 x 480 at 30 Hz) are
written first; then, for each worker count, a local cluster on 127.0.0.1 runs ``depthnav
batch TASK`` over them twice: a cold pass (numba compiles its kernels in every new worker
process) and a warm pass, whose figures are reported.  A serial pass in this process gives
the task's own time, so the engine's overhead per task is what the cluster adds.

Reported: frames/s, s per task (on its worker) and overhead per task, the I/O each worker
streams (input + output bytes per second of task time), and a projection to a cluster:
tasks are independent, so throughput grows with the workers until the shared storage is
the limit: ``workers x per-worker MB/s`` is the rate the storage must sustain.
Figures only, never asserts.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["add_arguments", "make_sim_bags", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--bags", type=int, default=20, help="number of bags (20)")
    p.add_argument("--seconds", type=float, default=0.34,
                   help="simulated drive per bag, s (0.34: 11 frames at 30 Hz)")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                   help="worker counts to time (1 2)")
    p.add_argument("--task", choices=("scan", "calibrate"), default="scan",
                   help="batch task (scan)")
    p.add_argument("--long-seconds", type=float, default=3.0,
                   help="drive of the extra long bag that gives the per-frame cost (3 s)")
    p.add_argument("--workdir", default=None, help="folder for bags and outputs (temp dir)")


def make_sim_bags(folder: Path, n: int, seconds: float) -> tuple[list[Path], Any]:
    """``n`` ROS 1 bags of seeded simulated drives; returns the bags and the camera mount.

    Parameters
    ----------
    folder : Path
        Working folder: the bags go to ``folder/bags/driveNNN.bag`` (the simulator's run
        folders, under ``folder/runs``, are removed once converted).
    n : int
        Number of bags (drive ``i`` is seeded with ``i``).
    seconds : float
        Length of each simulated drive (ReMeDi at 0.2 m/s in ``table_room``), s.

    Returns
    -------
    tuple of (list of Path, SensorMount)
        The bags and the robot's depth camera mount.
    """
    from depthnav.apps.sim_bag import run_folder_to_bag
    from depthnav.sim.recorder import DriveConfig, TeleopScript, record_run
    from depthnav.sim.robots import robot_preset
    from depthnav.sim.scene import load_scene

    robot = robot_preset("remedi")
    scene = load_scene("table_room")
    (folder / "bags").mkdir(parents=True, exist_ok=True)
    bags = []
    for i in range(n):
        run = folder / "runs" / f"run{i:03d}"
        record_run(scene, robot, TeleopScript(((0.2, 0.1 * ((i % 5) - 2), seconds),)), run,
                   DriveConfig(seed=i, laser_rate_hz=5.0), force=True)
        bag = folder / "bags" / f"drive{i:03d}.bag"
        run_folder_to_bag(run, bag, force=True)
        shutil.rmtree(run)
        bags.append(bag)
    return bags, robot.camera.mount


def _options(task: str, mount: Any) -> Any:
    from depthnav.batch.tasks import CalibrateOptions, ScanOptions
    from depthnav.perception.floor_calibration import FloorCalibrationConfig, FloorPrior
    from depthnav.perception.scan import ScanConfig

    if task == "scan":
        return ScanOptions(scan_config=ScanConfig(), mount=mount)
    return CalibrateOptions(prior=FloorPrior.none(), config=FloorCalibrationConfig())


def _pass(task: str, items: list, out: Path, options: Any, engine: Any) -> dict[str, float]:
    from depthnav.batch.engine import run_batch

    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    res = run_batch(task, items, out, options, options_key="bench", engine=engine,
                    progress=False)
    wall = time.perf_counter() - t0
    bad = [o for o in res.outcomes if o.status != "ok"]
    if bad:
        raise RuntimeError(f"{len(bad)} tasks failed: {bad[0].error}")
    frames = sum(int(o.row.get("frames", 0)) for o in res.outcomes)
    task_s = sum(o.duration_s for o in res.outcomes)
    out_bytes = sum(p.stat().st_size for p in out.iterdir() if p.is_file()
                    and not p.name.startswith("."))
    return {"wall_s": wall, "frames": frames, "task_s": task_s, "out_bytes": out_bytes}


def run(args: argparse.Namespace) -> int:
    """Run the batch throughput bench (needs the ``batch`` extra) with the parsed options ``args``
    (those of :func:`add_arguments`); prints the figures.

    Returns
    -------
    int
        The exit status: 0.
    """
    import distributed  # noqa: F401  (extra 'batch'; imported first so its loggers exist)

    from depthnav.batch.engine import Engine, quiet_dask_logs
    from depthnav.batch.inputs import name_items

    if not getattr(args, "verbose", False):
        quiet_dask_logs()

    tmp = Path(args.workdir) if args.workdir else Path(tempfile.mkdtemp(prefix="dn-bench-"))
    load = os.getloadavg()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {load[0]:.1f} (figures taken under that load), "
          f"python {platform.python_version()}")
    try:
        t0 = time.perf_counter()
        bags, mount = make_sim_bags(tmp, args.bags, args.seconds)
        in_bytes = sum(b.stat().st_size for b in bags)
        print(f"{len(bags)} simulated bags, {in_bytes / 1e6:.0f} MB, made in "
              f"{time.perf_counter() - t0:.1f} s; task: {args.task}")
        items = name_items(bags)
        options = _options(args.task, mount)
        with Engine(workers=0) as eng:
            _pass(args.task, items[:2], tmp / "warm", options, eng)  # compile in this process
            ser = _pass(args.task, items, tmp / "out", options, eng)
        n = len(items)
        print(f"\n{'engine':22s} {'start s':>8s} {'wall s':>7s} {'frames/s':>9s} "
              f"{'task s':>7s} {'overhead/task ms':>17s} {'speed-up':>9s}")
        print(f"{'serial (in process)':22s} {0.0:8.2f} {ser['wall_s']:7.2f} "
              f"{ser['frames'] / ser['wall_s']:9.1f} {ser['task_s'] / n:7.3f} {'-':>17s} "
              f"{1.0:9.2f}")
        best: dict[str, float] | None = None
        for w in args.workers:
            t1 = time.perf_counter()
            with Engine(workers=w) as eng:
                start = time.perf_counter() - t1
                _pass(args.task, items, tmp / "cold", options, eng)  # numba compiles
                r = _pass(args.task, items, tmp / "out", options, eng)
                from depthnav.apps.convert import peak_rss_mb

                rss = max(eng.client.run(peak_rss_mb).values())
            # what the cluster adds per task beyond the task's own time on its worker
            overhead = (r["wall_s"] * w - r["task_s"]) / n
            print(f"{f'Dask, {w} worker(s)':22s} {start:8.2f} {r['wall_s']:7.2f} "
                  f"{r['frames'] / r['wall_s']:9.1f} {r['task_s'] / n:7.3f} "
                  f"{overhead * 1e3:17.1f} {ser['wall_s'] / r['wall_s']:9.2f}")
            print(f"{'':22s} peak RSS of a worker after {2 * n} tasks: {rss:.0f} MB")
            if best is None or r["task_s"] < best["task_s"]:
                best = r
        print("(a task's time includes opening its bag (rosbags type store) and building the "
              "projection tables, as the single command does: ~0.6 s, fixed per bag)")
        # the per-frame cost without the fixed per-bag cost: a long bag against a short one
        long_bags, _ = make_sim_bags(tmp / "long", 1, args.long_seconds)
        long_items = name_items(long_bags)
        with Engine(workers=0) as eng:
            lo = _pass(args.task, long_items, tmp / "long_out", options, eng)
            sh = _pass(args.task, items[:1], tmp / "short_out", options, eng)
        frame_s = (lo["task_s"] - sh["task_s"]) / max(lo["frames"] - sh["frames"], 1)
        bytes_frame = long_bags[0].stat().st_size / max(lo["frames"], 1)
        fps_frame = 1.0 / frame_s if frame_s > 0 else float("nan")
        mbps = fps_frame * bytes_frame / 1e6
        print(f"\nper-frame cost (bag of {lo['frames']} vs {sh['frames']} frames): "
              f"{frame_s * 1e3:.2f} ms = {fps_frame:.0f} frames/s per worker, "
              f"{bytes_frame / 1e6:.2f} MB per frame read -> {mbps:.0f} MB/s per worker")
        if best is not None:
            print(f"short bags as measured: {best['frames'] / best['task_s']:.0f} frames/s "
                  f"per worker, {(in_bytes + best['out_bytes']) / best['task_s'] / 1e6:.0f} "
                  "MB/s per worker")
        print("projection (independent tasks: linear in workers until the storage is the "
              "limit):")
        for w in (2, 8, 32, 128):
            print(f"  {w:4d} workers: {w * fps_frame:9.0f} frames/s on long bags, needs "
                  f"{w * mbps / 1e3:7.2f} GB/s from the shared storage")
    finally:
        if not args.workdir:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0
