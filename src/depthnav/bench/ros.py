"""``depthnav bench ros``: the live scan node through the real middleware, on loopback.

The node runs as its own process (``python -m depthnav.ros scan --ros1|--ros2``, the
laserscan_kinect profile with the bench mount: Kinect v1 640 x 480 at 1.25 m, 30 deg down,
floor removal on, 440 band rows, row step 2, i.e. laserscan_kinect's defaults); a second
process (:mod:`depthnav.ros._bench_peer`) publishes 16UC1 frames + camera_info at the given
rate, stamped with the wall clock, and receives the scans.  Reported: latency from the
image stamp to the scan's arrival at the peer (median / p95 / max, ms), the node's CPU time
per frame and its share of one core (``/proc``), scans received / frames sent, the node's
RSS.  ROS 2: PyPI's Jazzy rclpy with Fast DDS, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
and a random domain.  ROS 1: an own ``rosmaster --core`` on a free loopback port, under an
interpreter that has rospy (``--ros1-python``, default ``.venv-ros1/bin/python`` or
``$DEPTHNAV_ROS1_PYTHON``).  Figures only, never asserts.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount

__all__ = ["add_arguments", "run"]

MOUNT = SensorMount.from_degrees(1.25, 30.0)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--frames", type=int, default=300, help="frames measured (300)")
    p.add_argument("--rate", type=float, default=30.0, help="publish rate, Hz (30)")
    p.add_argument("--middleware", nargs="+", default=["ros2", "ros1"],
                   choices=["ros1", "ros2"], help="which ROS to measure (both)")
    p.add_argument("--ros1-python", default=None, metavar="PY",
                   help="interpreter with rospy and depthnav (default .venv-ros1/bin/python)")
    p.add_argument("--json", default=None, metavar="OUT.json", help="also write the figures")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(5)


def _ros1_python(given: str | None) -> str | None:
    cands = [given, os.environ.get("DEPTHNAV_ROS1_PYTHON"), str(Path(".venv-ros1/bin/python")),
             sys.executable]
    for c in cands:
        if c and Path(c).exists():
            r = subprocess.run([c, "-c", "import rospy, depthnav"], capture_output=True,
                               timeout=60)
            if r.returncode == 0:
                return c
    return None


def _measure(ros: int, py: str, env: dict[str, str], frames_file: Path, cam: CameraModel,
             args: argparse.Namespace, work: Path, **params: Any) -> dict[str, Any]:
    node_params = {"sensor_mount_height": MOUNT.height_m, "sensor_tilt_angle": MOUNT.tilt_deg,
                   "ground_remove_en": True, "range_max": 5.0, **params}
    if ros == 2:
        extra = ["--ros-args"] + [a for k, v in node_params.items()
                                  for a in ("-p", f"{k}:={str(v).lower()}")]
    else:
        extra = [f"_{k}:={str(v).lower()}" for k, v in node_params.items()]
    log = open(work / f"node{ros}.log", "wb")
    node = subprocess.Popen([py, "-m", "depthnav.ros", "scan", f"--ros{ros}", *extra], env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    out_file = work / f"peer{ros}.json"
    try:
        cam_json = json.dumps(dict(width=cam.width, height=cam.height, fx=cam.fx, fy=cam.fy,
                                   cx=cam.cx, cy=cam.cy))
        subprocess.run([py, "-m", "depthnav.ros._bench_peer", "--ros", str(ros),
                        "--frames-file", str(frames_file), "--camera", cam_json,
                        "--frames", str(args.frames), "--rate", str(args.rate),
                        "--pid", str(node.pid), "--out", str(out_file)], env=env,
                       timeout=120 + 2 * args.frames / args.rate, check=True,
                       stdin=subprocess.DEVNULL)
    finally:
        _stop(node)
        log.close()
    return json.loads(out_file.read_text())


def _convert_ms(cam: CameraModel, frames: np.ndarray) -> float:
    from depthnav.ros.nodes import ScanNode

    node = ScanNode({"sensor_mount_height": MOUNT.height_m, "sensor_tilt_angle": MOUNT.tilt_deg,
                     "ground_remove_en": True})
    node.on_camera_info(cam)
    node.on_image(frames[0], None, 0)
    ts = []
    for i in range(60):
        t = time.perf_counter()
        node.on_image(frames[i % len(frames)], None, i)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1000)


def run(args: argparse.Namespace) -> int:
    """Run the live-node bench for each ``--middleware`` with the parsed options ``args`` (those of
    :func:`add_arguments`); prints the figures (and writes them to ``--json`` if given).

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    InputError
        When the ``--json`` file exists and ``--force`` is not given.
    """
    from depthnav.bench.bags import synthetic_depth_frames
    from depthnav.core.errors import InputError
    from depthnav.io.atomic import atomic_write_text

    if args.json and Path(args.json).exists() and not args.force:
        raise InputError(f"output {args.json} exists; use --force to overwrite it")

    cam = CameraModel.kinect_v1()
    frames = np.stack(synthetic_depth_frames(cam, MOUNT, n=8))
    results: dict[str, Any] = {
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "frames": args.frames, "rate_hz": args.rate,
        "in_process_convert_ms_median": _convert_ms(cam, frames),
    }
    with tempfile.TemporaryDirectory(prefix="depthnav-bench-ros-") as tmp:
        work = Path(tmp)
        np.save(work / "frames.npy", frames)
        for mw in args.middleware:
            if mw == "ros2":
                if importlib.util.find_spec("rclpy") is None:
                    results["ros2"] = "skipped: rclpy not installed"
                    continue
                env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(1, 100)),
                           ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
                for qos in ("best_effort", "reliable"):
                    results[f"ros2 image {qos}"] = _measure(
                        2, sys.executable, env, work / "frames.npy", cam, args, work,
                        image_qos_reliability=qos)
            else:
                py = _ros1_python(args.ros1_python)
                if py is None or shutil.which("rosmaster") is None:
                    results["ros1"] = "skipped: no interpreter with rospy, or no rosmaster"
                    continue
                port = _free_port()
                env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}",
                           ROS_IP="127.0.0.1", ROS_HOME=str(work / "roshome"))
                master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env,
                                          stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True)
                try:
                    time.sleep(1.5)
                    results["ros1"] = _measure(1, py, env, work / "frames.npy", cam, args,
                                               work)
                finally:
                    _stop(master)
    print(f"depthnav bench ros: {args.frames} frames 640 x 480 16UC1 at {args.rate:g} Hz, "
          f"node and peer as separate processes on loopback ({results['machine']})")
    print(f"  in-process ScanNode.on_image: {results['in_process_convert_ms_median']:.2f} ms "
          "median")
    for mw in [k for k in results if k.startswith("ros")]:
        r = results[mw]
        if isinstance(r, str):
            print(f"  {mw}: {r}")
            continue
        print(f"  {mw}: latency stamp -> scan received median {r['latency_ms_median']:.2f} ms, "
              f"p95 {r['latency_ms_p95']:.2f} ms, max {r['latency_ms_max']:.2f} ms; "
              f"node CPU {r['node_cpu_ms_per_frame']:.2f} ms/frame "
              f"({100 * r['node_cpu_fraction_of_one_core']:.0f} % of one core); "
              f"{r['scans_received']}/{r['frames_sent']} scans; RSS {r['node_rss_mb']:.0f} MB")
    if args.json:
        atomic_write_text(args.json, json.dumps(results, indent=2))
    return 0
