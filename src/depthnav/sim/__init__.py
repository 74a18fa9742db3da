"""Simulated indoor world: scenes, a Kinect-model depth camera, a 2D laser, wheeled robots.

Stable interfaces (see ``docs/sim.md``):

* scenes - :func:`load_scene` (shipped name or YAML path) -> :class:`Scene`;
  :func:`list_scenes`; ``Scene.primitives`` / ``Scene.holes`` / ``Scene.objects`` /
  ``Scene.outline()`` for plotting; :func:`rasterize_scene` / :func:`save_scene_map` for
  ground-truth map_server maps of a height band.
* depth camera - ``DepthCamera(scene, DepthCameraConfig()).render(mount, x, y, yaw,
  noise=..., rng=seed, encoding="16UC1"|"32FC1")`` for any :class:`SensorMount` (optical
  centre at world ``(x, y, mount.height_m)``, ``yaw`` = heading of its floor frame);
  ``.hits(...)`` gives the exact depth, the primitive hit per pixel and the incidence.
* laser - ``Laser(scene, LaserConfig()).scan(x, y, z, yaw, noise=..., rng=...)`` ->
  :class:`depthnav.LaserScan` (URG-04LX defaults).
* robots - :func:`robot_preset` ``("remedi" | "skid_steer")`` -> :class:`RobotSpec`
  (footprint, sizes, sensor mounts); ``RobotSim(spec, scene, pose, seed).step(v, w, dt)`` ->
  :class:`StepResult` (true pose, encoder ticks, odometry, IMU sample, collision);
  ``RobotSim.camera_pose()`` / ``.laser_pose()`` for rendering on demand.
* recording - :func:`record_run` writes a run folder (layout in docs/sim.md).
* demo - :func:`depthnav.sim.demo.run_demo` (the thesis' detection experiment).

World frame: x forward, y left, z up, metres; the floor is z = 0.
"""

from depthnav.sim.depth_camera import DepthCamera, DepthCameraConfig, DepthNoise, axial_sigma_m
from depthnav.sim.laser import Laser, LaserConfig
from depthnav.sim.maps import occupied_mask, rasterize_scene, save_scene_map
from depthnav.sim.raycast import Hits, cast_rays, render_hits
from depthnav.sim.recorder import (
    DriveConfig,
    RunSummary,
    TeleopScript,
    WaypointPath,
    load_commands,
    record_run,
)
from depthnav.sim.robots import (
    IMU_PRESETS,
    ROBOT_PRESETS,
    CameraMountSpec,
    Collision,
    ImuSpec,
    LaserMountSpec,
    RobotSim,
    RobotSpec,
    StepResult,
    footprint_collisions,
    imu_preset,
    robot_preset,
)
from depthnav.sim.scene import (
    Box,
    Cylinder,
    Hole,
    Scene,
    SceneObject,
    list_scenes,
    load_scene,
    parse_scene,
)

__all__ = [
    "Box",
    "CameraMountSpec",
    "Collision",
    "Cylinder",
    "DepthCamera",
    "DepthCameraConfig",
    "DepthNoise",
    "DriveConfig",
    "Hits",
    "Hole",
    "IMU_PRESETS",
    "ImuSpec",
    "Laser",
    "LaserConfig",
    "LaserMountSpec",
    "ROBOT_PRESETS",
    "RobotSim",
    "RobotSpec",
    "RunSummary",
    "Scene",
    "SceneObject",
    "StepResult",
    "TeleopScript",
    "WaypointPath",
    "axial_sigma_m",
    "cast_rays",
    "footprint_collisions",
    "imu_preset",
    "list_scenes",
    "load_commands",
    "load_scene",
    "occupied_mask",
    "parse_scene",
    "rasterize_scene",
    "record_run",
    "render_hits",
    "robot_preset",
    "save_scene_map",
]
