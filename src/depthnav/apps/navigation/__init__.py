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

Modules: ``config`` (the run config), ``costmaps`` (costmap factory, planner adapter),
``clearance`` (geometry), ``result``, ``loop``, ``record`` (the run folder).

The pose the navigator and the costmaps use comes from a :class:`Localizer`: the ground
truth or wheel odometry (AMCL plugs in later through the same protocol).  Sensor data are
placed in the map with that pose (an odometry drift shifts the marks as on a real robot).
A collision of the true footprint with the scene ends the run (``stop_on_collision``).

World frame: the scene's (x forward, y left, z up, metres).
"""

from depthnav.apps.navigation.clearance import clearance_to_objects, path_clearance
from depthnav.apps.navigation.config import (
    ROBOT_NAV_PRESET,
    SENSOR_TOPICS,
    NavRunConfig,
    with_footprint,
)
from depthnav.apps.navigation.costmaps import build_costmap, laser_plane_map
from depthnav.apps.navigation.loop import run_navigation
from depthnav.apps.navigation.record import write_run
from depthnav.apps.navigation.result import NavRunResult
from depthnav.localization.sim_pose import GroundTruthLocalizer, OdometryLocalizer

__all__ = [
    "ROBOT_NAV_PRESET",
    "SENSOR_TOPICS",
    "GroundTruthLocalizer",
    "NavRunConfig",
    "NavRunResult",
    "OdometryLocalizer",
    "build_costmap",
    "clearance_to_objects",
    "laser_plane_map",
    "path_clearance",
    "run_navigation",
    "with_footprint",
    "write_run",
]
