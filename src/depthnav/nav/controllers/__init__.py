"""Local controllers (local planners): the LocalController protocol and DWA.

``CONTROLLERS`` maps move_base's ``base_local_planner`` names to implementations.
"""

from depthnav.nav.controllers.base import ControlResult, GridView, LocalController, Twist2D
from depthnav.nav.controllers.dwa import DWAConfig, DWAPlanner

__all__ = [
    "CONTROLLERS",
    "ControlResult",
    "DWAConfig",
    "DWAPlanner",
    "GridView",
    "LocalController",
    "Twist2D",
]

#: base_local_planner name (move_base) -> class
CONTROLLERS = {
    "dwa_local_planner/DWAPlannerROS": DWAPlanner,
    "dwa": DWAPlanner,
}
