"""``depthnav calibrate-odometry``: fit wheel-radius and track-width factors (UMBmark-style)
from an odometry trajectory and a reference trajectory of the same run."""

from __future__ import annotations

import argparse

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav calibrate-odometry`` subcommand, with its options and :func:`run` as
    its handler, to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "calibrate-odometry",
        help="fit wheel-radius / track-width corrections from odometry vs a reference",
        description="Read the odometry poses a robot reported (TUM, nominal wheel figures) and "
        "a reference trajectory of the same run (TUM: motion capture, simulator truth, a "
        "SLAM result), recover the per-step wheel travels and fit left / right wheel-radius "
        "scales and the track-width scale that make segment-wise relative motion match "
        "(drive UMBmark's squares clockwise and counter-clockwise for a good fit).",
        epilog="example: depthnav calibrate-odometry odom.tum --reference mocap.tum "
        "--track-width 0.5",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("odometry", metavar="ODOM.tum")
    p.add_argument("--reference", required=True, metavar="REF.tum")
    p.add_argument("--track-width", required=True, type=float, metavar="M",
                   help="the nominal track width the odometry used (m)")
    p.add_argument("--segment", type=float, default=10.0, metavar="S",
                   help="segment length in seconds (10)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fit the wheel-radius and track-width factors of the odometry against the reference
    trajectory of the parsed options ``args``; prints the factors.

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    ConfigError
        When ``--track-width`` (m) or ``--segment`` (s) is not positive.
    """
    from depthnav.core.errors import ConfigError
    from depthnav.io.trajectory import read_tum
    from depthnav.localization.calibration import calibrate_odometry

    if not args.track_width > 0:
        raise ConfigError(f"--track-width must be > 0 m, got {args.track_width}")
    if not args.segment > 0:
        raise ConfigError(f"--segment must be > 0 s, got {args.segment}")
    odo = read_tum(args.odometry)
    ref = read_tum(args.reference)
    cal = calibrate_odometry(odo.stamps_s, odo.poses_2d(), ref.stamps_s, ref.poses_2d(),
                             args.track_width, args.segment)
    print(cal.format(args.track_width))
    return 0
