"""Numba kernels of the global planners (private; see depthnav.nav.planners.global_planner).

Transcriptions of ROS ``global_planner`` (DijkstraExpansion with its priority-threshold
buffers, PotentialCalculator / QuadraticCalculator, GradientPath, GridPath) plus an exact
A* with a bucket queue.  Grids are flat, row-major, index ``n = x + nx * y``; a cell's
traversal cost is ``lut[costmap value]`` (``lethal`` means blocked), and the border
row / column must be set to LETHAL by the caller (global_planner's ``outlineMap``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

POT_HIGH = np.float32(1.0e10)
INVSQRT2 = np.float32(0.707106781)


@njit(cache=True, nogil=True, inline="always")
def _cost(data, lut, n, nx, ny, lethal):
    """getCost: ``lut[value]``; the caller has set the border cells to LETHAL (outline)."""
    return lut[data[n]]


@njit(cache=True, nogil=True, inline="always")
def _calc_potential(potential, c, n, nx, quadratic, prev):
    """PotentialCalculator (prev + c) or QuadraticCalculator::calculatePotential."""
    if not quadratic:
        return prev + c
    left = potential[n - 1]
    right = potential[n + 1]
    up = potential[n - nx]
    down = potential[n + nx]
    tc = left if left < right else right
    ta = up if up < down else down
    hf = c
    dc = tc - ta
    if dc < 0:
        dc = -dc
        ta = tc
    if dc >= hf:
        return ta + hf
    d = dc / hf
    v = np.float32(-0.2301) * d * d + np.float32(0.5307) * d + np.float32(0.7040)
    return ta + hf * v


@njit(cache=True, nogil=True, inline="always")
def _min4(potential, n, nx):
    a = potential[n - 1]
    b = potential[n + 1]
    c = potential[n - nx]
    d = potential[n + nx]
    m = a if a < b else b
    m2 = c if c < d else d
    return m if m < m2 else m2


@njit(cache=True, nogil=True, boundscheck=False)
def dijkstra(data, lut, ilut, lethal, nx, ny, start, goal, quadratic, neutral, full, potential,
             pending, buf1, buf2, buf3):
    """DijkstraExpansion::calculatePotentials (non-precise start).

    ``potential`` (float32, ns) is filled; returns (reached, cells_visited).  With
    ``full`` the wave runs until the buffers are empty (every reachable cell); otherwise
    it stops after the cycle in which ``goal`` received a potential (global_planner).
    """
    ns = nx * ny
    for i in range(ns):
        potential[i] = POT_HIGH
        pending[i] = False
    threshold = lethal
    inc = 2.0 * neutral
    cur = buf1
    nxt = buf2
    over = buf3
    cur_end = 0
    nxt_end = 0
    over_end = 0
    potential[start] = 0.0
    for nb in (start + 1, start - 1, start - nx, start + nx):
        if 0 <= nb < ns and not pending[nb] and _cost(data, lut, nb, nx, ny, lethal) < lethal:
            cur[cur_end] = nb
            cur_end += 1
            pending[nb] = True
    visited = 0
    cycles = 2 * ns
    cycle = 0
    while cycle < cycles:
        if cur_end == 0 and nxt_end == 0:
            break
        for i in range(cur_end):
            pending[cur[i]] = False
        for i in range(cur_end):
            n = cur[i]
            visited += 1
            c = lut[data[n]]
            if c >= lethal:
                continue
            left = potential[n - 1]
            right = potential[n + 1]
            up = potential[n - nx]
            down = potential[n + nx]
            tc = left if left < right else right
            ta = up if up < down else down
            if quadratic:
                dc = tc - ta
                if dc < 0:
                    dc = -dc
                    ta = tc
                if dc >= c:
                    pot = ta + c
                else:
                    d = dc * ilut[data[n]]
                    v = np.float32(-0.2301) * d * d + np.float32(0.5307) * d + np.float32(0.7040)
                    pot = ta + c * v
            else:
                pot = (ta if ta < tc else tc) + c
            if pot < potential[n]:
                cl = lut[data[n - 1]]
                cr = lut[data[n + 1]]
                cu = lut[data[n - nx]]
                cd = lut[data[n + nx]]
                potential[n] = pot
                low = pot < threshold
                if left > pot + INVSQRT2 * cl and cl < lethal and not pending[n - 1]:
                    if low:
                        nxt[nxt_end] = n - 1
                        nxt_end += 1
                    else:
                        over[over_end] = n - 1
                        over_end += 1
                    pending[n - 1] = True
                if right > pot + INVSQRT2 * cr and cr < lethal and not pending[n + 1]:
                    if low:
                        nxt[nxt_end] = n + 1
                        nxt_end += 1
                    else:
                        over[over_end] = n + 1
                        over_end += 1
                    pending[n + 1] = True
                if up > pot + INVSQRT2 * cu and cu < lethal and not pending[n - nx]:
                    if low:
                        nxt[nxt_end] = n - nx
                        nxt_end += 1
                    else:
                        over[over_end] = n - nx
                        over_end += 1
                    pending[n - nx] = True
                if down > pot + INVSQRT2 * cd and cd < lethal and not pending[n + nx]:
                    if low:
                        nxt[nxt_end] = n + nx
                        nxt_end += 1
                    else:
                        over[over_end] = n + nx
                        over_end += 1
                    pending[n + nx] = True
        # swap current <-> next
        cur_end = nxt_end
        nxt_end = 0
        tmp = cur
        cur = nxt
        nxt = tmp
        if cur_end == 0:
            threshold += inc
            cur_end = over_end
            over_end = 0
            tmp = cur
            cur = over
            over = tmp
        cycle += 1
        if not full and potential[goal] < POT_HIGH:
            break
    return potential[goal] < POT_HIGH, visited


@njit(cache=True, nogil=True, boundscheck=False)
def clear_endpoint(data, lut, lethal, nx, ny, potential, gx, gy, s, quadratic, neutral):
    """DijkstraExpansion::clearEndpoint: give the cells around the goal a potential."""
    for i in range(-s, s + 1):
        for j in range(-s, s + 1):
            x = gx + i
            y = gy + j
            if x < 1 or y < 1 or x >= nx - 1 or y >= ny - 1:
                continue
            n = x + nx * y
            if potential[n] < POT_HIGH or lut[data[n]] >= lethal:
                continue  # (global_planner also fills blocked cells; depthnav does not)
            c = np.float32(data[n]) + neutral
            prev = _min4(potential, n, nx)
            potential[n] = _calc_potential(potential, c, n, nx, quadratic, prev)


@njit(cache=True, nogil=True, inline="always")
def _octile(ax, ay, k2):
    """Octile (``k2 = sqrt(2) - 1``) or Manhattan (``k2 = 1``) distance in cells."""
    return max(ax, ay) + k2 * min(ax, ay)


@njit(cache=True, nogil=True, boundscheck=False)
def astar(data, lut, lethal, nx, ny, start, goal, hmin, potential, closed, touched, ntouched,
          diagonal):
    """Exact A* on the 8-connected (``diagonal``) or 4-connected grid, bucket priority queue.

    Entering cell n' from n costs ``lut[data[n']]`` (straight) or ``sqrt(2)`` times that
    (diagonal; allowed only when both cells beside the diagonal are passable: no corner
    cutting).  Heuristic: octile (8-connected) or Manhattan (4-connected) distance in cells x
    ``hmin``, the lowest passable step cost (admissible and consistent).  ``goal < 0``
    expands every reachable cell (Dijkstra order).

    Open list: a circular array of buckets of width 1 cost unit (f = g + h is monotone with
    a consistent heuristic), LIFO inside a bucket (ties go to the most recent, deepest
    cell: good cache locality), entries recycled through a free list.  Exactness: inside a
    bucket the order is not the f order, so a cell closed in the current bucket may still
    get a lower g from a cell of the same bucket; ``closed`` holds the bucket stamp
    (``0x80 | bucket & 0x7f``, 0 = open) so that exactly those cells are re-opened (a cell
    closed in an earlier bucket has f below the current bucket's floor and cannot improve),
    and the search stops at the first bucket whose floor is >= g(goal).  So the potential
    of the goal is the optimal cost: with a float64 ``potential`` that of a float64
    Dijkstra (to ~1e-11 relative on a 2000 x 2000 map); with float32, up to the rounding
    of the stored g (a cell is re-opened only when the stored value drops).

    Work arrays, reused across calls: ``potential`` (float32 or float64, ns; POT_HIGH = not
    reached) and ``closed`` (uint8, ns) must be POT_HIGH / 0 except at the first
    ``ntouched`` cells listed in ``touched`` (int32, ns), which are reset here (or
    everything, when ``ntouched`` is large); on return ``touched`` lists the cells reached.
    Returns (reached, cells_expanded, ntouched).
    """
    ns = nx * ny
    if ntouched > ns // 8:
        for i in range(ns):
            potential[i] = POT_HIGH
            closed[i] = 0
    else:
        for i in range(ntouched):
            potential[touched[i]] = POT_HIGH
            closed[touched[i]] = 0
    use_h = goal >= 0
    gxc = goal % nx if use_h else 0
    gyc = goal // nx if use_h else 0
    hm = np.float64(hmin) if use_h else 0.0
    sq2 = math.sqrt(2.0)
    k2 = sq2 - 1.0 if diagonal else 1.0
    nb_buckets = 1024
    while nb_buckets < 2 * (lethal * sq2 + hmin * sq2 + 2):
        nb_buckets *= 2
    mask = nb_buckets - 1
    head = np.full(nb_buckets, -1, np.int32)
    cap = 1 << 16
    e_idx = np.empty(cap, np.int32)
    e_next = np.empty(cap, np.int32)
    potential[start] = 0.0
    touched[0] = start
    nt = 1
    e_idx[0] = start
    e_next[0] = -1
    m = 1
    cur = int(hm * _octile(abs(gxc - start % nx), abs(gyc - start // nx), k2))
    head[cur & mask] = 0
    count = 1
    expanded = 0
    free = -1
    reached = False
    inv_nx = 1.0 / nx
    while count > 0:
        while head[cur & mask] < 0:
            cur += 1
        if reached and potential[goal] <= cur:
            break  # every open cell has f >= cur >= g(goal)
        stamp = np.uint8(0x80 | (cur & 0x7F))
        e = head[cur & mask]
        head[cur & mask] = e_next[e]
        count -= 1
        n = e_idx[e]
        e_next[e] = free  # recycle the entry: the open list stays small and cache-hot
        free = e
        if closed[n] != 0:
            continue  # a duplicate entry of a closed cell
        closed[n] = stamp
        expanded += 1
        if n == goal:
            reached = True
            continue
        if m + 8 > cap:
            cap *= 2
            n1 = np.empty(cap, np.int32)
            n2 = np.empty(cap, np.int32)
            n1[:m] = e_idx[:m]
            n2[:m] = e_next[:m]
            e_idx = n1
            e_next = n2
        gn = np.float64(potential[n])
        y = int((n + 0.5) * inv_nx)
        x = n - y * nx
        if x == 0 or y == 0 or x == nx - 1 or y == ny - 1:
            continue  # only a border start gets here; its neighbours may wrap
        dx = gxc - x
        dy = gyc - y
        ce = np.float64(lut[data[n + 1]])  # the straight neighbours' step costs, also the
        cw = np.float64(lut[data[n - 1]])  # side cells of the diagonal steps
        cn = np.float64(lut[data[n + nx]])
        cs = np.float64(lut[data[n - nx]])
        # the eight neighbours written out, on purpose: constant offsets, no inner loop (2x
        # faster than a loop over offset arrays); a helper called per neighbour was 12-15x
        # slower, inlined or not (same-process A/B on the bench map: numba refcounts its
        # array arguments at every call), and a tuple of offsets is no compile-time unroll.
        # A gain that leaves an open cell's bucket unchanged adds no entry: its queued
        # entry is in that bucket already (entries carry no g; a pop reads the potential).
        # east
        nb = n + 1
        s = closed[nb]
        if s == 0 or s == stamp:
            c = ce
            if c < lethal:
                g = gn + c
                p = potential[nb]
                if g < p:
                    potential[nb] = g
                    if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                        if p == POT_HIGH:
                            touched[nt] = nb
                            nt += 1
                        closed[nb] = 0
                        hh = hm * _octile(abs(dx - 1), abs(dy), k2)
                        b = int(g + hh)
                        if b < cur:
                            b = cur
                        if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                            if free >= 0:
                                slot = free
                                free = e_next[free]
                            else:
                                slot = m
                                m += 1
                            e_idx[slot] = nb
                            e_next[slot] = head[b & mask]
                            head[b & mask] = slot
                            count += 1
        # west
        nb = n - 1
        s = closed[nb]
        if s == 0 or s == stamp:
            c = cw
            if c < lethal:
                g = gn + c
                p = potential[nb]
                if g < p:
                    potential[nb] = g
                    if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                        if p == POT_HIGH:
                            touched[nt] = nb
                            nt += 1
                        closed[nb] = 0
                        hh = hm * _octile(abs(dx + 1), abs(dy), k2)
                        b = int(g + hh)
                        if b < cur:
                            b = cur
                        if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                            if free >= 0:
                                slot = free
                                free = e_next[free]
                            else:
                                slot = m
                                m += 1
                            e_idx[slot] = nb
                            e_next[slot] = head[b & mask]
                            head[b & mask] = slot
                            count += 1
        # north (+y)
        nb = n + nx
        s = closed[nb]
        if s == 0 or s == stamp:
            c = cn
            if c < lethal:
                g = gn + c
                p = potential[nb]
                if g < p:
                    potential[nb] = g
                    if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                        if p == POT_HIGH:
                            touched[nt] = nb
                            nt += 1
                        closed[nb] = 0
                        hh = hm * _octile(abs(dx), abs(dy - 1), k2)
                        b = int(g + hh)
                        if b < cur:
                            b = cur
                        if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                            if free >= 0:
                                slot = free
                                free = e_next[free]
                            else:
                                slot = m
                                m += 1
                            e_idx[slot] = nb
                            e_next[slot] = head[b & mask]
                            head[b & mask] = slot
                            count += 1
        # south
        nb = n - nx
        s = closed[nb]
        if s == 0 or s == stamp:
            c = cs
            if c < lethal:
                g = gn + c
                p = potential[nb]
                if g < p:
                    potential[nb] = g
                    if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                        if p == POT_HIGH:
                            touched[nt] = nb
                            nt += 1
                        closed[nb] = 0
                        hh = hm * _octile(abs(dx), abs(dy + 1), k2)
                        b = int(g + hh)
                        if b < cur:
                            b = cur
                        if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                            if free >= 0:
                                slot = free
                                free = e_next[free]
                            else:
                                slot = m
                                m += 1
                            e_idx[slot] = nb
                            e_next[slot] = head[b & mask]
                            head[b & mask] = slot
                            count += 1
        if not diagonal:
            continue
        pe = ce < lethal  # no corner cutting: both side cells of a diagonal step passable
        pw = cw < lethal
        pn = cn < lethal
        ps = cs < lethal
        if pe and pn:
            # north-east
            nb = n + nx + 1
            s = closed[nb]
            if s == 0 or s == stamp:
                c = np.float64(lut[data[nb]])
                if c < lethal:
                    g = gn + sq2 * c
                    p = potential[nb]
                    if g < p:
                        potential[nb] = g
                        if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                            if p == POT_HIGH:
                                touched[nt] = nb
                                nt += 1
                            closed[nb] = 0
                            hh = hm * _octile(abs(dx - 1), abs(dy - 1), k2)
                            b = int(g + hh)
                            if b < cur:
                                b = cur
                            if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                                if free >= 0:
                                    slot = free
                                    free = e_next[free]
                                else:
                                    slot = m
                                    m += 1
                                e_idx[slot] = nb
                                e_next[slot] = head[b & mask]
                                head[b & mask] = slot
                                count += 1
        if pw and pn:
            # north-west
            nb = n + nx - 1
            s = closed[nb]
            if s == 0 or s == stamp:
                c = np.float64(lut[data[nb]])
                if c < lethal:
                    g = gn + sq2 * c
                    p = potential[nb]
                    if g < p:
                        potential[nb] = g
                        if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                            if p == POT_HIGH:
                                touched[nt] = nb
                                nt += 1
                            closed[nb] = 0
                            hh = hm * _octile(abs(dx + 1), abs(dy - 1), k2)
                            b = int(g + hh)
                            if b < cur:
                                b = cur
                            if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                                if free >= 0:
                                    slot = free
                                    free = e_next[free]
                                else:
                                    slot = m
                                    m += 1
                                e_idx[slot] = nb
                                e_next[slot] = head[b & mask]
                                head[b & mask] = slot
                                count += 1
        if pe and ps:
            # south-east
            nb = n - nx + 1
            s = closed[nb]
            if s == 0 or s == stamp:
                c = np.float64(lut[data[nb]])
                if c < lethal:
                    g = gn + sq2 * c
                    p = potential[nb]
                    if g < p:
                        potential[nb] = g
                        if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                            if p == POT_HIGH:
                                touched[nt] = nb
                                nt += 1
                            closed[nb] = 0
                            hh = hm * _octile(abs(dx - 1), abs(dy + 1), k2)
                            b = int(g + hh)
                            if b < cur:
                                b = cur
                            if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                                if free >= 0:
                                    slot = free
                                    free = e_next[free]
                                else:
                                    slot = m
                                    m += 1
                                e_idx[slot] = nb
                                e_next[slot] = head[b & mask]
                                head[b & mask] = slot
                                count += 1
        if pw and ps:
            # south-west
            nb = n - nx - 1
            s = closed[nb]
            if s == 0 or s == stamp:
                c = np.float64(lut[data[nb]])
                if c < lethal:
                    g = gn + sq2 * c
                    p = potential[nb]
                    if g < p:
                        potential[nb] = g
                        if s == 0 or potential[nb] < p:  # re-open on a gain as stored
                            if p == POT_HIGH:
                                touched[nt] = nb
                                nt += 1
                            closed[nb] = 0
                            hh = hm * _octile(abs(dx + 1), abs(dy + 1), k2)
                            b = int(g + hh)
                            if b < cur:
                                b = cur
                            if s != 0 or p == POT_HIGH or b != int(np.float64(p) + hh):
                                if free >= 0:
                                    slot = free
                                    free = e_next[free]
                                else:
                                    slot = m
                                    m += 1
                                e_idx[slot] = nb
                                e_next[slot] = head[b & mask]
                                head[b & mask] = slot
                                count += 1
    return reached, expanded, nt


@njit(cache=True, nogil=True, boundscheck=False)
def grid_path(potential, nx, ny, start, goal):
    """GridPath::getPath: from the goal, step to the lowest of the 8 neighbours until the
    start.  Returns cell indices goal -> start (empty on failure)."""
    ns = nx * ny
    cap = 1024
    out = np.empty(cap, np.int64)
    out[0] = goal
    m = 1
    cur = goal
    c = 0
    while cur != start:
        x = cur % nx
        y = cur // nx
        best = POT_HIGH
        bn = -1
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx == 0 and dy == 0:
                    continue
                xx = x + dx
                yy = y + dy
                if xx < 0 or yy < 0 or xx >= nx or yy >= ny:
                    continue
                k = xx + nx * yy
                if potential[k] < best:
                    best = potential[k]
                    bn = k
        if bn < 0 or best >= potential[cur]:
            return out[:0]
        cur = bn
        if m == cap:
            cap *= 2
            o2 = np.empty(cap, np.int64)
            o2[:m] = out[:m]
            out = o2
        out[m] = cur
        m += 1
        c += 1
        if c > 4 * ns:
            return out[:0]
    return out[:m]


@njit(cache=True, nogil=True, inline="always")
def _grad_cell(potential, n, nx, ns, lethal, g):
    """GradientPath::gradCell (uncached): normalised gradient at cell n into g[0], g[1]."""
    g[0] = 0.0
    g[1] = 0.0
    if n < nx or n > ns - nx - 1:
        return
    cv = potential[n]
    dx = 0.0
    dy = 0.0
    if cv >= POT_HIGH:
        if potential[n - 1] < POT_HIGH:
            dx = -lethal
        elif potential[n + 1] < POT_HIGH:
            dx = lethal
        if potential[n - nx] < POT_HIGH:
            dy = -lethal
        elif potential[n + nx] < POT_HIGH:
            dy = lethal
    else:
        if potential[n - 1] < POT_HIGH:
            dx += potential[n - 1] - cv
        if potential[n + 1] < POT_HIGH:
            dx += cv - potential[n + 1]
        if potential[n - nx] < POT_HIGH:
            dy += potential[n - nx] - cv
        if potential[n + nx] < POT_HIGH:
            dy += cv - potential[n + nx]
    norm = math.hypot(dx, dy)
    if norm > 0:
        g[0] = dx / norm
        g[1] = dy / norm


@njit(cache=True, nogil=True, boundscheck=False)
def gradient_path(potential, nx, ny, start_x, start_y, goal_x, goal_y, lethal, step):
    """GradientPath::getPath: descend the interpolated potential gradient from the goal
    (continuous cell coordinates, cell centres at integers) to within half a cell of the
    start.  Returns (points (M, 2) goal -> start, ok)."""
    ns = nx * ny
    cap = 1024
    out = np.empty((cap, 2), np.float64)
    m = 0
    fx = math.floor(goal_x)
    fy = math.floor(goal_y)
    stc = int(fx) + nx * int(fy)
    dx = goal_x - fx
    dy = goal_y - fy
    g00 = np.zeros(2)
    g10 = np.zeros(2)
    g01 = np.zeros(2)
    g11 = np.zeros(2)
    c = 0
    while c < ns * 4:
        c += 1
        px = stc % nx + dx
        py = stc // nx + dy
        # never record a point in a cell without potential (blocked): snap to the cell
        # centre instead (global_planner can clip such corners; depthnav does not)
        cx = int(math.floor(px + 0.5))
        cy = int(math.floor(py + 0.5))
        if cx < 0 or cy < 0 or cx >= nx or cy >= ny or potential[cx + nx * cy] >= POT_HIGH:
            dx = 0.0
            dy = 0.0
            px = stc % nx
            py = stc // nx
        if abs(px - start_x) < 0.5 and abs(py - start_y) < 0.5:
            if m == cap:
                cap *= 2
                o2 = np.empty((cap, 2), np.float64)
                o2[:m] = out[:m]
                out = o2
            out[m, 0] = start_x
            out[m, 1] = start_y
            m += 1
            return out[:m], True
        if stc < nx or stc > ns - nx - 1:
            return out[:m], False
        if m == cap:
            cap *= 2
            o2 = np.empty((cap, 2), np.float64)
            o2[:m] = out[:m]
            out = o2
        out[m, 0] = px
        out[m, 1] = py
        m += 1
        osc = m > 2 and out[m - 1, 0] == out[m - 3, 0] and out[m - 1, 1] == out[m - 3, 1]
        stcnx = stc + nx
        stcpx = stc - nx
        if (potential[stc] >= POT_HIGH or potential[stc + 1] >= POT_HIGH
                or potential[stc - 1] >= POT_HIGH or potential[stcnx] >= POT_HIGH
                or potential[stcnx + 1] >= POT_HIGH or potential[stcnx - 1] >= POT_HIGH
                or potential[stcpx] >= POT_HIGH or potential[stcpx + 1] >= POT_HIGH
                or potential[stcpx - 1] >= POT_HIGH or osc):
            # follow the grid: lowest of the eight neighbours
            minc = stc
            minp = potential[stc]
            for st in (stcpx - 1, stcpx, stcpx + 1, stc - 1, stc + 1, stcnx - 1, stcnx,
                       stcnx + 1):
                if potential[st] < minp:
                    minp = potential[st]
                    minc = st
            stc = minc
            dx = 0.0
            dy = 0.0
            if potential[stc] >= POT_HIGH:
                return out[:m], False
        else:
            _grad_cell(potential, stc, nx, ns, lethal, g00)
            _grad_cell(potential, stc + 1, nx, ns, lethal, g10)
            _grad_cell(potential, stcnx, nx, ns, lethal, g01)
            _grad_cell(potential, stcnx + 1, nx, ns, lethal, g11)
            x1 = (1.0 - dx) * g00[0] + dx * g10[0]
            x2 = (1.0 - dx) * g01[0] + dx * g11[0]
            x = (1.0 - dy) * x1 + dy * x2
            y1 = (1.0 - dx) * g00[1] + dx * g10[1]
            y2 = (1.0 - dx) * g01[1] + dx * g11[1]
            y = (1.0 - dy) * y1 + dy * y2
            if x == 0.0 and y == 0.0:
                return out[:m], False
            ss = step / math.hypot(x, y)
            dx += x * ss
            dy += y * ss
            if dx > 1.0:
                stc += 1
                dx -= 1.0
            if dx < -1.0:
                stc -= 1
                dx += 1.0
            if dy > 1.0:
                stc += nx
                dy -= 1.0
            if dy < -1.0:
                stc -= nx
                dy += 1.0
    return out[:m], False
