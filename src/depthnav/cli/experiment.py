"""``depthnav experiment``: the thesis' navigation experiments over seeds (laser vs laser+depth)."""

from __future__ import annotations

import argparse
import sys

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav experiment`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    from depthnav.apps.experiment import EXPERIMENTS
    from depthnav.localization.protocol import POSE_SOURCES

    p = sub.add_parser(
        "experiment",
        help="repeat a thesis navigation experiment over seeds and print a table",
        description="Repeat one of the thesis' navigation experiments in the simulator for "
        "every sensor set over several seeds (sensor noise, odometry slip, start jitter) and "
        "print: goals reached, runs with a collision, minimum clearance, plan clearance, "
        "time.  " + "  ".join(f"{k}: {v.description}." for k, v in EXPERIMENTS.items()),
        epilog="examples:\n  depthnav experiment table\n"
        "  depthnav experiment table --seeds 3 --plot table.png\n"
        "  depthnav experiment mapping --seeds 3 --plot mapping.png\n"
        "  depthnav experiment localization --world willow --seeds 3 --plot willow.png\n"
        "  depthnav experiment door --sensors laser+depth\n"
        "  depthnav experiment table --seeds 100 --workers 2\n"
        "  depthnav experiment door --seeds 20 --sweep costmap_common.inflation_radius=0.5,0.6 "
        "--results door.csv --scheduler tcp://10.0.0.5:8786",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", choices=sorted([*EXPERIMENTS, "localization", "mapping"]),
                   help="which experiment (localization: depthnav.apps.localization_experiment,"
                        " mapping: depthnav.apps.mapping_experiment)")
    p.add_argument("--seeds", type=int, default=10, metavar="N",
                   help="number of seeds, 0..N-1 (default 10)")
    p.add_argument("--sensors", nargs="+", choices=("laser", "laser+depth", "depth"),
                   help="sensor sets (default: laser and laser+depth)")
    p.add_argument("--plot", metavar="PNG", help="write the driven paths, one panel per set")
    p.add_argument("--localizer", default=None, choices=POSE_SOURCES,
                   help="pose the navigator and its costmaps use (default: the simulator's "
                        "truth; ekf / ukf / amcl / amcl2: an estimator, as on a robot)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--methods", default=None, metavar="M1,M2",
                   help="localization experiment: only these methods (e.g. "
                        "odom,madgwick,ukf,ukf_dn,ukf_acc, the fast rows; default all)")
    p.add_argument("--world", default="corridor", choices=("corridor", "willow", "mit"),
                   help="localization experiment: the built corridor block (default) or a "
                        "loop in a shared building map (willow, mit: MIT building 31)")
    p.add_argument("--data-dir", default=None, metavar="DIR",
                   help="localization experiment: the shared data folder with maps/ "
                        "(default: ../shared/data beside the checkout)")
    p.add_argument("--sweep", action="append", default=[], metavar="PARAM=V1,V2",
                   help="repeat for every value (a run parameter such as camera_rate_hz, or "
                        "a dotted move_base path such as costmap_common.inflation_radius); "
                        "several --sweep: every combination")
    p.add_argument("--results", metavar="RUNS.csv",
                   help="write one row per run (sweep values, sensors, seed, outcome)")
    p.add_argument("--force", action="store_true", help="overwrite --results / --plot")
    from depthnav.cli.batch import add_engine_arguments

    add_engine_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the experiment of the parsed options ``args`` (a navigation experiment over seeds
    or a ``--sweep`` grid, or the localization / mapping experiments); prints the results.

    Returns
    -------
    int
        The exit status: 0, or that of the localization / mapping experiment.

    Raises
    ------
    ConfigError
        When ``--seeds`` is below 1.
    """
    from depthnav.apps.experiment import EXPERIMENTS, format_table, run_experiment, summarize
    from depthnav.core.errors import ConfigError

    if args.seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {args.seeds}")
    if args.name == "localization":
        from depthnav.apps.localization_experiment import run_cli

        return run_cli(args)
    if args.name == "mapping":
        from depthnav.apps.mapping_experiment import run_cli as run_mapping_cli

        return run_mapping_cli(args)
    spec = EXPERIMENTS[args.name]
    show = not args.quiet and sys.stderr.isatty()
    if args.localizer is not None and args.name == "localization":
        raise ConfigError("--localizer is for the navigation experiments; the localization "
                          "experiment compares every localizer itself")
    if args.sweep or args.results or args.workers is not None or args.scheduler is not None:
        if args.localizer is not None:
            args.sweep = [*args.sweep, f"pose_source={args.localizer}"]
        return _run_grid(args, spec)

    def progress(sensors: str, seed: int, r) -> None:  # noqa: ANN001
        if show:
            print(f"  {sensors:12s} seed {seed}: {r.outcome.status} ({r.outcome.reason}), "
                  f"{r.sim_time_s:.1f} s", file=sys.stderr)

    extra = {} if args.localizer is None else {"pose_source": args.localizer}
    results = run_experiment(args.name, range(args.seeds), sensors=args.sensors,
                             progress=progress, **extra)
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


def _run_grid(args: argparse.Namespace, spec) -> int:  # noqa: ANN001
    """Seeds x sensor sets x sweep points on the batch engine; the serial tables."""
    from depthnav.apps.experiment import format_table, summarize
    from depthnav.batch.experiment import parse_sweep, run_experiment_grid
    from depthnav.cli.batch import engine_from_args
    from depthnav.core.errors import ConfigError
    from depthnav.io.atomic import check_writable

    sweep = parse_sweep(args.sweep)
    if args.plot:
        raise ConfigError("--plot draws the maps of a serial run: drop --workers, "
                          "--scheduler, --sweep and --results for it")
    if args.results:
        check_writable(args.results, force=args.force)
    n_runs = args.seeds * len(args.sensors or spec.sensors)
    for _, values in sweep:
        n_runs *= len(values)
    done = [0]

    def progress(rec) -> None:  # noqa: ANN001
        done[0] += 1
        if bar is not None:
            bar.update(1)

    show = not args.quiet and sys.stderr.isatty()
    bar = None
    with engine_from_args(args, n_runs) as engine:
        if engine.distributed:
            print(f"engine: {engine.description}", file=sys.stderr)
        if show:
            from tqdm import tqdm

            bar = tqdm(total=n_runs, unit="run", file=sys.stderr, dynamic_ncols=True)
        try:
            grid = run_experiment_grid(args.name, range(args.seeds), args.sensors, sweep,
                                       engine, progress=progress)
        finally:
            if bar is not None:
                bar.close()
    print(f"experiment {args.name}: {spec.description}")
    print(f"scene {spec.scene}, robot {spec.robot}, preset {spec.preset}, "
          f"footprint from the {spec.footprint}, {args.seeds} seeds")
    for point, results in grid:
        if point:
            print("sweep: " + ", ".join(f"{k}={v}" for k, v in point))
        print(format_table(summarize(results, spec.focus), spec.focus))
    if args.results:
        _write_results(args.results, grid, spec.focus)
        print(f"wrote {args.results}")
    return 0


def _write_results(path: str, grid, focus: str) -> None:  # noqa: ANN001
    import csv
    import io

    from depthnav.io.atomic import atomic_write_text

    keys = [k for k, _ in grid[0][0]] if grid else []
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*keys, "sensors", "seed", "status", "reason", "reached", "collided",
                f"clearance_{focus}_m", f"plan_clearance_{focus}_m", "sim_time_s",
                "path_length_m"])
    for point, results in grid:
        for s, recs in results.items():
            for r in recs:
                w.writerow([*(v for _, v in point), s, r.seed, r.status, r.reason,
                            int(r.reached), int(r.collided),
                            f"{r.clearance_m.get(focus, float('inf')):.4f}",
                            f"{r.plan_clearance_m.get(focus, float('inf')):.4f}",
                            f"{r.sim_time_s:.2f}", f"{r.path_length_m:.3f}"])
    atomic_write_text(path, buf.getvalue())
