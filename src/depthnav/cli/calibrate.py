"""``depthnav calibrate``: camera height, tilt and roll from the floor (one frame or a stream)."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from typing import Any

from depthnav.core.errors import ConfigError, InputError

__all__ = ["build_prior", "register", "run"]

#: frames listed one per line up to this many; beyond, every n-th
_LIST_MAX = 60


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav calibrate`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "calibrate",
        help="estimate the camera's height, tilt and roll from the floor",
        description="Fit the floor plane (RANSAC + noise-weighted least squares) in depth "
        "frames and report the camera's height, tilt (positive down) and roll (positive when "
        "the image's right side dips) with their standard errors and a status (ok, "
        "too_few_floor_points, ambiguous, ill_conditioned). Several frames, a folder or a bag "
        "run the floor tracker (moving average) over the stream. Exit code 1 when no "
        "estimate could be made.",
        epilog="examples:\n"
        "  depthnav calibrate frame.png --camera-info cam.yaml --out mount.yaml\n"
        "  depthnav calibrate tum/TUM_depth.png --camera-info tum.yaml --depth-scale 5000 "
        "--height-range 0.3 2.0 --tilt-range 0 60 --debug-image dbg.png\n"
        "  depthnav calibrate run.bag --window 100 --median --plot calib.png --out mount.yaml\n"
        "then: depthnav scan frame.png --camera-info cam.yaml --mount mount.yaml -o scan.json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="FRAME",
                   help="depth frame(s) (.png 16-bit, .npy), an image folder or a ROS bag")
    p.add_argument("--camera-info", metavar="CAM.yaml",
                   help="camera_calibration / CameraInfo YAML (bags carry their own)")
    p.add_argument("--depth-scale", type=float, metavar="UNITS",
                   help="16-bit depth units per metre (default 1000 = mm; TUM: 5000)")
    p.add_argument("--topic", metavar="TOPIC", help="depth image topic of a bag")
    g = p.add_argument_group("prior (default: none beyond 'above the floor, looking forward "
                             "or down')")
    g.add_argument("--height-range", nargs=2, type=float, metavar=("MIN", "MAX"),
                   help="camera height range, m (depth_sensor_pose mount_height_min/max)")
    g.add_argument("--tilt-range", nargs=2, type=float, metavar=("MIN", "MAX"),
                   help="tilt range, deg, positive down (tilt_angle_min/max)")
    g.add_argument("--roll-max", type=float, metavar="DEG",
                   help="|roll| limit with ranges, deg (default 10)")
    g.add_argument("--rough", nargs=2, type=float, metavar=("HEIGHT", "TILT"),
                   help="rough height (m) and tilt (deg) with tolerances (thesis Algorithm 1)")
    g.add_argument("--tolerance", nargs=2, type=float, metavar=("DH", "DTILT"),
                   default=(0.1, 5.0), help="tolerances of --rough: m and deg (0.1 5)")
    g.add_argument("--params", metavar="P.yaml",
                   help="depth_sensor_pose parameter file (ROS 1 flat or ROS 2 layout)")
    t = p.add_argument_group("stream (several frames, folder, bag)")
    t.add_argument("--window", type=int, default=100, metavar="N",
                   help="moving-average window in good frames (thesis: 100)")
    t.add_argument("--median", action="store_true", help="moving median instead of mean")
    o = p.add_argument_group("output")
    o.add_argument("--out", metavar="MOUNT.yaml",
                   help="write sensor_mount_height / sensor_tilt_angle / sensor_roll_angle "
                        "(+ _std) for 'depthnav scan --mount'; only when the status is ok")
    o.add_argument("--force", action="store_true", help="overwrite existing outputs")
    o.add_argument("--debug-image", metavar="DBG.png",
                   help="candidates (blue) and inliers (green) over the depth (last frame)")
    o.add_argument("--plot", metavar="PLOT.png",
                   help="estimate over the frames (stream) or the debug image (one frame)")
    p.add_argument("--seed", type=int, default=0, help="RANSAC seed (0)")
    p.add_argument("--threads", type=int, metavar="N",
                   help="threads numpy's BLAS may use per frame (default 1)")
    p.set_defaults(func=run)


def build_prior(args: argparse.Namespace):
    """FloorPrior and FloorCalibrationConfig from --params / --rough / ranges (flags win)."""
    from depthnav.perception.floor_calibration import FloorCalibrationConfig, FloorPrior

    prior = FloorPrior.none()
    config = FloorCalibrationConfig()
    warnings: list[str] = []
    if args.params:
        from depthnav.io.params import read_yaml_mapping

        data = read_yaml_mapping(args.params)
        prior, w1 = FloorPrior.from_ros_params(data)
        config, _ = FloorCalibrationConfig.from_ros_params(data)
        warnings += [f"{args.params}: {w}" for w in w1]
    if getattr(args, "threads", None) is not None:
        config = replace(config, threads=args.threads)
    if args.rough is not None:
        if args.height_range or args.tilt_range:
            raise ConfigError("give either --rough or --height-range/--tilt-range, not both")
        h, tilt = args.rough
        dh, dt = args.tolerance
        prior = FloorPrior.rough(h, math.radians(tilt), height_tol_m=dh,
                                 tilt_tol_rad=math.radians(dt))
    elif args.height_range or args.tilt_range or args.roll_max is not None:
        hr = args.height_range or (prior.height_min_m, prior.height_max_m)
        tr = args.tilt_range or (math.degrees(prior.tilt_min_rad),
                                 math.degrees(prior.tilt_max_rad))
        rm = 10.0 if args.roll_max is None else args.roll_max
        prior = FloorPrior.ranges(hr[0], hr[1], math.radians(tr[0]), math.radians(tr[1]),
                                  math.radians(rm))
    return prior, config, warnings


def _fmt(res) -> list[str]:
    """Lines describing one FloorCalibration."""
    lines = [f"status {res.status}: {res.message}"]
    if res.has_estimate:
        lines += [
            f"  height {res.height_m:.4f} m   +- {res.height_std_m * 1000:.1f} mm",
            f"  tilt   {math.degrees(res.tilt_rad):8.3f} deg +- "
            f"{math.degrees(res.tilt_std_rad):.3f} (positive down)",
            f"  roll   {math.degrees(res.roll_rad):8.3f} deg +- "
            f"{math.degrees(res.roll_std_rad):.3f} (positive: right side dips)",
            f"  inliers {res.inlier_count} of {res.candidate_count} candidates "
            f"({100 * res.inlier_ratio:.0f}%), residual RMS {res.residual_rms_m * 1000:.1f} mm",
        ]
    return lines


def _check_outputs(args: argparse.Namespace) -> None:
    from depthnav.cli._common import check_command_outputs

    check_command_outputs([args.out, args.debug_image, args.plot],
                          [*args.inputs, getattr(args, "camera_info", None),
                           getattr(args, "params", None)], args.force)


def run(args: argparse.Namespace) -> int:
    """Estimate the camera's height (m), tilt and roll from the floor in one frame or, over a
    stream, tracked, with the parsed options ``args``; prints the estimate (and writes the
    outputs asked for).

    Returns
    -------
    int
        The exit status: 0, or 1 when there is no estimate (no usable floor).

    Raises
    ------
    ConfigError
        When ``--window`` is below 1 (and for other invalid options).
    """
    from depthnav.io.camera_info import load_camera_info_yaml
    from depthnav.io.sources import open_depth_source

    prior, config, warnings = build_prior(args)
    for w in warnings:
        print(f"depthnav: warning: {w}", file=sys.stderr)
    _check_outputs(args)
    if args.window < 1:
        raise ConfigError(f"--window must be >= 1, got {args.window}")
    camera = load_camera_info_yaml(args.camera_info) if args.camera_info else None
    source = open_depth_source(args.inputs, topic=args.topic, depth_scale=args.depth_scale,
                               camera=camera, skip_bad=True)
    with source:
        n_total = source.count
        if n_total == 1 and source.kind == "files":
            return _single(args, source, camera, prior, config)
        return _stream(args, source, camera, prior, config)


def _single(args, source, camera, prior, config) -> int:
    from depthnav.perception.floor_calibration import calibrate_floor

    frames = list(source)
    if not frames:
        raise InputError("; ".join(source.problems) or "no readable depth frame")
    f = frames[0]
    cam = f.camera or camera
    if cam is None:
        raise ConfigError("--camera-info is needed for image files (bags carry their own)")
    res = calibrate_floor(f.depth, cam, prior, config, depth_scale=f.depth_scale,
                          encoding=f.encoding, seed=args.seed)
    print(f"{f.source_name or args.inputs[0]}: " + "\n".join(_fmt(res)))
    dbg = args.debug_image or args.plot
    if dbg:
        from depthnav.viz.calibration import calibration_debug_image
        from depthnav.viz.scan_plots import save_rgb_png

        for path in {p for p in (args.debug_image, args.plot) if p}:
            save_rgb_png(path, calibration_debug_image(f.depth, res, f.depth_scale))
            print(f"wrote {path}")
    if not res.ok:
        from depthnav.perception.mount_check import likely_depth_scale

        guess = likely_depth_scale(f.depth, cam, prior, f.depth_scale)
        if guess is not None:
            units, m = guess
            print(f"depthnav: warning: with --depth-scale {units:g} (now {f.depth_scale or 1000:g} "
                  f"units per metre) the floor fits: height {m.height_m:.3f} m, tilt "
                  f"{m.tilt_deg:.2f} deg", file=sys.stderr)
        if args.out:
            print(f"not writing {args.out}: status {res.status}", file=sys.stderr)
        return 1
    if args.out:
        _write_mount(args.out, res.mount, res.std)
    return 0


def _write_mount(path: str, mount, std: dict[str, float]) -> None:
    from depthnav.io.params import save_mount_yaml

    save_mount_yaml(path, mount, std=std)
    print(f"wrote {path} (depthnav scan ... --mount {path})")


def _stream(args, source, camera, prior, config) -> int:
    from depthnav.perception.floor_stream import track_floor
    from depthnav.perception.floor_tracker import TrackerConfig

    tcfg = TrackerConfig(window=args.window, method="median" if args.median else "mean")
    estimates: list[Any] = []
    bad: list[str] = []
    last: tuple[Any, Any] | None = None
    n = source.count
    every = 1 if (n is None or n <= _LIST_MAX) else max(1, n // _LIST_MAX)
    print(f"{source.describe()}")
    print("frame  status                 height m  tilt deg  roll deg | tracked h / tilt / roll")
    for f, est in track_floor(source, camera, prior, config, tcfg, seed=args.seed):
        if last is not None:  # keep the pixel masks (0.6 MB a VGA frame) of the last only
            prev = estimates[-1]
            estimates[-1] = replace(prev, frame=replace(prev.frame, candidate_mask=None,
                                                        inlier_mask=None))
        estimates.append(est)
        last = (f, est)
        r = est.frame
        name = f.source_name or str(f.index)
        if not r.ok:
            bad.append(f"{name}: {r.status} ({r.message})")
        if len(estimates) % every == 0 or est.jump or not r.ok:
            cur = est.mount
            raw = (f"{r.height_m:8.3f}  {math.degrees(r.tilt_rad):8.2f}  "
                   f"{math.degrees(r.roll_rad):8.2f}" if r.has_estimate else " " * 28)
            tr = ("-" if cur is None else
                  f"{cur.height_m:.3f} / {cur.tilt_deg:.2f} / {cur.roll_deg:.2f} ({est.source})")
            flag = "  JUMP" if est.jump else ("  outlier" if est.outlier else "")
            print(f"{f.index:5d}  {r.status:21s}  {raw} | {tr}{flag}")
    for problem in source.problems:
        bad.append(problem)
    if not estimates:
        raise InputError("; ".join(source.problems) or "no readable depth frame")
    print(f"frames: {len(estimates)}, used {sum(e.frame_used for e in estimates)}, "
          f"jumps {sum(e.jump for e in estimates)}, unusable {len(bad)}")
    if bad:
        print("frames that could not be used:")
        for b in bad[:20]:
            print(f"  {b}")
        if len(bad) > 20:
            print(f"  ... and {len(bad) - 20} more")
    assert last is not None  # at least one frame was read
    f, est = last
    if args.debug_image:
        from depthnav.viz.calibration import calibration_debug_image
        from depthnav.viz.scan_plots import save_rgb_png

        save_rgb_png(args.debug_image, calibration_debug_image(f.depth, est.frame,
                                                                f.depth_scale))
        print(f"wrote {args.debug_image} (last frame)")
    if args.plot:
        from depthnav.viz.calibration import save_tracker_plot

        save_tracker_plot(args.plot, estimates, title=f"depthnav calibrate: {source.describe()}")
        print(f"wrote {args.plot}")
    if est.source != "tracked":
        print("no estimate: no frame had a usable floor", file=sys.stderr)
        return 1
    m = est.mount
    assert m is not None  # a tracked estimate has a mount
    print(f"estimate ({est.window_count} frames in the window, {tcfg.method}): "
          f"height {m.height_m:.4f} m +- {est.height_std_m * 1000:.1f} mm, "
          f"tilt {m.tilt_deg:.3f} +- {math.degrees(est.tilt_std_rad):.3f} deg, "
          f"roll {m.roll_deg:.3f} +- {math.degrees(est.roll_std_rad):.3f} deg")
    if args.out:
        _write_mount(args.out, m, {"height_m": est.height_std_m, "tilt_rad": est.tilt_std_rad,
                                   "roll_rad": est.roll_std_rad})
    return 0

