"""``depthnav batch TASK INPUTS... --out-dir DIR``: one single command over many recordings.

Each task takes the options of its single command (copied from that command's parser, minus
its input and output arguments), builds the same configuration with the same helpers and
hands it to :func:`depthnav.batch.engine.run_batch`.  Adding a task: one :class:`_Command` in
:data:`COMMANDS` (the single command's module, the arguments batch replaces, a builder from
parsed arguments to the task's options) and one entry in :data:`depthnav.batch.tasks.TASKS`.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import math
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from depthnav.core.errors import ConfigError

__all__ = ["COMMANDS", "add_engine_arguments", "engine_from_args", "register",
           "run"]


@dataclass(frozen=True)
class _Command:
    """A batch task's CLI: the single command it mirrors and how its options are built."""

    module: str
    drop: tuple[str, ...]
    build: Callable[[argparse.Namespace], Any]
    help: str
    optional: tuple[str, ...] = ()
    extra: Callable[[argparse.ArgumentParser], None] | None = None


def _scan_extra(p: argparse.ArgumentParser) -> None:
    p.add_argument("--format", choices=("mcap", "bag", "db3"), default="mcap",
                   help="output bag per input: NAME.mcap (default), NAME.bag or NAME.db3")


def _scan_options(args: argparse.Namespace) -> Any:
    from depthnav.batch.tasks import ScanOptions
    from depthnav.cli._scan_source import build_cliff_detector, calibrator_settings
    from depthnav.cli.scan import _mount, build_scan_config

    config, params = build_scan_config(args)
    mount = _mount(args, params, required=False)
    if mount is None and not args.auto_calibrate:
        raise ConfigError(
            "the camera mount is needed: give --height and --tilt, --mount, or --auto-calibrate")
    camera = None
    if args.camera_info:
        from depthnav.io.camera_info import load_camera_info_yaml

        camera = load_camera_info_yaml(args.camera_info)
    prior, calib = calibrator_settings(args, mount) if args.auto_calibrate else (None, None)
    return ScanOptions(
        scan_config=config, mount=mount, auto_calibrate=args.auto_calibrate, prior=prior,
        calibration=calib, cliff=build_cliff_detector(args) if args.cliff else None,
        camera=camera, topic=args.topic, depth_scale=args.depth_scale,
        out_topic=args.out_topic or "/scan_depth", copy_topics=args.copy_topics,
        view=args.view, skip_bad=args.skip_bad, extension=f".{args.format}")


def _calibrate_options(args: argparse.Namespace) -> Any:
    from depthnav.batch.tasks import CalibrateOptions
    from depthnav.cli.calibrate import build_prior
    from depthnav.geometry.camera import CameraModel

    prior, config, warnings = build_prior(args)
    for w in warnings:
        print(f"depthnav: warning: {w}", file=sys.stderr)
    if args.window < 1:
        raise ConfigError(f"--window must be >= 1, got {args.window}")
    camera = CameraModel.from_camera_info(args.camera_info) if args.camera_info else None
    return CalibrateOptions(prior=prior, config=config, window=args.window,
                            method="median" if args.median else "mean", seed=args.seed,
                            camera=camera, topic=args.topic, depth_scale=args.depth_scale)


def _cliff_options(args: argparse.Namespace) -> Any:
    from depthnav.batch.tasks import CliffOptions
    from depthnav.cli.cliff import build_cliff_settings

    camera, mount, config = build_cliff_settings(args)
    return CliffOptions(mount=mount, config=config, camera=camera,
                        depth_scale=args.depth_scale, topic=args.topic)


def _cliff_extra(p: argparse.ArgumentParser) -> None:
    p.add_argument("--topic", help="depth image topic of a bag (default: the only one)")


