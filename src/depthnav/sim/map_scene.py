"""A simulator scene from a map_server occupancy map: occupied cells extruded into walls.

The occupied cells (value ``>= occupied_min``, unknown cells optionally too) are merged
into axis-aligned rectangles in the grid frame (runs along x, stacked along y while the run
is the same), and each rectangle becomes a :class:`~depthnav.sim.scene.Box` from the floor
to ``wall_height_m``, rotated by the map origin's yaw.  A robot can then drive the shared
building maps (willow, MIT) with the laser, the depth camera and collisions.  The start pose
is the free cell nearest to the walls' centroid that is 0.6 - 3 m from every wall (indoors,
with room to turn), or the free cell farthest from the walls when there is none.

Ray casting costs grow with the number of boxes (the simulator tests every primitive), so
big maps are slow to render with the depth camera; the laser stays usable.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from depthnav.core.errors import SceneError
from depthnav.io.map_server import load_map
from depthnav.sim.scene import Box, Scene, SceneObject

__all__ = ["grid_rectangles", "scene_from_grid", "scene_from_map_yaml"]


def grid_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of ``mask[iy, ix]`` by rectangles ``(ix0, iy0, ix1, iy1)``
    (half-open cell ranges): maximal runs along x, merged along y when identical."""
    m = np.asarray(mask, dtype=bool)
    out: list[tuple[int, int, int, int]] = []
    open_rects: dict[tuple[int, int], int] = {}  # (ix0, ix1) -> iy0
    for iy in range(m.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if iy < m.shape[0]:
            row = np.concatenate([[False], m[iy], [False]])
            d = np.diff(row.astype(np.int8))
            starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
            runs = set(zip(starts.tolist(), ends.tolist(), strict=True))
        for key in list(open_rects):
            if key not in runs:
                out.append((key[0], open_rects.pop(key), key[1], iy))
        for key in runs:
            open_rects.setdefault(key, iy)
    return out


def scene_from_grid(grid: Any, wall_height_m: float = 2.0, occupied_min: int = 65,
                    unknown_is_wall: bool = False, name: str = "map") -> Scene:
    """A :class:`Scene` named ``name`` whose walls, ``wall_height_m`` tall, are the occupied
    cells of ``grid`` (value >= ``occupied_min``; unknown ones too with
    ``unknown_is_wall``); see the module docstring."""
    if not (math.isfinite(wall_height_m) and wall_height_m > 0):
        raise SceneError(f"wall_height_m must be > 0, got {wall_height_m!r}")
    data = np.asarray(grid.data)
    mask = data >= occupied_min
    if unknown_is_wall:
        mask |= data < 0
    if not mask.any():
        raise SceneError("the map has no occupied cell: nothing to extrude")
    res = float(grid.resolution_m)
    ox, oy, oth = (float(v) for v in grid.origin)
    c, s = math.cos(oth), math.sin(oth)
    boxes = []
    for k, (x0, y0, x1, y1) in enumerate(grid_rectangles(mask)):
        gx, gy = (x0 + x1) / 2 * res, (y0 + y1) / 2 * res
        boxes.append(Box(cx_m=ox + c * gx - s * gy, cy_m=oy + s * gx + c * gy, z_min_m=0.0,
                         z_max_m=float(wall_height_m), sx_m=(x1 - x0) * res,
                         sy_m=(y1 - y0) * res,
                         yaw_rad=oth, name=f"walls/w{k}"))
    h, w = data.shape
    corners = np.array([[0, 0], [w * res, 0], [0, h * res], [w * res, h * res]])
    wx = ox + c * corners[:, 0] - s * corners[:, 1]
    wy = oy + s * corners[:, 0] + c * corners[:, 1]
    free = (data >= 0) & (data <= 25)
    start = (float(ox), float(oy), 0.0)
    if free.any():
        from scipy.ndimage import distance_transform_edt  # scipy: a core dependency

        dist = distance_transform_edt(~mask) * res
        dist[~free] = -1
        ok = (dist >= 0.6) & (dist <= 3.0)
        if ok.any():
            wy_, wx_ = np.nonzero(mask)
            cy_, cx_ = wy_.mean(), wx_.mean()
            cy_c, cx_c = np.nonzero(ok)
            k = int(np.argmin((cy_c - cy_) ** 2 + (cx_c - cx_) ** 2))
            iy, ix = int(cy_c[k]), int(cx_c[k])
        else:
            iy_, ix_ = np.unravel_index(int(np.argmax(dist)), dist.shape)
            iy, ix = int(iy_), int(ix_)
        gx, gy = (ix + 0.5) * res, (iy + 0.5) * res
        start = (ox + c * gx - s * gy, oy + s * gx + c * gy, 0.0)
    return Scene(name=name, description=f"walls of a {w} x {h} map at {res} m, "
                 f"{wall_height_m} m high", primitives=tuple(boxes), holes=(),
                 objects=(SceneObject("walls", "wall", tuple(range(len(boxes)))),),
                 bounds=(float(wx.min()), float(wy.min()), float(wx.max()), float(wy.max())),
                 start=start)


def scene_from_map_yaml(yaml_path: str, wall_height_m: float = 2.0, **kw: Any) -> Scene:
    """:func:`scene_from_grid` (walls ``wall_height_m`` tall, the other keywords as it takes
    them) of the map_server YAML file ``yaml_path``."""
    from pathlib import Path


    return scene_from_grid(load_map(yaml_path), wall_height_m, name=Path(yaml_path).stem, **kw)
