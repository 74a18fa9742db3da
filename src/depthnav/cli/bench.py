"""``depthnav bench NAME``: benchmarks that report figures (they never gate CI).

Each benchmark lives in ``depthnav.bench.<module>`` and exposes ``add_arguments(parser)``
and ``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib

__all__ = ["BENCHMARKS", "register"]

#: benchmark name -> (module, one-line help)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "scan": ("depthnav.bench.scan", "depth-to-scan conversion, ms per 640x480 frame"),
    "calibrate": ("depthnav.bench.calibrate", "floor calibration accuracy sweep and speed"),
    "sim": ("depthnav.bench.sim", "simulator: depth frame and laser scan rendering speed"),
    "planners": ("depthnav.bench.planning", "maps, inflation and global planners vs alternatives"),
    "nav": ("depthnav.bench.navigation", "local costmap, DWA cycle and navigation loop speed"),
    "bags": ("depthnav.bench.bags", "bag-to-bag conversion throughput and memory"),
    "batch": ("depthnav.bench.batch", "batch on 1 vs 2 Dask workers: frames/s, overhead, "
              "cluster projection"),
    "ros": ("depthnav.bench.ros", "live scan node on ROS 1 / ROS 2: latency and CPU per frame"),
    "localization": ("depthnav.bench.localization",
                     "AMCL updates, EKF / UKF steps and covariance robustness"),
    "scaling": ("depthnav.bench.scaling", "cost vs image size, band, candidate points, map "
                "size and sensor count, with log-log exponents"),
    "mapping": ("depthnav.bench.mapping", "SLAM relations error, speed and memory on the "
                "Freiburg logs"),
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``depthnav bench`` and one subcommand per benchmark (its module's ``add_arguments``
    options, its ``run`` as handler) to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "bench",
        help="run a benchmark and print its figures",
        description="Benchmarks print medians / percentiles measured on this machine.",
        epilog="example: depthnav bench scan --frames 200",
    )
    bsub = p.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, (module_name, help_text) in BENCHMARKS.items():
        module = importlib.import_module(module_name)
        bp = bsub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(bp)
        bp.set_defaults(func=module.run)
