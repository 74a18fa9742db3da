"""End-to-end simulated navigation: sensors -> converter -> costmaps -> planner -> DWA ->
velocity filter -> simulated robot, until the goal's outcome.

One run (:func:`run_navigation`) on the simulator's clock (seconds from 0):

* the robot (:class:`depthnav.sim.RobotSim`) is stepped at ``physics_rate_hz``;
* the laser (topic ``scan``) is cast at ``laser_rate_hz``; the depth camera is rendered at
  ``camera_rate_hz`` and converted by :class:`depthnav.DepthToScan` (topic ``scan2``), the
  thesis' ``/scan2``.  ``sensors`` chooses which observation sources of the costmap
  configuration receive data: ``laser`` (``scan``), ``depth`` (``scan2``), ``laser+depth``;
* the global costmap (static layer on the laser-plane map - what gmapping would have built
  from the laser - plus obstacles and inflation) and the rolling local costmap update at
  their ``update_frequency``;
* the :class:`~depthnav.nav.navigator.Navigator` (move_base) runs at
  ``controller_frequency``; its command goes through the
  :class:`~depthnav.nav.velocity.VelocityMux` and the
  :class:`~depthnav.nav.velocity.VelocityFilter` to the robot.

The pose the navigator and the costmaps use comes from a :class:`Localizer`: the ground
truth or wheel odometry (AMCL plugs in later through the same protocol).  Sensor data are
placed in the map with that pose (an odometry drift shifts the marks as on a real robot).
A collision of the true footprint with the scene ends the run (``stop_on_collision``).

World frame: the scene's (x forward, y left, z up, metres).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import CameraModel
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.depth_image import write_depth_png
from depthnav.io.params import read_yaml_mapping
from depthnav.io.run_folder import write_run_folder
from depthnav.localization.protocol import Localizer
from depthnav.localization.sim_pose import GroundTruthLocalizer, OdometryLocalizer
from depthnav.nav.config import (
    NavConfig,
    _merge,
    load_nav_config,
    load_preset,
    nav_config_from_mapping,
)
from depthnav.nav.controllers.base import Twist2D
from depthnav.nav.controllers.dwa import DWAPlanner
from depthnav.nav.costmap import (
    CostmapConfig,
    InflationLayer,
    InflationLayerConfig,
    LayeredCostmap,
    ObstacleLayer,
    ObstacleLayerConfig,
    StaticLayer,
    StaticLayerConfig,
)
from depthnav.nav.footprint import footprint_polygons
from depthnav.nav.navigator import Navigator, NavOutcome
from depthnav.nav.planners import GlobalPlannerConfig, make_planner
from depthnav.nav.velocity import CommandSource, VelocityFilter, VelocityMux
from depthnav.perception.scan import DepthToScan, ScanConfig
from depthnav.sim import (
    DepthCamera,
    DepthCameraConfig,
    Laser,
    LaserConfig,
    RobotSim,
    load_scene,
    rasterize_scene,
    robot_preset,
)
from depthnav.sim.recorder import quaternion_xyzw
from depthnav.sim.scene import Box, scene_path

__all__ = [
    "SENSOR_TOPICS",
    "GroundTruthLocalizer",
    "NavRunConfig",
    "NavRunResult",
    "OdometryLocalizer",
    "build_costmap",
    "clearance_to_objects",
    "run_navigation",
    "write_run",
]

log = logging.getLogger(__name__)

#: --sensors value -> observation-source topics that receive data
SENSOR_TOPICS: dict[str, tuple[str, ...]] = {
    "laser": ("scan",),
    "depth": ("scan2",),
    "laser+depth": ("scan", "scan2"),
}

#: robot preset -> navigation preset
ROBOT_NAV_PRESET = {"remedi": "remedi_layers", "skid_steer": "skid_steer"}


@dataclass(frozen=True)
class NavRunConfig:
    """One simulated navigation run.

    scene, robot : simulator scene name / path and robot preset
    goal : (x, y[, yaw]) in the scene frame, m / rad (yaw default: the start-to-goal heading)
    start : (x, y, yaw) or None (the scene's start pose)
    sensors : "laser", "laser+depth" or "depth"
    seed : sensor noise, odometry slip and the start-pose jitter
    start_jitter_m, start_jitter_rad : sigma of a seeded start perturbation (0: exact start)
    pose_source : "ground_truth" or "odometry"
    preset / config_files : navigation configuration (ROS files override the preset)
    overrides : move_base parameter tree merged over the configuration (ROS names)
    camera_rate_hz, laser_rate_hz, physics_rate_hz : sensor and simulation rates
    camera_scale : 1 = 640 x 480 Kinect frames, 2 = 320 x 240 (QVGA mode, 4x faster)
    time_limit_s : abort the goal after this much simulated time
    noise : sensor / odometry noise
    record_depth : keep the depth frames (for the run folder)
    footprint : "config" - the configuration's footprint (the thesis' 0.56 m square for
        ReMeDi); "robot" - the simulated robot's outline (its collision model, a 0.66 m
        octagon for ReMeDi) replaces it
    depth_inf_as_nan : publish the converted depth scan's "+inf" (a column that saw only
        floor) as NaN, as the thesis' laserscan_kinect did.  With ``inf_is_valid`` a +inf
        clears the costmap out to ``raytrace_range`` in directions where the tilted camera
        saw the floor only near the robot, erasing table tops it marked a moment before.
    teleop : ((t_start_s, v_mps, w_radps, duration_s), ...) joystick segments; the mux gives
        them priority over navigation while they last (a human taking over)
    """

    goal: tuple[float, ...]
    scene: str = "table_room"
    robot: str = "remedi"
    start: tuple[float, float, float] | None = None
    sensors: str = "laser+depth"
    seed: int = 0
    start_jitter_m: float = 0.0
    start_jitter_rad: float = 0.0
    pose_source: str = "ground_truth"
    preset: str | None = None
    config_files: tuple[str, ...] = ()
    overrides: dict[str, Any] = field(default_factory=dict)
    camera_rate_hz: float = 5.0
    laser_rate_hz: float = 10.0
    physics_rate_hz: float = 40.0
    camera_scale: int = 2
    time_limit_s: float = 120.0
    noise: bool = True
    record_depth: bool = False
    stop_on_collision: bool = True
    footprint: str = "config"
    depth_inf_as_nan: bool = True
    teleop: tuple[tuple[float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.sensors not in SENSOR_TOPICS:
            raise ConfigError(f"sensors must be one of {', '.join(SENSOR_TOPICS)}, "
                              f"got {self.sensors!r}")
        if self.pose_source not in ("ground_truth", "odometry"):
            raise ConfigError("pose_source must be 'ground_truth' or 'odometry', "
                              f"got {self.pose_source!r}")
        if len(self.goal) not in (2, 3) or not all(math.isfinite(float(v)) for v in self.goal):
            raise ConfigError(f"goal must be (x, y) or (x, y, yaw) finite, got {self.goal!r}")
        for name in ("camera_rate_hz", "laser_rate_hz", "physics_rate_hz", "time_limit_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise ConfigError(f"{name} must be > 0, got {v!r}")
        if self.footprint not in ("robot", "config"):
            raise ConfigError(f"footprint must be 'robot' or 'config', got {self.footprint!r}")
        if self.camera_scale not in (1, 2, 4):
            raise ConfigError(f"camera_scale must be 1, 2 or 4, got {self.camera_scale!r}")


# ----------------------------------------------------------------------------- costmaps


def build_costmap(params: CostmapConfig, grid: Any, topics: Sequence[str]) -> Any:
    """A part-A :class:`~depthnav.nav.costmap.LayeredCostmap` from ROS costmap parameters.

    Only observation sources whose topic is in ``topics`` are configured.  A static layer
    without a map and the cliff layer (no cliff detector in the loop) are skipped.
    """

    cfg = params  # one class: the ROS reader's CostmapConfig drives the costmap as is
    layers: list[Any] = []
    for p in params.plugins:
        if p.kind == "static":
            if grid is None:
                log.info("%s: static layer %s skipped (no map)", params.name, p.name)
                continue
            layers.append(StaticLayer(grid, StaticLayerConfig(
                unknown_cost_value=params.unknown_cost_value,
                lethal_cost_threshold=params.lethal_cost_threshold,
                track_unknown_space=params.track_unknown_static,
                trinary_costmap=params.trinary_costmap), name=p.name))
        elif p.kind == "obstacle":
            sources = tuple(s for s in params.sources
                            if s.topic in topics and s.layer in ("", p.name))
            layers.append(ObstacleLayer(ObstacleLayerConfig(
                observation_sources=sources, track_unknown_space=params.track_unknown_space),
                name=p.name))
        elif p.kind == "inflation":
            layers.append(InflationLayer(InflationLayerConfig(
                inflation_radius=params.inflation_radius_m,
                cost_scaling_factor=params.cost_scaling_factor,
                inflate_unknown=params.inflate_unknown), name=p.name))
        else:
            log.info("%s: layer %s (%s) not simulated", params.name, p.name, p.type)
    geom = grid.geometry if (grid is not None and not params.rolling_window) else None
    return LayeredCostmap(cfg, layers, map_geometry=geom)


class _Costmaps:
    """The navigator's view of the two layered costmaps."""

    def __init__(self, global_cm: Any, local_cm: Any) -> None:
        self.global_layered = global_cm
        self.local_layered = local_cm

    @property
    def global_costmap(self) -> Any:
        return self.global_layered.costmap

    @property
    def local_costmap(self) -> Any:
        return self.local_layered.costmap

    def clear_outside(self, pose: np.ndarray, reset_distance_m: float,
                      layer_names: Sequence[str]) -> None:
        for lc in (self.global_layered, self.local_layered):
            if not layer_names:
                lc.clear_obstacles_outside(float(pose[0]), float(pose[1]), reset_distance_m)
                continue
            hit = False
            for ly in lc.obstacle_layers:
                if ly.name in layer_names:
                    ly.clear_outside(float(pose[0]), float(pose[1]), reset_distance_m)
                    hit = True
            if hit:
                lc.request_full_update()  # next update rebuilds the whole master

    def add_scan(self, topic: str, scan: Any, sensor_pose: tuple[float, ...], t_s: float
                 ) -> None:
        for lc in (self.global_layered, self.local_layered):
            for ly in lc.obstacle_layers:
                for src in ly.config.observation_sources:
                    if src.topic == topic:
                        ly.add_scan(src.name, scan, sensor_pose, t_s)


