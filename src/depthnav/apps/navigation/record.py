"""Writing a navigation run as a run folder (:mod:`depthnav.io.run_folder`, docs/sim.md).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.apps.navigation.config import (
    SENSOR_TOPICS,
)
from depthnav.apps.navigation.loop import _scaled_camera
from depthnav.apps.navigation.result import NavRunResult
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.depth_image import write_depth_png
from depthnav.io.run_folder import write_run_folder
from depthnav.sim import (
    DepthCameraConfig,
)
from depthnav.sim.recorder import quaternion_xyzw
from depthnav.sim.scene import scene_path


def write_run(result: NavRunResult, out_dir: str | Path, *, force: bool = False,
              picture: bool = True) -> Path:
    """Write the run folder (the simulator's layout, docs/sim.md, plus the navigation files).

    ``result``: the :func:`run_navigation` record; ``out_dir``: the folder to create;
    ``force``: replace an existing one; ``picture``: also draw ``navigation.png``.

    Simulator files: ``meta.yaml``, ``scene.yaml``, ``camera_info.yaml``, ``depth/*.png`` +
    ``depth.csv`` (when depth frames were recorded), ``laser.npz``, ``odom.csv``,
    ``imu.csv``, ``ground_truth.csv``, ``cmd_vel.csv``, ``collisions.csv``.  Navigation:
    ``report.yaml`` (outcome, time, path length, clearances, collisions), ``plans.npz``
    (every global plan: ``t_s`` and ``plan_<i>`` (N, 3)), ``depth_scan.npz`` (the converted
    ``scan2`` scans, laser.npz's layout), ``estimated_pose.csv``, ``events.csv``,
    ``costmaps.npz`` (final global / local cost grids with origin and resolution),
    ``navigation.png`` (the picture).  Written into a temporary folder and renamed (atomic).
    """
    import shutil

    with write_run_folder(out_dir, force=force) as w:
        tmp = w.path
        ns = w.stamp_ns
        spec = result.robot
        cfg = result.config

        try:
            shutil.copyfile(scene_path(cfg.scene), tmp / "scene.yaml")
        except Exception:  # noqa: BLE001 - a scene without a file: name only
            w.text("scene.yaml", f"name: {result.scene.name}\n")
        tr = result.trajectory
        w.csv("ground_truth.csv", ("stamp_ns", "x", "y", "yaw", "v", "w"),
              [(ns(r[0]), *r[1:]) for r in tr])
        w.csv("odom.csv", ("stamp_ns", "left_ticks", "right_ticks", "x", "y", "yaw", "v", "w"),
              [(ns(r[0]), *r[1:]) for r in result.odom])
        w.csv("imu.csv", ("stamp_ns", "gyro_z", "acc_x", "acc_y", "acc_z"),
              [(ns(r[0]), *r[1:]) for r in result.imu])
        w.csv("cmd_vel.csv", ("stamp_ns", "v", "w"),
              [(ns(r[0]), r[1], r[2]) for r in result.commands])
        w.csv("collisions.csv", ("stamp_ns", "object", "part", "x", "y", "yaw"),
              [(ns(tc), part.split("/")[0], part, *pose) for tc, part, pose in result.collisions])
        w.csv("estimated_pose.csv", ("stamp_ns", "x", "y", "yaw"),
              [(ns(r[0]), *r[1:]) for r in result.estimated])
        w.csv("events.csv", ("stamp_ns", "event"), [(ns(te), ev) for te, ev in result.events])
        for name, scans in (("laser.npz", result.laser_scans),
                            ("depth_scan.npz", result.depth_scans)):
            w.scans(name, [ns(ts) for ts, _ in scans], [sc for _, sc in scans])
        plans: dict[str, Any] = {f"plan_{i}": p for i, (_, p) in enumerate(result.plans)}
        np.savez_compressed(tmp / "plans.npz", t_s=np.array([tp for tp, _ in result.plans]),
                            **plans)
        gcm, lcm = result.global_costmap, result.local_costmap
        np.savez_compressed(
            tmp / "costmaps.npz", global_costs=gcm.data, local_costs=lcm.data,
            global_origin=np.array([gcm.origin_x_m, gcm.origin_y_m, gcm.origin_yaw_rad]),
            local_origin=np.array([lcm.origin_x_m, lcm.origin_y_m, 0.0]),
            resolution=np.array([gcm.resolution_m, lcm.resolution_m]))
        rows = []
        if result.depth_frames:
            (tmp / "depth").mkdir()
            for i, (td, frame) in enumerate(result.depth_frames):
                rel = f"depth/{i:06d}.png"
                write_depth_png(tmp / rel, frame)
                rows.append((i, ns(td), rel))
        w.csv("depth.csv", ("index", "stamp_ns", "file"), rows)
        if "scan2" in SENSOR_TOPICS[cfg.sensors]:
            save_camera_info_yaml(_scaled_camera(DepthCameraConfig().camera, cfg.camera_scale),
                                  tmp / "camera_info.yaml")
        t0 = w.start_stamp_ns
        w.yaml("report.yaml", result.report())
        m = spec.camera.mount
        meta = {
            "kind": "navigation",
            "scene": result.scene.name, "robot": spec.name, "robot_spec": spec.to_dict(),
            "seed": cfg.seed, "noise": cfg.noise, "start_stamp_ns": t0,
            "duration_s": round(result.sim_time_s, 6),
            "start_pose": dict(zip(("x", "y", "yaw"), map(float, result.start), strict=True)),
            "goal": dict(zip(("x", "y", "yaw"), map(float, result.goal), strict=True)),
            "frames": {"map": "map", "odom": "odom", "base": "base_link",
                       "camera": "camera_depth_optical_frame", "laser": "laser",
                       "imu": "imu_link"},
            "navigation": {"sensors": cfg.sensors, "pose_source": cfg.pose_source,
                           "config": result.nav_config.source,
                           "outcome": result.outcome.status, "reason": result.outcome.reason},
            "ground_truth": {"rate_hz": cfg.physics_rate_hz, "count": len(tr),
                             "frame_id": "map"},
            "odom": {"rate_hz": cfg.physics_rate_hz, "count": len(result.odom),
                     "ticks_per_rev": spec.ticks_per_rev, "wheel_radius_m": spec.wheel_radius_m,
                     "track_width_m": spec.odom_track_width_m},
            "imu": {"rate_hz": cfg.physics_rate_hz, "count": len(result.imu),
                    "frame_id": "imu_link"},
        }

        def rot_z(yaw: float) -> np.ndarray:
            c, s_ = math.cos(yaw), math.sin(yaw)
            return np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])

        if result.depth_scans:
            meta["camera"] = {
                "frame_id": "camera_depth_optical_frame", "rate_hz": cfg.camera_rate_hz,
                "encoding": "16UC1", "depth_scale": 1000.0, "count": len(result.depth_frames),
                "camera_info": "camera_info.yaml",
                "mount": {"x": spec.camera.x_m, "y": spec.camera.y_m, "z": m.height_m,
                          "yaw": spec.camera.yaw_rad, "tilt_deg": m.tilt_deg,
                          "roll_deg": m.roll_deg},
                "T_base_optical": {
                    "translation": [spec.camera.x_m, spec.camera.y_m, m.height_m],
                    "rotation_xyzw": quaternion_xyzw(rot_z(spec.camera.yaw_rad)
                                                     @ m.rotation_floor_from_optical())},
                "scans": {"file": "depth_scan.npz", "count": len(result.depth_scans),
                          "topic": "scan2"}}
        if result.laser_scans and spec.laser is not None:
            meta["laser"] = {"frame_id": "laser", "rate_hz": cfg.laser_rate_hz,
                             "count": len(result.laser_scans),
                             "mount": {"x": spec.laser.x_m, "y": spec.laser.y_m,
                                       "z": spec.laser.z_m, "yaw": spec.laser.yaw_rad},
                             "T_base_laser": {
                                 "translation": [spec.laser.x_m, spec.laser.y_m,
                                                 spec.laser.z_m],
                                 "rotation_xyzw": quaternion_xyzw(rot_z(spec.laser.yaw_rad))}}
        w.meta(meta)
        if picture:
            from depthnav.viz.navigation import plot_navigation

            plot_navigation(result, tmp / "navigation.png")
    return Path(out_dir)
