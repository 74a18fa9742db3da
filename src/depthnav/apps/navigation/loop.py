"""The simulated navigation loop: robot physics, sensors, costmaps, navigator, velocity mux.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from depthnav.apps.navigation.clearance import (
    clearance_to_objects,
    path_clearance,
)
from depthnav.apps.navigation.config import (
    SENSOR_TOPICS,
    NavRunConfig,
    _nav_config,
    with_footprint,
)
from depthnav.apps.navigation.costmaps import (
    _Costmaps,
    _PlannerAdapter,
    build_costmap,
    laser_plane_map,
)
from depthnav.apps.navigation.result import NavRunResult
from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import CameraModel
from depthnav.localization.protocol import Localizer
from depthnav.localization.sim_localizers import localizer_factory
from depthnav.localization.sim_pose import GroundTruthLocalizer, OdometryLocalizer
from depthnav.nav.controllers.base import Twist2D
from depthnav.nav.controllers.dwa import DWAPlanner
from depthnav.nav.navigator import Navigator, NavOutcome
from depthnav.nav.velocity import CommandSource, VelocityFilter, VelocityMux
from depthnav.perception.scan import DepthToScan, ScanConfig
from depthnav.sim import (
    DepthCamera,
    DepthCameraConfig,
    Laser,
    LaserConfig,
    RobotSim,
    load_scene,
    robot_preset,
)

log = logging.getLogger(__name__)


def _scaled_camera(camera: Any, scale: int) -> Any:
    if scale == 1:
        return camera

    return CameraModel(camera.width // scale, camera.height // scale, camera.fx / scale,
                       camera.fy / scale, (camera.cx + 0.5) / scale - 0.5,
                       (camera.cy + 0.5) / scale - 0.5)


def run_navigation(cfg: NavRunConfig, *, progress: Callable[[float], None] | None = None,
                   localizer: Callable[[Any, tuple[float, float, float]], Any] | None = None,
                   ) -> NavRunResult:
    """Run one goal in the simulator (see the module docstring); returns the record.

    ``cfg``: the run (scene, robot, goal, sensors, seed...); ``progress``: called with the
    simulated time (s) after every navigator step.

    ``localizer`` plugs in another pose source (AMCL, a UKF...): a factory called with the
    :class:`~depthnav.sim.RobotSim` (its ``odom_pose``, ``ticks``, ``pose``...) and the start
    pose, returning a :class:`~depthnav.nav.navigator.Localizer` (``pose(t)``; optionally
    ``velocity(t)``, else the odometry's velocity is used).  It overrides ``pose_source``.
    """

    wall0 = time.perf_counter()
    scene = load_scene(cfg.scene)
    spec = robot_preset(cfg.robot)
    nav_cfg = _nav_config(cfg)
    if cfg.footprint == "robot":
        nav_cfg = with_footprint(nav_cfg, spec.footprint)
    topics = SENSOR_TOPICS[cfg.sensors]
    if "scan" in topics and spec.laser is None:
        raise ConfigError(f"robot {spec.name!r} has no laser; use --sensors depth")
    rng = np.random.default_rng(cfg.seed)
    s0 = cfg.start if cfg.start is not None else scene.start
    start = (float(s0[0]), float(s0[1]), float(s0[2]))
    if cfg.start_jitter_m > 0 or cfg.start_jitter_rad > 0:
        j = rng.standard_normal(3)
        start = (start[0] + cfg.start_jitter_m * j[0], start[1] + cfg.start_jitter_m * j[1],
                 start[2] + cfg.start_jitter_rad * j[2])
    gx, gy = float(cfg.goal[0]), float(cfg.goal[1])
    gyaw = float(cfg.goal[2]) if len(cfg.goal) == 3 else math.atan2(gy - start[1],
                                                                    gx - start[0])
    goal = (gx, gy, gyaw)

    sim = RobotSim(spec, scene, start, seed=cfg.seed, noise=cfg.noise)
    if sim.collisions_at(sim.pose):
        raise ConfigError(f"start pose {tuple(round(v, 3) for v in start)} collides with "
                          f"{', '.join(sim.collisions_at(sim.pose))}")
    odometry = OdometryLocalizer(sim, start)
    static_map = laser_plane_map(scene, spec, nav_cfg.global_costmap.resolution_m)
    loc: Localizer
    if localizer is not None:
        loc = localizer(sim, start)
        if not isinstance(loc, Localizer):
            raise ConfigError(f"the localizer factory returned {type(loc).__name__}, which "
                              "has no pose(t)")
    elif cfg.pose_source == "ground_truth":
        loc = GroundTruthLocalizer(sim)
    elif cfg.pose_source == "odometry":
        loc = odometry
    else:  # an estimator; AMCL localizes on the same laser-plane map the planner uses
        loc = localizer_factory(cfg.pose_source, grid=static_map, seed=cfg.seed)(sim, start)
    velocity_of = loc.velocity if hasattr(loc, "velocity") else odometry.velocity

    global_cm = build_costmap(nav_cfg.global_costmap, static_map, topics)
    local_cm = build_costmap(nav_cfg.local_costmap, None, topics)
    costmaps = _Costmaps(global_cm, local_cm)
    mb = nav_cfg.move_base
    dwa = DWAPlanner(nav_cfg.local_planner)
    planner = _PlannerAdapter(mb.base_global_planner, nav_cfg.global_planner)
    nav = Navigator(mb, planner, dwa, costmaps, nav_cfg.footprint,
                    min_rot_vel_radps=mb.rotate_min_vel_radps,
                    time_limit_s=cfg.time_limit_s)
    mux = VelocityMux([CommandSource("navigation", 1, 0.5), CommandSource("teleop", 10, 0.5)])
    vfilter = VelocityFilter(nav_cfg.velocity_filter)

    # one rate per sensor: scans carry scan_time = 1 / laser_rate_hz (issue 9)
    laser = Laser(scene, LaserConfig(rate_hz=cfg.laser_rate_hz)) if "scan" in topics else None
    camera = None
    converter: DepthToScan | None = None
    if "scan2" in topics:
        base_cam = DepthCameraConfig()
        cam_model = _scaled_camera(base_cam.camera, cfg.camera_scale)
        camera = DepthCamera(scene, replace(base_cam, camera=cam_model,
                                            rate_hz=cfg.camera_rate_hz))
        converter = DepthToScan(cam_model, ScanConfig(
            range_min_m=0.45, range_max_m=5.0, obstacle_height_max_m=spec.height_m,
            scan_time_s=1.0 / cfg.camera_rate_hz), spec.camera.mount)

    dt = 1.0 / cfg.physics_rate_hz
    ticks_of = lambda hz: max(1, int(round(cfg.physics_rate_hz / hz)))  # noqa: E731
    k_ctrl = ticks_of(mb.controller_frequency_hz)
    k_laser = ticks_of(cfg.laser_rate_hz)
    k_cam = ticks_of(cfg.camera_rate_hz)
    k_local = ticks_of(max(nav_cfg.local_costmap.update_frequency_hz, 1e-3))
    k_global = ticks_of(max(nav_cfg.global_costmap.update_frequency_hz, 1e-3))

    traj: list[tuple[float, ...]] = [(0.0, *start, 0.0, 0.0)]
    est: list[tuple[float, ...]] = []
    cmds: list[tuple[float, float, float]] = []
    plans: list[tuple[float, np.ndarray]] = []
    collisions: list[tuple[float, str, tuple[float, float, float]]] = []
    laser_scans: list[tuple[float, Any]] = []
    depth_scans: list[tuple[float, Any]] = []
    depth_frames: list[tuple[float, np.ndarray]] = []
    odom_rows: list[tuple] = []
    scan_poses: dict[str, list[tuple[float, ...]]] = {"scan": [], "scan2": []}
    imu_rows: list[tuple] = []
    tm = {"laser": [0.0, 0], "camera": [0.0, 0], "convert": [0.0, 0], "local_costmap": [0.0, 0],
          "global_costmap": [0.0, 0], "navigator": [0.0, 0]}

    def timed(key: str, fn: Callable[..., Any]) -> Any:
        t0 = time.perf_counter()
        out = fn()
        tm[key][0] += time.perf_counter() - t0
        tm[key][1] += 1
        return out

    sources_seen: list[tuple[float, str]] = []
    outcome: NavOutcome | None = None
    last_plan: np.ndarray | None = None
    n_max = int(math.ceil((cfg.time_limit_s + 5.0) / dt))
    loop0 = time.perf_counter()
    t = 0.0
    nav_started = False
    def silent(topic: str, t: float) -> bool:  # a sensor_dropouts window: nothing published
        return any(d[0] == topic and d[1] <= t < d[1] + d[2] for d in cfg.sensor_dropouts)

    for k in range(n_max):
        t = k * dt
        pose_est = loc.pose(t)
        # ---- sensors (placed with the estimated pose)
        if laser is not None and k % k_laser == 0 and not silent("scan", t):
            lx, ly, lz, lyaw = sim.laser_pose()
            scan = timed("laser", lambda lx=lx, ly=ly, lz=lz, lyaw=lyaw: laser.scan(
                lx, ly, lz, lyaw, noise=cfg.noise, rng=rng))
            assert spec.laser is not None  # checked: sensors with scan need a laser
            ex, ey, eyaw = spec.laser.world_pose(tuple(pose_est))
            costmaps.add_scan("scan", scan, (ex, ey, spec.laser.z_m, eyaw), t)
            laser_scans.append((t, scan))
            scan_poses["scan"].append((ex, ey, spec.laser.z_m, eyaw))
        if camera is not None and k % k_cam == 0 and not silent("scan2", t):
            cx, cy, cyaw = sim.camera_pose()
            depth = timed("camera", lambda cx=cx, cy=cy, cyaw=cyaw: camera.render(
                spec.camera.mount, cx, cy, cyaw, noise=cfg.noise, rng=rng))
            assert converter is not None  # built with the camera
            scan2 = timed("convert", lambda depth=depth: converter.convert(depth))
            if cfg.depth_inf_as_nan:
                scan2 = replace(scan2, ranges=np.where(np.isposinf(scan2.ranges), np.nan,
                                                       scan2.ranges).astype(np.float32))
            ex, ey, eyaw = spec.camera.world_pose(tuple(pose_est))
            costmaps.add_scan("scan2", scan2, (ex, ey, spec.camera.mount.height_m, eyaw), t)
            depth_scans.append((t, scan2))
            scan_poses["scan2"].append((ex, ey, spec.camera.mount.height_m, eyaw))
            if cfg.record_depth:
                depth_frames.append((t, depth))
        # ---- costmaps
        if k % k_local == 0:
            timed("local_costmap", lambda p=pose_est: local_cm.update_map(tuple(p)))
        if k % k_global == 0:
            timed("global_costmap", lambda p=pose_est: global_cm.update_map(tuple(p)))
        # ---- move_base
        if k % k_ctrl == 0:
            if not nav_started:
                nav.set_goal(goal, t)
                nav_started = True
            vel_est = velocity_of(t)
            step = timed("navigator", lambda t=t, p=pose_est, v=vel_est: nav.step(t, p, v))
            est.append((t, *pose_est))
            if step.plan is not None and step.plan is not last_plan:
                plans.append((t, step.plan.copy()))
                last_plan = step.plan
            mux.push("navigation", step.command, t)
            if step.outcome is not None:
                outcome = step.outcome
                break
            if progress is not None:
                progress(t)
        for t0_tel, v_tel, w_tel, d_tel in cfg.teleop:
            if t0_tel <= t < t0_tel + d_tel:
                mux.push("teleop", Twist2D(v_tel, 0.0, w_tel), t)
        source, cmd = mux.select(t)
        if source == "teleop" and (not sources_seen or sources_seen[-1][1] != "teleop"):
            sources_seen.append((t, "teleop"))
        elif source == "navigation" and sources_seen and sources_seen[-1][1] == "teleop":
            sources_seen.append((t, "navigation"))
        out = vfilter.apply(cmd, dt)
        cmds.append((t, out.vx_mps, out.wz_radps))
        res = sim.step(out.vx_mps, out.wz_radps, dt)
        traj.append((res.t_s, *res.pose, res.v_mps, res.w_radps))
        odom_rows.append((res.t_s, *res.ticks, *res.odom_pose, res.odom_v_mps, res.odom_w_radps))
        imu_rows.append((res.t_s, res.imu.gyro_z, res.imu.acc_x, res.imu.acc_y, res.imu.acc_z))
        if res.collision is not None:
            for part in res.collision.parts:
                collisions.append((res.t_s, part, res.collision.pose))
            if cfg.stop_on_collision:
                objs = ", ".join(res.collision.objects)
                outcome = NavOutcome("aborted", f"collision with {objs}",
                                     res.t_s, tuple(nav.recoveries_run))
                nav._event(f"collision with {', '.join(res.collision.parts)}", res.t_s)
                break
    loop_wall = time.perf_counter() - loop0
    if outcome is None:
        outcome = NavOutcome("aborted", "simulation time limit", t, tuple(nav.recoveries_run))
    traj_a = np.array(traj, dtype=float)
    band = (spec.ground_clearance_m, spec.height_m)
    sub = traj_a[:: max(1, int(round(0.05 / dt))), 1:4]
    sub = np.vstack([sub, traj_a[-1:, 1:4]])
    clearance = clearance_to_objects(scene, spec.footprint_array, sub, *band)
    plan_clear: dict[str, float] = {}
    objects = sorted({p.name.split("/")[0] for p in scene.primitives})
    if plans:
        for obj in objects:
            if obj == "walls":
                continue
            plan_clear[obj] = min(path_clearance(scene, pl[:, :2], obj, *band) for _, pl in plans)
    timings = {k: 1e3 * v[0] / v[1] for k, v in tm.items() if v[1]}
    wall = time.perf_counter() - wall0
    return NavRunResult(
        config=cfg, nav_config=nav_cfg, outcome=outcome, sim_time_s=float(traj_a[-1, 0]),
        wall_time_s=wall, trajectory=traj_a, estimated=np.array(est, dtype=float).reshape(-1, 4),
        commands=np.array(cmds, dtype=float).reshape(-1, 3), plans=plans,
        events=sorted(list(nav.events) + [(ts, f"velocity mux: {name} selected")
                                          for ts, name in sources_seen]),
        collisions=collisions, clearance_m=clearance,
        plan_clearance_m=plan_clear, start=start, goal=goal, static_map=static_map,
        global_costmap=global_cm.costmap.copy(), local_costmap=local_cm.costmap.copy(),
        scene=scene, robot=spec, laser_scans=laser_scans, depth_scans=depth_scans,
        depth_frames=depth_frames, odom=odom_rows, imu=imu_rows, timings=timings,
        loop_wall_time_s=loop_wall, scan_poses=scan_poses,
    )
