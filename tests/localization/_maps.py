"""Hand-made maps and analytic scans for the AMCL tests (no simulator, no ray marching)."""

from __future__ import annotations

import math

import numpy as np

from depthnav.core.grid import OccupancyGrid
from depthnav.core.laserscan import LaserScan

#: room interior [0, 8] x [0, 5] m, walls one cell thick outside; a box obstacle
ROOM = (0.0, 8.0, 0.0, 5.0)
BOX = (5.0, 6.0, 1.0, 2.0)
RES = 0.1


def room_grid() -> OccupancyGrid:
    """10 cm grid with origin (-0.5, -0.5): walls just outside the room, the box inside."""
    w, h = 90, 60
    occ = np.zeros((h, w), dtype=bool)
    xs = -0.5 + (np.arange(w) + 0.5) * RES
    ys = -0.5 + (np.arange(h) + 0.5) * RES
    X, Y = np.meshgrid(xs, ys)
    inside = (X > ROOM[0]) & (X < ROOM[1]) & (Y > ROOM[2]) & (Y < ROOM[3])
    occ |= ~inside & (X > ROOM[0] - 0.2) & (X < ROOM[1] + 0.2) & (Y > ROOM[2] - 0.2) \
        & (Y < ROOM[3] + 0.2)
    occ |= (X > BOX[0]) & (X < BOX[1]) & (Y > BOX[2]) & (Y < BOX[3])
    unknown = ~inside & ~occ
    return OccupancyGrid.from_occupied_mask(occ, RES, (-0.5, -0.5, 0.0), unknown=unknown)


def _ray_box(ox, oy, dx, dy, box, inside: bool) -> float:
    x0, x1, y0, y1 = box
    if (dx == 0 and not x0 <= ox <= x1) or (dy == 0 and not y0 <= oy <= y1):
        return math.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.array([(x0 - ox) / dx, (x1 - ox) / dx]) if dx != 0 else np.array([-np.inf, np.inf])
        ty = np.array([(y0 - oy) / dy, (y1 - oy) / dy]) if dy != 0 else np.array([-np.inf, np.inf])
    tmin = max(tx.min(), ty.min())
    tmax = min(tx.max(), ty.max())
    if inside:
        return float(tmax)
    if tmax >= max(tmin, 0.0):
        return float(tmin) if tmin > 0 else math.inf
    return math.inf


def room_scan(pose, n_beams: int = 181, fov_rad: float = math.radians(240),
              range_max: float = 20.0) -> LaserScan:
    """Exact ranges from ``pose`` (laser at base_link) to the room walls and the box."""
    x, y, th = pose
    angles = np.linspace(-fov_rad / 2, fov_rad / 2, n_beams)
    r = np.empty(n_beams)
    for i, a in enumerate(angles):
        dx, dy = math.cos(th + a), math.sin(th + a)
        r[i] = min(_ray_box(x, y, dx, dy, ROOM, True), _ray_box(x, y, dx, dy, BOX, False))
    r = np.where(r > range_max, np.inf, r)
    return LaserScan(angle_min=float(angles[0]), angle_max=float(angles[-1]),
                     angle_increment=float(angles[1] - angles[0]), range_min=0.02,
                     range_max=range_max, ranges=r.astype(np.float32))
