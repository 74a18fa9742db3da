"""Footprint cost checks on a costmap, vectorised over many poses (for DWA rollouts).

Semantics of base_local_planner's ``CostmapModel::footprintCost`` (which DWAPlannerROS
uses): the cost of a pose is the maximum cost over the robot centre cell and the cells
under the footprint's outline; a LETHAL (or, with ``unknown_is_lethal``, NO_INFORMATION)
cell on the outline or at the centre means a collision (-1), a centre or outline point off
the grid gives -3 (a lethal centre is reported as -1 first; along the outline, leaving the
grid takes precedence over a lethal cell).  A circular footprint (``robot_radius``) is
checked at its centre only: there INSCRIBED (253) also means a collision, as in
base_local_planner.
"""

from __future__ import annotations

import math

import numpy as np

from depthnav.core.validate import require_positive
from depthnav.nav.costmap import _kernels
from depthnav.nav.costmap.costmap2d import INSCRIBED_INFLATED_OBSTACLE, Costmap2D
from depthnav.nav.footprint import Footprint

__all__ = ["COLLISION", "OFF_MAP", "FootprintCostChecker"]

#: Returned cost of a pose whose footprint touches a lethal (or unknown) cell.
COLLISION = -1.0
#: Returned cost of a pose whose footprint leaves the grid.
OFF_MAP = -3.0


class FootprintCostChecker:
    """Footprint costs at many poses.

    Parameters
    ----------
    footprint : Footprint
    resolution_m : float
        Spacing of the outline samples (use the costmap's resolution or finer).
    unknown_is_lethal : bool
        NO_INFORMATION on the outline is a collision (base_local_planner: yes).
    """

    def __init__(self, footprint: Footprint, resolution_m: float,
                 unknown_is_lethal: bool = True) -> None:
        self.footprint = footprint
        self.resolution_m = require_positive("resolution_m", resolution_m)
        self.unknown_is_lethal = bool(unknown_is_lethal)
        if footprint.is_circular:
            self._pts = np.zeros((0, 2), np.float64)
        else:
            self._pts = footprint.outline_points(resolution_m * 0.5)

    @property
    def outline_points(self) -> np.ndarray:
        """Sampled outline in the base frame, (K, 2) metres (empty for a circle)."""
        return self._pts

    def costs(self, costmap: Costmap2D, poses: np.ndarray) -> np.ndarray:
        """Footprint cost per pose.

        Parameters
        ----------
        costmap : Costmap2D
        poses : ndarray, shape (N, 3) or (..., 3)
            (x_m, y_m, yaw_rad) in the costmap's world frame.

        Returns
        -------
        ndarray, shape (N,) or (...), float64
            Max cost (0..253, 255 for unknown when not lethal), COLLISION (-1) or
            OFF_MAP (-3).
        """
        p = np.asarray(poses, dtype=np.float64)
        shape = p.shape[:-1]
        p = p.reshape(-1, 3)
        out = np.empty(p.shape[0], np.float64)
        g = costmap.geometry
        c0, s0 = math.cos(g.origin_yaw_rad), math.sin(g.origin_yaw_rad)
        _kernels.footprint_costs(costmap.data, g.origin_x_m, g.origin_y_m, c0, s0,
                                 1.0 / g.resolution_m, np.ascontiguousarray(p[:, 0]),
                                 np.ascontiguousarray(p[:, 1]), np.ascontiguousarray(p[:, 2]),
                                 np.ascontiguousarray(self._pts[:, 0]),
                                 np.ascontiguousarray(self._pts[:, 1]),
                                 self.unknown_is_lethal, out)
        if self.footprint.is_circular:
            out[out == INSCRIBED_INFLATED_OBSTACLE] = COLLISION
        return out.reshape(shape)

    def collides(self, costmap: Costmap2D, poses: np.ndarray) -> np.ndarray:
        """Boolean per pose of ``poses`` (N, 3): footprint in collision or off the grid of
        ``costmap``.
        """
        return self.costs(costmap, poses) < 0
