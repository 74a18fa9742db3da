"""Pure-Python reference implementations for parity tests (slow; small grids only)."""

from __future__ import annotations

import heapq
import math

import numpy as np

__all__ = ["brute_force_dijkstra"]


def brute_force_dijkstra(step_cost: np.ndarray, start: tuple[int, int], *,
                         connectivity: int = 4, lethal: float = 253.0) -> np.ndarray:
    """Textbook Dijkstra with a binary heap on a (H, W) grid of per-cell entry costs.

    Entering cell (x, y) costs ``step_cost[y, x]`` (``sqrt(2)`` times that diagonally, no
    corner cutting: both side cells must be passable); cells with cost >= ``lethal`` and
    the border are impassable.  Returns the distance per cell (inf where unreachable),
    float64.  ``start`` is (x, y).
    """
    h, w = step_cost.shape
    blocked = step_cost >= lethal
    blocked[0, :] = blocked[-1, :] = True
    blocked[:, 0] = blocked[:, -1] = True
    dist = np.full((h, w), math.inf)
    sx, sy = start
    dist[sy, sx] = 0.0
    done = np.zeros((h, w), bool)
    heap = [(0.0, sx, sy)]
    straight = ((1, 0), (-1, 0), (0, 1), (0, -1))
    diag = ((1, 1), (-1, 1), (1, -1), (-1, -1))
    while heap:
        d, x, y = heapq.heappop(heap)
        if done[y, x]:
            continue
        done[y, x] = True
        moves = [(dx, dy, 1.0) for dx, dy in straight]
        if connectivity == 8:
            moves += [(dx, dy, math.sqrt(2.0)) for dx, dy in diag]
        for dx, dy, k in moves:
            xx, yy = x + dx, y + dy
            if not (0 <= xx < w and 0 <= yy < h) or blocked[yy, xx]:
                continue
            if dx and dy and (blocked[y, x + dx] or blocked[y + dy, x]):
                continue
            nd = d + k * float(step_cost[yy, xx])
            if nd < dist[yy, xx]:
                dist[yy, xx] = nd
                heapq.heappush(heap, (nd, xx, yy))
    return dist
