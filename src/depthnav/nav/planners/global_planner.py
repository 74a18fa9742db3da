"""ROS global_planner on a :class:`Costmap2D`: Dijkstra / A*, potentials, path extraction.

Cost model (global_planner / navfn): entering a cell of costmap value ``c`` costs
``min(c * cost_factor + neutral_cost, lethal_cost - 1)`` when ``c < lethal_cost - 1``
(or ``c == 255`` with ``allow_unknown``); other cells are impassable, and so is the
outer row / column of the costmap (``outlineMap``).  With the defaults (neutral 50,
factor 3, lethal 253) free cells cost 50, inflated cells up to 251 and cells of cost
>= 252 (inscribed, lethal) are blocked.

* **Dijkstra** (``use_dijkstra``) is DijkstraExpansion's priority-threshold wavefront,
  from the start, with the quadratic potential (``use_quadratic``, a fast-marching-like
  interpolation of the two lowest neighbours) or the plain 4-neighbour sum; it stops
  after the cycle in which the goal gets a potential (global_planner) unless
  ``full_potential`` is asked for (every reachable cell, e.g. to serve many goals).
* **A*** is an exact A* on the 8-connected grid (diagonal steps cost sqrt(2) x the
  entered cell's cost, no corner cutting), heuristic octile distance x neutral_cost, or
  on the 4-connected grid (``connectivity=4``, Manhattan heuristic: much faster on open
  maps, but its optimal paths are staircases).
  global_planner's AStarExpansion is 4-connected, sets a cell's potential once and is
  not optimal (its paths are staircases); this one relaxes and is optimal.
* **Path**: gradient descent on the interpolated potential from the goal to the start
  (GradientPath, step 0.5 cell, falling back to grid steps at the potential's
  boundary), or the grid path (GridPath, lowest of 8 neighbours, ``use_grid_path``).
* **Orientation** (``orientation_mode``): OrientationFilter's none / forward /
  interpolate / forward_then_interpolate / backward / leftward / rightward.  The last
  pose carries the goal's yaw.  As in ROS (orientation_filter.cpp), ``leftward`` (5) sets
  each yaw to the path direction minus pi/2, so the robot moves towards its left side;
  ``rightward`` (6) adds pi/2.

Cells: the start / goal cell is the cell containing the pose; continuous coordinates for
the path ends keep the exact positions.  The start cell is treated as free
(``clearRobotCell``) unless it is LETHAL (StartOccupied).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import ArrayLike

from depthnav.core.errors import NoPathFound, OutOfBounds, StartOccupied
from depthnav.nav.costmap.costmap2d import FREE_SPACE, LETHAL_OBSTACLE, Costmap2D
from depthnav.nav.planners import _kernels
from depthnav.nav.planners.base import (
    GlobalPlannerConfig,
    Path,
    register_planner,
)

__all__ = ["AStarPlanner", "DijkstraPlanner", "GlobalPlannerBase", "Potential",
           "apply_orientation"]

log = logging.getLogger(__name__)
POT_HIGH = float(_kernels.POT_HIGH)


class Potential:
    """A navigation function: potential per cell (float32, (size_y, size_x); POT_HIGH =
    not reached) computed from ``start_cell`` on a costmap's geometry."""

    def __init__(self, values: np.ndarray, start_cell: tuple[int, int], visited: int) -> None:
        self.values = values
        self.start_cell = start_cell
        self.visited = visited

    def reached(self) -> np.ndarray:
        """Cells the wavefront reached (potential below POT_HIGH)."""
        return self.values < POT_HIGH


def _wrap(a: ArrayLike) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _derivative_angles(xy: np.ndarray, window: int) -> np.ndarray:
    n = len(xy)
    idx = np.arange(n)
    i0 = np.maximum(0, idx - window)
    i1 = np.minimum(n - 1, idx + window)
    d = xy[i1] - xy[i0]
    return np.arctan2(d[:, 1], d[:, 0])


