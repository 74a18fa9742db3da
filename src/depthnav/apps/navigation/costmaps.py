"""The costmap factory (:func:`build_costmap`: a LayeredCostmap from a CostmapConfig), the
costmap pair and the planner adapter the navigator drives, the laser-plane static map.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np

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
from depthnav.nav.planners import GlobalPlannerConfig, make_planner
from depthnav.nav.planners.base import PLANNER_ROS_NAMES
from depthnav.sim import (
    rasterize_scene,
)

log = logging.getLogger(__name__)


def build_costmap(params: CostmapConfig, grid: Any, topics: Sequence[str]) -> Any:
    """A part-A :class:`~depthnav.nav.costmap.LayeredCostmap` from ROS costmap parameters.

    ``params``: the costmap's parameters (its plugins, sources, inflation); ``grid``: the
    static map (an OccupancyGrid) or None.  Only observation sources whose topic is in
    ``topics`` are configured.  A static layer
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
                inflation_radius_m=params.inflation_radius_m,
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
                if ly.name.rsplit("/", 1)[-1] in layer_names:  # as ROS: the last segment
                    ly.clear_outside(float(pose[0]), float(pose[1]), reset_distance_m)
                    hit = True
            if hit:
                lc.request_full_update()  # next update rebuilds the whole master

    def stale_sources(self, t_s: float) -> list[Any]:
        """The controller (local) costmap's out-of-date sources: move_base checks only
        ``controller_costmap_ros_->isCurrent()``."""
        return list(self.local_layered.stale_sources(t_s))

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
        # the file's ROS names -> the config's unit-suffixed fields (the table is data)
        named = {PLANNER_ROS_NAMES.get(k, k): v for k, v in params.items()}
        cfg = GlobalPlannerConfig(**{k: v for k, v in named.items() if k in known})
        self.planner = make_planner(name, cfg)
        self.name = name

    def plan(self, costmap: Any, start: Any, goal: Any) -> Any:
        return self.planner.plan(costmap, start, goal)


def laser_plane_map(scene: Any, robot: Any, resolution_m: float = 0.05) -> Any:
    """The map gmapping would build: the ``scene`` cut at the laser's height of ``robot``
    (a robot spec; the whole height band of the robot for a robot without a laser), an
    OccupancyGrid of cell size ``resolution_m`` (m)."""

    if robot.laser is not None:
        z = robot.laser.z_m
        return rasterize_scene(scene, resolution_m, z, z)
    return rasterize_scene(scene, resolution_m, robot.ground_clearance_m, robot.height_m)
