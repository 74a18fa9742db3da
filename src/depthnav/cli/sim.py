"""``depthnav sim``: render, record and rasterise the simulated world."""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

from depthnav.core.errors import InputError

__all__ = ["register", "run"]

BAG_SUFFIXES = (".bag", ".mcap", ".db3")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``depthnav sim`` and its subcommands (``list``, ``render``, ``drive``, ``map``) to
    ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "sim",
        help="simulated world: render a pose, record a run, rasterise a scene map",
        description="Simulator: shipped scenes (or a scene YAML), a Kinect v1 depth camera, "
        "a Hokuyo URG-04LX laser and the ReMeDi / skid-steer robots.",
        epilog="examples:\n"
        "  depthnav sim list\n"
        "  depthnav sim render --scene table_room --robot remedi --pose 0 0 0 -o out/\n"
        "  depthnav sim drive --scene table_room --robot remedi --path waypoints.yaml -o run/\n"
        "  depthnav sim drive --scene hospital --robot remedi --teleop-script cmds.yaml "
        "-o run.mcap\n"
        "  depthnav sim map --scene table_room --z-min 0.25 --z-max 0.25 -o laser_map.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ssub = p.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)

    ls = ssub.add_parser("list", help="list the shipped scenes and robots")
    ls.set_defaults(func=run_list)

    r = ssub.add_parser(
        "render", help="render one robot pose: depth PNG, laser scan, camera info, mount",
        epilog="example: depthnav sim render --scene table_room --robot remedi "
        "--pose 0 0 0 -o out/",
    )
    _scene_robot(r)
    r.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "YAW_DEG"),
                   help="robot pose in the scene, m m deg (default: the scene's start)")
    _camera_overrides(r)
    r.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    _noise(r)
    r.add_argument("--force", action="store_true", help="overwrite an existing output")
    r.set_defaults(func=run_render)

    d = ssub.add_parser(
        "drive", help="record a run (depth, laser, encoders, IMU, ground truth)",
        epilog="example: depthnav sim drive --scene table_room --robot remedi "
        "--teleop-script cmds.yaml -o run/   (layout: docs/sim.md)",
    )
    _scene_robot(d)
    src = d.add_mutually_exclusive_group(required=True)
    src.add_argument("--path", metavar="WAYPOINTS.yaml",
                     help="waypoints: {waypoints: [[x, y], ...], speed: 0.3, tolerance: 0.15}")
    src.add_argument("--teleop-script", metavar="CMDS.yaml",
                     help="velocity segments: {commands: [{v: 0.3, w: 0.0, duration: 2}, ...]}")
    d.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "YAW_DEG"),
                   help="start pose (default: the scene's start)")
    _camera_overrides(d)
    d.add_argument("--duration", type=float, default=300.0, metavar="S",
                   help="stop after this many simulated seconds (default 300)")
    d.add_argument("--depth-rate", type=float, default=30.0, metavar="HZ",
                   help="depth frame rate (default 30)")
    d.add_argument("--laser-rate", type=float, default=10.0, metavar="HZ",
                   help="laser scan rate (default 10)")
    d.add_argument("--no-depth", action="store_true", help="record no depth frames")
    d.add_argument("--stop-on-collision", action="store_true",
                   help="end the run at the first collision (default: the robot is held, the "
                        "collision steps are recorded, and the run ends after 3 s stuck)")
    d.add_argument("-o", "--output", required=True, metavar="RUN",
                   help="run folder, or a bag (.bag/.mcap/.db3, needs depthnav.apps.sim_bag)")
    _noise(d)
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.add_argument("--force", action="store_true", help="overwrite an existing output")
    d.set_defaults(func=run_drive)

    m = ssub.add_parser(
        "map", help="rasterise a scene into a map_server map (PGM + YAML) for a height band",
        epilog="example: depthnav sim map --scene table_room --z-min 0.25 --z-max 0.25 "
        "-o laser_map.yaml",
    )
    m.add_argument("--scene", default="table_room", help="scene name or YAML (table_room)")
    m.add_argument("--resolution", type=float, default=0.05, metavar="M",
                   help="cell size (default 0.05 m)")
    m.add_argument("--z-min", type=float, default=0.0, metavar="M",
                   help="band bottom (default 0: everything from the floor)")
    m.add_argument("--z-max", type=float, default=None, metavar="M",
                   help="band top (default: no limit); --z-min 0.25 --z-max 0.25 = a laser plane")
    m.add_argument("--holes-free", action="store_true",
                   help="do not mark floor holes (drops) as occupied")
    m.add_argument("-o", "--output", required=True, metavar="MAP.yaml")
    m.add_argument("--force", action="store_true", help="overwrite existing files")
    m.set_defaults(func=run_map)