def apply_orientation(xy: np.ndarray, start_yaw: float, goal_yaw: float, mode: str,
                      window: int = 1) -> np.ndarray:
    """OrientationFilter::processPath on positions ``xy`` (N, 2) from ``start_yaw`` to
    ``goal_yaw`` with ``mode`` and ``window``; returns yaw (N,), last = goal.
    """
    n = len(xy)
    yaw = np.zeros(n)
    if n == 0:
        return yaw
    if n == 1:
        yaw[0] = goal_yaw
        return yaw
    if mode in ("forward", "backward", "leftward", "rightward", "forward_then_interpolate"):
        yaw[:-1] = _derivative_angles(xy, window)[:-1]
        yaw[:-1] = _wrap(yaw[:-1] + {"forward": 0.0, "forward_then_interpolate": 0.0,
                                     # ROS orientation_filter.cpp: LEFTWARD = heading
                                     # - pi/2 (the robot's left side leads), RIGHTWARD +
                                     "backward": math.pi, "leftward": -math.pi / 2,
                                     "rightward": math.pi / 2}[mode])
    yaw[-1] = goal_yaw
    if mode == "interpolate":
        yaw = _interpolate(yaw, 0, n - 1, start_yaw, goal_yaw)
    elif mode == "forward_then_interpolate":
        # keep the forward heading until the path stops turning, then blend to the goal yaw
        i = max(n - 3, 0)
        last = yaw[i]
        while i > 0:
            if abs(_wrap(yaw[i - 1] - last)) > 0.35:
                break
            i -= 1
        yaw = _interpolate(yaw, i, n - 1, yaw[i], goal_yaw)
        yaw[0] = start_yaw
    return yaw


def _interpolate(yaw: np.ndarray, i0: int, i1: int, y0: float, y1: float) -> np.ndarray:
    """Linear yaw blend from y0 at i0 to y1 at i1 along the shortest turn.

    (global_planner's interpolate multiplies the increment by i instead of i - i0; this
    uses i - i0 so that the blend ends exactly on the goal yaw.)"""
    out = yaw.copy()
    if i1 <= i0:
        out[i1] = y1
        return out
    diff = float(_wrap(y1 - y0))
    k = np.arange(i0, i1 + 1) - i0
    out[i0:i1 + 1] = _wrap(y0 + diff * k / (i1 - i0))
    out[i1] = y1
    return out


