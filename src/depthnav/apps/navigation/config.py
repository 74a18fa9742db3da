"""What a simulated navigation run is asked to do (:class:`NavRunConfig`) and the navigation
configuration it resolves to (preset or ROS files, footprint override).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from depthnav.core.errors import ConfigError
from depthnav.io.params import read_yaml_mapping
from depthnav.localization.protocol import POSE_SOURCES
from depthnav.nav.config import (
    NavConfig,
    _merge,
    load_nav_config,
    load_preset,
    nav_config_from_mapping,
)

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
    pose_source : one of :data:`POSE_SOURCES`
        The navigator's pose (``--localizer``): the simulator's truth, its odometry, or an
        estimator of :mod:`depthnav.localization` (``ekf`` / ``ukf``: wheel odometry + IMU;
        ``amcl``: the laser on the laser-plane map; ``amcl2``: the converted depth scan). The
        costmaps are placed from this pose, as on a robot (map -> odom -> base_link).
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
    sensor_dropouts : ((topic, t_start_s, duration_s), ...) windows in which a sensor
        publishes nothing (topic ``scan`` = the laser, ``scan2`` = the converted depth scan):
        a driver that stops, to exercise ``expected_update_rate``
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
    sensor_dropouts: tuple[tuple[str, float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.sensors not in SENSOR_TOPICS:
            raise ConfigError(f"sensors must be one of {', '.join(SENSOR_TOPICS)}, "
                              f"got {self.sensors!r}")
        if self.pose_source not in POSE_SOURCES:
            raise ConfigError(f"pose_source (--localizer) must be one of "
                              f"{', '.join(POSE_SOURCES)}, got {self.pose_source!r}")
        if len(self.goal) not in (2, 3) or not all(math.isfinite(float(v)) for v in self.goal):
            raise ConfigError(f"goal must be (x, y) or (x, y, yaw) finite, got {self.goal!r}")
        for name in ("camera_rate_hz", "laser_rate_hz", "physics_rate_hz", "time_limit_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise ConfigError(f"{name} must be > 0, got {v!r}")
        if self.footprint not in ("robot", "config"):
            raise ConfigError(f"footprint must be 'robot' or 'config', got {self.footprint!r}")
        for i, d in enumerate(self.sensor_dropouts):
            ok = (isinstance(d, tuple | list) and len(d) == 3 and d[0] in ("scan", "scan2")
                  and all(isinstance(v, int | float) and math.isfinite(v) and v >= 0
                          for v in d[1:]))
            if not ok:
                raise ConfigError(f"sensor_dropouts[{i}] must be (topic scan|scan2, "
                                  f"t_start_s >= 0, duration_s >= 0), got {d!r}")
        if self.camera_scale not in (1, 2, 4):
            raise ConfigError(f"camera_scale must be 1, 2 or 4, got {self.camera_scale!r}")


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
    """``nav_cfg`` with another ``footprint`` polygon ((x, y) vertices in the base frame, m)
    in both costmaps and in the local planner (padded there as costmap_2d pads it)."""
    fp = tuple((float(x), float(y)) for x, y in footprint)
    gc = replace(nav_cfg.global_costmap, footprint=fp)
    lc = replace(nav_cfg.local_costmap, footprint=fp)
    pad = lc.footprint_padding_m
    padded = tuple((x + math.copysign(pad, x), y + math.copysign(pad, y)) for x, y in fp)
    return replace(nav_cfg, global_costmap=gc, local_costmap=lc,
                   local_planner=replace(nav_cfg.local_planner, footprint=padded))
