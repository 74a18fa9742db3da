"""A costmap_2d ``Costmap2D``: a uint8 grid of cost values with an origin and resolution.

Cost values (costmap_2d / Nav2 ``cost_values.h``): 0 free, 1..252 inflated costs,
253 inscribed (the robot centre here means a collision), 254 lethal, 255 unknown.
``data[iy, ix]``, row 0 at the origin (the same convention as
:class:`depthnav.core.grid.OccupancyGrid`).  The origin may carry a yaw (a global costmap
built on a rotated map keeps the map's cells); rolling windows are axis aligned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.grid import GridGeometry

__all__ = [
    "FREE_SPACE",
    "INSCRIBED_INFLATED_OBSTACLE",
    "LETHAL_OBSTACLE",
    "NO_INFORMATION",
    "Bounds",
    "Costmap2D",
    "update_with_max",
    "update_with_overwrite",
    "update_with_true_overwrite",
]

FREE_SPACE: int = 0
INSCRIBED_INFLATED_OBSTACLE: int = 253
LETHAL_OBSTACLE: int = 254
NO_INFORMATION: int = 255


@renamed_fields({"min_x": "min_x_m", "min_y": "min_y_m", "max_x": "max_x_m",
                 "max_y": "max_y_m"})
@dataclass(frozen=True)
class Bounds:
    """An axis-aligned world-frame window ``[min_x_m, max_x_m] x [min_y_m, max_y_m]``, metres.

    ``Bounds.empty()`` (min > max) is the neutral element of :meth:`expand`.
    """

    min_x_m: float
    min_y_m: float
    max_x_m: float
    max_y_m: float

    @staticmethod
    def empty() -> Bounds:
        """The empty window (min = +inf, max = -inf)."""
        return Bounds(math.inf, math.inf, -math.inf, -math.inf)

    @property
    def is_empty(self) -> bool:
        return self.min_x_m > self.max_x_m or self.min_y_m > self.max_y_m

    def expand(self, min_x_m: float, min_y_m: float, max_x_m: float, max_y_m: float
               ) -> Bounds:
        """The smallest window holding this one and ``[min_x_m, max_x_m] x [min_y_m,
        max_y_m]`` (metres)."""
        return Bounds(
            min(self.min_x_m, min_x_m), min(self.min_y_m, min_y_m),
            max(self.max_x_m, max_x_m), max(self.max_y_m, max_y_m),
        )

    def expand_points(self, x_m: ArrayLike, y_m: ArrayLike) -> Bounds:
        """The smallest window holding this one and the points ``(x_m, y_m)`` (metres)."""
        x = np.asarray(x_m)
        y = np.asarray(y_m)
        if x.size == 0:
            return self
        return self.expand(float(x.min()), float(y.min()), float(x.max()), float(y.max()))

    def pad(self, d_m: float) -> Bounds:
        """The window grown by ``d_m`` metres on every side (an empty one stays empty)."""
        if self.is_empty:
            return self
        return Bounds(self.min_x_m - d_m, self.min_y_m - d_m, self.max_x_m + d_m,
                      self.max_y_m + d_m)


class Costmap2D:
    """A uint8 cost grid.

    Parameters
    ----------
    size_x, size_y : int
        Cells along x and y.
    resolution_m : float
    origin_x_m, origin_y_m : float
        World position of the lower-left corner of cell (0, 0).
    origin_yaw_rad : float
        Grid rotation (0 for costmaps that do not sit on a rotated map).
    default_value : int
        Value cells are (re)set to: 0 or 255 (NO_INFORMATION with track_unknown_space).

    Attributes
    ----------
    data : ndarray, shape (size_y, size_x), uint8
        ``data[iy, ix]``; layers write it in place.
    """

    def __init__(
        self,
        size_x: int,
        size_y: int,
        resolution_m: float,
        origin_x_m: float = 0.0,
        origin_y_m: float = 0.0,
        origin_yaw_rad: float = 0.0,
        default_value: int = FREE_SPACE,
    ) -> None:
        if not 0 <= int(default_value) <= 255:
            raise ConfigError(f"default_value must be in [0, 255], got {default_value!r}")
        self.default_value = int(default_value)
        self._geometry = GridGeometry(
            size_x, size_y, resolution_m, origin_x_m, origin_y_m, origin_yaw_rad
        )
        self.data = np.full((self._geometry.height, self._geometry.width), self.default_value,
                            dtype=np.uint8)

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_geometry(cls, geometry: GridGeometry, default_value: int = FREE_SPACE) -> Costmap2D:
        """A costmap of ``geometry``'s size, resolution and origin, filled with
        ``default_value``.
        """
        return cls(geometry.width, geometry.height, geometry.resolution_m, geometry.origin_x_m,
                   geometry.origin_y_m, geometry.origin_yaw_rad, default_value)

    @classmethod
    def from_array(
        cls,
        data: np.ndarray,
        resolution_m: float,
        origin_x_m: float = 0.0,
        origin_y_m: float = 0.0,
        origin_yaw_rad: float = 0.0,
        default_value: int = FREE_SPACE,
    ) -> Costmap2D:
        """Wrap a copy of a (size_y, size_x) array of cost values.

        Parameters
        ----------
        data : ndarray, shape (size_y, size_x)
            Cost values (copied).
        resolution_m : float
            Cell edge, m.
        origin_x_m, origin_y_m, origin_yaw_rad : float
            World pose of cell (0, 0)'s corner (m, rad).
        default_value : int
            The cost :meth:`reset` writes.
        """
        a = np.asarray(data)
        if a.ndim != 2:
            raise ConfigError(f"costmap data must be 2-D, got shape {a.shape}")
        cm = cls(a.shape[1], a.shape[0], resolution_m, origin_x_m, origin_y_m, origin_yaw_rad,
                 default_value)
        cm.data[...] = a.astype(np.uint8)
        return cm

    def copy(self) -> Costmap2D:
        """A copy with its own data array."""
        cm = Costmap2D.from_geometry(self._geometry, self.default_value)
        cm.data[...] = self.data
        return cm

    # -- geometry ---------------------------------------------------------------------
    @property
    def geometry(self) -> GridGeometry:
        return self._geometry

    @property
    def size_x(self) -> int:
        return self._geometry.width

    @property
    def size_y(self) -> int:
        return self._geometry.height

    @property
    def resolution_m(self) -> float:
        return self._geometry.resolution_m

    @property
    def origin_x_m(self) -> float:
        return self._geometry.origin_x_m

    @property
    def origin_y_m(self) -> float:
        return self._geometry.origin_y_m

    @property
    def origin_yaw_rad(self) -> float:
        return self._geometry.origin_yaw_rad

    def world_to_cell(self, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """World metres ``(x_m, y_m)`` -> ``(ix, iy)`` int64 (floor; may be off the grid)."""
        return self._geometry.world_to_cell(x_m, y_m)

    def world_to_grid(self, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`depthnav.core.grid.GridGeometry.world_to_grid`."""
        return self._geometry.world_to_grid(x_m, y_m)

    def cell_to_world(self, ix: np.ndarray, iy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices ``(ix, iy)`` -> world metres of the cell centres."""
        return self._geometry.cell_to_world(ix, iy)

    def in_bounds(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """See :meth:`depthnav.core.grid.GridGeometry.in_bounds`."""
        return self._geometry.in_bounds(ix, iy)

    def cell_distance(self, d_m: float) -> int:
        """costmap_2d cellDistance: ``ceil(d / resolution)`` cells (>= 0)."""
        return int(max(0.0, math.ceil(d_m / self.resolution_m - 1e-9)))

    def world_bounds_to_cells(self, b: Bounds) -> tuple[int, int, int, int]:
        """World window -> clipped half-open cell window ``(i0, j0, i1, j1)``.

        For a rotated grid the window's corners are mapped and their cell hull is used.
        """
        if b.is_empty:
            return (0, 0, 0, 0)
        xs = np.array([b.min_x_m, b.max_x_m, b.max_x_m, b.min_x_m])
        ys = np.array([b.min_y_m, b.min_y_m, b.max_y_m, b.max_y_m])
        xs = np.clip(xs, -1e12, 1e12)
        ys = np.clip(ys, -1e12, 1e12)
        gx, gy = self._geometry.world_to_grid(xs, ys)
        i0 = int(np.clip(math.floor(gx.min()), 0, self.size_x))
        j0 = int(np.clip(math.floor(gy.min()), 0, self.size_y))
        i1 = int(np.clip(math.floor(gx.max()) + 1, 0, self.size_x))
        j1 = int(np.clip(math.floor(gy.max()) + 1, 0, self.size_y))
        return (i0, j0, i1, j1)

    # -- queries ----------------------------------------------------------------------
    def cost_at(self, x_m: ArrayLike, y_m: ArrayLike,
                outside: int = NO_INFORMATION) -> np.ndarray:
        """Cost at the world points ``(x_m, y_m)`` (uint8, vectorised); points off the grid
        give ``outside``.
        """
        ix, iy = self.world_to_cell(x_m, y_m)
        ok = self.in_bounds(ix, iy)
        out = np.full(np.shape(ix), outside, dtype=np.uint8)
        out[ok] = self.data[iy[ok], ix[ok]]
        return out

    # -- modification -----------------------------------------------------------------
    def reset(self, window: tuple[int, int, int, int] | None = None) -> None:
        """Set all cells (or the half-open window (i0, j0, i1, j1)) to default_value."""
        if window is None:
            self.data.fill(self.default_value)
        else:
            i0, j0, i1, j1 = window
            self.data[j0:j1, i0:i1] = self.default_value

    def update_origin(self, new_origin_x_m: float, new_origin_y_m: float) -> None:
        """Move an axis-aligned grid (costmap_2d updateOrigin): keep the overlap, reset the rest.

        The new origin is snapped to a whole number of cells from the old one.

        Parameters
        ----------
        new_origin_x_m, new_origin_y_m : float
            The new origin, world metres.
        """
        g = self._geometry
        if g.origin_yaw_rad != 0.0:
            raise ConfigError("update_origin needs an axis-aligned costmap (origin yaw 0)")
        res = g.resolution_m
        cdx = int(math.floor((new_origin_x_m - g.origin_x_m) / res))
        cdy = int(math.floor((new_origin_y_m - g.origin_y_m) / res))
        if cdx == 0 and cdy == 0:
            return
        new_geom = GridGeometry(g.width, g.height, res, g.origin_x_m + cdx * res,
                                g.origin_y_m + cdy * res, 0.0)
        new = np.full(g.shape, self.default_value, dtype=np.uint8)
        # overlap in old cell coordinates
        x0, x1 = max(0, cdx), min(g.width, g.width + cdx)
        y0, y1 = max(0, cdy), min(g.height, g.height + cdy)
        if x0 < x1 and y0 < y1:
            new[y0 - cdy:y1 - cdy, x0 - cdx:x1 - cdx] = self.data[y0:y1, x0:x1]
        self.data = new
        self._geometry = new_geom

    def __repr__(self) -> str:
        g = self._geometry
        return (f"Costmap2D({g.width} x {g.height} cells, {g.resolution_m:g} m, origin "
                f"({g.origin_x_m:g}, {g.origin_y_m:g}, {g.origin_yaw_rad:g}))")


def _window(master: Costmap2D, window: tuple[int, int, int, int] | None) -> tuple[slice, slice]:
    if window is None:
        return slice(None), slice(None)
    i0, j0, i1, j1 = window
    return slice(j0, j1), slice(i0, i1)


def update_with_max(master: Costmap2D, layer: np.ndarray,
                    window: tuple[int, int, int, int] | None = None) -> None:
    """costmap_2d updateWithMax: layer cells that are not NO_INFORMATION raise the master;
    master NO_INFORMATION cells take the layer's known value.

    Parameters
    ----------
    master : Costmap2D
        The costmap written.
    layer : ndarray
        The layer's cost array (same shape).
    window : (i0, j0, i1, j1), optional
        Half-open cell window (default: the whole grid).
    """
    sy, sx = _window(master, window)
    m = master.data[sy, sx]
    lay = layer[sy, sx]
    take = (lay != NO_INFORMATION) & ((m == NO_INFORMATION) | (m < lay))
    m[take] = lay[take]


def update_with_overwrite(master: Costmap2D, layer: np.ndarray,
                          window: tuple[int, int, int, int] | None = None) -> None:
    """costmap_2d updateWithOverwrite: copy every ``layer`` cell that is not NO_INFORMATION
    into ``master`` inside ``window``.
    """
    sy, sx = _window(master, window)
    m = master.data[sy, sx]
    lay = layer[sy, sx]
    take = lay != NO_INFORMATION
    m[take] = lay[take]


def update_with_true_overwrite(master: Costmap2D, layer: np.ndarray,
                               window: tuple[int, int, int, int] | None = None) -> None:
    """costmap_2d updateWithTrueOverwrite: copy every ``layer`` cell, unknown included,
    into ``master`` inside ``window``.
    """
    sy, sx = _window(master, window)
    master.data[sy, sx] = layer[sy, sx]
