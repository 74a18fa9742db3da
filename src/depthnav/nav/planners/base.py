"""Global planner interface, configuration, plan type and the registry of planners by name.

Poses are ``(x_m, y_m, yaw_rad)`` in the costmap's world frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_int_range, require_positive
from depthnav.nav.costmap.costmap2d import Costmap2D

__all__ = [
    "PLANNER_ROS_NAMES",
    "ORIENTATION_MODES",
    "PLANNERS",
    "GlobalPlanner",
    "GlobalPlannerConfig",
    "Path",
    "make_planner",
    "register_planner",
]

#: global_planner's orientation_mode values (index = the ROS integer).
ORIENTATION_MODES = ("none", "forward", "interpolate", "forward_then_interpolate", "backward",
                     "leftward", "rightward")


#: ROS (global_planner / navfn) parameter names -> GlobalPlannerConfig fields, where they differ
PLANNER_ROS_NAMES = {"default_tolerance": "default_tolerance_m",
                     "planner_frequency": "planner_frequency_hz"}


@renamed_fields({**PLANNER_ROS_NAMES, "path_step": "path_step_cells"})
@dataclass(frozen=True)
class GlobalPlannerConfig:
    """ROS global_planner parameters (same names and defaults except allow_unknown's note).

    allow_unknown : bool, default True -- plan through NO_INFORMATION cells
    default_tolerance_m : float, m, default 0.0 -- accept the nearest reachable cell within
        this (square) distance of an unreachable goal (navfn's behaviour)
    use_dijkstra : bool, default True -- False: A* (used by the name "global_planner")
    use_quadratic : bool, default True -- quadratic potential interpolation (Dijkstra)
    use_grid_path : bool, default False -- grid path instead of gradient descent
    lethal_cost : int, default 253
    neutral_cost : int, default 50
    cost_factor : float, default 3.0
    orientation_mode : int or str, default "none" (0 none, 1 forward, 2 interpolate,
        3 forward_then_interpolate, 4 backward, 5 leftward, 6 rightward)
    orientation_window_size : int, default 1
    path_step_cells : float, cells, default 0.5 -- gradient descent step
    connectivity : {8, 4}, default 8 -- A* neighbourhood (not a ROS parameter; the
        Dijkstra wavefront is 4-neighbour with interpolation by construction)
    planner_frequency_hz : float, Hz -- informational (the navigator replans)
    """

    allow_unknown: bool = True
    default_tolerance_m: float = 0.0
    use_dijkstra: bool = True
    use_quadratic: bool = True
    use_grid_path: bool = False
    lethal_cost: int = 253
    neutral_cost: int = 50
    cost_factor: float = 3.0
    orientation_mode: int | str = "none"
    orientation_window_size: int = 1
    path_step_cells: float = 0.5
    connectivity: int = 8
    planner_frequency_hz: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "default_tolerance_m",
                           require_positive("default_tolerance_m", self.default_tolerance_m,
                                            allow_zero=True))
        require_int_range("lethal_cost", self.lethal_cost, 1, 255)
        require_int_range("neutral_cost", self.neutral_cost, 1, 252)
        if self.neutral_cost >= self.lethal_cost:
            raise ConfigError(
                f"neutral_cost must be < lethal_cost ({self.lethal_cost}), got {self.neutral_cost}"
            )
        object.__setattr__(self, "cost_factor",
                           require_positive("cost_factor", self.cost_factor, allow_zero=True))
        object.__setattr__(self, "orientation_mode", _orientation_mode(self.orientation_mode))
        require_int_range("orientation_window_size", self.orientation_window_size, 1)
        object.__setattr__(self, "path_step_cells",
                           require_positive("path_step_cells", self.path_step_cells))
        if self.connectivity not in (4, 8) or isinstance(self.connectivity, bool):
            raise ConfigError(f"connectivity must be 4 or 8, got {self.connectivity!r}")
        object.__setattr__(self, "planner_frequency_hz",
                           require_positive("planner_frequency_hz", self.planner_frequency_hz,
                                            allow_zero=True))

    def cost_lut(self) -> np.ndarray:
        """Traversal cost by costmap value (global_planner getCost), float32 (256,).

        ``c < lethal_cost - 1`` (or unknown with allow_unknown) -> ``min(c * cost_factor +
        neutral_cost, lethal_cost - 1)``; everything else ``lethal_cost`` (blocked).
        """
        c = np.arange(256, dtype=np.float64)
        val = np.minimum(c * self.cost_factor + self.neutral_cost, self.lethal_cost - 1)
        ok = c < self.lethal_cost - 1
        if self.allow_unknown:
            ok[255] = True
        return np.where(ok, val, self.lethal_cost).astype(np.float32)


def _orientation_mode(v: int | str) -> str:
    if isinstance(v, bool):
        raise ConfigError(f"orientation_mode must be a name or 0..6, got {v!r}")
    if isinstance(v, int | np.integer):
        if not 0 <= int(v) < len(ORIENTATION_MODES):
            raise ConfigError(f"orientation_mode must be in 0..6, got {v!r}")
        return ORIENTATION_MODES[int(v)]
    s = str(v).lower()
    if s not in ORIENTATION_MODES:
        raise ConfigError(
            f"orientation_mode must be one of {', '.join(ORIENTATION_MODES)} (or 0..6), got {v!r}"
        )
    return s


@dataclass(frozen=True, eq=False)
class Path:
    """A planned path (nav_msgs/Path): poses (N, 3) = (x_m, y_m, yaw_rad), world frame.

    ``cost`` is the planner's potential at the goal (navigation-function units),
    ``cells`` the (ix, iy) grid cells of the poses (N, 2) int.
    """

    poses: np.ndarray
    frame_id: str = "map"
    cost: float = math.nan
    planner: str = ""
    cells: np.ndarray | None = None

    @property
    def xy(self) -> np.ndarray:
        return self.poses[:, :2]

    @property
    def yaw(self) -> np.ndarray:
        return self.poses[:, 2]

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    @property
    def length_m(self) -> float:
        """Sum of the segment lengths in metres."""
        if len(self) < 2:
            return 0.0
        d = np.diff(self.poses[:, :2], axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum())


@runtime_checkable
class GlobalPlanner(Protocol):
    """nav_core::BaseGlobalPlanner / nav2_core::GlobalPlanner ``makePlan`` / ``createPlan``."""

    name: str

    def plan(self, costmap: Costmap2D, start_pose: tuple[float, float, float],
             goal_pose: tuple[float, float, float]) -> Path:
        """A path from start to goal on ``costmap``.

        Parameters
        ----------
        costmap : Costmap2D
            The costmap.
        start_pose, goal_pose : (x_m, y_m, yaw_rad)
            Start and goal, costmap frame.

        Raises
        ------
        StartOccupied
            The start cell is LETHAL.
        OutOfBounds
            Start or goal off the costmap.
        NoPathFound
            The goal (and every cell within default_tolerance) is unreachable.
        """
        ...


#: planner name -> factory(config) -> GlobalPlanner
PLANNERS: dict[str, Callable[[GlobalPlannerConfig], GlobalPlanner]] = {}


def register_planner(name: str, factory: Callable[[GlobalPlannerConfig], GlobalPlanner]) -> None:
    """Register a planner ``factory`` (config -> planner) under ``name`` (lower case)."""
    PLANNERS[name.lower()] = factory


def make_planner(name: str, config: GlobalPlannerConfig | None = None) -> GlobalPlanner:
    """Instantiate a registered planner: "dijkstra", "astar", "global_planner" (follows
    ``use_dijkstra``), "navfn" (Dijkstra, quadratic), also the ROS plugin names
    "global_planner/GlobalPlanner", "navfn/NavfnROS", "nav2_navfn_planner/NavfnPlanner".

    Raises ConfigError for an unknown name.

    Parameters
    ----------
    name : str
        The planner's name.
    config : GlobalPlannerConfig, optional
        Its parameters (default: ROS' defaults).
    """
    from depthnav.nav.planners import global_planner  # noqa: F401  (registers the planners)

    key = str(name).lower()
    if key not in PLANNERS:
        raise ConfigError(
            f"unknown planner name {name!r}; known planners: {', '.join(sorted(PLANNERS))}"
        )
    return PLANNERS[key](config or GlobalPlannerConfig())