def _scene_robot(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="table_room",
                   help="shipped scene name or scene YAML (default table_room; see 'sim list')")
    p.add_argument("--robot", default="remedi", choices=("remedi", "skid_steer"),
                   help="robot preset (default remedi)")


def _camera_overrides(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("camera mount override (default: the robot's)")
    g.add_argument("--height", type=float, metavar="M", help="optical centre above the floor")
    g.add_argument("--tilt", type=float, metavar="DEG", help="tilt, positive down")
    g.add_argument("--roll", type=float, metavar="DEG", help="roll, positive right side down")


def _noise(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-noise", action="store_true", help="exact sensors (no noise)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")


def _robot(args: argparse.Namespace):
    from dataclasses import replace

    from depthnav.geometry.mount import SensorMount
    from depthnav.sim.robots import robot_preset

    spec = robot_preset(args.robot)
    m = spec.camera.mount
    if args.height is not None or args.tilt is not None or args.roll is not None:
        mount = SensorMount.from_degrees(
            m.height_m if args.height is None else args.height,
            m.tilt_deg if args.tilt is None else args.tilt,
            m.roll_deg if args.roll is None else args.roll,
        )
        spec = replace(spec, camera=spec.camera.with_mount(mount))
    return spec


def _pose(args: argparse.Namespace, scene) -> tuple[float, float, float]:
    if args.pose is None:
        return scene.start
    x, y, yaw_deg = args.pose
    return (x, y, math.radians(yaw_deg))


def run_list(args: argparse.Namespace) -> int:
    from depthnav.sim.robots import ROBOT_PRESETS
    from depthnav.sim.scene import list_scenes, load_scene

    print("scenes:")
    for name in list_scenes():
        s = load_scene(name)
        print(f"  {name:18s} {len(s.primitives):3d} primitives  {s.description[:60]}")
    print("robots:")
    for name, r in ROBOT_PRESETS.items():
        laser = f"laser at {r.laser.z_m:g} m" if r.laser else "no laser"
        print(f"  {name:18s} {r.drive}, {r.height_m:g} m tall, camera at "
              f"{r.camera.mount.height_m:g} m / {r.camera.mount.tilt_deg:g} deg, {laser}")
    return 0


def run_render(args: argparse.Namespace) -> int:
    from depthnav.cli._common import check_command_outputs
    from depthnav.sim.recorder import write_snapshot
    from depthnav.sim.scene import load_scene

    check_command_outputs([], [args.scene] if Path(args.scene).exists() else [], args.force,
                          folders=[args.output])
    scene = load_scene(args.scene)
    spec = _robot(args)
    snap = write_snapshot(scene, spec, _pose(args, scene), args.output,
                          noise=not args.no_noise, seed=args.seed, force=args.force)
    print(f"wrote {', '.join(snap.files)} to {snap.out_dir}/ "
          f"({snap.depth_valid_fraction:.0%} of pixels with a reading"
          + (f", {snap.laser_finite_beams} laser returns)" if spec.laser else ")"))
    return 0


def run_drive(args: argparse.Namespace) -> int:
    from depthnav.sim.recorder import DriveConfig, load_commands, record_run
    from depthnav.sim.scene import load_scene

    scene = load_scene(args.scene)
    spec = _robot(args)
    commands = load_commands(args.path or args.teleop_script)
    cfg = DriveConfig(depth_rate_hz=args.depth_rate, laser_rate_hz=args.laser_rate,
                      max_duration_s=args.duration, noise=not args.no_noise, seed=args.seed,
                      record_depth=not args.no_depth,
                      stop_on_collision=args.stop_on_collision)
    from depthnav.cli._common import check_command_outputs

    out = Path(args.output)
    to_bag = out.suffix.lower() in BAG_SUFFIXES
    inputs = [args.path or args.teleop_script,
              *([args.scene] if Path(args.scene).exists() else [])]
    if to_bag:
        from depthnav.io.ros._lib import require_rosbags

        require_rosbags("rosbags.rosbag1" if out.suffix.lower() == ".bag"
                        else "rosbags.rosbag2")
        try:
            from depthnav.apps.sim_bag import run_folder_to_bag
        except ImportError:
            raise InputError("bag output needs depthnav.apps.sim_bag; write a run folder "
                             "instead (-o run/)") from None
        check_command_outputs([out], inputs, args.force)
    else:
        check_command_outputs([], inputs, args.force, folders=[out])
    total = getattr(commands, "duration_s", None) or args.duration
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=round(min(total, args.duration), 2), unit="sim s", file=sys.stderr,
                   bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    progress = None

    if bar is not None:
        def progress(t_s: float) -> None:
            bar.update(min(t_s, float(bar.total or 0.0)) - bar.n)
    try:
        if to_bag:
            import shutil

            from depthnav.io.atomic import register_pending, unregister_pending

            # named after the output, and removed (or named) by an interrupt
            td = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".run", dir=out.parent))
            register_pending(td)
            try:
                run_dir = td / "run"
                summary = record_run(scene, spec, commands, run_dir, cfg,
                                     start_pose=_pose(args, scene), progress=progress)
                counts = run_folder_to_bag(run_dir, out, force=args.force)
            finally:
                shutil.rmtree(td, ignore_errors=True)
                if not td.exists():
                    unregister_pending(td)
        else:
            summary = record_run(scene, spec, commands, out, cfg, start_pose=_pose(args, scene),
                                 force=args.force, progress=progress)
            counts = None
    finally:
        if bar is not None:
            bar.close()
    x, y, yaw = summary.final_pose
    ox, oy, oyaw = summary.final_odom_pose
    laser = f"{summary.laser_scans} laser scans" if spec.laser else "no laser"
    print(f"recorded {summary.duration_s:.2f} s: {summary.depth_frames} depth frames, "
          f"{laser}, {summary.steps} odometry/IMU samples, "
          f"{summary.collisions} collision steps -> {out}")
    print(f"final pose x={x:.3f} y={y:.3f} yaw={math.degrees(yaw):.1f} deg; "
          f"odometry x={ox:.3f} y={oy:.3f} yaw={math.degrees(oyaw):.1f} deg (odom frame)"
          + {"end": "", "duration": "; stopped at --duration before the end",
             "collision": "; stopped at the first collision (--stop-on-collision)",
             "stuck": "; stopped: held by a collision for 3 s"}[summary.stop_reason])
    if counts:
        print("bag topics: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    return 0


def run_map(args: argparse.Namespace) -> int:
    from depthnav.sim.maps import save_scene_map
    from depthnav.sim.scene import load_scene

    scene = load_scene(args.scene)
    z_max = math.inf if args.z_max is None else args.z_max
    img = save_scene_map(scene, args.output, args.resolution, args.z_min, z_max,
                         holes_occupied=not args.holes_free, force=args.force)
    band = f"{args.z_min:g} .. {'inf' if args.z_max is None else f'{args.z_max:g}'} m"
    print(f"wrote {args.output} and {img} (scene {scene.name}, band {band}, "
          f"{args.resolution:g} m cells)")
    return 0


def run(args: argparse.Namespace) -> int:  # pragma: no cover - dispatch via set_defaults
    """Run the ``depthnav sim`` subcommand chosen in ``args`` (its ``func``); returns its exit
    status."""
    return int(args.func(args))
