"""``depthnav scan``: depth frames (or a bag / folder) -> LaserScan."""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

from depthnav.cli._common import add_mount_arguments, warn_if_mount_disagrees
from depthnav.core.errors import ConfigError, InputError

__all__ = ["build_scan_config", "register", "run"]

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".npy", ".pgm", ".tif", ".tiff")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav scan`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "scan",
        help="convert a depth frame, a folder or a ROS bag into LaserScans",
        description="Convert depth frames into a laser scan: exact projection through the "
        "camera's tilt and roll, floor removal, height band, REP 117 ranges. One image file "
        "writes one scan (.json, .csv, .npz); a bag or folder writes a bag of scans.",
        epilog="examples:\n"
        "  depthnav scan frame.png --camera-info cam.yaml --height 0.8 --tilt 30 -o scan.json\n"
        "  depthnav scan frame.png --camera-info cam.yaml --params laserscan_kinect.yaml "
        "-o scan.csv --debug-image dbg.png --plot top.png\n"
        "  depthnav scan tum/depth.png --camera-info tum.yaml --depth-scale 5000 "
        "--auto-calibrate -o scan.json\n"
        "  depthnav scan run.bag --mount mount.yaml -o scans.mcap",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="depth frame(s) (.png 16-bit, .npy), an image folder or a ROS bag")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="scan file (.json/.csv/.npz) for one frame; .bag/.db3/.mcap otherwise")
    p.add_argument("--camera-info", metavar="CAM.yaml",
                   help="camera_calibration / CameraInfo YAML (bags carry their own)")
    p.add_argument("--depth-scale", type=float, metavar="UNITS",
                   help="integer depth units per metre (default 1000 = mm; TUM PNGs: 5000)")
    p.add_argument("--encoding", choices=("16UC1", "mono16", "32FC1"),
                   help="depth encoding (default: from the array's dtype)")
    p.add_argument("--params", metavar="P.yaml",
                   help="laserscan_kinect / depthimage_to_laserscan / depthnav parameter file "
                        "(ROS 1 flat or ROS 2 node: ros__parameters:)")
    add_mount_arguments(p)
    p.add_argument("--auto-calibrate", action="store_true",
                   help="estimate height/tilt/roll from the floor (FloorTracker)")
    c = p.add_argument_group("conversion (override the parameter file)")
    c.add_argument("--projection", choices=("exact", "column"))
    c.add_argument("--range-min", type=float, metavar="M")
    c.add_argument("--range-max", type=float, metavar="M")
    c.add_argument("--scan-height", type=int, metavar="ROWS")
    c.add_argument("--row-step", type=int, metavar="N")
    c.add_argument("--no-ground-remove", action="store_true", help="keep floor pixels")
    c.add_argument("--ground-margin", type=float, metavar="M")
    c.add_argument("--obstacle-height-max", type=float, metavar="M")
    c.add_argument("--angle-increment", type=float, metavar="DEG", help="bin width, degrees")
    c.add_argument("--frame-id", metavar="ID", help="output_frame_id of the scans")
    c.add_argument("--floor-only", choices=("nan", "inf"),
                   help="a bin that saw only floor nearer than range_max: nan (default, no "
                        "reading) or inf (depthnav 0.1.0, laserscan_kinect: nothing in range)")
    o = p.add_argument_group("outputs")
    o.add_argument("--debug-image", metavar="PNG", help="RGB debug picture (one frame)")
    o.add_argument("--plot", metavar="PNG", help="top-down plot of the scan (one frame)")
    o.add_argument("--force", action="store_true", help="overwrite existing outputs")
    b = p.add_argument_group("bags and folders")
    b.add_argument("--topic", help="depth image topic (default: the only depth stream)")
    b.add_argument("--out-topic", default="/scan_depth", help="LaserScan topic (/scan_depth)")
    b.add_argument("--free-range-topic", metavar="TOPIC",
                   help="also write each bin's free range (how far its band was seen free, m) "
                        "as a LaserScan on TOPIC, for depthnav map --free-range-topic")
    b.add_argument("--copy-topics", action="store_true", help="copy the other topics through")
    b.add_argument("--cliff", action="store_true", help="also write cliff points")
    b.add_argument("--view", action="store_true", help="write a Foxglove-ready MCAP")
    b.add_argument("--skip-bad", action="store_true", help="skip and count unusable frames")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def build_scan_config(args: argparse.Namespace):
    """ScanConfig from defaults < --params file < command-line flags; returns (config, params)."""
    from depthnav.io.params import ScanParams, load_scan_params
    from depthnav.perception.scan import ScanConfig

    params = load_scan_params(args.params) if args.params else ScanParams()
    for w in params.warnings:
        log.warning("%s", w)  # names the file and the key
    fields = dict(params.scan)
    overrides = {
        "projection": args.projection,
        "range_min_m": args.range_min,
        "range_max_m": args.range_max,
        "scan_height": args.scan_height,
        "row_step": args.row_step,
        "ground_margin_m": args.ground_margin,
        "obstacle_height_max_m": args.obstacle_height_max,
        "output_frame_id": args.frame_id,
        "floor_only": getattr(args, "floor_only", None),
    }
    fields.update({k: v for k, v in overrides.items() if v is not None})
    if args.angle_increment is not None:
        fields["angle_increment_rad"] = math.radians(args.angle_increment)
    if args.no_ground_remove:
        fields["ground_remove"] = False
    return ScanConfig(**fields), params


def _mount(args: argparse.Namespace, params, required: bool):
    from depthnav.cli._common import mount_from_args

    if params.mount and getattr(args, "mount", None) is None:
        # the parameter file's sensor_mount_height / sensor_tilt_angle, flags override
        ns = argparse.Namespace(**vars(args))
        if ns.height is None and "height_m" in params.mount:
            ns.height = params.mount["height_m"]
        if ns.tilt is None and "tilt_deg" in params.mount:
            ns.tilt = params.mount["tilt_deg"]
        if ns.roll is None and "roll_deg" in params.mount:
            ns.roll = params.mount["roll_deg"]
        return mount_from_args(ns, required=required)
    return mount_from_args(args, required=required)


def run(args: argparse.Namespace) -> int:
    """Convert the depth input of the parsed options ``args`` (frames, a bag or a folder) to
    LaserScan and write it.

    Returns
    -------
    int
        The exit status: 0, or 2 when no frame of a bag / folder was converted.
    """
    config, params = build_scan_config(args)
    single = len(args.inputs) == 1 and Path(args.inputs[0]).suffix.lower() in IMAGE_SUFFIXES
    mount = _mount(args, params, required=not args.auto_calibrate and single)
    if not single:
        from depthnav.cli import _scan_source

        return _scan_source.run(args, config, mount)
    return _run_single(args, config, mount)


def _run_single(args: argparse.Namespace, config, mount) -> int:
    import numpy as np

    from depthnav.io.atomic import atomic_group, check_outputs
    from depthnav.io.camera_info import load_camera_info_yaml
    from depthnav.io.depth_image import infer_encoding, read_depth_file
    from depthnav.io.scan_files import SCAN_FORMATS, write_scan
    from depthnav.perception.scan import DepthToScan

    out = Path(args.output)
    if out.suffix.lower() not in SCAN_FORMATS:
        raise InputError(
            f"one frame gives one scan: -o must end in {', '.join(SCAN_FORMATS)}, got {out.name}"
        )
    outputs = [out] + [Path(p) for p in (args.debug_image, args.plot) if p]
    check_outputs(outputs, [*args.inputs, args.camera_info, getattr(args, "params", None),
                            getattr(args, "mount", None)], force=args.force)
    if not args.camera_info:
        raise ConfigError("--camera-info is needed for an image file (bags carry their own)")
    camera = load_camera_info_yaml(args.camera_info)
    depth = read_depth_file(args.inputs[0], expected_shape=camera.shape)
    encoding = infer_encoding(depth, args.encoding)
    camera.check_frame(depth.shape)
    if args.auto_calibrate:
        from depthnav.perception.floor_calibration import FloorPrior
        from depthnav.perception.floor_tracker import FloorTracker

        # a given mount is a rough prior (thesis' Algorithm 1); otherwise no prior
        prior = (FloorPrior.rough(mount.height_m, mount.tilt_rad, mount.roll_rad)
                 if mount is not None else FloorPrior.none())
        tracker = FloorTracker(camera, prior=prior)
        est = tracker.update(depth, depth_scale=args.depth_scale, encoding=encoding)
        if est.source != "tracked":
            hint = ""
            if mount is not None:
                hint = "".join(f"; {m}" for m in warn_if_mount_disagrees(
                    depth, camera, mount, depth_scale=args.depth_scale, encoding=encoding,
                    source=str(args.inputs[0])))
            raise InputError(f"auto-calibration failed on {args.inputs[0]}: {est.status}{hint}")
        mount = tracker.mount
        print(f"auto-calibrated: height {mount.height_m:.3f} m, tilt {mount.tilt_deg:.2f} deg, "
              f"roll {mount.roll_deg:.2f} deg ({est.status})")
    else:
        warn_if_mount_disagrees(depth, camera, mount, depth_scale=args.depth_scale,
                                encoding=encoding, source=str(args.inputs[0]))
    conv = DepthToScan(camera, config, mount)
    scan = conv.convert(depth, encoding=encoding, depth_scale=args.depth_scale)
    fin = scan.finite_mask()
    msg = (f"{args.inputs[0]} -> {out}: {len(scan)} bins, {int(fin.sum())} with an obstacle, "
           f"{int(np.isposinf(scan.ranges).sum())} clear (+inf), "
           f"{int(np.isnan(scan.ranges).sum())} without data (NaN)")
    if fin.any():
        i = int(scan.ranges[fin].argmin())
        ang = scan.angles()[fin][i]
        msg += f"; nearest {float(scan.ranges[fin][i]):.3f} m at {math.degrees(ang):+.1f} deg"
    # the scan, the debug image and the plot appear together or not at all
    with atomic_group(outputs) as tmp:
        write_scan(tmp[0], scan)
        k = 1
        if args.debug_image:
            from depthnav.viz.scan_plots import debug_image, save_rgb_png

            save_rgb_png(tmp[k], debug_image(depth, conv, encoding, args.depth_scale))
            k += 1
        if args.plot:
            from depthnav.viz.scan_plots import save_scan_plot

            save_scan_plot(tmp[k], {"depth scan": scan},
                           title=f"{Path(args.inputs[0]).name}: {config.projection} projection")
    print(msg)
    for p in outputs[1:]:
        print(f"wrote {p}")
    return 0


