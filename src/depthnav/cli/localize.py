"""``depthnav localize``: run odometry, Madgwick, EKF / UKF or AMCL over a recorded bag and
write the trajectory as a TUM file."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav localize`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "localize",
        help="localize a recorded bag (odom, madgwick, ekf, ukf, amcl) -> TUM trajectory",
        description="Play a ROS 1 / ROS 2 bag (read-only) through a localization filter and "
        "write one pose per filter output as a TUM trajectory (t x y z qx qy qz qw): "
        "odometry poses (odom frame), the Madgwick IMU orientation, robot_localization's "
        "EKF / UKF (world_frame), or AMCL on a map_server map (base_link in map, REP 105). "
        "Odometry, IMU and LaserScan topics are found by type; choose with the flags.",
        epilog="examples:\n"
        "  depthnav localize run.bag --filter ukf --params ukf.yaml -o ukf.tum\n"
        "  depthnav localize run.bag --filter amcl --map map.yaml --initial-pose 1 2 90 "
        "-o amcl.tum\n  depthnav localize run.bag --filter amcl --map map.yaml "
        "--scan-topic /scan2 -o amcl2.tum",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag", metavar="BAG", help=".bag, ROS 2 bag folder, .db3 or .mcap")
    p.add_argument("--filter", required=True, choices=("odom", "madgwick", "ekf", "ukf", "amcl"))
    p.add_argument("--params", metavar="FILE.yaml", type=Path,
                   help="robot_localization / amcl / imu_filter_madgwick parameters "
                   "(ROS 1 or ROS 2 layout)")
    p.add_argument("--node", metavar="NAME", help="node of the parameter file to use")
    p.add_argument("--map", metavar="MAP.yaml", type=Path, help="map_server map (amcl)")
    p.add_argument("--initial-pose", nargs=3, type=float, metavar=("X", "Y", "YAW_DEG"),
                   help="AMCL initial pose in the map frame (m, m, degrees)")
    p.add_argument("--global-localization", action="store_true",
                   help="AMCL: start from particles spread over the free space")
    p.add_argument("--odom-topic", metavar="TOPIC")
    p.add_argument("--imu-topic", metavar="TOPIC")
    p.add_argument("--scan-topic", metavar="TOPIC", action="append", default=[],
                   help="LaserScan topic(s) for AMCL (repeat for several, e.g. /scan and "
                   "/scan2)")
    p.add_argument("--laser-pose", nargs=3, type=float, metavar=("X", "Y", "YAW_DEG"),
                   help="laser pose in base_link when the bag has no tf for it")
    p.add_argument("-o", "--output", required=True, metavar="OUT", type=Path,
                   help="TUM trajectory (.tum / .txt) or a bag (.bag, .mcap, .db3, folder): "
                   "nav_msgs/Odometry, PoseWithCovarianceStamped, tf map -> odom (amcl)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def request_from_args(args: argparse.Namespace, bag: Path) -> Any:
    """The :class:`~depthnav.apps.localize.LocalizeRequest` of the command's options (degrees
    of ``--initial-pose`` / ``--laser-pose`` converted to radians once, here)."""
    from depthnav.apps.localize import LocalizeRequest

    def rad(v: Any) -> tuple[float, float, float] | None:
        return None if v is None else (float(v[0]), float(v[1]), math.radians(float(v[2])))

    return LocalizeRequest(
        bag=bag, filter=args.filter, params=args.params, node=args.node,
        map_yaml=args.map, initial_pose=rad(args.initial_pose),
        global_localization=args.global_localization, odom_topic=args.odom_topic,
        imu_topic=args.imu_topic, scan_topics=tuple(args.scan_topic),
        laser_pose=rad(args.laser_pose))


def run(args: argparse.Namespace) -> int:
    """Run the estimator of the parsed options ``args`` (odometry, Madgwick, EKF / UKF or AMCL)
    over the bag and write the trajectory (TUM file or bag).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When the output is neither a TUM file (``.tum``, ``.txt``) nor a bag.
    """
    from depthnav.apps.localize import localize_bag, write_localization_bag
    from depthnav.cli._common import check_command_outputs
    from depthnav.core.errors import InputError
    from depthnav.io.trajectory import write_tum

    out = Path(args.output)
    check_command_outputs([out], [args.bag, args.params, args.map], args.force)
    as_bag = out.suffix.lower() in (".bag", ".mcap", ".db3") or out.suffix == ""
    if not as_bag and out.suffix.lower() not in (".tum", ".txt"):
        raise InputError(f"output {out} must be a TUM file (.tum, .txt) or a bag (.bag, "
                         ".mcap, .db3, a folder name)")

    req = request_from_args(args, Path(args.bag))
    bar = None
    if not args.no_progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(unit="msg", file=sys.stderr, leave=False)
    try:
        res = localize_bag(req, progress=bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    if as_bag:
        write_localization_bag(out, res, force=args.force)
    else:
        write_tum(out, res.trajectory)
    used = ", ".join(f"{k} {', '.join(v)}" for k, v in res.topics.items() if v)
    print(f"{args.filter}: {len(res.trajectory)} poses from {used} -> {out}")
    for n in res.notes:
        print(f"note: {n}")
    return 0