def _check_file(path: Any, flag: str) -> None:
    """ConfigError unless ``path`` is a regular file (an option read by every worker)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{flag} {p}: not a regular file" if p.exists()
                          else f"{flag} {p}: not found")


def _localize_options(args: argparse.Namespace) -> Any:
    from depthnav.cli.localize import request_from_args

    if args.filter == "amcl" and args.map is None:
        raise ConfigError("--filter amcl needs --map MAP.yaml")
    for flag, v in (("--params", args.params), ("--map", args.map)):
        if v is not None:
            _check_file(v, flag)

    return request_from_args(args, Path())  # each input's bag is filled in by the task


def _map_options(args: argparse.Namespace) -> Any:
    from depthnav.batch.tasks import MapOptions
    from depthnav.cli.map import load_config

    if args.no_odometry and args.odom_topic:
        raise ConfigError("--no-odometry and --odom-topic exclude each other")
    if args.no_odometry and args.odom_tf:  # a mutually exclusive pair in depthnav map
        raise ConfigError("--no-odometry and --odom-tf exclude each other")
    return MapOptions(config=load_config(args.params, args.no_loop_closing),
                      scan_topic=args.scan_topic, odom_topic=args.odom_topic,
                      use_tf=args.odom_tf, no_odometry=args.no_odometry,
                      picture=not args.no_picture)


#: task name -> its CLI; the order is the order of ``depthnav batch --help``
COMMANDS: dict[str, _Command] = {
    "scan": _Command(
        "depthnav.cli.scan",
        drop=("inputs", "output", "debug_image", "plot", "force", "quiet", "encoding"),
        build=_scan_options, extra=_scan_extra,
        help="every recording -> a bag of LaserScans (NAME.mcap)"),
    "calibrate": _Command(
        "depthnav.cli.calibrate", drop=("inputs", "out", "debug_image", "plot", "force"),
        build=_calibrate_options,
        help="floor calibration per recording (NAME.mount.yaml, NAME.calib.csv)"),
    "cliff": _Command(
        "depthnav.cli.cliff", drop=("input", "output", "scan_out", "plot", "force"),
        build=_cliff_options, optional=("camera_info",), extra=_cliff_extra,
        help="cliffs per frame (NAME.cliff.csv; one image: NAME.cliff.json)"),
    "localize": _Command(
        "depthnav.cli.localize", drop=("bag", "output", "force", "no_progress"),
        build=_localize_options,
        help="a localization filter per bag (NAME.tum)"),
    "map": _Command(
        "depthnav.cli.map", drop=("bag", "output", "trajectory", "force", "quiet"),
        build=_map_options,
        help="2D SLAM per log (NAME.yaml + NAME.pgm, NAME.tum, NAME.png)"),
}


def _single_parser(module: str, name: str) -> argparse.ArgumentParser:
    root = argparse.ArgumentParser(add_help=False)
    sub = root.add_subparsers()
    importlib.import_module(module).register(sub)
    return sub.choices[name]


def add_engine_arguments(p: argparse.ArgumentParser) -> None:
    """--workers N | --scheduler tcp://HOST:PORT, --connect-timeout."""
    g = p.add_argument_group("engine (Dask distributed, extra 'batch')")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--workers", type=int, metavar="N",
                   help="local cluster of N worker processes on 127.0.0.1 (default: one per "
                        "CPU; 0: serial in this process)")
    x.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="a running Dask scheduler (workers must see the same paths)")
    g.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to reach --scheduler (10)")



