"""``depthnav experiment``: the thesis' navigation experiments over seeds (laser vs laser+depth)."""

from __future__ import annotations

import argparse
import sys

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    from depthnav.nav.experiment import EXPERIMENTS

    p = sub.add_parser(
        "experiment",
        help="repeat a thesis navigation experiment over seeds and print a table",
        description="Repeat one of the thesis' navigation experiments in the simulator for "
        "every sensor set over several seeds (sensor noise, odometry slip, start jitter) and "
        "print: goals reached, runs with a collision, minimum clearance, plan clearance, "
        "time.  " + "  ".join(f"{k}: {v.description}." for k, v in EXPERIMENTS.items()),
        epilog="examples:\n  depthnav experiment table\n"
        "  depthnav experiment table --seeds 3 --plot table.png\n"
        "  depthnav experiment door --sensors laser+depth",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", choices=sorted([*EXPERIMENTS, "localization"]),
                   help="which experiment (localization: depthnav.apps.localization_experiment)")
    p.add_argument("--seeds", type=int, default=10, metavar="N",
                   help="number of seeds, 0..N-1 (default 10)")
    p.add_argument("--sensors", nargs="+", choices=("laser", "laser+depth", "depth"),
                   help="sensor sets (default: laser and laser+depth)")
    p.add_argument("--plot", metavar="PNG", help="write the driven paths, one panel per set")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from depthnav.core.errors import ConfigError
    from depthnav.nav.experiment import EXPERIMENTS, format_table, run_experiment, summarize

    if args.seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {args.seeds}")
    if args.name == "localization":
        from depthnav.apps.localization_experiment import run_cli

        return run_cli(args)
    spec = EXPERIMENTS[args.name]
    show = not args.quiet and sys.stderr.isatty()

    def progress(sensors: str, seed: int, r) -> None:  # noqa: ANN001
        if show:
            print(f"  {sensors:12s} seed {seed}: {r.outcome.status} ({r.outcome.reason}), "
                  f"{r.sim_time_s:.1f} s", file=sys.stderr)

    results = run_experiment(args.name, range(args.seeds), sensors=args.sensors,
                             progress=progress)
    rows = summarize(results, spec.focus)
    print(f"experiment {args.name}: {spec.description}")
    print(f"scene {spec.scene}, robot {spec.robot}, preset {spec.preset}, "
          f"footprint from the {spec.footprint}, {args.seeds} seeds")
    print(format_table(rows, spec.focus))
    if args.plot:
        from depthnav.viz.navigation import plot_experiment

        plot_experiment([results[s] for s in results], list(results), args.plot)
        print(f"wrote {args.plot}")
    return 0
