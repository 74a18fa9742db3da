"""Ground-truth occupancy maps rasterised from a scene for a height band.

A cell is occupied when a primitive that reaches into the band ``[z_min_m, z_max_m]`` (closed;
``z_min_m == z_max_m`` is a plane, e.g. a laser's) covers the cell's centre or comes within half
a cell of it (so a 3 cm chair leg still marks a 5 cm cell), or, with ``holes_occupied``, when the
centre lies over a floor hole.  All other cells inside the scene bounds are free.  The grid is a
:class:`depthnav.core.grid.OccupancyGrid` (row 0 at the origin = the bounds' lower-left corner);
:func:`save_scene_map` writes it as a map_server PGM + YAML (trinary: 254 free, 0 occupied).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.grid import OccupancyGrid
from depthnav.core.validate import require_finite, require_positive
from depthnav.io.map_server import save_map
from depthnav.sim.scene import Box, Scene

if TYPE_CHECKING:
    from depthnav.core.grid import OccupancyGrid

__all__ = ["occupied_mask", "rasterize_scene", "save_scene_map"]


def occupied_mask(scene: Scene, resolution_m: float = 0.05, z_min_m: float = 0.0,
                  z_max_m: float = math.inf, holes_occupied: bool = True,
                  bounds: tuple[float, float, float, float] | None = None) -> np.ndarray:
    """Boolean mask ``[iy, ix]`` (row 0 at ``bounds`` ymin) of the cells of ``scene``
    occupied between heights ``z_min_m`` and ``z_max_m``, cell edge ``resolution_m``
    (``holes_occupied``: floor holes too)."""
    res = require_positive("resolution_m", resolution_m)
    z_lo = require_finite("z_min_m", z_min_m)
    z_hi = float(z_max_m)
    if not z_hi >= z_lo:
        raise ConfigError(f"z_max_m ({z_max_m}) must be >= z_min_m ({z_min_m})")
    x0, y0, x1, y1 = bounds if bounds is not None else scene.bounds
    nx = max(1, int(math.ceil((x1 - x0) / res - 1e-9)))
    ny = max(1, int(math.ceil((y1 - y0) / res - 1e-9)))
    if nx * ny > 50_000_000:
        raise ConfigError(f"map of {nx} x {ny} cells is too large; raise resolution_m")
    occ = np.zeros((ny, nx), dtype=bool)
    half = res / 2

    def window(cx: float, cy: float, r: float):
        ix0 = max(0, int(math.floor((cx - r - x0) / res)) - 1)
        ix1 = min(nx, int(math.ceil((cx + r - x0) / res)) + 1)
        iy0 = max(0, int(math.floor((cy - r - y0) / res)) - 1)
        iy1 = min(ny, int(math.ceil((cy + r - y0) / res)) + 1)
        if ix0 >= ix1 or iy0 >= iy1:
            return None
        xs = x0 + (np.arange(ix0, ix1) + 0.5) * res
        ys = y0 + (np.arange(iy0, iy1) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        return (slice(iy0, iy1), slice(ix0, ix1)), gx, gy

    for p in scene.primitives:
        if not (p.z_min_m <= z_hi and p.z_max_m >= z_lo):
            continue
        w = window(p.cx_m, p.cy_m, p.radius_xy + res)
        if w is None:
            continue
        sl, gx, gy = w
        if isinstance(p, Box):
            c, s = math.cos(p.yaw_rad), math.sin(p.yaw_rad)
            dx, dy = gx - p.cx_m, gy - p.cy_m
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            m = (np.abs(lx) <= p.sx_m / 2 + half) & (np.abs(ly) <= p.sy_m / 2 + half)
        else:
            m = np.hypot(gx - p.cx_m, gy - p.cy_m) <= p.radius_m + half
        occ[sl] |= m
    if holes_occupied:
        for h in scene.holes:
            w = window(h.cx_m, h.cy_m, math.hypot(h.sx_m, h.sy_m) / 2 + res)
            if w is None:
                continue
            sl, gx, gy = w
            occ[sl] |= h.contains(gx, gy)
    return occ


def rasterize_scene(scene: Scene, resolution_m: float = 0.05, z_min_m: float = 0.0,
                    z_max_m: float = math.inf, holes_occupied: bool = True,
                    bounds: tuple[float, float, float, float] | None = None,
                    frame_id: str = "map") -> OccupancyGrid:
    """``scene`` as an :class:`~depthnav.core.grid.OccupancyGrid` for a height band.

    Parameters
    ----------
    scene : Scene
        The scene.
    resolution_m : float
        Cell edge, m.
    z_min_m, z_max_m : float
        The height band: a primitive reaching into it is occupied, m.
    holes_occupied : bool
        Floor holes are occupied (a robot must not drive into them).
    bounds : (xmin, ymin, xmax, ymax), optional
        The map's extent, m (default: the scene's bounds).
    frame_id : str
        The map's frame.

    Examples
    --------
    >>> from depthnav.sim import load_scene, rasterize_scene
    >>> laser_map = rasterize_scene(load_scene("table_room"), 0.05, 0.25, 0.25)
    >>> laser_map.resolution_m, laser_map.origin
    (0.05, (-1.6, -2.6, 0.0))
    """

    occ = occupied_mask(scene, resolution_m, z_min_m, z_max_m, holes_occupied, bounds)
    b = bounds if bounds is not None else scene.bounds
    return OccupancyGrid.from_occupied_mask(occ, resolution_m, (b[0], b[1], 0.0),
                                            frame_id=frame_id)


def save_scene_map(scene: Scene, yaml_path: str | Path, resolution_m: float = 0.05,
                   z_min_m: float = 0.0, z_max_m: float = math.inf,
                   holes_occupied: bool = True, force: bool = True) -> Path:
    """Rasterise ``scene`` (:func:`rasterize_scene`: ``resolution_m``, ``z_min_m``,
    ``z_max_m``, ``holes_occupied``) and write a map_server map at ``yaml_path``
    (``<stem>.pgm`` + YAML; ``force``: replace); returns the image path."""

    grid = rasterize_scene(scene, resolution_m, z_min_m, z_max_m, holes_occupied)
    return save_map(grid, yaml_path, image_format="pgm", mode="trinary", force=force)
