"""``depthnav view SOURCE``: stream scans, depth, debug images and the floor fit to Foxglove.

SOURCE is what ``depthnav scan`` reads (a ROS bag, an image / TUM folder, depth frames, a
simulator run folder), or ``--sim SCENE``: the simulated Kinect turning on the spot.  Each
frame is converted (``DepthToScan``) with the given mount or, with ``--auto-calibrate`` (or
no mount given), the mount tracked from the floor (``FloorTracker``), and streamed by
:class:`depthnav.viz.live_view.LiveView` on ``ws://127.0.0.1:PORT`` at ``--rate`` frames
per second.  Nothing is written.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import logging
import math
import time
import types
from typing import Any

from depthnav.cli._common import add_mount_arguments, mount_from_args
from depthnav.core.errors import ConfigError, InputError

__all__ = ["register", "run"]

log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav view`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "view",
        help="stream scans, depth, debug images and the floor fit to the Foxglove app",
        description="Streams a bag / folder / frames through the converter to the Foxglove app "
        "over a WebSocket on 127.0.0.1 (foxglove-sdk). Topics: /scan, /depth, /debug_image, "
        "/tf (floor -> camera), /mount (JSON).",
        epilog="examples:\n"
        "  depthnav view run.bag --mount mount.yaml            then ws://127.0.0.1:8765\n"
        "  depthnav view TUM_folder/ --camera-info tum.yaml --auto-calibrate --loop\n"
        "  depthnav view sim_run/ --height 0.8 --tilt 25 --rate 10\n"
        "  depthnav view --sim table_room --pose 0 0 0 --height 0.8 --tilt 25",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="*", metavar="SOURCE",
                   help="ROS bag, image / TUM / simulator-run folder, or depth frames")
    p.add_argument("--sim", metavar="SCENE",
                   help="instead of SOURCE: the simulated Kinect in SCENE (a shipped name or a "
                   "YAML file), turning on the spot at --pose")
    p.add_argument("--pose", nargs=3, type=float, default=(0.0, 0.0, 0.0),
                   metavar=("X", "Y", "YAW_DEG"), help="--sim: camera position (m) and heading")
    p.add_argument("--spin", type=float, default=10.0, metavar="DEG_PER_S",
                   help="--sim: turn rate (10 deg/s; 0: still)")
    p.add_argument("--camera-info", metavar="CAM.yaml", help="intrinsics (required for files)")
    p.add_argument("--depth-scale", type=float, metavar="UNITS",
                   help="16-bit depth units per metre (default 1000; TUM 5000)")
    p.add_argument("--topic", metavar="TOPIC", help="depth topic of a bag")
    add_mount_arguments(p)
    p.add_argument("--auto-calibrate", action="store_true",
                   help="track the mount from the floor (the given mount is the prior)")
    p.add_argument("--range-max", type=float, default=5.0, metavar="M", help="(5.0)")
    p.add_argument("--port", type=int, default=8765, help="WebSocket port on 127.0.0.1 (8765)")
    p.add_argument("--rate", type=float, default=10.0, metavar="HZ",
                   help="frames per second streamed (10)")
    p.add_argument("--loop", action="store_true", help="start over at the end of the source")
    p.add_argument("--frames", type=int, default=None, metavar="N",
                   help="stop after N frames (default: the whole source, then keep serving "
                   "until Ctrl-C)")
    p.add_argument("--exit-at-end", action="store_true",
                   help="stop serving when the source ends (instead of waiting for Ctrl-C)")
    p.set_defaults(func=run)


def _stream(args: argparse.Namespace, view, camera, mount) -> int:
    from depthnav.io.sources import open_depth_source
    from depthnav.perception.floor_calibration import FloorPrior
    from depthnav.perception.floor_tracker import FloorTracker
    from depthnav.perception.scan import DepthToScan, ScanConfig

    cfg = ScanConfig(range_max_m=args.range_max)
    conv = None
    tracker = None
    sent = 0
    period = 1.0 / args.rate
    t_next = time.monotonic()
    while True:
        src: Any
        if args.sim:
            src = contextlib.nullcontext(_sim_frames(args, mount, period))
        else:
            src = open_depth_source(args.inputs if len(args.inputs) > 1 else args.inputs[0],
                                    topic=args.topic, depth_scale=args.depth_scale,
                                    camera=camera)
        with src as frames:
            for fr in frames:
                cam = fr.camera
                if cam is None:
                    raise InputError(f"{fr.source_name}: no camera model: give --camera-info")
                info: dict[str, Any] = {"source": "given"}
                cur = mount
                if args.auto_calibrate or mount is None:
                    if tracker is None or tracker.camera != cam:
                        prior = (FloorPrior.rough(mount.height_m, mount.tilt_rad, mount.roll_rad)
                                 if mount is not None else FloorPrior.none())
                        tracker = FloorTracker(cam, prior)
                    est = tracker.update(fr.depth, fr.depth_scale, fr.stamp_ns,
                                         encoding=fr.encoding)
                    cur = est.mount
                    info = {"source": est.source, "height_std_m": est.height_std_m,
                            "tilt_std_deg": math.degrees(est.tilt_std_rad),
                            "roll_std_deg": math.degrees(est.roll_std_rad)}
                stamp = fr.stamp_ns if fr.stamp_ns is not None else time.time_ns()
                scan = dbg = None
                if cur is not None:
                    if conv is None or conv.camera != cam or conv.mount != cur:
                        conv = DepthToScan(cam, cfg, cur)
                    scan = conv.convert(fr.depth, fr.encoding, stamp, fr.depth_scale)
                    from depthnav.ros.nodes import DEBUG_LEVELS

                    dbg = DEBUG_LEVELS[conv.classify(fr.depth, fr.encoding, fr.depth_scale)]
                view.publish(stamp, scan=scan, depth=fr.depth, encoding=fr.encoding,
                             debug_image=dbg, mount=cur, mount_info=info)
                sent += 1
                if args.frames is not None and sent >= args.frames:
                    return sent
                t_next += period
                time.sleep(max(0.0, t_next - time.monotonic()))
        if not args.loop or args.sim:
            return sent


def _sim_frames(args: argparse.Namespace, mount, period_s: float):
    """Frames of the simulated Kinect turning on the spot (endless; 16UC1 mm)."""
    from depthnav.sim.depth_camera import DepthCamera
    from depthnav.sim.scene import load_scene

    if mount is None:
        raise ConfigError("--sim needs the mount: give --height and --tilt (or --mount)")
    cam = DepthCamera(load_scene(args.sim))
    x, y, yaw_deg = args.pose
    for k in itertools.count():
        yaw = math.radians(yaw_deg + args.spin * k * period_s)
        depth = cam.render(mount, x, y, yaw, rng=k)
        yield types.SimpleNamespace(depth=depth, encoding="16UC1", depth_scale=1000.0,
                                    camera=cam.camera, stamp_ns=time.time_ns(),
                                    source_name=f"{args.sim}#{k}")


def run(args: argparse.Namespace) -> int:
    """Stream the scans, depth, debug images and floor fit of the source (or ``--sim`` scene)
    of the parsed options ``args`` to Foxglove, until interrupted (or, with ``--exit-at-end``,
    until the source ends).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When both a SOURCE and ``--sim`` are given, or neither.
    ConfigError
        When ``--rate`` is not positive or ``--port`` is outside 0..65535.
    """
    from depthnav.geometry.camera import CameraModel
    from depthnav.viz.live_view import LiveView

    if bool(args.inputs) == bool(args.sim):
        raise InputError("give a SOURCE (bag, folder, frames) or --sim SCENE, not both")
    if not args.rate > 0:
        raise ConfigError(f"--rate must be > 0 frames per second, got {args.rate}")
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 0..65535, got {args.port}")
    camera = CameraModel.from_camera_info(args.camera_info) if args.camera_info else None
    mount = mount_from_args(args, required=False)
    view = LiveView(port=args.port)
    print(f"depthnav view: Foxglove WebSocket on ws://127.0.0.1:{view.port} "
          "(/scan, /depth, /debug_image, /tf, /mount); Ctrl-C stops", flush=True)
    try:
        n = _stream(args, view, camera, mount)
        print(f"depthnav view: streamed {n} frames", flush=True)
        if not args.exit_at_end:
            while True:
                time.sleep(1.0)
    finally:
        view.close()
    return 0
