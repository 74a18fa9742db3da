"""Numba kernels of the DWA local planner (private; see depthnav.nav.controllers.dwa).

Each kernel has a NumPy reference (``*_ref``) used by the parity tests.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["bfs_distance", "bfs_distance_ref", "footprint_costs", "footprint_costs_ref"]


@njit(cache=True, nogil=True, boundscheck=False)
def footprint_costs(px, py, pth, n_check, n_score, scale, fp_x, fp_y, costs, ox, oy, res):
    """Max footprint cost per rollout and the first colliding step.

    Parameters
    ----------
    px, py, pth : float64 (K, N)   rollout poses in the costmap frame
    n_check : int64 (K,)           steps checked for collision (0 <= n_check <= N)
    n_score : int64 (K,)           steps whose costs enter the maximum (<= n_check)
    scale : float64 (K,)           footprint scale per rollout
    fp_x, fp_y : float64 (M,)      footprint sample points in the base frame
    costs : uint8 (ny, nx)         costmap; >= 254 (lethal, no information) or off-map collides
    ox, oy, res : float            origin of cell (0, 0)'s corner and cell size, m

    Returns
    -------
    max_cost : float64 (K,), first_hit : int64 (K,)   (-1 when the rollout never collides)
    """
    K = px.shape[0]
    ny, nx = costs.shape
    M = fp_x.shape[0]
    inv = 1.0 / res
    gox = ox * inv
    goy = oy * inv
    gfx = fp_x * inv
    gfy = fp_y * inv
    fnx = float(nx)
    fny = float(ny)
    max_cost = np.zeros(K)
    first_hit = np.full(K, -1, dtype=np.int64)
    for k in range(K):
        s = scale[k]
        best = 0
        ns = n_score[k]
        for i in range(n_check[k]):
            c = np.cos(pth[k, i]) * s
            sn = np.sin(pth[k, i]) * s
            x0 = px[k, i] * inv - gox
            y0 = py[k, i] * inv - goy
            hit = False
            for m in range(M):
                gx = x0 + c * gfx[m] - sn * gfy[m]
                gy = y0 + sn * gfx[m] + c * gfy[m]
                if gx < 0.0 or gy < 0.0 or gx >= fnx or gy >= fny:
                    hit = True
                    break
                v = costs[int(gy), int(gx)]
                if v >= 254:
                    hit = True
                    break
                if v > best and i < ns:
                    best = v
            if hit:
                first_hit[k] = i
                break
        max_cost[k] = best
    return max_cost, first_hit


def footprint_costs_ref(px, py, pth, n_check, n_score, scale, fp_x, fp_y, costs, ox, oy, res):
    """NumPy reference of :func:`footprint_costs` (same arguments and results)."""
    K, N = px.shape
    ny, nx = costs.shape
    c = np.cos(pth)[..., None]
    s = np.sin(pth)[..., None]
    fx = fp_x[None, None, :] * scale[:, None, None]
    fy = fp_y[None, None, :] * scale[:, None, None]
    wx = px[..., None] + c * fx - s * fy
    wy = py[..., None] + s * fx + c * fy
    ix = np.floor((wx - ox) / res).astype(np.int64)
    iy = np.floor((wy - oy) / res).astype(np.int64)
    inside = (ix >= 0) & (iy >= 0) & (ix < nx) & (iy < ny)
    v = np.where(inside, costs[np.clip(iy, 0, ny - 1), np.clip(ix, 0, nx - 1)], 255)
    step = np.arange(N)[None, :]
    bad = ((v >= 254).any(axis=2)) & (step < n_check[:, None])
    first_hit = np.where(bad.any(axis=1), np.argmax(bad, axis=1), -1).astype(np.int64)
    limit = np.where(first_hit >= 0, np.minimum(first_hit, n_score), n_score)
    v_ok = np.where(v >= 254, 0, v).astype(float)
    vmax_step = v_ok.max(axis=2)
    vmax_step[step >= limit[:, None]] = 0.0
    # steps before the hit within n_score count fully; the hit step itself counts the cells
    # visited before the colliding one in the kernel, which the reference approximates by
    # ignoring that step (only rollouts without a hit are ever scored).
    return vmax_step.max(axis=1), first_hit


@njit(cache=True, nogil=True)
def bfs_distance(costs, seed_ix, seed_iy):
    """base_local_planner MapGrid distances: 4-connected steps from the seed cells.

    Cells with cost >= 253 (inscribed, lethal, no information) get ``ny * nx`` (obstacle)
    and are not expanded; cells never reached keep ``ny * nx + 1`` (unreachable).
    """
    ny, nx = costs.shape
    n = ny * nx
    dist = np.full((ny, nx), n + 1, dtype=np.int64)
    mark = np.zeros((ny, nx), dtype=np.bool_)
    qx = np.empty(n, dtype=np.int64)
    qy = np.empty(n, dtype=np.int64)
    head = 0
    tail = 0
    for j in range(seed_ix.shape[0]):
        x = seed_ix[j]
        y = seed_iy[j]
        if not mark[y, x]:
            mark[y, x] = True
            dist[y, x] = 0
            qx[tail] = x
            qy[tail] = y
            tail += 1
    while head < tail:
        x = qx[head]
        y = qy[head]
        head += 1
        d = dist[y, x] + 1
        for t in range(4):
            if t == 0:
                cx, cy = x - 1, y
            elif t == 1:
                cx, cy = x + 1, y
            elif t == 2:
                cx, cy = x, y - 1
            else:
                cx, cy = x, y + 1
            if cx < 0 or cy < 0 or cx >= nx or cy >= ny or mark[cy, cx]:
                continue
            mark[cy, cx] = True
            if costs[cy, cx] >= 253:
                dist[cy, cx] = n
                continue
            dist[cy, cx] = d
            qx[tail] = cx
            qy[tail] = cy
            tail += 1
    return dist


def bfs_distance_ref(costs, seed_ix, seed_iy):
    """NumPy/pure-Python reference of :func:`bfs_distance` (same results)."""
    from collections import deque

    ny, nx = costs.shape
    n = ny * nx
    dist = np.full((ny, nx), n + 1, dtype=np.int64)
    mark = np.zeros((ny, nx), dtype=bool)
    q: deque[tuple[int, int]] = deque()
    for x, y in zip(seed_ix.tolist(), seed_iy.tolist(), strict=True):
        if not mark[y, x]:
            mark[y, x] = True
            dist[y, x] = 0
            q.append((x, y))
    while q:
        x, y = q.popleft()
        for cx, cy in ((x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)):
            if 0 <= cx < nx and 0 <= cy < ny and not mark[cy, cx]:
                mark[cy, cx] = True
                if costs[cy, cx] >= 253:
                    dist[cy, cx] = n
                else:
                    dist[cy, cx] = dist[y, x] + 1
                    q.append((cx, cy))
    return dist
