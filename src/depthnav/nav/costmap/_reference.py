"""Pure-Python / SciPy reference implementations for the costmap kernels' parity tests."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bresenham_cells", "inflation_reference"]


def bresenham_cells(x0: int, y0: int, x1: int, y1: int, max_length: float) -> list[tuple[int, int]]:
    """costmap_2d raytraceLine / bresenham2D: the cells visited from (x0, y0) toward
    (x1, y1), at most ``max_length`` steps of the dominant axis, last cell included."""
    dx, dy = x1 - x0, y1 - y0
    adx, ady = abs(dx), abs(dy)
    sx = (dx > 0) - (dx < 0)
    sy = (dy > 0) - (dy < 0)
    dist = math.hypot(dx, dy)
    scale = 1.0 if dist == 0.0 else min(1.0, max_length / dist)
    out = []
    x, y = x0, y0
    if adx >= ady:
        err = adx // 2
        for _ in range(min(int(scale * adx), adx)):
            out.append((x, y))
            x += sx
            err += ady
            if err >= adx:
                y += sy
                err -= adx
    else:
        err = ady // 2
        for _ in range(min(int(scale * ady), ady)):
            out.append((x, y))
            y += sy
            err += adx
            if err >= ady:
                x += sx
                err -= ady
    out.append((x, y))
    return out


def _compute_cost_reference(distance_cells: float, resolution_m: float,
                            inscribed_radius_m: float, cost_scaling_factor: float) -> int:
    """costmap_2d ``InflationLayer::computeCost``, written out again from its source
    (independent of the production :func:`~depthnav.nav.costmap.inflation_layer.inflation_cost`):
    0 cells -> LETHAL 254; within the inscribed radius -> 253; beyond,
    ``(unsigned char)((253 - 1) * exp(-k * (d * res - inscribed)))``."""
    if distance_cells == 0:
        return 254
    d_m = distance_cells * resolution_m
    if d_m <= inscribed_radius_m:
        return 253
    return int((253 - 1) * math.exp(-cost_scaling_factor * (d_m - inscribed_radius_m)))


def inflation_reference(data: np.ndarray, resolution_m: float, inflation_radius: float,
                        inscribed_radius_m: float, cost_scaling_factor: float) -> np.ndarray:
    """Inflation with scipy's exact EDT and costmap_2d's formula per cell (unknown cells
    untouched unless the cost is >= INSCRIBED)."""
    from scipy import ndimage  # scipy is a core dependency; imported here to keep it lazy

    d = ndimage.distance_transform_edt(data != 254)
    r = int(max(0.0, math.ceil(inflation_radius / resolution_m - 1e-9)))
    cost = np.zeros(data.shape, dtype=np.uint8)
    for (iy, ix), dc in np.ndenumerate(d):
        if dc <= r:
            cost[iy, ix] = _compute_cost_reference(float(dc), resolution_m, inscribed_radius_m,
                                                   cost_scaling_factor)
    out = data.copy()
    unk = data == 255
    take = ~unk & (cost > data)
    out[take] = cost[take]
    out[unk & (cost >= 253)] = cost[unk & (cost >= 253)]
    return out
