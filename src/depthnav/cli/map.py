"""``depthnav map BAG -o map.yaml``: loop-closing 2D SLAM over a recorded log.

Writes the map (map_server layout: trinary PGM + YAML), a picture of it with the trajectory
(``<stem>.png`` beside the YAML, unless ``--no-picture``), and with ``--trajectory`` the
optimised pose of every scan (TUM, stamped with the scans' header times). Parameters come
from a slam_toolbox-style YAML (``--params``; ROS 1 / ROS 2 layouts; unknown keys warn).
"""

from __future__ import annotations

import argparse
import logging
import stat
import sys
from pathlib import Path

from depthnav.core.errors import InputError

__all__ = ["register"]

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav map`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "map",
        help="build an occupancy map and trajectory from a bag (loop-closing 2D SLAM)",
        description=__doc__.split("\n\n", 1)[1],
        epilog="example: depthnav map intel.bag -o intel.yaml --trajectory intel.tum\n"
               "         depthnav map run/ --scan-topic /scan2 -o depth_map.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag", help="ROS 1 .bag, ROS 2 bag folder / .db3 / .mcap, or a "
                                "'depthnav sim drive' run folder")
    p.add_argument("-o", "--output", required=True, metavar="MAP.yaml",
                   help="map YAML to write (the PGM goes beside it)")
    p.add_argument("--trajectory", metavar="EST.tum", help="also write a pose per scan (TUM)")
    p.add_argument("--params", metavar="SLAM.yaml",
                   help="parameters (slam_toolbox names: resolution, max_laser_range, "
                        "minimum_travel_distance, minimum_travel_heading, do_loop_closing, "
                        "loop_search_maximum_distance, ...)")
    p.add_argument("--scan-topic", default=None, help="LaserScan topic (default: the only "
                   "one; /scan2 of a simulator run is the converted depth scan)")
    p.add_argument("--odom-topic", default=None,
                   help="nav_msgs/Odometry topic (default: the only one; its pose is used)")
    odo = p.add_mutually_exclusive_group()
    odo.add_argument("--odom-tf", action="store_true",
                     help="take odometry from /tf (odom -> base_link) instead")
    odo.add_argument("--no-odometry", action="store_true", help="scan matching only")
    p.add_argument("--free-range-topic", default=None, metavar="TOPIC",
                   help="per-bin free ranges of a depth scan (depthnav scan "
                        "--free-range-topic): its NaN bins clear up to them")
    p.add_argument("--no-loop-closing", action="store_true",
                   help="same as do_loop_closing: false")
    p.add_argument("--no-picture", action="store_true", help="do not write <stem>.png")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def check_input(path: Path) -> None:
    """InputError unless ``path`` is a regular file or a folder (never open a FIFO)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise InputError(f"input not found: {path}") from None
    except OSError as err:
        raise InputError(f"cannot read {path}: {err.strerror}") from err
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise InputError(f"{path} is not a regular file or folder")


def _outputs(args: argparse.Namespace) -> list[Path]:
    out = Path(args.output)
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise InputError(f"-o must name a .yaml file (map_server layout), got {out}")
    outs = [out, out.with_suffix(".pgm")]
    if not args.no_picture:
        outs.append(out.with_suffix(".png"))
    if args.trajectory:
        outs.append(Path(args.trajectory))
    if len({o.resolve() for o in outs}) != len(outs):
        raise InputError("the outputs (map YAML, PGM, picture, trajectory) must differ")
    from depthnav.cli._common import check_command_outputs

    check_command_outputs(outs, [args.bag, getattr(args, "params", None)], args.force)
    return outs


def load_config(path: str | None, no_loop_closing: bool):
    """SlamConfig from a slam_toolbox-style YAML (unknown keys warn) and the flags."""
    from depthnav.apps.mapping import load_slam_config

    if path:
        check_input(Path(path))
    return load_slam_config(path, no_loop_closing)


def run(args: argparse.Namespace) -> int:
    from depthnav.apps.mapping import map_input, write_outputs

    src = Path(args.bag)
    if args.no_odometry and args.odom_topic:
        raise InputError("--no-odometry and --odom-topic exclude each other")
    check_input(src)
    outs = _outputs(args)
    cfg = load_config(args.params, args.no_loop_closing)
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=1, unit="scan", file=sys.stderr, dynamic_ncols=True)

    def progress(stage: str, done: int, total: int) -> None:
        if bar is None:
            return
        if bar.desc != stage:
            bar.set_description(stage)
            bar.reset(total=total)
            bar.unit = "msg" if stage == "read" else "scan"
        bar.update(done - bar.n)

    kw = dict(scan_topic=args.scan_topic, odom_topic=args.odom_topic, use_tf=args.odom_tf,
              no_odometry=args.no_odometry, progress=progress,
              free_range_topic=args.free_range_topic)
    try:
        result = map_input(src, cfg, **kw)
    finally:
        if bar is not None:
            bar.close()
    write_outputs(result, outs[0], trajectory=Path(args.trajectory) if args.trajectory else None,
                  picture=None if args.no_picture else outs[0].with_suffix(".png"),
                  force=args.force)
    s = result.slam
    print(f"{result.scans} scans over {result.duration_s:.1f} s (odometry: "
          f"{result.odom_source}): {len(s.keyframes)} keyframes, {s.loop_closures} loop "
          f"closures ({s.loops_rejected} rejected) in {result.wall_s:.1f} s "
          f"({result.realtime_factor:.1f}x real time)")
    g = result.grid
    print(f"map {g.width} x {g.height} cells at {g.resolution_m:g} m -> {outs[0]}"
          + (f"; trajectory -> {args.trajectory}" if args.trajectory else ""))
    return 0