class _PlannerAdapter:
    """Part A's planner behind the navigator's ``plan(costmap, start, goal)``."""

    def __init__(self, name: str, params: dict[str, Any]) -> None:
        from dataclasses import fields as dc_fields


        known = {f.name for f in dc_fields(GlobalPlannerConfig)}
        cfg = GlobalPlannerConfig(**{k: v for k, v in params.items() if k in known})
        self.planner = make_planner(name, cfg)
        self.name = name

    def plan(self, costmap: Any, start: Any, goal: Any) -> Any:
        return self.planner.plan(costmap, start, goal)


# ----------------------------------------------------------------------------- geometry


def _convex_distance(poly_a: np.ndarray, poly_b: np.ndarray) -> np.ndarray:
    """Distance between convex polygons, batched over the first axis of ``poly_a``.

    poly_a : (T, N, 2), poly_b : (M, 2); 0 where they overlap (separating-axis test).
    """
    def seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        # p (..., P, 2), segments a, b (..., S, 2) -> min over P x S
        d = b - a
        dd = np.maximum((d * d).sum(-1), 1e-18)
        ap = p[..., :, None, :] - a[..., None, :, :]
        t = np.clip((ap * d[..., None, :, :]).sum(-1) / dd[..., None, :], 0.0, 1.0)
        q = ap - t[..., None] * d[..., None, :, :]
        return np.sqrt((q * q).sum(-1)).min(axis=(-1, -2))

    T = poly_a.shape[0]
    b = np.broadcast_to(poly_b, (T, *poly_b.shape))
    d1 = seg_dist(poly_a, b, np.roll(b, -1, axis=1))
    d2 = seg_dist(b, poly_a, np.roll(poly_a, -1, axis=1))
    dist = np.minimum(d1, d2)
    # separating axes: edge normals of both polygons
    overlap = np.ones(T, dtype=bool)
    for poly in (poly_a, b):
        e = np.roll(poly, -1, axis=1) - poly
        n = np.stack([-e[..., 1], e[..., 0]], axis=-1)  # (T, K, 2)
        pa = np.einsum("tkc,tnc->tkn", n, poly_a)
        pb = np.einsum("tkc,tnc->tkn", n, b)
        sep = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
        overlap &= ~sep.any(-1)
    return np.where(overlap, 0.0, dist)