def engine_from_args(args: argparse.Namespace, n_tasks: int) -> Any:
    """The Engine the options ask for (a local cluster of min(CPUs, tasks) by default).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options with the engine's arguments (``workers``, ``scheduler``,
        ``connect_timeout``; ``--workers 0``: serial, in this process).
    n_tasks : int
        Number of tasks, the cap of the local cluster's workers.

    Returns
    -------
    Engine
        A :class:`depthnav.batch.engine.Engine`; serial when Dask is not installed and no
        worker count or scheduler was asked for (a note on stderr says so).
    """
    from depthnav.batch.engine import Engine, quiet_dask_logs

    workers = args.workers
    if workers == 0 and args.scheduler is None:
        return Engine(workers=0)
    try:
        import distributed  # noqa: F401  (optional extra 'batch')
    except ImportError:
        have_dask = False
    else:
        have_dask = True
        if not getattr(args, "verbose", False):
            quiet_dask_logs()
    if workers is None and args.scheduler is None:
        if not have_dask:
            print("depthnav: note: Dask is not installed (pip install 'depthnav[batch]'); "
                  "running serially", file=sys.stderr)
            workers = 0
        else:
            workers = max(1, min(os.cpu_count() or 1, n_tasks))
    return Engine(workers=workers, scheduler=args.scheduler,
                  connect_timeout_s=args.connect_timeout)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``depthnav batch`` and its tasks (``scan``, ``calibrate``, ``cliff``, ``localize``,
    ``map``) to ``sub`` (the subparsers of the ``depthnav`` parser).

    Each task's parser holds the batch options (inputs, ``--out-dir``, ``--force``, ``--quiet``,
    the engine's) and the options of the single command it runs, copied from that command's
    parser minus the input and output arguments; its handler is :func:`run`.
    """
    p = sub.add_parser(
        "batch",
        help="run scan / calibrate / cliff / localize / map over many recordings (Dask), "
        "with one summary",
        description="Run one single command over many recordings (bags, folders, glob "
        "patterns), one output per input under --out-dir, on a local Dask cluster (default; "
        "127.0.0.1), a running scheduler (--scheduler) or serially (--workers 0). Resumable: "
        "a re-run skips inputs whose outputs are complete (content hashes in "
        "DIR/.depthnav-batch.jsonl). A failing input is recorded with its error; the others "
        "go on (exit code 1 when any failed). Writes DIR/batch-summary.csv and .json and, "
        "for calibrate, DIR/batch-calibration.png.",
        epilog="examples:\n"
        "  depthnav batch scan bags/*.bag --out-dir scans/ --height 1.25 --tilt 30\n"
        "  depthnav batch calibrate bags/ --out-dir calib/ --workers 2\n"
        "  depthnav batch cliff bags/ --out-dir cliffs/ --mount mount.yaml "
        "--scheduler tcp://10.0.0.5:8786\n"
        "  depthnav batch localize bags/ --out-dir ekf/ --filter ekf --params ekf.yaml\n"
        "  depthnav batch map runs/ --out-dir maps/ --params slam.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tasks = p.add_subparsers(dest="batch_task", metavar="TASK")
    for name, cmd in COMMANDS.items():
        q = tasks.add_parser(name, help=cmd.help, description=f"depthnav batch {name}: "
                             f"{cmd.help}; the options of 'depthnav {name}' apply.")
        q.add_argument("inputs", nargs="+", metavar="INPUT",
                       help="bags, recording folders, folders of bags, glob patterns")
        q.add_argument("--out-dir", required=True, metavar="DIR", help="output folder")
        q.add_argument("--force", action="store_true",
                       help="overwrite outputs that this batch did not write")
        q.add_argument("--quiet", action="store_true", help="no progress bar")
        add_engine_arguments(q)
        if cmd.extra is not None:
            cmd.extra(q)
        own = {a.dest for a in q._actions}
        single = _single_parser(cmd.module, name)
        g = q.add_argument_group(f"options of 'depthnav {name}'")
        for action in single._actions:
            if action.dest in ("help", *cmd.drop) or action.dest in own:
                continue
            if action.dest in cmd.optional:
                action.required = False
            # reuse the single command's argument definitions (argparse has no public copy)
            g._add_action(action)
        q.set_defaults(func=run, batch_task=name)
    p.set_defaults(func=_no_task, batch_parser=p)


def _no_task(args: argparse.Namespace) -> int:
    args.batch_parser.print_help()
    return 2


def _options_key(args: argparse.Namespace, cmd: _Command) -> str:
    """A stable text of the user's options; file-valued options add their content hash."""
    skip = {"inputs", "out_dir", "force", "quiet", "workers", "scheduler", "connect_timeout",
            "func", "batch_task", "batch_parser", "command", "verbose"}
    items = {}
    for k, v in sorted(vars(args).items()):
        if k in skip:
            continue
        if isinstance(v, str | os.PathLike) and os.path.isfile(v):
            with open(v, "rb") as f:
                v = f"{v}#sha256={hashlib.sha256(f.read()).hexdigest()[:16]}"
        items[k] = v if isinstance(v, int | float | str | bool | type(None)) else repr(v)
    return json.dumps({"task": args.batch_task, **items}, sort_keys=True)


