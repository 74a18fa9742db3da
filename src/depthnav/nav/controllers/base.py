"""Local-controller interface: velocity commands, control results, the costmap view.

Frames: every pose, plan and costmap handed to a controller is in one planar world frame
(the local costmap's ``global_frame``: x, y in metres, yaw in radians, REP 103).  Velocities
are in the robot's base frame (x forward, y left; ``wz`` counter-clockwise).
"""


from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from depthnav.core.errors import InputError

__all__ = [
    "ControlResult",
    "GridView",
    "LocalController",
    "Twist2D",
    "as_grid_view",
    "as_plan",
    "as_pose",
]

#: costmap_2d cost values
FREE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255


class Twist2D(NamedTuple):
    """A planar velocity command in the base frame: m/s forward, m/s left, rad/s CCW."""

    vx_mps: float = 0.0
    vy_mps: float = 0.0
    wz_radps: float = 0.0

    def as_array(self) -> np.ndarray:
        """``[vx_mps, vy_mps, wz_radps]`` as a float array."""
        return np.array([self.vx_mps, self.vy_mps, self.wz_radps], dtype=float)


@dataclass(frozen=True)
class ControlResult:
    """Outcome of one controller cycle.

    Attributes
    ----------
    command : Twist2D
        Velocity to send (zero when ``ok`` is False).
    ok : bool
        False when no valid command exists (move_base's ``computeVelocityCommands`` false).
    goal_reached : bool
        True once position and yaw are within tolerance and the robot is stopped.
    mode : str
        ``"dwa"``, ``"stop"`` (braking inside the xy tolerance), ``"rotate"`` (rotate to the
        goal yaw), ``"reached"`` or ``"failed"``.
    reason : str
        Why ``ok`` is False (empty otherwise).
    trajectory : ndarray, shape (N, 3) or None
        The chosen rollout (x, y, yaw) in the world frame.
    n_valid : int
        Number of collision-free, admissible rollouts this cycle.
    """

    command: Twist2D
    ok: bool
    goal_reached: bool = False
    mode: str = "dwa"
    reason: str = ""
    trajectory: np.ndarray | None = None
    n_valid: int = 0
    extras: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class LocalController(Protocol):
    """A local planner (Nav2 ``nav2_core::Controller``, ROS 1 ``BaseLocalPlanner``)."""

    def compute_command(
        self, pose: Any, velocity: Any, plan: np.ndarray, costmap: Any
    ) -> ControlResult:
        """One control cycle: ``pose`` (x, y, yaw), ``velocity`` (vx, vy, wz), ``plan`` (N,
        2|3) on ``costmap``.
        """
        ...

    def reset(self) -> None:
        """Forget per-goal state (latched tolerance, oscillation flags)."""
        ...


class GridView(NamedTuple):
    """The numbers a controller needs from a costmap (cell (0, 0) lower-left corner).

    ``costs[iy, ix]`` is the cost of the cell whose lower-left corner is
    ``(origin_x_m + ix * resolution_m, origin_y_m + iy * resolution_m)``.
    """

    costs: np.ndarray
    origin_x_m: float
    origin_y_m: float
    resolution_m: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.costs.shape

    def world_to_cell(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World metres ``(x, y)`` -> cell indices ``(ix, iy)`` (int64, floor; may be off the
        grid).
        """
        ix = np.floor((np.asarray(x) - self.origin_x_m) / self.resolution_m).astype(np.int64)
        iy = np.floor((np.asarray(y) - self.origin_y_m) / self.resolution_m).astype(np.int64)
        return ix, iy


def _first_attr(obj: Any, names: tuple[str, ...]) -> Any:
    for n in names:
        if hasattr(obj, n):
            return getattr(obj, n)
    return None


def as_grid_view(costmap: Any) -> GridView:
    """Adapt a costmap object (depthnav's Costmap2D, a GridView, or a dict) to a GridView.

    Looks for the cost array as ``costs`` / ``data`` / ``grid`` (uint8, (ny, nx)), the origin
    as ``origin_x_m``/``origin_y_m`` or ``origin`` (x, y[, yaw]) and the cell size as
    ``resolution_m`` / ``resolution``.
    """
    if isinstance(costmap, GridView):
        return costmap
    if isinstance(costmap, dict):
        return GridView(
            np.asarray(costmap["costs"], dtype=np.uint8),
            float(costmap["origin_x_m"]),
            float(costmap["origin_y_m"]),
            float(costmap["resolution_m"]),
        )
    view = getattr(costmap, "grid_view", None)
    if callable(view):
        return view()
    costs = _first_attr(costmap, ("costs", "costmap", "data", "grid"))
    if callable(costs):
        costs = costs()
    if costs is not None and not isinstance(costs, np.ndarray) and hasattr(costs, "data"):
        return as_grid_view(costs)  # a wrapper (LayeredCostmap) around a Costmap2D
    res = _first_attr(costmap, ("resolution_m", "resolution"))
    ox = _first_attr(costmap, ("origin_x_m", "origin_x"))
    oy = _first_attr(costmap, ("origin_y_m", "origin_y"))
    if ox is None or oy is None:
        origin = _first_attr(costmap, ("origin_m", "origin"))
        if origin is not None:
            ox, oy = float(origin[0]), float(origin[1])
    if costs is None or res is None or ox is None or oy is None:
        raise InputError(f"cannot read costs / origin / resolution from {type(costmap).__name__}")
    return GridView(np.asarray(costs, dtype=np.uint8), float(ox), float(oy), float(res))


def as_pose(pose: Any) -> np.ndarray:
    """(x, y, yaw) from a sequence or an object with x/y/yaw attributes -> float array (3,)."""
    if hasattr(pose, "x") and hasattr(pose, "y"):
        yaw = getattr(pose, "yaw", getattr(pose, "theta", 0.0))
        return np.array([pose.x, pose.y, yaw], dtype=float)
    a = np.asarray(pose, dtype=float).reshape(-1)
    if a.shape[0] < 3:
        raise InputError(f"a pose needs x, y, yaw; got {a.shape[0]} values")
    return a[:3].copy()


def as_plan(plan: Any) -> np.ndarray:
    """A plan as float array (N, 3) of x, y, yaw (yaw NaN when the plan has only x, y)."""
    p = np.asarray(getattr(plan, "poses", plan), dtype=float)
    if p.ndim != 2 or p.shape[1] < 2:
        raise InputError(f"a plan must have shape (N, 2) or (N, 3), got {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.full(len(p), np.nan)])
    return p[:, :3]
