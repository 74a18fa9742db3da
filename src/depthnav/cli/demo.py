"""``depthnav demo``: the thesis' obstacle-detection experiment in the simulator.

The experiment itself is :func:`depthnav.sim.demo.run_demo`; the pictures are drawn by
:func:`depthnav.viz.demo_plots.save_demo_figures`; this module parses the options and prints
the comparison.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    pass

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav demo`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "demo",
        help="built-in scene: laser vs converted depth scan, floor removal, projections",
        description="Render ReMeDi's Kinect (1.25 m, 30 deg down) and Hokuyo laser (0.25 m) in "
        "the simulated table_room, convert the depth frame with the exact projection and floor "
        "removal, without floor removal, and with the thesis' column projection, print the "
        "comparison and write pictures (demo.png is the overview).",
        epilog="example: depthnav demo            (pictures in ./depthnav-demo/)\n"
        "         depthnav demo -o /tmp/demo --no-plots",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", default="depthnav-demo", metavar="DIR",
                   help="output folder (default ./depthnav-demo)")
    p.add_argument("--no-plots", action="store_true",
                   help="skip the pictures (no matplotlib needed)")
    p.add_argument("--scene", default="table_room", help="scene name or YAML (table_room)")
    p.add_argument("--no-noise", action="store_true", help="exact sensors")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the obstacle-detection experiment (:func:`depthnav.sim.demo.run_demo`) with the
    parsed options ``args``; prints the comparison and writes its files (and figures, with
    matplotlib) to ``--output``.

    Returns
    -------
    int
        The exit status: 0.
    """
    from depthnav.sim.demo import run_demo, save_demo_files

    t0 = time.perf_counter()
    result = run_demo(args.scene, "remedi", noise=not args.no_noise, seed=args.seed)
    print("\n".join(result.summary_lines()))
    plots = not args.no_plots
    if plots:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print("matplotlib is not installed (pip install 'depthnav[viz]'): no pictures")
            plots = False
    out = Path(args.output)
    written = save_demo_files(result, out)
    if plots:
        from depthnav.viz.demo_plots import save_demo_figures

        written += save_demo_figures(result, out)
    print(f"wrote {', '.join(p.name for p in written)} to {args.output}/ "
          f"in {time.perf_counter() - t0:.1f} s")
    return 0