def _fmt(v: Any, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def run(args: argparse.Namespace) -> int:
    """Run the batch task ``args.batch_task`` over every input of the parsed options ``args``;
    prints a summary table and writes the summary files under ``--out-dir``.

    Returns
    -------
    int
        The exit status: 0, or 1 when any input failed or was not run.

    Raises
    ------
    BatchError
        When no input is left (every input lies inside ``--out-dir``).
    """
    from depthnav.batch.engine import run_batch
    from depthnav.batch.inputs import expand_inputs, name_items
    from depthnav.batch.summary import summary_rows, write_summary

    cmd = COMMANDS[args.batch_task]
    options = cmd.build(args)
    out_dir = Path(args.out_dir)
    out_res = out_dir.resolve()
    paths = [p for p in expand_inputs(args.inputs)
             if out_res != p.resolve() and out_res not in p.resolve().parents]
    if not paths:
        from depthnav.batch.errors import BatchError

        raise BatchError("no input left (every input lies inside --out-dir)")
    items = name_items(paths)
    show = not args.quiet
    with engine_from_args(args, len(items)) as engine:
        print(f"depthnav batch {args.batch_task}: {len(items)} inputs -> {out_dir}; "
              f"{engine.description}", flush=True)
        result = run_batch(args.batch_task, items, out_dir, options,
                           options_key=_options_key(args, cmd), engine=engine,
                           force=args.force, progress=show)
    rows = summary_rows(result.outcomes)
    written = write_summary(result.out_dir, rows)
    _print_table(rows, args.batch_task)
    if args.batch_task == "calibrate":
        pic = _calibration_picture(result.out_dir, rows)
        if pic is not None:
            written.append(pic)
    n_err = result.count("error") + result.count("not run")
    print(f"{result.count('ok')} done, {result.count('skipped')} skipped (complete), "
          f"{n_err} failed; {result.wall_s:.1f} s; wrote "
          + ", ".join(str(p) for p in written))
    return 1 if n_err else 0


#: the printed table's task-specific columns: (header, summary column, format)
_TABLE: dict[str, tuple[tuple[str, str, str], ...]] = {
    "localize": (("poses", "frames", "d"), ("filter", "filter", "s"),
                 ("span s", "recording_s", ".1f")),
    "map": (("scans", "frames", "d"), ("keyframes", "keyframes", "d"),
            ("loops", "loop_closures", "d"), ("span s", "recording_s", ".1f")),
}
_DEPTH_TABLE = (("frames", "frames", "d"), ("height m", "height_m", ".4f"),
                ("tilt deg", "tilt_deg", ".3f"), ("roll deg", "roll_deg", ".3f"),
                ("cliffs", "cliff_points", "d"))


def _print_table(rows: list[dict[str, Any]], task: str = "scan") -> None:
    cols = _TABLE.get(task, _DEPTH_TABLE)
    print(f"{'input':28s} {'status':8s} " + " ".join(f"{h:>9s}" for h, _, _ in cols)
          + f" {'s':>6s}  error")
    for r in rows:
        name = r["name"] if len(r["name"]) <= 28 else "..." + r["name"][-25:]
        print(f"{name:28s} {r['status']:8s} "
              + " ".join(f"{_fmt(r.get(c), f):>9s}" for _, c, f in cols)
              + f" {_fmt(r['duration_s'], '.2f'):>6s}  {r['error'] or ''}")


def _calibration_picture(out_dir: Path, rows: list[dict[str, Any]]) -> Path | None:
    try:
        import matplotlib  # noqa: F401  (optional extra 'viz')
    except ImportError:
        print("depthnav: note: no calibration picture (pip install 'depthnav[viz]')",
              file=sys.stderr)
        return None
    from depthnav.batch.summary import load_calibration_series
    from depthnav.viz.batch import save_calibration_overview

    series = load_calibration_series(out_dir, rows)
    if not series:
        return None
    path = out_dir / "batch-calibration.png"
    save_calibration_overview(path, series)
    return path
