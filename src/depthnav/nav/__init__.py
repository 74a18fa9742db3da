"""2D navigation: maps, layered costmaps, global planners, the DWA local planner, a
move_base-like navigator, the velocity mux / filter, ROS-layout configuration and
end-to-end simulated runs.

Frames (REP 103): one planar world frame (``map``) for poses, plans and costmaps, x/y in
metres, yaw in radians; velocities in the base frame.  Cost values follow costmap_2d
(0 free, 253 inscribed, 254 lethal, 255 unknown).

Stable names (import from here):

* maps - :class:`OccupancyGrid`, :class:`GridGeometry` (map_server I/O: depthnav.io.map_server);
* costmaps - :class:`LayeredCostmap`, :class:`CostmapConfig`, :func:`make_costmap`, the
  layers (:class:`StaticLayer`, :class:`ObstacleLayer`, :class:`InflationLayer`,
  :class:`CliffLayer`) and :class:`Footprint`;
* global planners - :func:`make_planner`, :class:`GlobalPlannerConfig`, :class:`Path`;
* local controllers - :class:`LocalController` (protocol), :class:`DWAPlanner`,
  :class:`DWAConfig`, :class:`Twist2D`, :class:`ControlResult`;
* navigation loop - :class:`Navigator`, :class:`Localizer` (protocol), :class:`NavOutcome`;
  :class:`VelocityMux`, :class:`VelocityFilter`;
* configuration - :func:`load_nav_config` (ROS files), :func:`load_preset`
  (``remedi``, ``remedi_layers``, ``skid_steer``), :class:`NavConfig`;
* simulation - :func:`run_navigation` / :class:`NavRunConfig` (depthnav.apps.navigation),
  :func:`run_experiment` (depthnav.apps.experiment).
"""

from depthnav.core.grid import GridGeometry, OccupancyGrid
from depthnav.nav.config import (
    CostmapParams,
    MoveBaseParams,
    NavConfig,
    list_presets,
    load_nav_config,
    load_preset,
    nav_config_from_mapping,
)
from depthnav.nav.controllers import (
    CONTROLLERS,
    ControlResult,
    DWAConfig,
    DWAPlanner,
    GridView,
    LocalController,
    Twist2D,
)
from depthnav.nav.costmap import (
    CliffLayer,
    Costmap2D,
    CostmapConfig,
    InflationLayer,
    LayeredCostmap,
    ObservationSource,
    ObstacleLayer,
    StaticLayer,
    make_costmap,
)
from depthnav.nav.costmap.collision import FootprintCostChecker
from depthnav.nav.footprint import Footprint
from depthnav.nav.navigator import Localizer, Navigator, NavOutcome, NavState, NavStep
from depthnav.nav.planners import GlobalPlanner, GlobalPlannerConfig, Path, make_planner
from depthnav.nav.planners.base import register_planner
from depthnav.nav.velocity import CommandSource, VelocityFilter, VelocityFilterConfig, VelocityMux

__all__ = [
    "CONTROLLERS",
    "CliffLayer",
    "CommandSource",
    "ControlResult",
    "Costmap2D",
    "CostmapConfig",
    "CostmapParams",
    "DWAConfig",
    "DWAPlanner",
    "Footprint",
    "FootprintCostChecker",
    "GlobalPlanner",
    "GlobalPlannerConfig",
    "GridGeometry",
    "GridView",
    "InflationLayer",
    "LayeredCostmap",
    "LocalController",
    "Localizer",
    "MoveBaseParams",
    "NavConfig",
    "NavOutcome",
    "NavState",
    "NavStep",
    "Navigator",
    "ObservationSource",
    "ObstacleLayer",
    "OccupancyGrid",
    "Path",
    "StaticLayer",
    "Twist2D",
    "VelocityFilter",
    "VelocityFilterConfig",
    "VelocityMux",
    "list_presets",
    "load_nav_config",
    "load_preset",
    "make_costmap",
    "make_planner",
    "nav_config_from_mapping",
    "register_planner",
]
