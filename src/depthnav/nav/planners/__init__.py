"""Global planners (ROS global_planner / navfn semantics) and their registry by name."""

from depthnav.nav.planners.base import (
    ORIENTATION_MODES,
    PLANNERS,
    GlobalPlanner,
    GlobalPlannerConfig,
    Path,
    make_planner,
    register_planner,
)
from depthnav.nav.planners.global_planner import (
    AStarPlanner,
    DijkstraPlanner,
    Potential,
    apply_orientation,
)

__all__ = [
    "ORIENTATION_MODES",
    "PLANNERS",
    "AStarPlanner",
    "DijkstraPlanner",
    "GlobalPlanner",
    "GlobalPlannerConfig",
    "Path",
    "Potential",
    "apply_orientation",
    "make_planner",
    "register_planner",
]
