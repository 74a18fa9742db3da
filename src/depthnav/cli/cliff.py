"""``depthnav cliff``: negative obstacles (stairs down, holes) in one depth frame."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from depthnav.cli._common import add_mount_arguments, mount_from_args, warn_if_mount_disagrees
from depthnav.core.errors import ConfigError, InputError
from depthnav.io.cliff_files import write_cliff_points

__all__ = ["build_cliff_settings", "register", "run", "write_cliff_points"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav cliff`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "cliff",
        help="find cliffs (stairs down, holes) in a depth frame with a known mount",
        description="Pixels whose point lies below the floor by more than a margin, or that "
        "read 'too far' where the floor should be, are cliff evidence; blocks of pixels vote "
        "(cliff_detector's block_size / block_points_thresh). Writes the cliff points in the "
        "floor frame (x forward, y left, z up, m; z = 0: where each ray crosses the floor) "
        "and the nearest cliff edge per bearing as a LaserScan.",
        epilog="examples:\n"
        "  depthnav cliff frame.png --camera-info cam.yaml --mount mount.yaml -o cliff.json\n"
        "  depthnav cliff frame.png --camera-info cam.yaml --height 0.5 --tilt 30 "
        "-o cliff.csv --scan-out cliff_scan.json --plot cliff.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", metavar="FRAME", help="depth frame (.png 16-bit or .npy)")
    p.add_argument("--camera-info", required=True, metavar="CAM.yaml",
                   help="camera_calibration / CameraInfo YAML")
    p.add_argument("--depth-scale", type=float, metavar="UNITS",
                   help="16-bit depth units per metre (default 1000 = mm; TUM: 5000)")
    add_mount_arguments(p)
    c = p.add_argument_group("detector (override --params)")
    c.add_argument("--params", metavar="P.yaml",
                   help="cliff_detector parameter file (ROS 1 flat or ROS 2 layout)")
    c.add_argument("--ground-margin", type=float, metavar="M",
                   help="depth below the floor that counts, m (0.05)")
    c.add_argument("--block-size", type=int, metavar="PX", help="vote block side, px (8)")
    c.add_argument("--block-points", type=int, metavar="N",
                   help="evidence pixels a block needs (10)")
    c.add_argument("--range-max", type=float, metavar="M", help="farthest reading used, m (4)")
    c.add_argument("--missing-is-cliff", action="store_true",
                   help="count missing readings where the floor should be as evidence")
    o = p.add_argument_group("output")
    o.add_argument("-o", "--output", metavar="OUT", help="cliff points: .json or .csv")
    o.add_argument("--scan-out", metavar="SCAN", help="nearest-edge scan (.json/.csv/.npz)")
    o.add_argument("--plot", metavar="PLOT.png", help="debug image + top view")
    o.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=run)


def build_cliff_settings(args: argparse.Namespace):
    """``(CameraModel, SensorMount, CliffConfig)`` from --camera-info, --params, the flags and
    the mount options (flags win over the parameter file)."""
    from depthnav.io.camera_info import load_camera_info_yaml
    from depthnav.perception.cliff import CliffConfig

    camera = load_camera_info_yaml(args.camera_info) if args.camera_info else None
    values: dict = {}
    mount_kw: dict = {}
    if args.params:
        from depthnav.io.params import read_yaml_mapping
        from depthnav.perception.cliff import parse_cliff_params

        values, mount_kw, warnings = parse_cliff_params(read_yaml_mapping(args.params),
                                                      source=str(args.params))
        for w in warnings:
            print(f"depthnav: warning: {args.params}: {w}")
    for flag, name in (("ground_margin", "ground_margin_m"), ("block_size", "block_size"),
                       ("block_points", "block_points_thresh"), ("range_max", "range_max_m")):
        if getattr(args, flag) is not None:
            values[name] = getattr(args, flag)
    if args.missing_is_cliff:
        values["missing_is_cliff"] = True
    config = CliffConfig(**values)
    mount = mount_from_args(args, required=False)
    if mount is None:
        if "height_m" in mount_kw and "tilt_deg" in mount_kw:
            from depthnav.geometry.mount import SensorMount

            mount = SensorMount.from_degrees(mount_kw["height_m"], mount_kw["tilt_deg"],
                                             mount_kw.get("roll_deg", 0.0))
        else:
            raise ConfigError("the camera mount is needed: give --height and --tilt, --mount, "
                              "or sensor_mount_height / sensor_tilt_angle in --params")
    return camera, mount, config


def run(args: argparse.Namespace) -> int:
    """Detect the negative obstacles (stairs down, holes) in the depth frame of the parsed
    options ``args``; prints a summary (and writes the points, scan and picture asked for).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When ``-o`` does not end in ``.json`` or ``.csv``.
    """
    from depthnav.io.atomic import atomic_group, check_outputs
    from depthnav.io.depth_image import read_depth_file
    from depthnav.perception.cliff import CliffDetector

    check_outputs([o for o in (args.output, args.scan_out, args.plot) if o],
                  [args.input, args.camera_info, getattr(args, "params", None),
                   getattr(args, "mount", None)], force=args.force)
    if args.output and Path(args.output).suffix.lower() not in (".json", ".csv"):
        raise InputError(f"-o must end in .json or .csv, got {args.output}")
    camera, mount, config = build_cliff_settings(args)
    depth = read_depth_file(args.input, expected_shape=camera.shape)
    warn_if_mount_disagrees(depth, camera, mount, depth_scale=args.depth_scale, encoding=None,
                            source=str(args.input))
    det = CliffDetector(camera, mount, config)
    res = det.detect(depth, depth_scale=args.depth_scale)
    sc = res.scan
    n_fin = int(sum(1 for r in sc.ranges if math.isfinite(r)))
    msg = (f"{args.input}: {len(res)} cliff pixels in {res.n_blocks} blocks "
           f"(mount {mount.height_m:.3f} m, {mount.tilt_deg:.2f} deg down)")
    if len(res):
        msg += f"; nearest cliff edge {res.nearest_m:.3f} m; {n_fin} of {len(sc)} bearings"
    print(msg)
    outputs = [o for o in (args.output, args.scan_out, args.plot) if o]
    # the points, the scan and the picture appear together or not at all
    with atomic_group(outputs) as tmp:
        k = 0
        if args.output:
            write_cliff_points(tmp[k], res)
            k += 1
        if args.scan_out:
            from depthnav.io.scan_files import write_scan

            write_scan(tmp[k], sc)
            k += 1
        if args.plot:
            from depthnav.viz.calibration import save_cliff_plot

            save_cliff_plot(tmp[k], depth, res, args.depth_scale)
    for o in outputs:
        print(f"wrote {o}")
    return 0
