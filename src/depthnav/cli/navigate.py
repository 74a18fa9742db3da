"""``depthnav navigate``: one simulated navigation goal, end to end, recorded to a run folder."""

from __future__ import annotations

import argparse
import math
import sys

__all__ = ["register", "run"]

#: output suffixes recorded as a ROS bag (depthnav.apps.sim_bag) instead of a run folder
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav navigate`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    from depthnav.localization.protocol import POSE_SOURCES

    p = sub.add_parser(
        "navigate",
        help="drive a simulated robot to a goal: sensors -> costmaps -> planner -> DWA",
        description="Run one navigation goal in the simulator: the laser and/or the depth "
        "camera (converted to a LaserScan by depthnav) feed layered costmaps, the global "
        "planner plans on the laser-plane map, DWA follows the plan, move_base-style recovery "
        "handles failures.  Writes the run folder (the simulator's layout plus report.yaml and "
        "navigation.png) and prints the outcome, time, path length, minimum clearance to every "
        "obstacle and collisions.",
        epilog="examples:\n  depthnav navigate --scene table_room --robot remedi --goal 4 0.3 "
        "--sensors laser -o run_laser/\n"
        "  depthnav navigate --scene table_room --robot remedi --goal 4 0.3 "
        "--sensors laser+depth --seed 3 -o run/\n"
        "  depthnav navigate --goal 4 0.3 --nav-config move_base_params.yaml "
        "costmap_common_params.yaml dwa_local_planner_params.yaml -o run/",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scene", default="table_room", help="scene name or YAML (default table_room)")
    p.add_argument("--robot", default="remedi", choices=("remedi", "skid_steer"),
                   help="robot preset (default remedi)")
    p.add_argument("--goal", type=float, nargs="+", required=True, metavar="X Y [YAW_DEG]",
                   help="goal position in the scene frame, m, and optional yaw in degrees")
    p.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "YAW_DEG"),
                   help="start pose (default: the scene's start)")
    p.add_argument("--sensors", default="laser+depth", choices=("laser", "laser+depth", "depth"),
                   help="what feeds the costmaps (default laser+depth)")
    p.add_argument("--seed", type=int, default=0, help="noise / slip seed (default 0)")
    p.add_argument("--localizer", "--pose-source", dest="pose_source", default="ground_truth",
                   choices=POSE_SOURCES,
                   help="pose the navigator and the costmaps use: the simulator's truth "
                        "(default), its odometry, or an estimator (ekf / ukf: odometry + IMU; "
                        "amcl: laser; amcl2: the converted depth scan)")
    p.add_argument("--preset", default=None,
                   help="navigation preset: remedi (thesis appendix C as listed), "
                        "remedi_layers (the same, the Kinect in its own obstacle layer; default "
                        "for remedi), skid_steer")
    p.add_argument("--nav-config", nargs="+", metavar="ROS.yaml",
                   help="ROS parameter files (move_base tree; costmap_common*.yaml into both "
                        "costmaps) instead of a preset")
    p.add_argument("--footprint", default="config", choices=("robot", "config"),
                   help="config: the configuration's footprint (the thesis' +-0.28 m square); "
                        "robot: the simulated robot's outline (default config)")
    p.add_argument("--teleop", type=float, nargs=4, action="append",
                   metavar=("T_S", "V", "W", "DURATION_S"),
                   help="a joystick segment (m/s, rad/s) from T_S for DURATION_S seconds; the "
                        "velocity mux prefers it over navigation (repeatable)")
    p.add_argument("--time-limit", type=float, default=120.0, metavar="S",
                   help="abort after this much simulated time (default 120 s)")
    p.add_argument("--camera-rate", type=float, default=5.0, metavar="HZ",
                   help="depth frames per second rendered (default 5)")
    p.add_argument("--full-resolution", action="store_true",
                   help="render 640 x 480 depth frames (default 320 x 240, 4x faster)")
    p.add_argument("--no-noise", action="store_true", help="switch sensor / odometry noise off")
    p.add_argument("--no-depth-frames", action="store_true",
                   help="do not store the depth frames in the run folder")
    p.add_argument("-o", "--output", required=True, metavar="DIR|BAG",
                   help="run folder to write; a .bag / .mcap / .db3 name records a ROS bag "
                        "instead (plus <name>.png and <name>.report.yaml)")
    p.add_argument("--force", action="store_true", help="overwrite a non-empty output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Drive the simulated robot to the goal of the parsed options ``args`` and record the run
    to a run folder.

    Returns
    -------
    int
        The exit status: 0 when the goal was reached, 1 otherwise.

    Raises
    ------
    ConfigError
        When ``--goal`` is not ``X Y [YAW_DEG]`` (m, m, deg) or a pose lies outside the
        scene's map.
    InputError
        When a bag output is asked for and the bag writer is unavailable.
    """
    from depthnav.apps.navigation import NavRunConfig, run_navigation, write_run
    from depthnav.core.errors import ConfigError

    if len(args.goal) not in (2, 3):
        raise ConfigError(f"--goal takes X Y [YAW_DEG], got {len(args.goal)} numbers")
    goal = tuple(args.goal[:2]) + ((math.radians(args.goal[2]),) if len(args.goal) == 3 else ())
    start = None
    if args.start is not None:
        start = (args.start[0], args.start[1], math.radians(args.start[2]))
    from pathlib import Path

    from depthnav.cli._common import check_command_outputs
    from depthnav.core.errors import InputError
    from depthnav.sim.scene import load_scene

    out = Path(args.output)
    inputs = [*(args.nav_config or ()), *([args.scene] if Path(args.scene).exists() else [])]
    if out.suffix in BAG_SUFFIXES:  # the bag and its two side files, all before simulating
        from depthnav.io.ros._lib import require_rosbags

        require_rosbags("rosbags.rosbag1" if out.suffix == ".bag" else "rosbags.rosbag2")
        try:
            import depthnav.apps.sim_bag  # noqa: F401 - fail before the work, not after
        except ImportError:
            raise InputError("bag output needs depthnav.apps.sim_bag; write a run folder "
                             "instead (-o run/)") from None
        check_command_outputs([out, out.with_suffix(".png"), out.with_suffix(".report.yaml")],
                              inputs, args.force)
    else:
        check_command_outputs([], inputs, args.force, folders=[out])
    scene = load_scene(args.scene)
    x0, y0, x1, y1 = scene.bounds
    for what, (x, y) in (("goal", goal[:2]), ("start", (start or scene.start)[:2])):
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ConfigError(f"--{what} ({x:g}, {y:g}) is outside the map of scene "
                              f"{scene.name!r}: x {x0:g} .. {x1:g}, y {y0:g} .. {y1:g} m")
    cfg = NavRunConfig(
        goal=goal, scene=args.scene, robot=args.robot, start=start, sensors=args.sensors,
        seed=args.seed, pose_source=args.pose_source, preset=args.preset,
        config_files=tuple(args.nav_config or ()), footprint=args.footprint,
        time_limit_s=args.time_limit, camera_rate_hz=args.camera_rate,
        camera_scale=1 if args.full_resolution else 2, noise=not args.no_noise,
        record_depth=not args.no_depth_frames,
        teleop=tuple(tuple(seg) for seg in (args.teleop or ())))
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=round(args.time_limit), unit="sim s", file=sys.stderr, leave=False)

    def progress(t: float) -> None:
        if bar is not None and int(t) > bar.n:
            bar.update(int(t) - bar.n)

    try:
        result = run_navigation(cfg, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    if out.suffix in BAG_SUFFIXES:
        import shutil
        import tempfile

        from depthnav.apps.sim_bag import run_folder_to_bag
        from depthnav.io.atomic import (
            atomic_group,
            register_pending,
            unregister_pending,
        )

        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".run", dir=out.parent))
        register_pending(tmp)  # an interrupt removes it (or names it)
        bag_existed = out.exists() or out.is_symlink()
        try:
            write_run(result, tmp / "run", force=True)
            # the bag, its picture and its report appear together or not at all
            sides = [out.with_suffix(".png"), out.with_suffix(".report.yaml")]
            with atomic_group(sides) as (t_png, t_report):  # claimed above
                shutil.copyfile(tmp / "run" / "navigation.png", t_png)
                shutil.copyfile(tmp / "run" / "report.yaml", t_report)
                run_folder_to_bag(tmp / "run", out, force=args.force)
        except BaseException:
            if not bag_existed and (out.exists() or out.is_symlink()):
                if out.is_dir() and not out.is_symlink():
                    shutil.rmtree(out, ignore_errors=True)
                else:
                    out.unlink(missing_ok=True)
            raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
            if not tmp.exists():
                unregister_pending(tmp)
    else:
        write_run(result, out, force=args.force)
    rep = result.report()
    print(f"outcome: {rep['outcome']} ({rep['reason']})")
    print(f"time: {rep['time_s']:.1f} s simulated in {rep['wall_time_s']:.1f} s "
          f"({rep['real_time_factor']:.0f}x real time)")
    print(f"path length: {rep['path_length_m']:.2f} m; final distance to the goal "
          f"{rep['goal_distance_m']:.2f} m")
    if rep["recoveries"]:
        print(f"recoveries: {', '.join(rep['recoveries'])}")
    print(f"collisions: {rep['collisions']}"
          + (f" ({', '.join(rep['collided_with'])})" if rep["collided_with"] else ""))
    print("minimum clearance [m]: " + ", ".join(f"{k} {v:.2f}"
                                                for k, v in rep["min_clearance_m"].items()))
    if out.suffix in BAG_SUFFIXES:
        print(f"wrote {out} (+ {out.with_suffix('.png').name}, "
              f"{out.with_suffix('.report.yaml').name})")
    else:
        print(f"wrote {out}/ (report.yaml, navigation.png, ground_truth.csv, ...)")
    return 0 if result.reached else 1
