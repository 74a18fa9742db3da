"""A simulator run folder (docs/sim.md, "Run-folder layout") as a ROS bag.

:func:`run_folder_to_bag` writes, in stamp order:

==========================  ==========================  =====================================
topic                       type                        from
==========================  ==========================  =====================================
/camera/depth/image_raw     sensor_msgs/Image 16UC1 mm  ``depth/*.png`` (``depth.csv`` stamps)
/camera/depth/camera_info   sensor_msgs/CameraInfo      ``camera_info.yaml``, one per frame
/scan                       sensor_msgs/LaserScan       ``laser.npz`` (when the robot has one)
/scan2                      sensor_msgs/LaserScan       ``depth_scan.npz``: the depth camera
                                                        converted by depthnav (written by
                                                        ``depthnav navigate``; the thesis' name)
/odom                       nav_msgs/Odometry           ``odom.csv`` (encoder dead reckoning),
                                                        frame ``odom``, child ``base_link``
/imu                        sensor_msgs/Imu             ``imu.csv`` (orientation not given:
                                                        ``orientation_covariance[0] = -1``)
/ground_truth/odom          nav_msgs/Odometry           ``ground_truth.csv`` (frame ``map``)
/cmd_vel                    geometry_msgs/Twist         ``cmd_vel.csv``
/tf                         tf2_msgs/TFMessage          ``odom -> base_link`` at the odom rate
/tf_static                  tf2_msgs/TFMessage          ``base_link -> camera optical frame``,
                                                        ``-> laser``, ``-> imu_link`` (latched)
==========================  ==========================  =====================================

Frame names come from ``meta.yaml`` (``frames:``).  The output format follows the
extension (``.bag`` ROS 1, ``.mcap`` / ``.db3`` / folder ROS 2), written atomically.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import InputError
from depthnav.core.laserscan import LaserScan
from depthnav.io.bags import BagWriter
from depthnav.io.camera_info import load_camera_info_yaml
from depthnav.io.depth_image import read_depth_file
from depthnav.io.run_folder import read_run_meta

__all__ = ["SIM_TOPICS", "run_folder_to_bag"]

SIM_TOPICS = {
    "depth": "/camera/depth/image_raw",
    "camera_info": "/camera/depth/camera_info",
    "scan": "/scan",
    "depth_scan": "/scan2",
    "odom": "/odom",
    "imu": "/imu",
    "ground_truth": "/ground_truth/odom",
    "cmd_vel": "/cmd_vel",
}


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    if not path.is_file():
        return [], []
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


def _columns(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    header, rows = _read_csv(path)
    if not header:
        return {n: np.zeros(0) for n in names}
    missing = [n for n in names if n not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    out = {}
    for n in names:
        j = header.index(n)
        dtype = np.int64 if n in ("stamp_ns", "left_ticks", "right_ticks", "index") else float
        try:
            out[n] = np.array([r[j] for r in rows], dtype=dtype)
        except (ValueError, IndexError) as err:
            raise InputError(f"{path}: bad value in column {n}: {err}") from err
    return out


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def run_folder_to_bag(run_dir: str | Path, out_path: str | Path, force: bool = False) -> dict:
    """Convert the simulator run folder ``run_dir`` into the bag ``out_path``.

    Returns
    -------
    dict
        Messages written per topic.

    Raises
    ------
    InputError
        ``run_dir`` is not a depthnav-sim-run folder, or a file in it is malformed;
        ``out_path`` exists and not ``force``.
    """

    run = Path(run_dir)
    o, r = Path(out_path).resolve(), run.resolve()
    if o == r or r in o.parents or o in r.parents:
        raise InputError(f"output {out_path} would overwrite or sit inside the run {run}")
    meta = read_run_meta(run)
    frames = {"map": "map", "odom": "odom", "base": "base_link",
              "camera": "camera_depth_optical_frame", "laser": "laser", "imu": "imu_link"}
    frames.update(meta.get("frames") or {})
    cam_meta = meta.get("camera") or {}
    optical = str(cam_meta.get("frame_id") or frames["camera"])

    depth = _columns(run / "depth.csv", ("index", "stamp_ns"))
    _, depth_rows = _read_csv(run / "depth.csv")
    depth_files = [r[2] for r in depth_rows]
    camera = load_camera_info_yaml(run / "camera_info.yaml") if depth_files else None
    odom = _columns(run / "odom.csv", ("stamp_ns", "x", "y", "yaw", "v", "w"))
    imu = _columns(run / "imu.csv", ("stamp_ns", "gyro_z", "acc_x", "acc_y", "acc_z"))
    gt = _columns(run / "ground_truth.csv", ("stamp_ns", "x", "y", "yaw", "v", "w"))
    cmd = _columns(run / "cmd_vel.csv", ("stamp_ns", "v", "w"))
    scans: dict[str, dict[str, Any] | None] = {"scan": None, "depth_scan": None}
    for kind, name in (("scan", "laser.npz"), ("depth_scan", "depth_scan.npz")):
        if (run / name).is_file():
            with np.load(run / name, allow_pickle=False) as z:
                scans[kind] = {k: z[k] for k in z.files}

    events: list[tuple[int, int, str, int]] = []
    for kind, prio, stamps in (
        ("depth", 0, depth["stamp_ns"]), ("odom", 1, odom["stamp_ns"]),
        ("imu", 2, imu["stamp_ns"]), ("gt", 3, gt["stamp_ns"]), ("cmd", 4, cmd["stamp_ns"]),
        *((kind, 5 + j, sc["stamps_ns"]) for j, (kind, sc) in enumerate(scans.items())
          if sc is not None),
    ):
        events.extend((int(s), prio, kind, i) for i, s in enumerate(stamps))
    events.sort()
    t_start = events[0][0] if events else int(meta.get("start_stamp_ns", 0))

    with BagWriter(out_path, force=force) as w:
        f = w.factory
        statics = []
        cm = cam_meta.get("T_base_optical")
        if cm:
            statics.append(f.transform(frames["base"], optical, cm["translation"],
                                       cm["rotation_xyzw"], t_start))
        lm = (meta.get("laser") or {}).get("T_base_laser")
        if lm:
            statics.append(f.transform(frames["base"], frames["laser"], lm["translation"],
                                       lm["rotation_xyzw"], t_start))
        statics.append(f.transform(frames["base"], frames["imu"], (0, 0, 0), (0, 0, 0, 1),
                                   t_start))
        w.write_msg("/tf_static", "tf2_msgs/msg/TFMessage", f.tf_message(statics), t_start,
                    latched=True)
        twist_t = f._t["geometry_msgs/msg/Twist"]
        vec = f._t["geometry_msgs/msg/Vector3"]
        for t, _, kind, i in events:
            if kind == "depth":
                arr = read_depth_file(run / depth_files[i])
                w.write_msg(SIM_TOPICS["depth"], "sensor_msgs/msg/Image",
                            f.image(arr, "16UC1", t, optical), t)
                assert camera is not None  # depth frames come with camera_info.yaml
                w.write_msg(SIM_TOPICS["camera_info"], "sensor_msgs/msg/CameraInfo",
                            f.camera_info(camera, t, optical), t)
            elif kind == "odom":
                x, y, yaw = odom["x"][i], odom["y"][i], odom["yaw"][i]
                q = _yaw_quat(yaw)
                w.write_msg(SIM_TOPICS["odom"], "nav_msgs/msg/Odometry",
                            f.odometry((x, y, 0.0), q, (odom["v"][i], 0, 0),
                                       (0, 0, odom["w"][i]), t, frames["odom"],
                                       frames["base"]), t)
                w.write_msg("/tf", "tf2_msgs/msg/TFMessage", f.tf_message(
                    [f.transform(frames["odom"], frames["base"], (x, y, 0.0), q, t)]), t)
            elif kind == "imu":
                w.write_msg(SIM_TOPICS["imu"], "sensor_msgs/msg/Imu",
                            f.imu((0, 0, 0, 1), (0, 0, imu["gyro_z"][i]),
                                  (imu["acc_x"][i], imu["acc_y"][i], imu["acc_z"][i]), t,
                                  frames["imu"], orientation_known=False), t)
            elif kind == "gt":
                w.write_msg(SIM_TOPICS["ground_truth"], "nav_msgs/msg/Odometry",
                            f.odometry((gt["x"][i], gt["y"][i], 0.0), _yaw_quat(gt["yaw"][i]),
                                       (gt["v"][i], 0, 0), (0, 0, gt["w"][i]), t,
                                       frames["map"], frames["base"]), t)
            elif kind == "cmd":
                msg = twist_t(linear=vec(x=float(cmd["v"][i]), y=0.0, z=0.0),
                              angular=vec(x=0.0, y=0.0, z=float(cmd["w"][i])))
                w.write_msg(SIM_TOPICS["cmd_vel"], "geometry_msgs/msg/Twist", msg, t)
            elif kind in scans:
                sc = scans[kind]
                assert sc is not None
                w.write_msg(SIM_TOPICS[kind], "sensor_msgs/msg/LaserScan",
                            f.laser_scan(_laser_scan(sc, i, t)), t)
        counts = dict(w.counts)
    return counts


def _laser_scan(laser: dict[str, Any], i: int, stamp: int):

    return LaserScan(
        angle_min=float(laser["angle_min"]), angle_max=float(laser["angle_max"]),
        angle_increment=float(laser["angle_increment"]),
        time_increment=float(laser["time_increment"]), scan_time=float(laser["scan_time"]),
        range_min=float(laser["range_min"]), range_max=float(laser["range_max"]),
        ranges=laser["ranges"][i], frame_id=str(laser["frame_id"]), stamp=stamp,
    )
