"""``depthnav mount``: dead zones and detection heights of a mount; Table 4.1; mount search."""

from __future__ import annotations

import argparse
import math

from depthnav.core.errors import ConfigError

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav mount`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "mount",
        help="where to mount the camera: dead zone, highest point seen, Table 4.1, search",
        description="Mount analysis of the thesis (ch. 4.5): the lower dead zone (4.9) and the "
        "highest point seen at a distance (4.10), with the thesis' symmetric field of view and "
        "exactly from a camera model.",
        epilog="examples:\n  depthnav mount --height 1.4 --tilt 30 --distance 0.5 1.0\n"
        "  depthnav mount --thesis-table\n"
        "  depthnav mount --recommend --robot-height 1.5 --see-height 0.05 --at 1.0 "
        "--stop-distance 2.5\n  depthnav mount --height 1.25 --tilt 30 --plot side.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--height", type=float, metavar="M", help="optical centre above floor, m")
    p.add_argument("--tilt", type=float, metavar="DEG", help="tilt, degrees, positive down")
    fov = p.add_mutually_exclusive_group()
    fov.add_argument("--fov-v", type=float, metavar="DEG",
                     help="vertical field of view, degrees (default 43, Kinect v1)")
    fov.add_argument("--camera-info", metavar="CAM.yaml", help="camera info for exact FOV edges")
    p.add_argument("--distance", type=float, nargs="+", default=[0.5, 1.0], metavar="M",
                   help="distances for the highest point seen (default 0.5 1.0)")
    p.add_argument("--h1", type=float, default=0.0, metavar="M",
                   help="height of the plane for the dead zone (default 0 = floor)")
    p.add_argument("--thesis-table", action="store_true", help="print the thesis' Table 4.1")
    p.add_argument("--plot", metavar="PNG", help="write a side view of the mount")
    r = p.add_argument_group("mount search (--recommend)")
    r.add_argument("--recommend", action="store_true", help="search height and tilt")
    r.add_argument("--robot-height", type=float, metavar="M", help="robot's full height, m")
    r.add_argument("--see-height", type=float, metavar="M", help="lowest obstacle to see, m")
    r.add_argument("--at", type=float, metavar="M", help="...at this distance or nearer, m")
    r.add_argument("--stop-distance", type=float, metavar="M",
                   help="see the robot's full height at this distance (default --at)")
    r.add_argument("--height-range", type=float, nargs=2, metavar=("MIN", "MAX"),
                   help="mount heights to search, m (default 0.1 .. robot height)")
    r.add_argument("--min-depth", type=float, default=0.5, metavar="M",
                   help="camera's minimum depth, m (default 0.5, Kinect v1 in practice)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the dead zones and detection heights of the mount of the parsed options ``args``
    (or the thesis' Table 4.1, or the recommended mount with ``--recommend``).

    Returns
    -------
    int
        The exit status: 0, or 1 when no mount meets every need of ``--recommend``.

    Raises
    ------
    ConfigError
        When the field of view is not in (0, 180) deg, or the mount or the needs of
        ``--recommend`` are missing.
    """
    from depthnav.geometry import placement as pl
    from depthnav.geometry.camera import CameraModel
    from depthnav.geometry.mount import SensorMount
    from depthnav.io.camera_info import load_camera_info_yaml

    if args.fov_v is not None and not 0.0 < args.fov_v < 180.0:
        raise ConfigError(f"--fov-v is the vertical field of view in degrees, 0 < fov < 180; "
                          f"got {args.fov_v:g}")
    if args.thesis_table:
        fov = math.radians(args.fov_v if args.fov_v is not None else 43.0)
        print(f"Table 4.1 (theta_v = {math.degrees(fov):.1f} deg): computed | thesis")
        print(f"{'h [m]':>6} {'tilt [deg]':>10} {'l1 [m]':>7} {'d_m [m]':>15} {'h_max [m]':>15}")
        for (h, a, l1, dm, hm), t in zip(pl.thesis_table(fov), pl.THESIS_TABLE_4_1, strict=True):
            print(f"{h:6.1f} {a:10.1f} {l1:7.1f} {dm:7.2f} | {t[3]:5.2f} {hm:7.2f} | {t[4]:5.2f}")
        return 0
    camera = None
    if args.camera_info:
        camera = load_camera_info_yaml(args.camera_info)
    fov_v = math.radians(args.fov_v) if args.fov_v is not None else (
        camera.fov_v_rad if camera else math.radians(43.0))
    if camera is None:
        # a symmetric pinhole with the requested vertical FOV (Kinect-like 640 x 480)
        fy = 240.0 / math.tan(fov_v / 2)
        camera = CameraModel(640, 480, fy, fy, 319.5, 239.5)
    if args.recommend:
        missing = [n for n in ("robot_height", "see_height", "at") if getattr(args, n) is None]
        if missing:
            raise ConfigError("--recommend needs " + ", ".join("--" + m.replace("_", "-")
                                                             for m in missing))
        rec = pl.recommend_mount(
            camera, args.robot_height, args.see_height, args.at,
            stop_distance_m=args.stop_distance,
            height_range_m=tuple(args.height_range) if args.height_range else None,
            min_depth_m=args.min_depth,
        )
        if not rec.feasible:
            print(f"no mount meets every need: {rec.explanation}")
            return 1
        print(f"recommended: {rec.explanation}")
        return 0
    if args.height is None or args.tilt is None:
        raise ConfigError("give --height and --tilt (or --thesis-table, or --recommend)")
    mount = SensorMount.from_degrees(args.height, args.tilt)
    up, down = pl.fov_edges_rad(camera)
    print(f"mount: height {mount.height_m:.3f} m, tilt {mount.tilt_deg:.2f} deg; vertical FOV "
          f"{math.degrees(fov_v):.2f} deg (exact edges: {math.degrees(up):.2f} up, "
          f"{math.degrees(down):.2f} down)")
    dz = pl.dead_zone_m(mount.height_m, mount.tilt_rad, fov_v, args.h1)
    dze = pl.dead_zone_exact_m(camera, mount, args.h1)
    print(f"lower dead zone at {args.h1:.2f} m (4.9): {dz:.3f} m   exact: {dze:.3f} m")
    print(f"floor seen up to: {pl.floor_reach_m(camera, mount):.3f} m")
    print(f"{'distance [m]':>12} {'h_max (4.10) [m]':>17} {'h_max exact [m]':>16}")
    for d in args.distance:
        hm = pl.max_detection_height_m(mount.height_m, mount.tilt_rad, fov_v, d)
        hme = pl.max_detection_height_exact_m(camera, mount, d)
        print(f"{d:12.2f} {hm:17.3f} {hme:16.3f}")
    if args.plot:
        from depthnav.viz.mount_plots import save_side_view

        save_side_view(args.plot, camera, mount, min_depth_m=0.5)
        print(f"wrote {args.plot}")
    return 0
