"""Recording simulated runs: command sources and the run-folder writer.

``record_run`` steps a :class:`~depthnav.sim.robots.RobotSim` at the IMU rate under a command
source (a teleop script of ``(v, w, duration)`` segments, or a waypoint path followed by a
simple heading controller), renders depth frames and laser scans at their rates and writes
the run folder documented in ``docs/sim.md`` ("Run-folder layout").  Everything is written
into a temporary folder beside the output and renamed at the end (atomic).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError, InputError
from depthnav.core.laserscan import LaserScan
from depthnav.core.validate import require_positive
from depthnav.io.atomic import atomic_dir
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.params import save_mount_yaml
from depthnav.io.run_folder import (
    DEFAULT_START_STAMP_NS,
    RUN_FORMAT,
    RUN_VERSION,
    write_run_folder,
)
from depthnav.io.scan_files import write_scan
from depthnav.io.textfile import load_yaml_file
from depthnav.sim.depth_camera import DepthCamera, DepthCameraConfig, DepthNoise
from depthnav.sim.laser import Laser, LaserConfig
from depthnav.sim.robots import RobotSim, RobotSpec
from depthnav.sim.scene import Scene

__all__ = [
    "DEFAULT_START_STAMP_NS",
    "DriveConfig",
    "RUN_FORMAT",
    "RUN_VERSION",
    "RunSummary",
    "Snapshot",
    "TeleopScript",
    "WaypointPath",
    "load_commands",
    "quaternion_xyzw",
    "record_run",
    "write_snapshot",
]

#: a command source: (time s, true pose) -> (v, w) or None when done
Controller = Callable[[float, tuple[float, float, float]], tuple[float, float] | None]


@dataclass(frozen=True)
class TeleopScript:
    """Velocity segments ``(v_mps, w_radps, duration_s)`` played one after the other."""

    segments: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        if not self.segments:
            raise ConfigError("a teleop script needs at least one segment")
        for i, (_, _, d) in enumerate(self.segments):
            require_positive(f"segments[{i}].duration", d)

    @property
    def duration_s(self) -> float:
        return float(sum(s[2] for s in self.segments))

    def controller(self) -> Controller:
        """The controller ``(t, pose) -> (v, w) or None`` that plays the segments."""
        ends = np.cumsum([s[2] for s in self.segments])

        def ctrl(t: float, pose: tuple[float, float, float]) -> tuple[float, float] | None:
            i = int(np.searchsorted(ends, t + 1e-9, side="right"))
            if i >= len(self.segments):
                return None
            return self.segments[i][0], self.segments[i][1]

        return ctrl


@renamed_fields({"heading_gain": "heading_gain_per_s"})
@dataclass(frozen=True)
class WaypointPath:
    """Waypoints ``(x, y)`` in the world (metres), followed with speed ``speed_mps``.

    The controller turns toward the next waypoint (``w = heading_gain_per_s * heading
    error``, rad/s per rad of error) and drives at ``speed_mps * max(0, cos(error))^2``; a
    waypoint counts as reached within ``tolerance_m``.  The run ends at the last waypoint.
    """

    waypoints: tuple[tuple[float, float], ...]
    speed_mps: float = 0.3
    tolerance_m: float = 0.15
    heading_gain_per_s: float = 1.5

    def __post_init__(self) -> None:
        if not self.waypoints:
            raise ConfigError("a path needs at least one waypoint")
        require_positive("speed_mps", self.speed_mps)
        require_positive("tolerance_m", self.tolerance_m)
        require_positive("heading_gain_per_s", self.heading_gain_per_s)

    def controller(self) -> Controller:
        """The controller ``(t, pose) -> (v, w) or None`` that follows the waypoints."""
        state = {"i": 0}
        wps = self.waypoints

        def ctrl(t: float, pose: tuple[float, float, float]) -> tuple[float, float] | None:
            while state["i"] < len(wps):
                gx, gy = wps[state["i"]]
                if math.hypot(gx - pose[0], gy - pose[1]) > self.tolerance_m:
                    break
                state["i"] += 1
            if state["i"] >= len(wps):
                return None
            gx, gy = wps[state["i"]]
            err = math.atan2(gy - pose[1], gx - pose[0]) - pose[2]
            err = (err + math.pi) % (2 * math.pi) - math.pi
            v = self.speed_mps * max(0.0, math.cos(err)) ** 2
            return v, self.heading_gain_per_s * err

        return ctrl


def load_commands(path: str | Path) -> TeleopScript | WaypointPath:
    """Read a command file: ``{commands: [{v, w, duration}, ...]}`` (teleop script) or
    ``{waypoints: [[x, y], ...], speed, tolerance}`` (path)."""
    p = Path(path)
    doc = load_yaml_file(p, "command file")  # regular file, UTF-8, alias-safe
    if isinstance(doc, list):
        doc = {"commands": doc} if doc and isinstance(doc[0], Mapping) else {"waypoints": doc}
    if not isinstance(doc, Mapping):
        raise InputError(f"{p}: expected a mapping with 'commands' or 'waypoints'")
    try:
        if "commands" in doc:
            segs = []
            for i, c in enumerate(doc["commands"]):
                unknown = set(c) - {"v", "w", "duration"}
                if unknown:
                    raise InputError(f"{p}: commands[{i}] has unknown key(s) {sorted(unknown)}")
                segs.append((float(c.get("v", 0.0)), float(c.get("w", 0.0)),
                             float(c["duration"])))
            return TeleopScript(tuple(segs))
        if "waypoints" in doc:
            unknown = set(doc) - {"waypoints", "speed", "tolerance", "heading_gain"}
            if unknown:
                raise InputError(f"{p}: unknown key(s) {sorted(unknown)}")
            wps = tuple((float(w[0]), float(w[1])) for w in doc["waypoints"])
            return WaypointPath(wps, float(doc.get("speed", 0.3)),
                                float(doc.get("tolerance", 0.15)),
                                float(doc.get("heading_gain", 1.5)))
    except (KeyError, TypeError, ValueError, IndexError) as err:
        if isinstance(err, InputError | ConfigError):
            raise InputError(f"{p}: {err}") from err
        raise InputError(f"{p}: malformed command file ({err!r})") from err
    raise InputError(f"{p}: expected a 'commands' (teleop script) or 'waypoints' (path) key")


@dataclass(frozen=True)
class DriveConfig:
    """Rates and switches of a recorded run.

    The run ends at the end of the commands, after ``max_duration_s``, at the first collision
    (``stop_on_collision``) or once the robot has been held by collisions for
    ``stuck_timeout_s`` in a row.
    """

    dt_s: float = 0.01
    depth_rate_hz: float = 30.0
    laser_rate_hz: float = 10.0
    max_duration_s: float = 300.0
    noise: bool = True
    seed: int = 0
    start_stamp_ns: int = DEFAULT_START_STAMP_NS
    record_depth: bool = True
    stop_on_collision: bool = False
    stuck_timeout_s: float = 3.0
    camera: DepthCameraConfig = field(default_factory=DepthCameraConfig)
    laser: LaserConfig = field(default_factory=LaserConfig)

    def __post_init__(self) -> None:
        require_positive("dt_s", self.dt_s)
        require_positive("depth_rate_hz", self.depth_rate_hz)
        require_positive("laser_rate_hz", self.laser_rate_hz)
        require_positive("max_duration_s", self.max_duration_s)
        require_positive("stuck_timeout_s", self.stuck_timeout_s)


@dataclass(frozen=True)
class RunSummary:
    """What a recorded run holds."""

    out_dir: Path
    duration_s: float
    steps: int
    depth_frames: int
    laser_scans: int
    collisions: int
    final_pose: tuple[float, float, float]
    final_odom_pose: tuple[float, float, float]
    reached_end: bool
    stop_reason: str = "end"


def quaternion_xyzw(rot: np.ndarray) -> list[float]:
    """Unit quaternion (x, y, z, w) of a 3x3 rotation matrix."""
    m = np.asarray(rot, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    qa = np.array(q)
    if qa[3] < 0:
        qa = -qa
    return [float(v) for v in qa / np.linalg.norm(qa)]


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _empty_dir(p: Path) -> bool:
    return p.is_dir() and not any(p.iterdir())


def _write_png16(path: Path, depth: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(depth).save(path, format="PNG", compress_level=1)


def record_run(scene: Scene, robot: RobotSpec, commands: TeleopScript | WaypointPath,
               out_dir: str | Path, config: DriveConfig | None = None, *,
               start_pose: tuple[float, float, float] | None = None, force: bool = False,
               progress: Callable[[float], None] | None = None) -> RunSummary:
    """Simulate and record a run into ``out_dir`` (layout: docs/sim.md).

    Parameters
    ----------
    scene, robot : Scene, RobotSpec
    commands : TeleopScript or WaypointPath
    out_dir : path
        Run folder to create; must not exist unless ``force``.
    config : DriveConfig, optional
    start_pose : (x, y, yaw), optional
        Default: the scene's start pose.
    progress : callable, optional
        Called after each step with the simulated time so far, seconds (for a progress bar).
    """
    cfg = config or DriveConfig()
    out = Path(out_dir)
    if out.exists() and not force and not _empty_dir(out):
        raise InputError(f"output {out} exists; use --force to overwrite it")
    out.parent.mkdir(parents=True, exist_ok=True)
    pose0 = start_pose if start_pose is not None else scene.start
    sim = RobotSim(robot, scene, pose0, seed=cfg.seed, noise=cfg.noise)
    if sim.collisions_at(sim.pose):
        raise InputError(
            f"start pose {tuple(round(v, 3) for v in pose0)} collides with "
            f"{', '.join(sim.collisions_at(sim.pose))}"
        )
    cam_cfg = cfg.camera
    if not cfg.noise:
        cam_cfg = DepthCameraConfig(cam_cfg.camera, cam_cfg.rate_hz, cam_cfg.min_depth_m,
                                    cam_cfg.max_depth_m, DepthNoise(enabled=False),
                                    cam_cfg.frame_id)
    camera = DepthCamera(scene, cam_cfg)
    # one rate per sensor: the scans' scan_time follows the rate they are cast at
    laser = (Laser(scene, replace(cfg.laser, rate_hz=cfg.laser_rate_hz))
             if robot.laser is not None else None)
    rng = np.random.default_rng(cfg.seed + 1)
    ctrl = commands.controller()
    limit = min(cfg.max_duration_s, commands.duration_s + 1e-9) if isinstance(
        commands, TeleopScript) else cfg.max_duration_s
    with write_run_folder(out, force=force, start_stamp_ns=cfg.start_stamp_ns) as w:
        tmp = w.path
        (tmp / "depth").mkdir()
        t0 = cfg.start_stamp_ns
        gt: list[tuple] = []
        odom: list[tuple] = []
        imu_rows: list[tuple] = []
        cmd_rows: list[tuple] = []
        coll_rows: list[tuple] = []
        depth_rows: list[tuple] = []
        laser_stamps: list[int] = []
        laser_scans: list[LaserScan] = []
        next_depth, next_laser = 0.0, 0.0
        step = 0
        reached = False
        reason = "duration"
        stuck_s = 0.0

        def stamp(t: float) -> int:
            return t0 + int(round(t * 1e9))

        def sensors(t: float) -> None:
            nonlocal next_depth, next_laser
            if cfg.record_depth and t >= next_depth - 1e-9:
                x, y, yaw = sim.camera_pose()
                frame = camera.render(robot.camera.mount, x, y, yaw, rng=rng)
                i = len(depth_rows)
                name = f"depth/{i:06d}.png"
                _write_png16(tmp / name, frame)
                depth_rows.append((i, stamp(t), name))
                next_depth += 1.0 / cfg.depth_rate_hz
            if laser is not None and t >= next_laser - 1e-9:
                lx, ly, lz, lyaw = sim.laser_pose()
                sc = laser.scan(lx, ly, lz, lyaw, noise=cfg.noise, rng=rng)
                laser_stamps.append(stamp(t))
                laser_scans.append(sc)
                next_laser += 1.0 / cfg.laser_rate_hz

        sensors(0.0)
        gt.append((stamp(0.0), *pose0, 0.0, 0.0))
        odom.append((stamp(0.0), 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0))
        t = 0.0
        while t < limit - 1e-9:
            cmd = ctrl(t, sim.pose)
            if cmd is None:
                reached = True
                reason = "end"
                break
            r = sim.step(cmd[0], cmd[1], cfg.dt_s)
            step += 1
            t = step * cfg.dt_s
            st = stamp(t)
            cmd_rows.append((st, cmd[0], cmd[1]))
            gt.append((st, *r.pose, r.v_mps, r.w_radps))
            odom.append((st, r.ticks[0], r.ticks[1], *r.odom_pose, r.odom_v_mps,
                         r.odom_w_radps))
            imu_rows.append((st, r.imu.gyro_z, r.imu.acc_x, r.imu.acc_y, r.imu.acc_z))
            if r.collision is not None:
                coll_rows.append((st, r.collision.objects[0], r.collision.parts[0], *r.pose))
                stuck_s += cfg.dt_s
            else:
                stuck_s = 0.0
            sensors(t)
            if progress is not None:
                progress(t)
            if r.collision is not None and cfg.stop_on_collision:
                reason = "collision"
                break
            if stuck_s >= cfg.stuck_timeout_s - 1e-9:
                reason = "stuck"
                break
        if isinstance(commands, TeleopScript) and t >= commands.duration_s - 1e-6:
            reached = True
            reason = "end"
        w.csv("depth.csv", ("index", "stamp_ns", "file"), depth_rows)
        w.csv("ground_truth.csv", ("stamp_ns", "x", "y", "yaw", "v", "w"), gt)
        w.csv("odom.csv", ("stamp_ns", "left_ticks", "right_ticks", "x", "y", "yaw",
                                      "v", "w"), odom)
        w.csv("imu.csv", ("stamp_ns", "gyro_z", "acc_x", "acc_y", "acc_z"), imu_rows)
        w.csv("cmd_vel.csv", ("stamp_ns", "v", "w"), cmd_rows)
        w.csv("collisions.csv", ("stamp_ns", "object", "part", "x", "y", "yaw"),
                   coll_rows)
        w.scans("laser.npz", laser_stamps, laser_scans)

        save_camera_info_yaml(cam_cfg.camera, tmp / "camera_info.yaml")
        (tmp / "scene.yaml").write_text(scene.source)
        meta = _meta(scene, robot, cfg, cam_cfg, pose0, t, len(depth_rows), len(laser_stamps),
                     len(gt), len(imu_rows), commands)
        w.meta(meta)
    return RunSummary(out, t, step, len(depth_rows), len(laser_stamps), len(coll_rows),
                      sim.pose, sim.odom_pose, reached, reason)


def _meta(scene: Scene, robot: RobotSpec, cfg: DriveConfig, cam_cfg: DepthCameraConfig,
          pose0: tuple[float, float, float], duration: float, n_depth: int, n_laser: int,
          n_gt: int, n_imu: int, commands: TeleopScript | WaypointPath) -> dict[str, Any]:
    cm = robot.camera
    r_base_opt = _rot_z(cm.yaw_rad) @ cm.mount.rotation_floor_from_optical()
    meta: dict[str, Any] = {
        "scene": scene.name,
        "robot": robot.name,
        "robot_spec": robot.to_dict(),
        "seed": cfg.seed,
        "noise": cfg.noise,
        "start_stamp_ns": cfg.start_stamp_ns,
        "duration_s": round(float(duration), 9),
        "start_pose": {"x": float(pose0[0]), "y": float(pose0[1]), "yaw": float(pose0[2])},
        "commands": ({"type": "teleop_script", "segments": [list(s) for s in commands.segments]}
                     if isinstance(commands, TeleopScript) else
                     {"type": "waypoints", "waypoints": [list(w) for w in commands.waypoints],
                      "speed": commands.speed_mps, "tolerance": commands.tolerance_m}),
        "frames": {"map": "map", "odom": "odom", "base": "base_link",
                   "camera": cam_cfg.frame_id, "laser": cfg.laser.frame_id, "imu": "imu_link"},
        "camera": {
            "frame_id": cam_cfg.frame_id,
            "rate_hz": cfg.depth_rate_hz,
            "encoding": "16UC1",
            "depth_scale": 1000.0,
            "count": n_depth,
            "camera_info": "camera_info.yaml",
            "mount": {"x": cm.x_m, "y": cm.y_m, "z": cm.mount.height_m, "yaw": cm.yaw_rad,
                      "tilt_deg": round(cm.mount.tilt_deg, 9),
                      "roll_deg": round(cm.mount.roll_deg, 9)},
            "T_base_optical": {"translation": [cm.x_m, cm.y_m, cm.mount.height_m],
                               "rotation_xyzw": quaternion_xyzw(r_base_opt)},
        },
        "odom": {"rate_hz": 1.0 / cfg.dt_s, "count": n_gt, "ticks_per_rev": robot.ticks_per_rev,
                 "wheel_radius_m": robot.wheel_radius_m,
                 "track_width_m": robot.odom_track_width_m},
        "imu": {"rate_hz": 1.0 / cfg.dt_s, "count": n_imu, "frame_id": "imu_link"},
        "ground_truth": {"rate_hz": 1.0 / cfg.dt_s, "count": n_gt, "frame_id": "map"},
    }
    if robot.laser is not None:
        lm = robot.laser
        meta["laser"] = {
            "frame_id": cfg.laser.frame_id,
            "rate_hz": cfg.laser_rate_hz,
            "count": n_laser,
            "mount": {"x": lm.x_m, "y": lm.y_m, "z": lm.z_m, "yaw": lm.yaw_rad},
            "T_base_laser": {"translation": [lm.x_m, lm.y_m, lm.z_m],
                             "rotation_xyzw": quaternion_xyzw(_rot_z(lm.yaw_rad))},
        }
    return meta


@dataclass(frozen=True)
class Snapshot:
    """What :func:`write_snapshot` wrote."""

    out_dir: Path
    files: tuple[str, ...]
    depth_valid_fraction: float
    laser_finite_beams: int


def write_snapshot(scene: Scene, robot: RobotSpec, pose: tuple[float, float, float],
                   out_dir: str | Path, *, noise: bool = True, seed: int = 0,
                   camera: DepthCameraConfig | None = None, laser: LaserConfig | None = None,
                   force: bool = False) -> Snapshot:
    """Render one robot pose into ``out_dir``: ``depth.png`` (16UC1 mm), ``laser_scan.json``
    (when the robot has a laser), ``camera_info.yaml``, ``mount.yaml`` (the true camera mount,
    :func:`depthnav.io.params.load_mount_yaml` format) and ``pose.yaml`` (robot, camera and
    laser poses in the world).

    Parameters
    ----------
    scene : Scene
        The world.
    robot : RobotSpec
        The robot and its sensors.
    pose : (x_m, y_m, yaw_rad)
        The robot's pose in the world.
    out_dir : str or Path
        The output folder.
    noise, seed : bool, int
        Sensor noise, and the seed of its generator.
    camera, laser : DepthCameraConfig, LaserConfig, optional
        Sensor settings (default: the robot's).
    force : bool
        Replace an existing output.
    """

    out = Path(out_dir)
    if out.exists() and not force and not _empty_dir(out):
        raise InputError(f"output {out} exists; use --force to overwrite it")
    out.parent.mkdir(parents=True, exist_ok=True)
    sim = RobotSim(robot, scene, pose, seed=seed, noise=noise)
    hit = sim.collisions_at(sim.pose)
    if hit:
        raise InputError(f"pose {tuple(round(v, 3) for v in pose)} collides with "
                         f"{', '.join(hit)}")
    cam_cfg = camera or DepthCameraConfig()
    cam = DepthCamera(scene, cam_cfg)
    rng = np.random.default_rng(seed)
    cx, cy, cyaw = sim.camera_pose()
    depth = cam.render(robot.camera.mount, cx, cy, cyaw, noise=noise, rng=rng)
    files = ["depth.png", "camera_info.yaml", "mount.yaml", "pose.yaml"]
    with atomic_dir(out, force=force) as tmp:
        _write_png16(tmp / "depth.png", depth)
        save_camera_info_yaml(cam_cfg.camera, tmp / "camera_info.yaml")
        save_mount_yaml(tmp / "mount.yaml", robot.camera.mount)
        poses: dict[str, Any] = {
            "scene": scene.name, "robot": robot.name, "noise": noise, "seed": seed,
            "robot_pose": {"x": pose[0], "y": pose[1], "yaw_deg": math.degrees(pose[2])},
            "camera_pose": {"x": cx, "y": cy, "z": robot.camera.mount.height_m,
                            "yaw_deg": round(math.degrees(cyaw), 9),
                            "tilt_deg": round(robot.camera.mount.tilt_deg, 9),
                            "roll_deg": round(robot.camera.mount.roll_deg, 9)},
        }
        n_laser = 0
        if robot.laser is not None:
            lx, ly, lz, lyaw = sim.laser_pose()
            sc = Laser(scene, laser).scan(lx, ly, lz, lyaw, noise=noise, rng=rng)
            write_scan(tmp / "laser_scan.json", sc)
            files.insert(1, "laser_scan.json")
            n_laser = int(np.isfinite(sc.ranges).sum())
            poses["laser_pose"] = {"x": lx, "y": ly, "z": lz, "yaw_deg": math.degrees(lyaw)}
        (tmp / "pose.yaml").write_text(yaml.safe_dump(poses, sort_keys=False))
    return Snapshot(out, tuple(files), float((depth > 0).mean()), n_laser)