class GlobalPlannerBase:
    """Shared machinery; use :class:`DijkstraPlanner` or :class:`AStarPlanner`."""

    name = "global_planner"
    use_dijkstra = True

    def __init__(self, config: GlobalPlannerConfig | None = None) -> None:
        self.config = config or GlobalPlannerConfig()
        self._lut = self.config.cost_lut()
        self._ilut = (1.0 / self._lut).astype(np.float32)  # the quadratic update's 1 / cost
        # A*'s heuristic scale: the lowest step cost of a passable cell (neutral_cost with a
        # non-negative cost_factor), so that octile distance x it is a lower bound
        self._hmin = np.float32(self._lut[self._lut < self.config.lethal_cost].min())
        self._ws_shape: tuple[int, int] | None = None
        self.last_potential: Potential | None = None
        self.last_visited = 0

    # -- workspace --------------------------------------------------------------------
    def _workspace(self, shape: tuple[int, int]) -> None:
        if self._ws_shape != shape:
            ns = shape[0] * shape[1]
            self._pot = np.empty(ns, np.float32)
            self._data = np.empty(shape, np.uint8)
            if self.use_dijkstra:
                self._flags = np.empty(ns, np.bool_)
                self._b1 = np.empty(ns, np.int32)
                self._b2 = np.empty(ns, np.int32)
                self._b3 = np.empty(ns, np.int32)
            else:
                # A*: closed stamps and the list of the cells the last search reached, so
                # that the next one resets only those (ns = unknown: reset everything)
                self._closed = np.empty(ns, np.uint8)
                self._touched = np.empty(ns, np.int32)
                self._ntouched = ns
            self._ws_shape = shape

    # -- cells ------------------------------------------------------------------------
    @staticmethod
    def _pose_cell(costmap: Costmap2D, pose: tuple[float, float, float], what: str,
                   ) -> tuple[int, int, float, float]:
        x, y = float(pose[0]), float(pose[1])
        gxa, gya = costmap.world_to_grid(x, y)
        gx, gy = float(gxa), float(gya)
        ix, iy = math.floor(gx), math.floor(gy)
        if not (0 <= ix < costmap.size_x and 0 <= iy < costmap.size_y):
            raise OutOfBounds(
                f"{what} ({x:.3f}, {y:.3f}) m is outside the costmap "
                f"({costmap.size_x} x {costmap.size_y} cells at {costmap.resolution_m:g} m, "
                f"origin {costmap.origin_x_m:g}, {costmap.origin_y_m:g})"
            )
        return ix, iy, gx - 0.5, gy - 0.5

    def _traversable(self, costmap: Costmap2D, ix: int, iy: int) -> bool:
        nx, ny = costmap.size_x, costmap.size_y
        if ix <= 0 or iy <= 0 or ix >= nx - 1 or iy >= ny - 1:
            return False
        return bool(self._lut[costmap.data[iy, ix]] < self.config.lethal_cost)

    # -- expansion --------------------------------------------------------------------
    def _expand(self, data: np.ndarray, nx: int, ny: int, start: int, goal: int,
                full: bool) -> tuple[bool, int]:
        cfg = self.config
        lethal = np.float32(cfg.lethal_cost)
        if self.use_dijkstra:
            return _kernels.dijkstra(data, self._lut, self._ilut, lethal, nx, ny, start, goal,
                                     cfg.use_quadratic, np.float32(cfg.neutral_cost), full,
                                     self._pot, self._flags, self._b1, self._b2, self._b3)
        reached, expanded, self._ntouched = _kernels.astar(
            data, self._lut, lethal, nx, ny, start, goal, self._hmin, self._pot, self._closed,
            self._touched, self._ntouched, cfg.connectivity == 8)
        return reached, expanded

    def _prepare(self, costmap: Costmap2D, start_pose) -> tuple[np.ndarray, tuple]:
        sx, sy, sfx, sfy = self._pose_cell(costmap, start_pose, "start")
        v = int(costmap.data[sy, sx])
        if v == LETHAL_OBSTACLE:
            raise StartOccupied(
                f"start ({start_pose[0]:.3f}, {start_pose[1]:.3f}) m lies in a lethal cell "
                f"({sx}, {sy})"
            )
        self._workspace((costmap.size_y, costmap.size_x))
        # a private copy: clearRobotCell (start cell free), then outlineMap (border lethal)
        d = self._data
        d[...] = costmap.data
        d[sy, sx] = FREE_SPACE
        d[0, :] = LETHAL_OBSTACLE
        d[-1, :] = LETHAL_OBSTACLE
        d[:, 0] = LETHAL_OBSTACLE
        d[:, -1] = LETHAL_OBSTACLE
        return d.ravel(), (sx, sy, sfx, sfy)

    def potential(self, costmap: Costmap2D, start_pose: tuple[float, float, float]) -> Potential:
        """The full navigation function from ``start_pose`` (every reachable cell).

        Parameters
        ----------
        costmap : Costmap2D
            The costmap.
        start_pose : (x_m, y_m, yaw_rad)
            Start, costmap frame.
        """
        data, (sx, sy, _, _) = self._prepare(costmap, start_pose)
        nx, ny = costmap.size_x, costmap.size_y
        start = sx + nx * sy
        if self.use_dijkstra:
            _, visited = self._expand(data, nx, ny, start, start, True)
        else:
            # A* with an unreachable goal index expands everything reachable
            _, visited = self._expand(data, nx, ny, start, -1, True)
        pot = Potential(self._pot.reshape(ny, nx).copy(), (sx, sy), int(visited))
        self.last_potential = pot
        return pot

    # -- planning ---------------------------------------------------------------------
    def plan(self, costmap: Costmap2D, start_pose: tuple[float, float, float],
             goal_pose: tuple[float, float, float], *, full_potential: bool = False) -> Path:
        """Plan from ``start_pose`` to ``goal_pose`` ((x_m, y_m, yaw_rad), costmap frame).

        ``full_potential`` expands every reachable cell before extracting the path.

        Parameters
        ----------
        costmap : Costmap2D
            The costmap.
        start_pose, goal_pose : (x_m, y_m, yaw_rad)
            Start and goal, costmap frame.
        full_potential : bool
            See above.

        Raises
        ------
        StartOccupied, OutOfBounds, NoPathFound
        """
        cfg = self.config
        data, (sx, sy, sfx, sfy) = self._prepare(costmap, start_pose)
        gix, giy, gfx, gfy = self._pose_cell(costmap, goal_pose, "goal")
        nx, ny = costmap.size_x, costmap.size_y
        start = sx + nx * sy
        reached = False
        visited = 0
        full_done = False
        if self._traversable(costmap, gix, giy) or (gix, giy) == (sx, sy):
            reached, visited = self._expand(data, nx, ny, start, gix + nx * giy, full_potential)
            full_done = full_potential or not reached
        if not reached:
            if cfg.default_tolerance_m <= 0.0:
                raise NoPathFound(
                    f"no path from ({start_pose[0]:.3f}, {start_pose[1]:.3f}) to "
                    f"({goal_pose[0]:.3f}, {goal_pose[1]:.3f}) m on the costmap"
                    + ("" if self._traversable(costmap, gix, giy)
                       else " (the goal cell is an obstacle)")
                )
            if not full_done:
                _, visited = self._expand(data, nx, ny, start, start, True) \
                    if self.use_dijkstra else self._expand(data, nx, ny, start, -1, True)
            gix, giy, gfx, gfy = self._tolerance_goal(costmap, goal_pose, start_pose)
        pot = self._pot
        if self.use_dijkstra:
            _kernels.clear_endpoint(data, self._lut, np.float32(cfg.lethal_cost), nx, ny, pot,
                                    gix, giy, 2, cfg.use_quadratic, np.float32(cfg.neutral_cost))
        self.last_visited = int(visited)
        self.last_potential = None
        goal_cost = float(pot[gix + nx * giy])
        pts = self._extract(pot, nx, ny, start, gix + nx * giy, sfx, sfy, gfx, gfy)
        if pts is None:
            raise NoPathFound(
                f"path extraction failed from ({start_pose[0]:.3f}, {start_pose[1]:.3f}) to "
                f"({goal_pose[0]:.3f}, {goal_pose[1]:.3f}) m"
            )
        pts = pts[::-1]  # start -> goal
        wx, wy = costmap.geometry.grid_to_world(pts[:, 0] + 0.5, pts[:, 1] + 0.5)
        xy = np.stack([wx, wy], axis=1)
        # exact end points: the start pose and the (tolerance) goal position
        xy[0] = (float(start_pose[0]), float(start_pose[1]))
        if (gix, giy) == self._pose_cell(costmap, goal_pose, "goal")[:2]:
            xy[-1] = (float(goal_pose[0]), float(goal_pose[1]))
        yaw = apply_orientation(xy, float(start_pose[2]), float(goal_pose[2]),
                                str(cfg.orientation_mode), cfg.orientation_window_size)
        cix, ciy = costmap.world_to_cell(xy[:, 0], xy[:, 1])
        return Path(np.column_stack([xy, yaw]), frame_id="map", cost=goal_cost,
                    planner=self.name, cells=np.stack([cix, ciy], axis=1))

    def _extract(self, pot: np.ndarray, nx: int, ny: int, start: int, goal: int, sfx: float,
                 sfy: float, gfx: float, gfy: float) -> np.ndarray | None:
        cfg = self.config
        if start == goal:
            return np.array([[gfx, gfy], [sfx, sfy]])
        if not cfg.use_grid_path:
            # descend to the start cell's centre (potential 0); plan() puts the exact
            # start position first
            sx, sy = start % nx, start // nx
            pts, ok = _kernels.gradient_path(pot, nx, ny, float(sx), float(sy), gfx, gfy,
                                             float(cfg.lethal_cost), cfg.path_step_cells)
            if ok:
                return pts
            log.debug("gradient path failed; falling back to the grid path")
        cells = _kernels.grid_path(pot, nx, ny, start, goal)
        if len(cells) == 0:
            return None
        pts = np.stack([(cells % nx).astype(np.float64), (cells // nx).astype(np.float64)],
                       axis=1)
        pts[0] = (gfx, gfy)
        pts[-1] = (sfx, sfy)
        return pts

    def _tolerance_goal(self, costmap: Costmap2D, goal_pose, start_pose,
                        ) -> tuple[int, int, float, float]:
        """navfn: the reachable cell nearest the goal within +-default_tolerance (square)."""
        tol = self.config.default_tolerance_m
        gx, gy = costmap.world_to_grid(float(goal_pose[0]), float(goal_pose[1]))
        r = int(math.ceil(tol / costmap.resolution_m))
        cx, cy = math.floor(float(gx)), math.floor(float(gy))
        xs = np.arange(cx - r, cx + r + 1)
        ys = np.arange(cy - r, cy + r + 1)
        X, Y = np.meshgrid(xs, ys)
        ok = (X >= 0) & (Y >= 0) & (X < costmap.size_x) & (Y < costmap.size_y)
        X, Y = X[ok], Y[ok]
        wx, wy = costmap.cell_to_world(X, Y)
        dxw = wx - float(goal_pose[0])
        dyw = wy - float(goal_pose[1])
        inside = (np.abs(dxw) <= tol + 1e-9) & (np.abs(dyw) <= tol + 1e-9)
        pot = self._pot.reshape(costmap.size_y, costmap.size_x)[Y, X]
        cand = inside & (pot < POT_HIGH)
        if not cand.any():
            raise NoPathFound(
                f"no reachable cell within default_tolerance {tol:g} m of the goal "
                f"({goal_pose[0]:.3f}, {goal_pose[1]:.3f}) m"
            )
        d2 = np.where(cand, dxw ** 2 + dyw ** 2, np.inf)
        k = int(np.argmin(d2))
        return int(X[k]), int(Y[k]), float(X[k]), float(Y[k])


class DijkstraPlanner(GlobalPlannerBase):
    """global_planner with ``use_dijkstra: true`` (the thesis' configuration)."""

    name = "dijkstra"
    use_dijkstra = True


class AStarPlanner(GlobalPlannerBase):
    """global_planner with ``use_dijkstra: false``: exact A* (8- or 4-connected)."""

    name = "astar"
    use_dijkstra = False


def _global_planner(config: GlobalPlannerConfig) -> GlobalPlannerBase:
    return DijkstraPlanner(config) if config.use_dijkstra else AStarPlanner(config)


register_planner("dijkstra", DijkstraPlanner)
register_planner("astar", AStarPlanner)
register_planner("a*", AStarPlanner)
register_planner("global_planner", _global_planner)
register_planner("global_planner/globalplanner", _global_planner)
register_planner("navfn", DijkstraPlanner)
register_planner("navfn/navfnros", DijkstraPlanner)
register_planner("nav2_navfn_planner/navfnplanner", _global_planner)