def _point_polygon_distance(poly: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from point c (2,) to convex polygons poly (T, N, 2); 0 inside."""
    a, b = poly, np.roll(poly, -1, axis=1)
    d = b - a
    t = np.clip(((c - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-18), 0.0, 1.0)
    q = a + t[..., None] * d - c
    dist = np.sqrt((q * q).sum(-1)).min(-1)
    cross = d[..., 0] * (c[1] - a[..., 1]) - d[..., 1] * (c[0] - a[..., 0])
    inside = (cross >= 0).all(-1) | (cross <= 0).all(-1)
    return np.where(inside, 0.0, dist)


def clearance_to_objects(scene: Any, footprint: np.ndarray, poses: np.ndarray,
                         z_lo: float, z_hi: float) -> dict[str, float]:
    """Minimum distance (m) from the footprint at ``poses`` (T, 3) to every scene object
    with a part reaching into the height band ``(z_lo, z_hi)``; 0 means contact."""

    if len(poses) == 0:
        return {}
    fp_w = footprint_polygons(np.asarray(footprint, float), np.asarray(poses, float))
    out: dict[str, float] = {}
    for p in scene.primitives:
        if not (p.z_max > z_lo and p.z_min < z_hi):
            continue
        obj = p.name.split("/")[0]
        if isinstance(p, Box):
            d = _convex_distance(fp_w, p.corners_xy()).min()
        else:
            d = max(0.0, float((_point_polygon_distance(fp_w, np.array([p.cx, p.cy]))
                                - p.radius).min()))
        out[obj] = min(out.get(obj, math.inf), float(d))
    return dict(sorted(out.items()))


def path_clearance(scene: Any, xy: np.ndarray, obj: str, z_lo: float, z_hi: float) -> float:
    """Minimum distance (m) of the points ``xy`` (a plan's centre line) to object ``obj``'s
    parts in the height band; 0 when a point lies inside a part (under the table top)."""

    best = math.inf
    pts = np.asarray(xy, float)
    for p in scene.primitives:
        if p.name.split("/")[0] != obj or not (p.z_max > z_lo and p.z_min < z_hi):
            continue
        if isinstance(p, Box):
            d = _many_point_dist(p.corners_xy(), pts)
        else:
            d = np.hypot(pts[:, 0] - p.cx, pts[:, 1] - p.cy) - p.radius
        best = min(best, float(np.min(d)))
    return best


def _many_point_dist(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Signed-ish distance of many points to one convex polygon: 0 inside, else the
    distance to the boundary."""
    a, b = poly[None, :, :], np.roll(poly, -1, axis=0)[None, :, :]
    d = b - a
    c = pts[:, None, :]
    t = np.clip(((c - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-18), 0.0, 1.0)
    q = a + t[..., None] * d - c
    dist = np.sqrt((q * q).sum(-1)).min(-1)
    cross = d[..., 0] * (c[..., 1] - a[..., 1]) - d[..., 1] * (c[..., 0] - a[..., 0])
    inside = (cross >= 0).all(-1) | (cross <= 0).all(-1)
    return np.where(inside, 0.0, dist)


# ----------------------------------------------------------------------------- results


@dataclass
class NavRunResult:
    """What a run produced (see :func:`run_navigation`)."""

    config: NavRunConfig
    nav_config: NavConfig
    outcome: NavOutcome
    sim_time_s: float
    wall_time_s: float
    trajectory: np.ndarray  # (T, 6) t, x, y, yaw, v, w (ground truth, physics rate)
    estimated: np.ndarray  # (T, 4) t, x, y, yaw (the pose the navigator used)
    commands: np.ndarray  # (T, 3) t, v, w after the filter
    plans: list[tuple[float, np.ndarray]]
    events: list[tuple[float, str]]
    collisions: list[tuple[float, str, tuple[float, float, float]]]
    clearance_m: dict[str, float]
    plan_clearance_m: dict[str, float]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    static_map: Any
    global_costmap: Any
    local_costmap: Any
    scene: Any
    robot: Any
    laser_scans: list[tuple[float, Any]] = field(default_factory=list)
    depth_scans: list[tuple[float, Any]] = field(default_factory=list)
    depth_frames: list[tuple[float, np.ndarray]] = field(default_factory=list)
    odom: list[tuple] = field(default_factory=list)
    imu: list[tuple] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    loop_wall_time_s: float = math.nan
    scan_poses: dict[str, list[tuple[float, ...]]] = field(default_factory=dict)

    def scan_points(self, topic: str, every: int = 1) -> np.ndarray:
        """World (x, y) of the returns of every ``every``-th scan of ``topic`` ("scan" laser,
        "scan2" converted depth), placed with the pose the costmaps used, (P, 2)."""
        scans = self.laser_scans if topic == "scan" else self.depth_scans
        poses = self.scan_poses.get(topic, [])
        pts = []
        for (_, sc), pose in list(zip(scans, poses, strict=False))[::every]:
            r = np.asarray(sc.ranges, float)
            a = sc.angles() + pose[3]
            ok = np.isfinite(r)
            pts.append(np.column_stack([pose[0] + r[ok] * np.cos(a[ok]),
                                        pose[1] + r[ok] * np.sin(a[ok])]))
        return np.concatenate(pts) if pts else np.zeros((0, 2))

    @property
    def reached(self) -> bool:
        return self.outcome.reached

    @property
    def collided(self) -> bool:
        return bool(self.collisions)

    @property
    def path_length_m(self) -> float:
        d = np.diff(self.trajectory[:, 1:3], axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum())

    @property
    def real_time_factor(self) -> float:
        """Simulated over wall time of the whole run (setup and analysis included)."""
        return self.sim_time_s / max(self.wall_time_s, 1e-9)

    @property
    def loop_real_time_factor(self) -> float:
        """Simulated over wall time of the closed loop alone (sensors to robot)."""
        return self.sim_time_s / max(self.loop_wall_time_s, 1e-9)

    @property
    def min_clearance_m(self) -> float:
        return min(self.clearance_m.values()) if self.clearance_m else math.inf

    def report(self) -> dict[str, Any]:
        """Plain-type summary (YAML-friendly)."""
        final = self.trajectory[-1, 1:4]
        objs = sorted({name.split("/")[0] for _, name, _ in self.collisions})
        return {
            "scene": self.scene.name, "robot": self.robot.name,
            "sensors": self.config.sensors, "seed": self.config.seed,
            "pose_source": self.config.pose_source,
            "start": [round(float(v), 4) for v in self.start],
            "goal": [round(float(v), 4) for v in self.goal],
            "outcome": self.outcome.status, "reason": self.outcome.reason,
            "recoveries": list(self.outcome.recoveries),
            "time_s": round(self.sim_time_s, 3),
            "path_length_m": round(self.path_length_m, 3),
            "final_pose": [round(float(v), 4) for v in final],
            "goal_distance_m": round(float(math.hypot(final[0] - self.goal[0],
                                                      final[1] - self.goal[1])), 4),
            "collisions": len(self.collisions), "collided_with": objs,
            "min_clearance_m": {k: round(v, 4) for k, v in self.clearance_m.items()},
            "plan_clearance_m": {k: round(v, 4) for k, v in self.plan_clearance_m.items()},
            "wall_time_s": round(self.wall_time_s, 3),
            "real_time_factor": round(self.real_time_factor, 2),
            "loop_real_time_factor": round(self.loop_real_time_factor, 2),
            "timings_ms_per_call": {k: round(v, 3) for k, v in self.timings.items()},
        }


# ----------------------------------------------------------------------------- the loop


def _nav_config(cfg: NavRunConfig) -> NavConfig:

    if cfg.config_files:
        base = load_nav_config(*cfg.config_files)
    else:
        base = load_preset(cfg.preset or ROBOT_NAV_PRESET.get(cfg.robot, "remedi"))
    if not cfg.overrides:
        return base
    from importlib import resources

    import yaml

    if cfg.config_files:
        tree: dict[str, Any] = {}

        for p in cfg.config_files:
            data = read_yaml_mapping(p)
            if Path(p).name.startswith("costmap_common"):
                data = {"costmap_common": data}
            _merge(tree, data)
    else:
        name = cfg.preset or ROBOT_NAV_PRESET.get(cfg.robot, "remedi")
        f = resources.files("depthnav.nav") / "presets" / f"{name}.yaml"
        tree = yaml.safe_load(f.read_text())
    _merge(tree, cfg.overrides)
    return nav_config_from_mapping(tree, source=base.source + " + overrides")


def with_footprint(nav_cfg: NavConfig, footprint: Sequence[Sequence[float]]) -> NavConfig:
    """The configuration with another footprint polygon (costmaps, local planner, padded as
    costmap_2d pads it)."""
    fp = tuple((float(x), float(y)) for x, y in footprint)
    gc = replace(nav_cfg.global_costmap, footprint=fp)
    lc = replace(nav_cfg.local_costmap, footprint=fp)
    pad = lc.footprint_padding_m
    padded = tuple((x + math.copysign(pad, x), y + math.copysign(pad, y)) for x, y in fp)
    return replace(nav_cfg, global_costmap=gc, local_costmap=lc,
                   local_planner=replace(nav_cfg.local_planner, footprint=padded))


def _scaled_camera(camera: Any, scale: int) -> Any:
    if scale == 1:
        return camera

    return CameraModel(camera.width // scale, camera.height // scale, camera.fx / scale,
                       camera.fy / scale, (camera.cx + 0.5) / scale - 0.5,
                       (camera.cy + 0.5) / scale - 0.5)


def laser_plane_map(scene: Any, robot: Any, resolution_m: float = 0.05) -> Any:
    """The map gmapping would build: the scene cut at the laser's height (the whole height
    band of the robot for a robot without a laser)."""

    if robot.laser is not None:
        z = robot.laser.z_m
        return rasterize_scene(scene, resolution_m, z, z)
    return rasterize_scene(scene, resolution_m, robot.ground_clearance_m, robot.height_m)


def run_navigation(cfg: NavRunConfig, *, progress: Callable[[float], None] | None = None,
                   localizer: Callable[[Any, tuple[float, float, float]], Any] | None = None,
                   ) -> NavRunResult:
    """Run one goal in the simulator (see the module docstring); returns the record.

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
    start = tuple(float(v) for v in (cfg.start if cfg.start is not None else scene.start))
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
    loc: Localizer
    if localizer is not None:
        loc = localizer(sim, start)
        if not isinstance(loc, Localizer):
            raise ConfigError(f"the localizer factory returned {type(loc).__name__}, which "
                              "has no pose(t)")
    elif cfg.pose_source == "ground_truth":
        loc = GroundTruthLocalizer(sim)
    else:
        loc = odometry
    velocity_of = loc.velocity if hasattr(loc, "velocity") else odometry.velocity

    static_map = laser_plane_map(scene, spec, nav_cfg.global_costmap.resolution_m)
    global_cm = build_costmap(nav_cfg.global_costmap, static_map, topics)
    local_cm = build_costmap(nav_cfg.local_costmap, None, topics)
    costmaps = _Costmaps(global_cm, local_cm)
    mb = nav_cfg.move_base
    dwa = DWAPlanner(nav_cfg.local_planner)
    planner = _PlannerAdapter(mb.base_global_planner, nav_cfg.global_planner)
    nav = Navigator(mb, planner, dwa, costmaps, nav_cfg.footprint,
                    min_rot_vel_radps=nav_cfg.local_planner.min_vel_theta_radps,
                    time_limit_s=cfg.time_limit_s)
    mux = VelocityMux([CommandSource("navigation", 1, 0.5), CommandSource("teleop", 10, 0.5)])
    vfilter = VelocityFilter(nav_cfg.velocity_filter)

    # one rate per sensor: scans carry scan_time = 1 / laser_rate_hz (issue 9)
    laser = Laser(scene, LaserConfig(rate_hz=cfg.laser_rate_hz)) if "scan" in topics else None
    camera = None
    converter = None
    if "scan2" in topics:
        base_cam = DepthCameraConfig()
        cam_model = _scaled_camera(base_cam.camera, cfg.camera_scale)
        camera = DepthCamera(scene, replace(base_cam, camera=cam_model,
                                            rate_hz=cfg.camera_rate_hz))
        converter = DepthToScan(cam_model, ScanConfig(
            range_min=0.45, range_max=5.0, obstacle_height_max=spec.height_m,
            scan_time=1.0 / cfg.camera_rate_hz), spec.camera.mount)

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

    def timed(key: str, fn: Callable[[], Any]) -> Any:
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
    for k in range(n_max):
        t = k * dt
        pose_est = loc.pose(t)
        # ---- sensors (placed with the estimated pose)
        if laser is not None and k % k_laser == 0:
            lx, ly, lz, lyaw = sim.laser_pose()
            scan = timed("laser", lambda lx=lx, ly=ly, lz=lz, lyaw=lyaw: laser.scan(
                lx, ly, lz, lyaw, noise=cfg.noise, rng=rng))
            ex, ey, eyaw = spec.laser.world_pose(tuple(pose_est))
            costmaps.add_scan("scan", scan, (ex, ey, spec.laser.z_m, eyaw), t)
            laser_scans.append((t, scan))
            scan_poses["scan"].append((ex, ey, spec.laser.z_m, eyaw))
        if camera is not None and k % k_cam == 0:
            cx, cy, cyaw = sim.camera_pose()
            depth = timed("camera", lambda cx=cx, cy=cy, cyaw=cyaw: camera.render(
                spec.camera.mount, cx, cy, cyaw, noise=cfg.noise, rng=rng))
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


# ----------------------------------------------------------------------------- run folder


def write_run(result: NavRunResult, out_dir: str | Path, *, force: bool = False,
              picture: bool = True) -> Path:
    """Write the run folder (the simulator's layout, docs/sim.md, plus the navigation files).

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
        plans = {f"plan_{i}": p for i, (_, p) in enumerate(result.plans)}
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
