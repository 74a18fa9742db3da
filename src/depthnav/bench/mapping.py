"""``depthnav bench mapping``: SLAM accuracy and speed on the Freiburg logs.

For every log (``<name>.orig.bag`` + ``<name>.relations`` in ``--data``; aces and intel are
shared in ``../shared/data/slam/freiburg``, the benchmark's others fr079, mit-csail, ... use
the same names), ``depthnav.apps.mapping.map_log`` runs in a fresh Python process pinned to
one thread (so its peak RSS is the log's alone), then Kümmerle's relations metric of the
trajectory (a pose per scan) is computed. Printed: the relations table (mean +- std of the
translational m and rotational deg errors), wall time split into read / SLAM / map, real-time
factor (log duration / wall time) and peak RSS. Figures only, never asserts.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

__all__ = ["add_arguments", "run", "run_one"]

_DEFAULT_DATA = Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "slam" / \
    "freiburg"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--data", default=str(_DEFAULT_DATA.resolve()),
                   help="folder of <log>.orig.bag + <log>.relations (default: ../shared/data/"
                        "slam/freiburg)")
    p.add_argument("--logs", nargs="+", default=["aces", "intel"], help="logs to run")
    p.add_argument("--params", default=None, help="SLAM parameter YAML (slam_toolbox names)")
    p.add_argument("--no-loop-closing", action="store_true")
    p.add_argument("--first-scans", type=int, default=None, help="only the first N scans")
    p.add_argument("--json", default=None, help="also write the figures as JSON here")


def run_one(bag: str, relations: str, params: str | None, no_loop_closing: bool,
            first_scans: int | None) -> dict:
    """Map one log and evaluate it (meant to run in its own process).

    Parameters
    ----------
    bag : str
        The log's ROS 1 bag (``<name>.orig.bag``).
    relations : str
        Its Freiburg ``.relations`` file (the ground-truth relative poses).
    params : str or None
        SLAM parameter YAML (slam_toolbox names); None: the defaults.
    no_loop_closing : bool
        Turn loop closing off.
    first_scans : int or None
        Map only the first this many scans (None: all).

    Returns
    -------
    dict
        JSON-ready figures: scans, the times (s) and real-time factor, keyframes and loop
        closures, the relations errors (``trans_*`` m, ``rot_*`` deg), map cells and the
        peak RSS (MB).
    """
    import resource

    from depthnav.apps.mapping import load_slam_config, map_log
    from depthnav.geometry.trajectory_metrics import relations_error
    from depthnav.io.trajectory import read_relations

    cfg = load_slam_config(params, no_loop_closing)
    r = map_log(bag, cfg, first_scans=first_scans)
    rel = read_relations(relations)
    e = relations_error(r.slam.stamps_s, r.slam.poses, rel.stamp1_s, rel.stamp2_s,
                        rel.poses_2d(), 0.001)
    return {"scans": r.scans, "duration_s": r.duration_s, "read_s": r.read_s,
            "slam_s": r.slam_s, "map_s": r.map_s, "wall_s": r.wall_s,
            "realtime_factor": r.realtime_factor, "keyframes": len(r.slam.keyframes),
            "loop_closures": r.slam.loop_closures, "loops_rejected": r.slam.loops_rejected,
            "relations_used": e.used, "relations_skipped": e.skipped,
            "trans_mean_m": e.trans_mean_m, "trans_std_m": e.trans_std_m,
            "rot_mean_deg": e.rot_mean_deg, "rot_std_deg": e.rot_std_deg,
            "trans2_mean": e.trans2_mean, "rot2_mean": e.rot2_mean,
            "map_cells": int(r.grid.data.size),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def run(args: argparse.Namespace) -> int:
    """Run the SLAM bench (one process per log) with the parsed options ``args`` (those of
    :func:`add_arguments`); prints the figures (and writes them to ``--json`` if given).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When a log's ``.orig.bag`` or ``.relations`` is not in ``--data``.
    """
    from depthnav.core.errors import InputError

    data = Path(args.data)
    jobs = []
    for name in args.logs:
        bag, rel = data / f"{name}.orig.bag", data / f"{name}.relations"
        if not bag.is_file() or not rel.is_file():
            raise InputError(f"log {name}: {bag} or {rel} not found")
        jobs.append((name, bag, rel))
    print(f"depthnav bench mapping on {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores (shared with other work: times are upper bounds), "
          f"python {platform.python_version()}; one thread per log")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    rows = {}
    for name, bag, rel in jobs:
        code = ("import json,sys; from depthnav.bench.mapping import run_one; "
                f"print(json.dumps(run_one({str(bag)!r}, {str(rel)!r}, {args.params!r}, "
                f"{bool(args.no_loop_closing)!r}, {args.first_scans!r})))")
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=False)
        if proc.returncode != 0:
            print(f"{name}: failed: {proc.stderr.strip().splitlines()[-1:]}")
            continue
        rows[name] = json.loads(proc.stdout.strip().splitlines()[-1])
    hdr = (f"{'log':<10} {'scans':>6} {'trans m (mean +- std)':>22} {'rot deg (mean +- std)':>22}"
           f" {'loops':>6} {'wall s':>7} {'read/slam/map s':>16} {'x real':>7} {'peak MB':>8}")
    print(hdr)
    for name, r in rows.items():
        print(f"{name:<10} {r['scans']:>6} {r['trans_mean_m']:>11.4f} +- {r['trans_std_m']:<7.4f}"
              f" {r['rot_mean_deg']:>11.3f} +- {r['rot_std_deg']:<7.3f} {r['loop_closures']:>6}"
              f" {r['wall_s']:>7.1f} {r['read_s']:>5.1f}/{r['slam_s']:>5.1f}/{r['map_s']:>4.1f}"
              f" {r['realtime_factor']:>7.1f} {r['peak_rss_mb']:>8.0f}")
    if args.json:
        from depthnav.io.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(rows, indent=2) + "\n")
    return 0
