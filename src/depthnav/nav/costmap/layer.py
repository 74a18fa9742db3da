"""The costmap layer interface (costmap_2d ``Layer`` / Nav2 ``nav2_costmap_2d::Layer``).

A layered costmap updates in two phases each cycle:

1. ``update_bounds(robot_pose, bounds) -> bounds``: every layer, in order, folds the
   world-frame window it will change into ``bounds`` (and updates its own state, e.g.
   ray-traces its observations);
2. ``update_costs(master, window)``: every layer, in order, writes its costs into the
   master grid inside the half-open cell window ``(i0, j0, i1, j1)`` of that union.

``match_size(master)`` is called when the master's geometry changes (a rolling window
moved: layers keep their overlapping cells), ``reset()`` by clear-costmap recoveries.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from depthnav.nav.costmap.costmap2d import Bounds, Costmap2D

__all__ = ["CellWindow", "CostmapLayer", "Pose2D"]

#: (x_m, y_m, yaw_rad) in the costmap's world frame.
Pose2D = tuple[float, float, float]
#: Half-open cell window (i0, j0, i1, j1): columns i0..i1-1, rows j0..j1-1.
CellWindow = tuple[int, int, int, int]


@runtime_checkable
class CostmapLayer(Protocol):
    """What :class:`depthnav.nav.costmap.LayeredCostmap` needs from a layer."""

    name: str
    enabled: bool

    def match_size(self, master: Costmap2D) -> None:
        """Adopt the master's geometry (keep overlapping cells if only the origin moved)."""
        ...

    def update_bounds(self, robot_pose: Pose2D, bounds: Bounds) -> Bounds:
        """Fold the world window this layer will change into ``bounds`` and return it.

        Parameters
        ----------
        robot_pose : Pose2D
            The robot's pose, world frame.
        bounds : Bounds
            The window so far.
        """
        ...

    def update_costs(self, master: Costmap2D, window: CellWindow) -> None:
        """Write this layer's costs into ``master.data`` inside ``window``."""
        ...

    def reset(self) -> None:
        """Forget observations / cached state (clear-costmap recovery)."""
        ...
