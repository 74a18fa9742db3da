"""StaticLayer (costmap_2d): costs from the map server's occupancy grid.

Cell translation (costmap_2d ``StaticLayer::interpretValue``), on the map value read as an
unsigned byte (so ``-1`` unknown is 255)::

    value == unknown_cost_value -> 255 NO_INFORMATION if track_unknown_space else 0 FREE
    value >= lethal_cost_threshold -> 254 LETHAL
    trinary_costmap              -> 0 FREE
    otherwise                    -> floor(254 * value / lethal_cost_threshold)

When the master costmap has the map's geometry (the global costmap) the cells are copied
(``use_maximum`` False: costmap_2d updateWithTrueOverwrite, else updateWithMax).  On any
other geometry (a rolling local costmap, a different resolution or a rotated map) each
master cell takes the map cell under its centre, and is combined with the maximum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from depthnav.core.grid import OccupancyGrid
from depthnav.core.validate import require_int_range
from depthnav.nav.costmap.costmap2d import (
    FREE_SPACE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Bounds,
    Costmap2D,
    update_with_max,
    update_with_true_overwrite,
)
from depthnav.nav.costmap.layer import CellWindow, Pose2D

__all__ = ["StaticLayer", "StaticLayerConfig", "interpret_map_values"]


@dataclass(frozen=True)
class StaticLayerConfig:
    """costmap_2d StaticLayer parameters (same names and defaults).

    unknown_cost_value : int, default -1 (map value meaning unknown, -1..255)
    lethal_cost_threshold : int, default 100 (0..255)
    track_unknown_space : bool, default True
    trinary_costmap : bool, default True
    use_maximum : bool, default False
    enabled : bool
    """

    unknown_cost_value: int = -1
    lethal_cost_threshold: int = 100
    track_unknown_space: bool = True
    trinary_costmap: bool = True
    use_maximum: bool = False
    enabled: bool = True

    def __post_init__(self) -> None:
        require_int_range("unknown_cost_value", self.unknown_cost_value, -1, 255)
        require_int_range("lethal_cost_threshold", self.lethal_cost_threshold, 0, 255)


def interpret_map_values(data: np.ndarray, config: StaticLayerConfig) -> np.ndarray:
    """Occupancy values ``data`` (int8 -1..100) -> costs (uint8), vectorised interpretValue
    with the thresholds of ``config``.
    """
    v = np.asarray(data).astype(np.int16) & 0xFF  # int8 -1 -> 255, as costmap_2d's uchar
    unknown_v = config.unknown_cost_value & 0xFF
    thr = config.lethal_cost_threshold
    if config.trinary_costmap:
        out = np.full(v.shape, FREE_SPACE, dtype=np.uint8)
    else:
        scale = v.astype(np.float64) / max(thr, 1)
        out = np.clip(np.floor(scale * LETHAL_OBSTACLE), 0, 255).astype(np.uint8)
    out[v >= thr] = LETHAL_OBSTACLE
    out[v == unknown_v] = NO_INFORMATION if config.track_unknown_space else FREE_SPACE
    return out


class StaticLayer:
    """The map as a costmap layer.

    Parameters
    ----------
    grid : OccupancyGrid
    config : StaticLayerConfig
    name : str
    """

    def __init__(self, grid: OccupancyGrid, config: StaticLayerConfig | None = None,
                 name: str = "static_layer") -> None:
        self.config = config or StaticLayerConfig()
        self.name = name
        self.enabled = self.config.enabled
        self.grid = grid
        self.costs = interpret_map_values(grid.data, self.config)
        self._same_geometry = False
        self._resampled: np.ndarray | None = None
        self._resampled_key: tuple | None = None
        self._dirty = True

    def set_map(self, grid: OccupancyGrid) -> None:
        """Replace the map (a new map_server message)."""
        self.grid = grid
        self.costs = interpret_map_values(grid.data, self.config)
        self._resampled_key = None
        self._dirty = True

    def match_size(self, master: Costmap2D) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.match_size`."""
        self._same_geometry = master.geometry == self.grid.geometry
        self._dirty = True

    def update_bounds(self, robot_pose: Pose2D, bounds: Bounds) -> Bounds:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_bounds`."""
        if not self.enabled:
            return bounds
        if self._same_geometry and not self._dirty:
            return bounds  # nothing changed since the last copy
        self._dirty = False
        c = self.grid.geometry.corners_world()
        return bounds.expand(float(c[:, 0].min()), float(c[:, 1].min()),
                             float(c[:, 0].max()), float(c[:, 1].max()))

    def _sample(self, master: Costmap2D) -> np.ndarray:
        key = (master.geometry,)
        if self._resampled is None or self._resampled_key != key:
            jj, ii = np.mgrid[0:master.size_y, 0:master.size_x]
            x, y = master.cell_to_world(ii, jj)
            mi, mj = self.grid.world_to_cell(x, y)
            ok = self.grid.in_bounds(mi, mj)
            out = np.full(master.data.shape, NO_INFORMATION, dtype=np.uint8)
            out[ok] = self.costs[mj[ok], mi[ok]]
            self._resampled = out
            self._resampled_key = key
        return self._resampled

    def update_costs(self, master: Costmap2D, window: CellWindow) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_costs`."""
        if not self.enabled:
            return
        if self._same_geometry:
            if self.config.use_maximum:
                update_with_max(master, self.costs, window)
            else:
                update_with_true_overwrite(master, self.costs, window)
        else:
            update_with_max(master, self._sample(master), window)

    def reset(self) -> None:
        """Re-read the map on the next update (costmap_2d StaticLayer::reset)."""
        self._dirty = True
