"""``depthnav`` command-line entry point: a thin dispatcher over the command modules.

Each command lives in its own module ``depthnav.cli.<name>`` exposing
``register(subparsers)``, which adds the sub-parser and sets ``func`` to a
``run(args) -> int`` function.  User errors (:class:`DepthnavError`, missing files)
become one line on stderr and exit code 2; Ctrl-C exits with 130.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import signal
import sqlite3
import sys
import threading
from collections.abc import Sequence
from typing import Any

from depthnav.core.errors import DepthnavError

__all__ = ["main", "build_parser"]

#: command name -> module; the order is the order of ``depthnav --help``.
COMMAND_MODULES: dict[str, str] = {
    "demo": "depthnav.cli.demo",
    "scan": "depthnav.cli.scan",
    "mount": "depthnav.cli.mount",
    "calibrate": "depthnav.cli.calibrate",
    "cliff": "depthnav.cli.cliff",
    "info": "depthnav.cli.info",
    "sim": "depthnav.cli.sim",
    "navigate": "depthnav.cli.navigate",
    "experiment": "depthnav.cli.experiment",
    "batch": "depthnav.cli.batch",
    "localize": "depthnav.cli.localize",
    "calibrate-odometry": "depthnav.cli.calibrate_odometry",
    "map": "depthnav.cli.map",
    "evaluate": "depthnav.cli.evaluate",
    "bench": "depthnav.cli.bench",
    "node": "depthnav.cli.node",
    "view": "depthnav.cli.view",
}

EPILOG = """examples:
  depthnav demo                                   built-in scene -> pictures in ./depthnav-demo/
  depthnav scan frame.png --camera-info cam.yaml --height 0.8 --tilt 30 -o scan.json
  depthnav mount --height 1.4 --tilt 30 --distance 0.5 1.0
  depthnav mount --thesis-table
  depthnav calibrate frame.png --camera-info cam.yaml --out mount.yaml
  depthnav cliff frame.png --camera-info cam.yaml --mount mount.yaml -o cliff.json
  depthnav info run.bag
  depthnav sim render --scene table_room --robot remedi --pose 0 0 0 -o out/
  depthnav navigate --scene table_room --robot remedi --goal 4 0 -o run/
  depthnav experiment table
  depthnav batch scan bags/ --out-dir scans/ --height 1.25 --tilt 30
  depthnav localize run.bag --filter amcl --map map.yaml --initial-pose 0 0 0 -o amcl.tum
  depthnav calibrate-odometry odom.tum --reference ref.tum --track-width 0.5
  depthnav map intel.bag -o intel.yaml --trajectory intel.tum
  depthnav evaluate intel.tum --relations intel.relations
  depthnav bench scan
  depthnav node scan --ros2 --ros-args -r image:=/camera/depth/image_raw
  depthnav view run.bag --mount mount.yaml        live view in Foxglove (ws://127.0.0.1:8765)
run 'depthnav COMMAND --help' for a command's options."""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    pass


def _named_command(argv: Sequence[str]) -> str | None:
    """The command an argument list names (its first non-option word), if it is known."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word if word in COMMAND_MODULES else None
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; given the arguments, only the command they name is registered (its module
    alone is imported: ``depthnav scan`` does not load the navigation stack), else all."""
    parser = argparse.ArgumentParser(
        prog="depthnav",
        description="Depth camera -> LaserScan conversion, floor calibration, mount analysis, "
        "simulation and 2D navigation, without ROS.",
        epilog=EPILOG,
        formatter_class=_Formatter,
    )
    from depthnav import __version__

    parser.add_argument("--version", action="version", version=f"depthnav {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    named = _named_command(argv) if argv is not None else None
    for name, module_name in COMMAND_MODULES.items():
        if named is None or name == named:
            importlib.import_module(module_name).register(sub)
    return parser


def _numba_busy() -> bool:
    """Whether this thread is inside numba's compiler (compiling, or loading a cached kernel:
    both hold its global compiler lock)."""
    lock_module = sys.modules.get("numba.core.compiler_lock")
    if lock_module is None:
        return False
    try:
        return bool(lock_module.global_compiler_lock.is_locked())
    except Exception:  # noqa: BLE001 - a numba without this internal: do not defer
        return False


def main(argv: Sequence[str] | None = None) -> int:
    """The ``depthnav`` command: parse ``argv`` and run the chosen subcommand.

    Errors of depthnav and of the file system are printed as one ``depthnav: error:`` line
    instead of a traceback; Ctrl-C and SIGTERM remove the partial outputs before exiting.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: the subcommand's (0: success), 2 for no subcommand or an error, 1 when
        stdout was closed early, 130 after Ctrl-C, 143 after SIGTERM.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="depthnav: %(levelname)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if hasattr(signal, "SIGXFSZ") and threading.current_thread() is threading.main_thread():
        # past `ulimit -f` a write then fails with EFBIG (an error below) instead of the
        # signal killing the process with a half-written temporary file
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    from depthnav.io.atomic import cleanup_pending, release_outputs

    terminated: list[int] = []
    deferred: list[int] = []
    main_thread = threading.current_thread() is threading.main_thread()
    old_handlers = ((signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM),
                     signal.getsignal(signal.SIGALRM)) if main_thread else None)
    if main_thread:
        def _on_interrupt(signum: int, frame: Any) -> None:
            # SIGTERM unwinds like Ctrl-C, so every atomic writer removes its temporary;
            # not while numba compiles or loads a kernel, where an exception has left the
            # process hanging: then as soon as it is done (re-checked every 50 ms)
            if signum == signal.SIGTERM and not terminated:
                terminated.append(signum)
            if _numba_busy():
                deferred.append(signum)
                signal.setitimer(signal.ITIMER_REAL, 0.05)
                return
            raise KeyboardInterrupt

        def _on_alarm(signum: int, frame: Any) -> None:
            if not deferred:
                return
            if _numba_busy():
                signal.setitimer(signal.ITIMER_REAL, 0.05)
                return
            deferred.clear()
            raise KeyboardInterrupt

        signal.signal(signal.SIGINT, _on_interrupt)
        signal.signal(signal.SIGTERM, _on_interrupt)
        signal.signal(signal.SIGALRM, _on_alarm)
    try:
        return int(args.func(args) or 0)
    except DepthnavError as err:
        print(f"depthnav: error: {err}", file=sys.stderr)
        return 2
    except FileNotFoundError as err:
        print(f"depthnav: error: file not found: {err.filename}", file=sys.stderr)
        return 2
    except IsADirectoryError as err:
        print(f"depthnav: error: is a directory: {err.filename}", file=sys.stderr)
        return 2
    except PermissionError as err:
        print(f"depthnav: error: permission denied: {err.filename}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # stdout was closed early (``depthnav ... | head``): stop quietly, as cat does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except OSError as err:  # disk full, file too large, read-only file system, quota ...
        where = f" {err.filename}" if err.filename else ""
        print(f"depthnav: error: cannot write or read{where}: {err.strerror or err}",
              file=sys.stderr)
        return 2
    except sqlite3.Error as err:  # a ROS 2 .db3 bag on a full or read-only disk
        print(f"depthnav: error: bag database: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # a second Ctrl-C (or SIGTERM) during the clean-up must not stop it half-way
        with contextlib.suppress(ValueError):  # ValueError: not the main thread
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            signal.setitimer(signal.ITIMER_REAL, 0.0)
        left = cleanup_pending()
        what = "terminated" if terminated else "interrupted"
        if left:
            names = ", ".join(str(p) for p in left)
            print(f"depthnav: {what}; could not remove the partial output {names}; "
                  "delete it", file=sys.stderr)
        else:
            print(f"depthnav: {what}; no partial output was left behind", file=sys.stderr)
        return 143 if terminated else 130
    finally:
        release_outputs()
        if old_handlers is not None:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGINT, old_handlers[0])
            signal.signal(signal.SIGTERM, old_handlers[1])
            signal.signal(signal.SIGALRM, old_handlers[2])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
