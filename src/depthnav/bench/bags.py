"""``depthnav bench bags``: bag-to-bag conversion throughput (frames/s) and peak memory.

A synthetic recording is written first: a Kinect v1 (640 x 480, 16UC1 mm) at 1.25 m,
30 deg down, 30 Hz, seeing floor, a wall and two boxes (the frames of
:func:`depthnav.bench.scan.synthetic_frames`, a handful rendered once and cycled with a
moving box so no two neighbouring frames are equal), with its CameraInfo per frame and a
``/tf_static``.  Then ``convert_source`` runs in a fresh Python process per output format,
so its peak RSS is the conversion's alone (imports included).  Figures only, never asserts.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount

__all__ = ["add_arguments", "run", "synthetic_depth_frames", "write_synthetic_bag"]

BENCH_MOUNT = SensorMount.from_degrees(1.25, 30.0)
DEPTH_TOPIC = "/camera/depth/image_raw"
INFO_TOPIC = "/camera/depth/camera_info"
OPTICAL_FRAME = "camera_depth_optical_frame"
START_NS = 1_700_000_000_000_000_000


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--seconds", type=float, default=60.0, help="recording length (60 s)")
    p.add_argument("--rate", type=float, default=30.0, help="frame rate, Hz (30)")
    p.add_argument("--formats", nargs="+", default=["bag", "mcap", "db3"],
                   choices=["bag", "mcap", "db3"], help="input = output formats to time")
    p.add_argument("--compressed", action="store_true",
                   help="write the depth as compressedDepth PNG instead of raw Image")
    p.add_argument("--workdir", default=None, help="folder for the bags (default: a temp dir)")
    p.add_argument("--seed", type=int, default=0)


def synthetic_depth_frames(camera: CameraModel, mount: SensorMount, n: int = 8,
                           seed: int = 0) -> list[np.ndarray]:
    """``n`` distinct uint16 (mm) frames of the bench scene (floor, wall, boxes, noise).

    Parameters
    ----------
    camera : CameraModel
        The depth camera whose image size and intrinsics the frames have.
    mount : SensorMount
        The camera's height (m) and tilt / roll (rad) over the floor.
    n : int
        Number of frames.
    seed : int
        Seed of the noise and holes.

    Returns
    -------
    list of numpy.ndarray
        ``n`` (H, W) uint16 depth images in millimetres (0: no reading).
    """
    from depthnav.bench.scan import synthetic_frames

    return synthetic_frames(camera, mount, n, seed=seed)


def write_synthetic_bag(path: str | Path, n_frames: int, *, rate_hz: float = 30.0,
                        camera: CameraModel | None = None, mount: SensorMount = BENCH_MOUNT,
                        compressed: bool = False, frames: list[np.ndarray] | None = None,
                        extra_topic: bool = True, seed: int = 0, force: bool = False) -> Path:
    """Write a depth recording: depth + camera info per frame, ``/tf_static``, ``/odom``-like.

    Frame ``i`` is ``frames[i % len(frames)]`` (default: 8 synthetic frames), stamped
    ``START_NS + i / rate_hz``; the output format follows ``path``'s extension.

    Parameters
    ----------
    path : str or Path
        The bag to write (``.bag``: ROS 1, ``.mcap`` / ``.db3``: ROS 2).
    n_frames : int
        Number of depth frames (each with its CameraInfo).
    rate_hz : float
        Frame rate, Hz.
    camera : CameraModel, optional
        The depth camera (default: Kinect v1, 640 x 480).
    mount : SensorMount
        The camera's height (m) and tilt / roll (rad), written as the ``/tf_static``
        transform ``base_footprint`` -> ``camera_depth_optical_frame`` (REP 103 / 105).
    compressed : bool
        Write the depth as ``compressedDepth`` PNG (CompressedImage) instead of a raw 16UC1
        Image.
    frames : list of numpy.ndarray, optional
        The uint16 (mm) frames to cycle (default: :func:`synthetic_depth_frames`).
    extra_topic : bool
        Also write a ``/chatter`` Float64 topic (a topic the conversion copies or drops).
    seed : int
        Seed of the synthetic frames.
    force : bool
        Overwrite an existing ``path``.

    Returns
    -------
    Path
        ``path``.
    """
    from depthnav.io.bags import BagWriter
    from depthnav.io.ros.messages import encode_compressed_depth, quaternion_from_matrix

    cam = camera or CameraModel.kinect_v1()
    base = frames if frames is not None else synthetic_depth_frames(cam, mount, 8, seed)
    dt = int(round(1e9 / rate_hz))
    with BagWriter(path, force=force) as w:
        f = w.factory
        img_type = ("sensor_msgs/msg/CompressedImage" if compressed
                    else "sensor_msgs/msg/Image")
        topic = DEPTH_TOPIC + ("/compressedDepth" if compressed else "")
        c_img = w.add_topic(topic, img_type)
        c_info = w.add_topic(INFO_TOPIC, "sensor_msgs/msg/CameraInfo")
        q = quaternion_from_matrix(mount.rotation_floor_from_optical())
        tf = f.tf_message([f.transform("base_footprint", OPTICAL_FRAME,
                                       (0, 0, mount.height_m), q, START_NS)])
        w.write_msg("/tf_static", "tf2_msgs/msg/TFMessage", tf, START_NS, latched=True)
        c_extra = w.add_topic("/chatter", "std_msgs/msg/Float64") if extra_topic else None
        payloads = None
        if compressed:
            payloads = [encode_compressed_depth(b) for b in base]
        for i in range(n_frames):
            t = START_NS + i * dt
            if compressed:
                assert payloads is not None
                fmt, data = payloads[i % len(base)]
                msg = f.compressed_image(fmt, data, t, OPTICAL_FRAME)
            else:
                msg = f.image(base[i % len(base)], "16UC1", t, OPTICAL_FRAME)
            w.write(c_img, t, f.serialize(msg, img_type))
            w.write(c_info, t, f.serialize(f.camera_info(cam, t, OPTICAL_FRAME),
                                           "sensor_msgs/msg/CameraInfo"))
            if c_extra is not None:
                w.write(c_extra, t, f.serialize(f.float64(i * 0.5), "std_msgs/msg/Float64"))
    return Path(path)


_CHILD = """
import json, sys, time
from depthnav.geometry.mount import SensorMount
from depthnav.apps.convert import convert_source, peak_rss_mb
from depthnav.perception.scan import ScanConfig
t = time.perf_counter()
r = convert_source(sys.argv[1], sys.argv[2], scan_config=ScanConfig(),
                   mount=SensorMount.from_degrees(1.25, 30.0), progress=False,
                   copy_topics=sys.argv[3] == "1")
