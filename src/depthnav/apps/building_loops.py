"""Closed drive loops through the corridors of the shared building maps (map_server maps).

The localization experiment (:mod:`depthnav.apps.localization_experiment`) drives its robots
around a loop; besides its built corridor block it can use a real building map, extruded into
walls (:func:`depthnav.sim.map_scene.scene_from_grid`), with the same map as AMCL's map (as on
a robot).  The loops are hand-picked way points in the map frame (REP 105 ``map``, metres):
centre lines of corridors found with a clearance-weighted shortest path on the map's pixels
and simplified to a polyline (see docs/localization.md), checked every time a world is built
(:func:`check_loop_clearance`: every point of the polyline at least the robot's radius from
every occupied or unknown cell).

* ``willow`` - the Willow Garage office (stage_ros' ``willow-full``, 0.1 m cells): the loop
  around the west block, up the west corridor (x 7-7.5 m), east along the north corridor
  (y 46.5-47 m), down the corridor at x 15.5 m into the hall with the tables, through its
  diagonal passage to the south-west and back: 61.9 m, three laps (186 m, the thesis' total);
  minimum clearance 0.42 m (ReMeDi's radius: 0.36 m).  The map's bigger loops (around the
  central block, around the hall) pass 0.7-0.8 m doorways or speckle in the SLAM map, too
  narrow for ReMeDi (0.66 m wide).
* ``mit`` - MIT building 31 (racecar_simulator's ``building_31``, 0.05 m cells): the loop
  around the north part of the west block of rooms, up its west corridor, along the north
  corridor, down the corridor between the two blocks and back west through the passage at
  y = 1.5 m: 44.3 m, four laps (177 m); minimum clearance 0.39 m.  The corridors south of it
  leave less than 0.42 m in places (the SLAM map's speckle).

A map is cropped to the loop's bounding box plus a margin (the origin moved to the crop's
corner, its yaw kept), which keeps the scene's box count and AMCL's map small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from depthnav.core.errors import ConfigError, InputError
from depthnav.core.grid import OccupancyGrid
from depthnav.io.map_server import load_map

__all__ = ["BUILDING_LOOPS", "BuildingLoop", "check_loop_clearance", "crop_grid",
           "default_data_dir", "load_building_loop", "loop_clearance_m"]


@dataclass(frozen=True)
class BuildingLoop:
    """A closed loop in a map_server map.

    Attributes
    ----------
    name : str
        The world's name (``--world``).
    map_path : str
        The map YAML relative to the shared data folder.
    waypoints_m : tuple of (x, y)
        The closed polyline in the map frame, metres (first point repeated at the end).
    laps : int
        Laps driven by default (about 190 m in all, the thesis' drive).
    crop_margin_m : float
        Margin kept around the loop's bounding box when the map is cropped, m.
    """

    name: str
    map_path: str
    waypoints_m: tuple[tuple[float, float], ...]
    laps: int
    crop_margin_m: float = 4.0

    @property
    def waypoints(self) -> np.ndarray:
        """The way points as a (K, 2) float64 array, metres."""
        return np.asarray(self.waypoints_m, dtype=np.float64)

    @property
    def length_m(self) -> float:
        """Length of one lap, m."""
        return float(np.sum(np.hypot(*np.diff(self.waypoints, axis=0).T)))

    @property
    def start(self) -> tuple[float, float, float]:
        """The start pose: the first way point, facing the second, ``(x_m, y_m, yaw_rad)``."""
        p = self.waypoints
        return (float(p[0, 0]), float(p[0, 1]),
                math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0]))


_WILLOW = ((7.5, 30.0), (7.0, 46.0), (7.4, 46.5), (8.8, 46.7), (14.8, 46.8), (15.3, 46.4),
           (15.6, 43.5), (15.7, 36.5), (16.4, 34.7), (16.4, 33.4), (14.8, 32.3), (14.8, 27.5),
           (12.4, 24.0), (9.4, 21.7), (8.7, 21.7), (7.9, 22.6), (7.5, 30.0))
# building_31's origin is (-26, -11): these are the grid-frame centre lines moved by it
_MIT = ((-17.15, 9.05), (-17.05, 12.7), (-17.3, 13.2), (-17.2, 15.7), (-17.5, 16.4),
        (-17.5, 17.0), (-17.15, 17.6), (-10.95, 17.6), (-11.0, 9.9), (-10.8, 6.6),
        (-10.95, 6.0), (-10.75, 5.3), (-10.9, 2.4), (-11.5, 1.5), (-16.0, 1.5), (-16.8, 1.5),
        (-17.1, 1.8), (-17.15, 9.05))

#: the building worlds of the localization experiment, by name
BUILDING_LOOPS: dict[str, BuildingLoop] = {
    "willow": BuildingLoop("willow", "maps/willow/willow-full.yaml", _WILLOW, laps=3),
    "mit": BuildingLoop("mit", "maps/mit/building_31.yaml", _MIT, laps=4),
}


def default_data_dir() -> Path:
    """The shared data folder: the first ``shared/data`` beside a parent of this file that
    holds the maps (a checkout next to ``../shared``), else ``../shared/data``."""
    here = Path(__file__).resolve()
    for up in here.parents:
        cand = up.parent / "shared" / "data"
        if (cand / "maps").is_dir():
            return cand
    return Path("../shared/data")


def _obstacles(grid: OccupancyGrid) -> np.ndarray:
    d = np.asarray(grid.data)
    return (d >= 65) | (d < 0)


def loop_clearance_m(grid: OccupancyGrid, waypoints: np.ndarray, step_m: float | None = None,
                     max_m: float = 1.0) -> np.ndarray:
    """Distance (m) from points along the polyline ``waypoints`` (K, 2; map frame, m), every
    ``step_m`` (default half a cell), to the nearest occupied or unknown cell (its square)
    of ``grid``, capped at ``max_m``; exact (the cells within ``max_m`` of each point are
    searched).  Points outside the grid get 0."""
    res = float(grid.resolution_m)
    step = res / 2 if step_m is None else float(step_m)
    p = np.asarray(waypoints, dtype=np.float64)
    pts = [p[:1]]
    for a, b in zip(p[:-1], p[1:], strict=True):
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / step)))
        pts.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    q = np.concatenate(pts)
    gx, gy = grid.geometry.world_to_grid(q[:, 0], q[:, 1])  # grid units (cells)
    obst = _obstacles(grid)
    h, w = obst.shape
    r = int(math.ceil(max_m / res)) + 1
    off = np.arange(-r, r + 1)
    out = np.zeros(len(q))
    for k in range(len(q)):
        x, y = float(gx[k]), float(gy[k])
        if not (0 <= x < w and 0 <= y < h):
            continue
        ix = np.clip(int(x) + off, 0, w - 1)
        iy = np.clip(int(y) + off, 0, h - 1)
        sub = obst[np.ix_(iy, ix)]
        if not sub.any():
            out[k] = max_m
            continue
        jy, jx = np.nonzero(sub)
        dx = np.maximum(np.abs(ix[jx] + 0.5 - x) - 0.5, 0.0)
        dy = np.maximum(np.abs(iy[jy] + 0.5 - y) - 0.5, 0.0)
        out[k] = min(max_m, float(np.sqrt(np.min(dx * dx + dy * dy))) * res)
    return out


def check_loop_clearance(grid: OccupancyGrid, waypoints: np.ndarray, radius_m: float,
                         name: str = "loop") -> float:
    """The minimum clearance (m) in ``grid`` of the loop ``waypoints`` (K, 2; map frame, m),
    :func:`loop_clearance_m`; raises :class:`ConfigError` naming ``name`` when it is below
    ``radius_m`` (the robot's footprint radius) anywhere."""
    c = loop_clearance_m(grid, waypoints)
    low = float(c.min())
    if low < radius_m:
        raise ConfigError(f"{name}: the loop passes {low:.2f} m from a wall, below the "
                          f"robot's radius {radius_m:.2f} m")
    return low


def crop_grid(grid: OccupancyGrid, waypoints: np.ndarray, margin_m: float) -> OccupancyGrid:
    """``grid`` cut to the bounding box of ``waypoints`` (K, 2; map frame, m) plus
    ``margin_m``, in the grid's own axes; the origin moves to the crop's lower-left corner
    (the yaw is kept), so every cell keeps its place in the map frame."""
    res = float(grid.resolution_m)
    p = np.asarray(waypoints, dtype=np.float64)
    gx, gy = grid.geometry.world_to_grid(p[:, 0], p[:, 1])
    m = margin_m / res
    h, w = grid.data.shape
    ix0 = max(0, int(math.floor(float(np.min(gx)) - m)))
    ix1 = min(w, int(math.ceil(float(np.max(gx)) + m)))
    iy0 = max(0, int(math.floor(float(np.min(gy)) - m)))
    iy1 = min(h, int(math.ceil(float(np.max(gy)) + m)))
    if ix0 >= ix1 or iy0 >= iy1:
        raise ConfigError("the loop lies outside the map")
    ox, oy = grid.geometry.grid_to_world(np.array([float(ix0)]), np.array([float(iy0)]))
    return OccupancyGrid(np.ascontiguousarray(grid.data[iy0:iy1, ix0:ix1]), res,
                         (float(ox[0]), float(oy[0]), float(grid.origin[2])), grid.frame_id)


def load_building_loop(world: str, data_dir: str | Path | None = None,
                       crop: bool = True) -> tuple[BuildingLoop, OccupancyGrid]:
    """The loop of ``world`` (a key of :data:`BUILDING_LOOPS`) and its map, read from
    ``data_dir`` (default :func:`default_data_dir`), cropped around the loop (``crop``).

    Raises
    ------
    ConfigError
        An unknown world.
    InputError
        The map file is missing or unreadable.
    """
    if world not in BUILDING_LOOPS:
        raise ConfigError(f"unknown building world {world!r}; choose from "
                          f"{', '.join(BUILDING_LOOPS)}")
    loop = BUILDING_LOOPS[world]
    root = Path(data_dir) if data_dir is not None else default_data_dir()
    path = root / loop.map_path
    if not path.is_file():
        raise InputError(f"world {world!r}: map {path} not found (the shared data folder; "
                         "pass data_dir)")
    grid = load_map(path)
    if crop:
        grid = crop_grid(grid, loop.waypoints, loop.crop_margin_m)
    return loop, grid
