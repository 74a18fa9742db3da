"""Occupancy grids (nav_msgs/OccupancyGrid look-alike) and grid geometry.

Conventions
-----------
* ``data[iy, ix]``: row ``iy`` counts cells along the grid's y axis **from the origin**
  (row 0 is the bottom row of a map_server image, as in nav_msgs/OccupancyGrid, whose
  flat ``data`` is this array's ``ravel()``); column ``ix`` counts cells along x.
* Cell values are int8: ``-1`` unknown, ``0`` free ... ``100`` occupied (probability in %).
* ``origin = (x_m, y_m, yaw_rad)`` is the pose of the **lower-left corner** of cell (0, 0)
  in the world (map) frame, as in the map_server YAML.  The yaw rotates the grid about that
  corner; :class:`GridGeometry` honours it in every conversion (costmap_2d ignores it).
* Cell ``(ix, iy)`` covers ``[ix, ix + 1) x [iy, iy + 1)`` in grid units; its centre is
  at ``(ix + 0.5, iy + 0.5) * resolution_m`` in the grid frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from depthnav.core.errors import ConfigError, InputError, OutOfBounds
from depthnav.core.validate import require_finite, require_positive

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "GridGeometry",
    "OccupancyGrid",
]

#: nav_msgs/OccupancyGrid special values.
UNKNOWN: int = -1
FREE: int = 0
OCCUPIED: int = 100


@dataclass(frozen=True)
class GridGeometry:
    """Size, resolution and origin of a 2D grid; vectorised world <-> cell conversions.

    Parameters
    ----------
    width, height : int
        Number of cells along the grid's x and y axes.
    resolution_m : float
        Cell edge in metres (> 0).
    origin_x_m, origin_y_m : float
        World position of the lower-left corner of cell (0, 0), metres.
    origin_yaw_rad : float
        Rotation of the grid axes in the world frame, rad (counter-clockwise).
    """

    width: int
    height: int
    resolution_m: float
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    origin_yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 0:
                raise ConfigError(f"{name} must be an integer >= 0, got {v!r}")
            object.__setattr__(self, name, int(v))
        object.__setattr__(
            self, "resolution_m", require_positive("resolution_m", self.resolution_m)
        )
        for name in ("origin_x_m", "origin_y_m", "origin_yaw_rad"):
            object.__setattr__(self, name, require_finite(name, getattr(self, name)))

    # -- derived ----------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """Array shape ``(height, width)``."""
        return (self.height, self.width)

    @property
    def origin(self) -> tuple[float, float, float]:
        """``(x_m, y_m, yaw_rad)`` as in the map_server YAML."""
        return (self.origin_x_m, self.origin_y_m, self.origin_yaw_rad)

    @property
    def size_x_m(self) -> float:
        return self.width * self.resolution_m

    @property
    def size_y_m(self) -> float:
        return self.height * self.resolution_m

    @property
    def is_axis_aligned(self) -> bool:
        """True when the origin yaw is zero (grid axes = world axes)."""
        return self.origin_yaw_rad == 0.0

    # -- conversions ------------------------------------------------------------------
    def world_to_grid(self, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """World metres ``(x_m, y_m)`` -> continuous grid coordinates in cells (cell ix spans
        [ix, ix+1))."""
        x = np.asarray(x_m, dtype=np.float64) - self.origin_x_m
        y = np.asarray(y_m, dtype=np.float64) - self.origin_y_m
        if self.origin_yaw_rad != 0.0:
            c, s = math.cos(self.origin_yaw_rad), math.sin(self.origin_yaw_rad)
            x, y = c * x + s * y, -s * x + c * y
        return x / self.resolution_m, y / self.resolution_m

    def grid_to_world(self, gx: np.ndarray, gy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Continuous grid coordinates ``(gx, gy)`` (cells) -> world metres; inverse of
        :meth:`world_to_grid`."""
        x = np.asarray(gx, dtype=np.float64) * self.resolution_m
        y = np.asarray(gy, dtype=np.float64) * self.resolution_m
        if self.origin_yaw_rad != 0.0:
            c, s = math.cos(self.origin_yaw_rad), math.sin(self.origin_yaw_rad)
            x, y = c * x - s * y, s * x + c * y
        return x + self.origin_x_m, y + self.origin_y_m

    def world_to_cell(self, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """World metres ``(x_m, y_m)`` -> integer cell indices ``(ix, iy)`` (int64, floor; may be
        off-grid).

        Use :meth:`in_bounds` on the result, or :meth:`world_to_cell_checked`.
        """
        gx, gy = self.world_to_grid(x_m, y_m)
        return np.floor(gx).astype(np.int64), np.floor(gy).astype(np.int64)

    def world_to_cell_checked(self, x_m: float, y_m: float) -> tuple[int, int]:
        """One world point ``(x_m, y_m)`` -> ``(ix, iy)``; raises OutOfBounds when it falls off
        the grid."""
        ix, iy = self.world_to_cell(x_m, y_m)
        if not bool(self.in_bounds(ix, iy)):
            raise OutOfBounds(
                f"point ({x_m:.3f}, {y_m:.3f}) m lies outside the grid "
                f"({self.width} x {self.height} cells at {self.resolution_m:g} m, "
                f"origin {self.origin_x_m:g}, {self.origin_y_m:g})"
            )
        return int(ix), int(iy)

    def cell_to_world(self, ix: np.ndarray, iy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices ``(ix, iy)`` -> world metres of the cell **centres**."""
        return self.grid_to_world(np.asarray(ix, np.float64) + 0.5,
                                  np.asarray(iy, np.float64) + 0.5)

    def in_bounds(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """Boolean mask of cell indices ``(ix, iy)`` inside ``[0, width) x [0, height)``."""
        ix = np.asarray(ix)
        iy = np.asarray(iy)
        return (ix >= 0) & (ix < self.width) & (iy >= 0) & (iy < self.height)

    def contains(self, x_m: ArrayLike, y_m: ArrayLike) -> np.ndarray:
        """Boolean mask of the world points ``(x_m, y_m)`` that fall on the grid."""
        return self.in_bounds(*self.world_to_cell(x_m, y_m))

    def corners_world(self) -> np.ndarray:
        """World coordinates of the grid's 4 outer corners, shape (4, 2), counter-clockwise."""
        gx = np.array([0.0, self.width, self.width, 0.0])
        gy = np.array([0.0, 0.0, self.height, self.height])
        x, y = self.grid_to_world(gx, gy)
        return np.stack([x, y], axis=1)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A nav_msgs/OccupancyGrid: int8 cells (-1 unknown, 0..100 occupancy %).

    Parameters
    ----------
    data : ndarray, shape (height, width), int8
        ``data[iy, ix]``, row 0 at the origin (see the module docstring).  Values outside
        ``{-1} U [0, 100]`` raise InputError.  The array is not copied.
    resolution_m : float
        Cell edge in metres.
    origin : (x_m, y_m, yaw_rad)
        Pose of the lower-left corner of cell (0, 0) in the map frame.
    frame_id : str
        ``header.frame_id``.
    """

    data: np.ndarray
    resolution_m: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame_id: str = "map"

    def __post_init__(self) -> None:
        a = np.asarray(self.data)
        if a.ndim != 2:
            raise InputError(f"occupancy data must be 2-D (height, width), got shape {a.shape}")
        if a.dtype != np.int8:
            if a.size and (a.min() < -1 or a.max() > 100):
                raise InputError(
                    f"occupancy values must be -1 or in [0, 100], got range [{a.min()}, {a.max()}]"
                )
            a = a.astype(np.int8)
        elif a.size and (a.min() < -1 or a.max() > 100):
            raise InputError(
                f"occupancy values must be -1 or in [0, 100], got range [{a.min()}, {a.max()}]"
            )
        object.__setattr__(self, "data", a)
        org = tuple(self.origin)
        if len(org) == 2:
            org = (org[0], org[1], 0.0)
        if len(org) != 3:
            raise ConfigError(f"origin must be (x, y, yaw), got {self.origin!r}")
        object.__setattr__(
            self,
            "origin",
            tuple(require_finite(f"origin[{i}]", v) for i, v in enumerate(org)),
        )
        object.__setattr__(
            self, "resolution_m", require_positive("resolution_m", self.resolution_m)
        )

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_occupied_mask(
        cls,
        occupied: np.ndarray,
        resolution_m: float,
        origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
        unknown: np.ndarray | None = None,
        frame_id: str = "map",
    ) -> OccupancyGrid:
        """Build a trinary grid from boolean masks ``occupied[iy, ix]`` (and ``unknown``).

        ``resolution_m`` is the cell edge (m), ``origin`` the map_server origin
        ``(x_m, y_m, yaw_rad)`` of cell (0, 0), ``frame_id`` the map's frame.
        """
        occ = np.asarray(occupied, dtype=bool)
        data = np.where(occ, np.int8(OCCUPIED), np.int8(FREE)).astype(np.int8)
        if unknown is not None:
            unk = np.asarray(unknown, dtype=bool)
            if unk.shape != occ.shape:
                raise InputError(f"unknown mask shape {unk.shape} != occupied {occ.shape}")
            data[unk & ~occ] = UNKNOWN
        return cls(data, resolution_m, origin, frame_id)

    # -- geometry ---------------------------------------------------------------------
    @cached_property
    def geometry(self) -> GridGeometry:
        h, w = self.data.shape
        return GridGeometry(w, h, self.resolution_m, *self.origin)

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    def world_to_cell(self, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`GridGeometry.world_to_cell`."""
        return self.geometry.world_to_cell(x_m, y_m)

    def cell_to_world(self, ix: np.ndarray, iy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`GridGeometry.cell_to_world` (cell centres)."""
        return self.geometry.cell_to_world(ix, iy)

    def in_bounds(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """See :meth:`GridGeometry.in_bounds`."""
        return self.geometry.in_bounds(ix, iy)

    def value_at(self, x_m: ArrayLike, y_m: ArrayLike, outside: int = UNKNOWN) -> np.ndarray:
        """Cell values at the world points ``(x_m, y_m)`` (int8); points off the grid give
        ``outside``."""
        ix, iy = self.world_to_cell(x_m, y_m)
        ok = self.in_bounds(ix, iy)
        out = np.full(np.shape(ix), outside, dtype=np.int8)
        out[ok] = self.data[iy[ok], ix[ok]]
        return out

    # -- masks ------------------------------------------------------------------------
    def unknown_mask(self) -> np.ndarray:
        """Cells of unknown occupancy (value < 0)."""
        return self.data < 0

    def occupied_mask(self, threshold: int = 65) -> np.ndarray:
        """Cells with value >= ``threshold`` (percent)."""
        return self.data >= threshold

    def free_mask(self, threshold: int = 25) -> np.ndarray:
        """Known cells with value <= ``threshold`` (percent)."""
        return (self.data >= 0) & (self.data <= threshold)

    def copy(self) -> OccupancyGrid:
        """A copy with its own data array."""
        return OccupancyGrid(self.data.copy(), self.resolution_m, self.origin, self.frame_id)

    def __repr__(self) -> str:
        return (
            f"OccupancyGrid({self.width} x {self.height} cells, {self.resolution_m:g} m, "
            f"origin={self.origin}, frame_id={self.frame_id!r})"
        )