print(json.dumps({"frames": r.frames_converted, "seconds": r.seconds, "fps": r.fps,
                  "wall_s": time.perf_counter() - t, "rss_mb": peak_rss_mb()}))
"""


_READ_CHILD = """
import json, sys, time
from pathlib import Path
from rosbags.highlevel import AnyReader
t = time.perf_counter()
n = 0
with AnyReader([Path(sys.argv[1])]) as reader:
    for conn, _, raw in reader.messages():
        reader.deserialize(raw, conn.msgtype)
        n += 1
print(json.dumps({"messages": n, "wall_s": time.perf_counter() - t}))
"""


def _read_child(src: Path) -> dict:
    """The limit: a fresh process reading and deserialising every message with rosbags."""
    out = subprocess.run([sys.executable, "-c", _READ_CHILD, str(src)], capture_output=True,
                         text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"reading failed: {out.stderr.strip()[-500:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _convert_child(src: Path, dst: Path, copy_topics: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(src), str(dst),
                          "1" if copy_topics else "0"], capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        raise RuntimeError(f"conversion failed: {out.stderr.strip()[-500:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(args: argparse.Namespace) -> int:
    """Run the conversion throughput bench with the parsed options ``args`` (those of
    :func:`add_arguments`); prints the figures.

    Returns
    -------
    int
        The exit status: 0.
    """
    n = max(1, int(round(args.seconds * args.rate)))
    print(f"bench bags: {n} frames 640x480 16UC1 ({args.seconds:g} s at {args.rate:g} Hz)"
          f"{', compressedDepth' if args.compressed else ''}; "
          f"{platform.platform()}, Python {platform.python_version()}, numpy {np.__version__}")
    with tempfile.TemporaryDirectory(dir=args.workdir) as tmp:
        rows = []
        for fmt in args.formats:
            src = Path(tmp) / f"in.{fmt}"
            t0 = time.perf_counter()
            write_synthetic_bag(src, n, rate_hz=args.rate, compressed=args.compressed,
                                seed=args.seed)
            gen_s = time.perf_counter() - t0
            size_mb = src.stat().st_size / 2**20
            read = _read_child(src)
            for copy in (False, True):
                dst = Path(tmp) / f"out{int(copy)}.{fmt}"
                r = _convert_child(src, dst, copy)
                r["read_s"] = read["wall_s"]
                rows.append((fmt, size_mb, gen_s, copy, r))
                dst.unlink()
            src.unlink()
    print(f"{'format':<7} {'bag MB':>7} {'write s':>8} {'copy':>5} {'frames':>7} "
          f"{'conv s':>7} {'frames/s':>9} {'x realtime':>10} {'peak RSS MB':>12} "
          f"{'read s':>7} {'conv/read':>9}")
    for fmt, size_mb, gen_s, copy, r in rows:
        print(f"{fmt:<7} {size_mb:7.0f} {gen_s:8.2f} {'yes' if copy else 'no':>5} "
              f"{r['frames']:7d} {r['seconds']:7.2f} {r['fps']:9.1f} "
              f"{r['fps'] / args.rate:10.1f} {r['rss_mb']:12.0f} {r['read_s']:7.2f} "
              f"{r['seconds'] / r['read_s']:9.2f}")
    print("frames/s: converted frames / conversion wall time (bag open to bag renamed); "
          "peak RSS of the converting process")
    print("read s: the limit, measured in the same run: a fresh process reading and "
          "deserialising every message of the input with rosbags (no conversion, no writing); "
          "conv/read: the conversion as a multiple of it")
    return 0
