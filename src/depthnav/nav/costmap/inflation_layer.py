"""InflationLayer (costmap_2d / Nav2): costs that decay with the distance to lethal cells.

For a cell at Euclidean distance ``d`` (metres, between cell centres) from the nearest
LETHAL cell (costmap_2d ``computeCost``)::

    d == 0                 -> 254 LETHAL
    d <= r_inscribed       -> 253 INSCRIBED_INFLATED_OBSTACLE
    d <= inflation_radius  -> floor(252 * exp(-cost_scaling_factor * (d - r_inscribed)))
    beyond                 -> unchanged

Cells are inflated when ``d / resolution <= ceil(inflation_radius / resolution)`` as in
costmap_2d (``cell_inflation_radius``).  The distance is exact (a bounded separable
distance transform in numba); costmap_2d's wavefront gives the same nearest-cell
distance.  The cost table is cached and rebuilt only when the radius, scaling factor,
inscribed radius or resolution change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.validate import require_positive
from depthnav.nav.costmap import _kernels
from depthnav.nav.costmap.costmap2d import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    Bounds,
    Costmap2D,
)
from depthnav.nav.costmap.layer import CellWindow, Pose2D

__all__ = ["InflationLayer", "InflationLayerConfig", "inflation_cost", "inflate"]


@renamed_fields({"inflation_radius": "inflation_radius_m"})
@dataclass(frozen=True)
class InflationLayerConfig:
    """Parameters with costmap_2d's names (metres, 1/m).

    inflation_radius_m : float, m (>= 0), default 0.55 (``inflation_radius``: deprecated
        alias)
    cost_scaling_factor : float, 1/m (>= 0), default 10.0
    inflate_unknown : bool, default False
    enabled : bool
    """

    inflation_radius_m: float = 0.55
    cost_scaling_factor: float = 10.0
    inflate_unknown: bool = False
    enabled: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "inflation_radius_m",
                           require_positive("inflation_radius_m", self.inflation_radius_m,
                                            allow_zero=True))
        object.__setattr__(self, "cost_scaling_factor",
                           require_positive("cost_scaling_factor", self.cost_scaling_factor,
                                            allow_zero=True))


def inflation_cost(distance_m: np.ndarray, inscribed_radius_m: float,
                   cost_scaling_factor: float) -> np.ndarray:
    """costmap_2d computeCost for ``distance_m`` (vectorised, uint8) with
    ``inscribed_radius_m`` and ``cost_scaling_factor`` (1/m).
    """
    d = np.asarray(distance_m, dtype=np.float64)
    factor = np.exp(-cost_scaling_factor * (d - inscribed_radius_m))
    cost = np.floor((INSCRIBED_INFLATED_OBSTACLE - 1) * factor)
    cost = np.where(d <= inscribed_radius_m, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(d == 0, LETHAL_OBSTACLE, cost)
    return np.clip(cost, 0, 255).astype(np.uint8)


class _Kernel:
    """Cached cost table indexed by squared cell distance."""

    def __init__(self, resolution_m: float, inflation_radius: float, inscribed_radius_m: float,
                 cost_scaling_factor: float) -> None:
        self.key = (resolution_m, inflation_radius, inscribed_radius_m, cost_scaling_factor)
        self.radius_cells = int(max(0.0, math.ceil(inflation_radius / resolution_m - 1e-9)))
        d2 = np.arange(self.radius_cells ** 2 + 1, dtype=np.float64)
        # costmap_2d compares the cell distance times resolution with the inscribed radius
        self.lut = inflation_cost(np.sqrt(d2) * resolution_m, inscribed_radius_m,
                                  cost_scaling_factor)


def inflate(costmap: Costmap2D, inflation_radius: float, inscribed_radius_m: float,
            cost_scaling_factor: float, window: CellWindow | None = None,
            inflate_unknown: bool = False, _kernel: _Kernel | None = None) -> None:
    """Inflate the LETHAL cells of ``costmap`` in place (the whole grid or a cell window).

    Parameters
    ----------
    costmap : Costmap2D
        Inflated in place.
    inflation_radius : float
        Inflation radius, m.
    inscribed_radius_m : float
        The footprint's inscribed radius, m.
    cost_scaling_factor : float
        Cost decay rate, 1/m.
    window : CellWindow, optional
        Cells to update (default: all).
    inflate_unknown : bool
        Inflate into NO_INFORMATION cells too.
    """
    k = _kernel or _Kernel(costmap.resolution_m, inflation_radius, inscribed_radius_m,
                           cost_scaling_factor)
    if k.radius_cells == 0:
        return
    i0, j0, i1, j1 = window if window is not None else (0, 0, costmap.size_x, costmap.size_y)
    _run(costmap.data, i0, j0, i1, j1, k, inflate_unknown)


#: windows with more cells than this use the multi-threaded kernel
PARALLEL_MIN_CELLS = 250_000


def _run(data: np.ndarray, i0: int, j0: int, i1: int, j1: int, k: _Kernel,
         inflate_unknown: bool) -> None:
    fn = (_kernels.inflate_window_parallel if (i1 - i0) * (j1 - j0) >= PARALLEL_MIN_CELLS
          else _kernels.inflate_window)
    fn(data, i0, j0, i1, j1, k.radius_cells, k.lut, bool(inflate_unknown))


class InflationLayer:
    """costmap_2d InflationLayer.

    Parameters
    ----------
    config : InflationLayerConfig
    inscribed_radius_m : float
        From the footprint (``LayeredCostmap`` sets it; ``Footprint.inscribed_radius_m``).
    name : str
    """

    def __init__(self, config: InflationLayerConfig | None = None,
                 inscribed_radius_m: float = 0.0, name: str = "inflation_layer") -> None:
        self.config = config or InflationLayerConfig()
        self.name = name
        self.enabled = self.config.enabled
        self.inscribed_radius_m = require_positive("inscribed_radius_m", inscribed_radius_m,
                                                   allow_zero=True)
        self._kernel: _Kernel | None = None
        self.kernel_builds = 0

    def set_inscribed_radius(self, inscribed_radius_m: float) -> None:
        """Set the footprint's inscribed radius (m), the distance of INSCRIBED cost."""
        self.inscribed_radius_m = require_positive("inscribed_radius_m", inscribed_radius_m,
                                                   allow_zero=True)

    def _get_kernel(self, resolution_m: float) -> _Kernel:
        key = (resolution_m, self.config.inflation_radius_m, self.inscribed_radius_m,
               self.config.cost_scaling_factor)
        if self._kernel is None or self._kernel.key != key:
            self._kernel = _Kernel(*key)
            self.kernel_builds += 1
        return self._kernel

    @property
    def lut(self) -> np.ndarray:
        """Cost by squared cell distance (after the first update)."""
        if self._kernel is None:
            raise RuntimeError("the inflation kernel is built on the first update")
        return self._kernel.lut

    def match_size(self, master: Costmap2D) -> None:
        """Nothing to resize: the kernel is keyed by resolution and rebuilt when it changes."""

    def update_bounds(self, robot_pose: Pose2D, bounds: Bounds) -> Bounds:
        # costmap_2d grows the window by the inflation radius so that obstacles changed
        # near its edge re-inflate the cells around them
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_bounds`."""
        return bounds.pad(self.config.inflation_radius_m)

    def update_costs(self, master: Costmap2D, window: CellWindow) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_costs`."""
        if not self.enabled:
            return
        k = self._get_kernel(master.resolution_m)
        if k.radius_cells == 0:
            return
        i0, j0, i1, j1 = window
        _run(master.data, i0, j0, i1, j1, k, self.config.inflate_unknown)

    def reset(self) -> None:
        """Nothing to forget (the inflation layer keeps no observations)."""
        pass
