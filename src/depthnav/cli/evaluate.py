"""``depthnav evaluate EST.tum``: trajectory error against relations or a reference.

``--relations FILE`` prints Kümmerle's relations metric (Freiburg benchmark: mean +- std
of the translational (m) and rotational (deg) errors, and of their squares).
``--reference REF.tum`` prints evo-compatible APE (translation, m; ``--align`` /
``--correct-scale`` / ``--align-origin`` as evo's ``-a`` / ``-s`` / ``--align_origin``)
and RPE (``--delta`` frames, translation m and rotation deg); ``--plot FILE.png`` saves a
picture of both. Stamps are matched within ``--t-max-diff`` seconds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from depthnav.core.errors import InputError

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav evaluate`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "evaluate",
        help="trajectory error: Freiburg relations metric, or APE / RPE against a reference",
        description=__doc__.split("\n\n", 1)[1],
        epilog="example: depthnav evaluate intel.tum --relations intel.relations\n"
               "         depthnav evaluate est.tum --reference truth.tum --align --plot e.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("estimate", help="estimated trajectory (TUM)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--relations", metavar="FILE", help="Freiburg relation file")
    g.add_argument("--reference", metavar="REF.tum", help="reference trajectory (TUM)")
    p.add_argument("--t-max-diff", type=float, default=0.01, metavar="S",
                   help="largest stamp difference of a match, s (default 0.01)")
    p.add_argument("--align", action="store_true", help="APE: Umeyama SE(3) alignment")
    p.add_argument("--correct-scale", action="store_true", help="APE: Sim(3) alignment")
    p.add_argument("--align-origin", action="store_true", help="APE: align the first poses")
    p.add_argument("--delta", type=int, default=1, help="RPE: frames between pairs (1)")
    p.add_argument("--plot", metavar="FILE.png", help="save an APE / RPE picture")
    p.add_argument("--force", action="store_true", help="overwrite an existing --plot file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from depthnav.cli.map import check_input
    from depthnav.geometry.trajectory_metrics import ape, relations_error, rpe
    from depthnav.io.trajectory import read_relations, read_tum

    if not (args.t_max_diff >= 0 and np.isfinite(args.t_max_diff)):
        raise InputError(f"--t-max-diff must be >= 0, got {args.t_max_diff}")
    if args.plot:
        if args.relations:
            raise InputError("--plot needs --reference (APE / RPE)")
        from depthnav.cli._common import check_command_outputs

        check_command_outputs([args.plot], [args.estimate, args.reference, args.relations],
                              args.force)
    check_input(Path(args.estimate))
    est = read_tum(args.estimate)
    if args.relations:
        check_input(Path(args.relations))
        rel = read_relations(args.relations)
        e = relations_error(est.stamps_s, est.poses_2d(), rel.stamp1_s, rel.stamp2_s,
                            rel.poses_2d(), args.t_max_diff)
        print(e.format())
        return 0
    check_input(Path(args.reference))
    ref = read_tum(args.reference)
    a = ape(est.stamps_s, est.positions_m, ref.stamps_s, ref.positions_m, align=args.align,
            correct_scale=args.correct_scale, align_origin=args.align_origin,
            max_diff_s=args.t_max_diff)
    rt = rpe(est.stamps_s, est.poses_2d(), ref.stamps_s, ref.poses_2d(), delta=args.delta,
             component="trans", max_diff_s=args.t_max_diff)
    rr = rpe(est.stamps_s, est.poses_2d(), ref.stamps_s, ref.poses_2d(), delta=args.delta,
             component="rot", max_diff_s=args.t_max_diff)
    for name, s, unit in (("APE translation", a, "m"), (f"RPE translation (delta {args.delta})",
                                                       rt, "m"),
                          (f"RPE rotation (delta {args.delta})", rr, "deg")):
        print(f"{name} [{unit}] ({s.count} poses): rmse {s.rmse:.4f}  mean {s.mean:.4f}  "
              f"median {s.median:.4f}  std {s.std:.4f}  min {s.min:.4f}  max {s.max:.4f}")
    if args.plot:
        from depthnav.geometry.trajectory_metrics import ape_series, rpe_series
        from depthnav.viz.mapping import plot_trajectory_errors

        t, e_ape = ape_series(est.stamps_s, est.positions_m, ref.stamps_s, ref.positions_m,
                              align=args.align, correct_scale=args.correct_scale,
                              align_origin=args.align_origin, max_diff_s=args.t_max_diff)
        e_rpe = rpe_series(est.stamps_s, est.poses_2d(), ref.stamps_s, ref.poses_2d(),
                           delta=args.delta, max_diff_s=args.t_max_diff)
        plot_trajectory_errors(t, e_ape, e_rpe, args.plot)
        print(f"plot -> {args.plot}")
    return 0
