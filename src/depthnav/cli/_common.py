"""Argument helpers shared by CLI commands (degrees converted here, once)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from depthnav.core.errors import ConfigError

if TYPE_CHECKING:
    from depthnav.geometry.mount import SensorMount

__all__ = ["add_mount_arguments", "check_command_outputs", "mount_from_args", "positive_float"]


def positive_float(text: str) -> float:
    """argparse type: a float > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def add_mount_arguments(p: argparse.ArgumentParser) -> None:
    """--height (m), --tilt (deg, positive down), --roll (deg, right side down), --mount YAML."""
    g = p.add_argument_group("camera mount")
    g.add_argument("--height", type=float, metavar="M", help="optical centre above floor, m")
    g.add_argument("--tilt", type=float, metavar="DEG", help="tilt in degrees, positive down")
    g.add_argument("--roll", type=float, default=None, metavar="DEG",
                   help="roll in degrees, positive when the image's right side dips (default 0)")
    g.add_argument("--mount", metavar="MOUNT.yaml",
                   help="mount file (sensor_mount_height, sensor_tilt_angle [deg], "
                        "sensor_roll_angle [deg]), e.g. written by 'depthnav calibrate --out'")


def mount_from_args(args: argparse.Namespace, required: bool = True) -> SensorMount | None:
    """Build a SensorMount from --mount and/or --height/--tilt/--roll (flags override file)."""
    from depthnav.geometry.mount import SensorMount
    from depthnav.io.params import load_mount_yaml

    height = tilt_deg = roll_deg = None
    if getattr(args, "mount", None):
        m = load_mount_yaml(args.mount)
        height, tilt_deg, roll_deg = m.height_m, m.tilt_deg, m.roll_deg
    if args.height is not None:
        height = args.height
    if args.tilt is not None:
        tilt_deg = args.tilt
    if getattr(args, "roll", None) is not None:
        roll_deg = args.roll
    if height is None or tilt_deg is None:
        if not required:
            return None
        raise ConfigError("the camera mount is needed: give --height and --tilt, or --mount")
    return SensorMount.from_degrees(height, tilt_deg, roll_deg or 0.0)


def warn_if_mount_disagrees(depth, camera, mount, *, depth_scale: float | None,
                            encoding: str | None, source: str) -> list[str]:
    """Log one warning per way the frame's floor disagrees with ``mount`` / the depth scale.

    Returns the messages (the first frame of a run is checked; an odd but real mount only
    warns, it never fails).
    """
    import logging

    from depthnav.perception.mount_check import check_mount

    messages = [str(d) for d in check_mount(depth, camera, mount, depth_scale=depth_scale,
                                            encoding=encoding)]
    for m in messages:
        logging.getLogger("depthnav").warning("%s: %s", source, m)
    return messages


def check_command_outputs(files: Sequence[str | Path | None],
                          inputs: Sequence[str | Path | None], force: bool, *,
                          folders: Sequence[str | Path | None] = ()) -> None:
    """Check and claim every output of one command before any work starts.

    ``files`` go through :func:`depthnav.io.atomic.check_outputs` (not an input, not given
    twice, absent unless ``force``, folder exists, claimed for the run).  A ``folders``
    output may also be an existing empty folder, and its parents may be missing (they are
    made when it is written; it is claimed then).
    """
    from depthnav.io.atomic import check_outputs, claim_output

    plain = [Path(f) for f in files if f]
    empty_dirs = []
    for f in folders:
        if not f:
            continue
        p = Path(f)
        if p.is_dir() and not p.is_symlink() and not any(p.iterdir()):
            empty_dirs.append(p)
        elif p.exists() or p.is_symlink() or p.parent.exists():
            plain.append(p)
    # inputs, twice, FIFOs, folders (claimed below with the real force)
    check_outputs([*plain, *empty_dirs], inputs, force=True, claim=False)
    check_outputs(plain, inputs, force=force)  # and existing outputs (not empty folders)
    for p in empty_dirs:
        claim_output(p, force)
