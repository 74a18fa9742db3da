"""Compiled AMCL sensor-model kernels (private; references in
:mod:`depthnav.localization.amcl_models`).

``poses_g`` are laser poses ``(N, 3)`` in the grid frame (metres from cell (0, 0)'s corner),
``bx`` / ``by`` the selected beams' end points ``(B,)`` in the laser frame (m); the end point
in the grid is ``(x + c bx - s by, y + s bx + c by)`` with ``c, s`` the laser heading's
cosine and sine (no trigonometry per beam), its cell ``floor(. * inv_res)``.
``pz_grid[iy, ix]`` holds the
likelihood-field value ``z_hit exp(-d^2 / 2 sigma^2) + z_rand / range_max`` of each cell and
``pz_out`` the value outside the map.  Results are written into ``out`` (N,).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "beam_kernel",
    "bin_clusters_dense_kernel",
    "bin_clusters_kernel",
    "cluster_estimate_kernel",
    "diff_motion_kernel",
    "cluster_estimate_poses_kernel",
    "diff_motion_fast_kernel",
    "kld_resample_kernel",
    "kld_stop_kernel",
    "lf_particles_kernel",
    "lf_kernel",
    "lf_prob_beamskip_kernel",
    "omni_motion_kernel",
]


@njit(cache=True, inline="always")
def _lookup(pz_grid, x, y, inv_res, pz_out):
    fx = math.floor(x * inv_res)
    fy = math.floor(y * inv_res)
    h, w = pz_grid.shape
    if fx < 0 or fy < 0 or fx >= w or fy >= h:
        return pz_out
    return pz_grid[int(fy), int(fx)]


@njit(cache=True)
def lf_kernel(poses_g, bx, by, pz_grid, inv_res, pz_out, log_mode, out):
    """``log_mode`` False: ``1 + sum pz^3`` (likelihood_field); True: ``exp(sum log pz)``
    (likelihood_field_prob without beam skipping)."""
    n = poses_g.shape[0]
    b = bx.shape[0]
    for i in range(n):
        x, y, th = poses_g[i, 0], poses_g[i, 1], poses_g[i, 2]
        c, s = math.cos(th), math.sin(th)
        acc = 0.0
        for j in range(b):
            pz = _lookup(pz_grid, x + c * bx[j] - s * by[j], y + s * bx[j] + c * by[j],
                         inv_res, pz_out)
            if log_mode:
                acc += math.log(pz)
            else:
                acc += pz * pz * pz
        out[i] = math.exp(acc) if log_mode else 1.0 + acc


@njit(cache=True)
def lf_prob_beamskip_kernel(poses_g, bx, by, pz_grid, dist_grid, inv_res, pz_out,
                            dist_out, skip_distance, skip_threshold, skip_error_threshold,
                            out):
    """likelihood_field_prob with amcl's beam skipping (two passes)."""
    n = poses_g.shape[0]
    b = bx.shape[0]
    pz = np.empty((n, b))
    count = np.zeros(b)
    for i in range(n):
        x, y, th = poses_g[i, 0], poses_g[i, 1], poses_g[i, 2]
        c, s = math.cos(th), math.sin(th)
        for j in range(b):
            ex = x + c * bx[j] - s * by[j]
            ey = y + s * bx[j] + c * by[j]
            pz[i, j] = _lookup(pz_grid, ex, ey, inv_res, pz_out)
            if _lookup(dist_grid, ex, ey, inv_res, dist_out) < skip_distance:
                count[j] += 1.0
    use = np.empty(b, dtype=np.bool_)
    skipped = 0
    for j in range(b):
        use[j] = count[j] / n > skip_threshold
        if not use[j]:
            skipped += 1
    if b > 0 and skipped / b > skip_error_threshold:
        use[:] = True
    for i in range(n):
        acc = 0.0
        for j in range(b):
            if use[j]:
                acc += math.log(pz[i, j])
        out[i] = math.exp(acc)


@njit(cache=True)
def beam_kernel(poses_g, ranges, angles, occ, res, range_max, z_hit, z_short, z_max, z_rand,
                sigma_hit, lambda_short, out):
    """amcl's beam model with ray casting every half cell (as the NumPy reference)."""
    n = poses_g.shape[0]
    b = ranges.shape[0]
    h, w = occ.shape
    step = res / 2
    k_max = int(math.floor(range_max / step))
    denom = 2 * sigma_hit * sigma_hit
    for i in range(n):
        x, y, th = poses_g[i, 0], poses_g[i, 1], poses_g[i, 2]
        acc = 0.0
        for j in range(b):
            a = th + angles[j]
            c, s = math.cos(a), math.sin(a)
            mr = range_max
            for k in range(1, k_max + 1):
                t = k * step
                fx = math.floor((x + t * c) / res)
                fy = math.floor((y + t * s) / res)
                if fx < 0 or fy < 0 or fx >= w or fy >= h or occ[int(fy), int(fx)] == 1:
                    mr = t
                    break
            obs = ranges[j]
            z = obs - mr
            pz = z_hit * math.exp(-(z * z) / denom)
            if z < 0:
                pz += z_short * lambda_short * math.exp(-lambda_short * obs)
            if obs >= range_max:
                pz += z_max
            else:
                pz += z_rand / range_max
            acc += pz * pz * pz
        out[i] = 1.0 + acc


@njit(cache=True)
def diff_motion_kernel(p, rot1, trans, rot2, sd1, sdt, sd2, g):
    """Odometry motion of particles ``p`` (N, 3) in place: per particle the sampled
    ``rot1 - sd1 g0``, ``trans - sdt g1``, ``rot2 - sd2 g2`` (angles wrapped as amcl's
    ``angle_diff``)."""
    for i in range(p.shape[0]):
        a = rot1 - sd1 * g[0, i]
        r1 = math.atan2(math.sin(a), math.cos(a))
        tr = trans - sdt * g[1, i]
        b = rot2 - sd2 * g[2, i]
        r2 = math.atan2(math.sin(b), math.cos(b))
        th = p[i, 2]
        p[i, 0] += tr * math.cos(th + r1)
        p[i, 1] += tr * math.sin(th + r1)
        t = th + r1 + r2
        p[i, 2] = math.atan2(math.sin(t), math.cos(t))


@njit(cache=True)
def omni_motion_kernel(p, bearing0, trans, rot, sdt, sdr, sds, g):
    """Omnidirectional motion in place (bearing = ``bearing0 + yaw`` per particle)."""
    for i in range(p.shape[0]):
        b = bearing0 + p[i, 2]
        cb, sb = math.cos(b), math.sin(b)
        t_hat = trans + sdt * g[0, i]
        r_hat = rot + sdr * g[1, i]
        s_hat = sds * g[2, i]
        p[i, 0] += t_hat * cb + s_hat * sb
        p[i, 1] += t_hat * sb - s_hat * cb
        t = p[i, 2] + r_hat
        p[i, 2] = math.atan2(math.sin(t), math.cos(t))


@njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True, nogil=True, inline="always")
def _merge_neighbour_bins(grid, bx, by, bz, nb, nx, ny, n_yaw):
    """Union-find over the occupied histogram bins: bins ``j`` (at ``bx, by, bz``) that touch
    (26-neighbourhood, yaw wrapping) share a root; returns the parent array."""
    parent = np.arange(nb)
    for j in range(nb):
        for dx in range(-1, 2):
            ax = bx[j] + dx
            if ax < 0 or ax >= nx:
                continue
            for dy in range(-1, 2):
                ay = by[j] + dy
                if ay < 0 or ay >= ny:
                    continue
                for dz in range(-1, 2):
                    m = grid[ax, ay, (bz[j] + dz) % n_yaw]
                    if m >= 0 and m != j:
                        ri, rj = _find(parent, j), _find(parent, m)
                        if ri != rj:
                            parent[max(ri, rj)] = min(ri, rj)
    return parent


@njit(cache=True)
def _compact_labels(parent, k, out):
    """Cluster labels 0..n-1 of the union-find forest ``parent`` into ``out``; returns n."""
    n = 0
    lab = np.full(k, -1)
    for i in range(k):
        r = _find(parent, i)
        if lab[r] < 0:
            lab[r] = n
            n += 1
        out[i] = lab[r]
    return n


@njit(cache=True)
def bin_clusters_kernel(keys, n_yaw, out):
    """Connected components (26-neighbourhood, the yaw axis periodic with ``n_yaw`` bins
    numbered ``-n_yaw / 2 .. n_yaw / 2 - 1``) of the distinct bins ``keys`` (K, 3) int64,
    sorted lexicographically; labels 0.. (order of first bin) into ``out``; returns the
    count."""
    k = keys.shape[0]
    parent = np.arange(k)
    for i in range(k):
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                for dz in range(-1, 2):
                    if dx == 0 and dy == 0 and dz == 0:
                        continue
                    a, b, c = keys[i, 0] + dx, keys[i, 1] + dy, keys[i, 2] + dz
                    if c >= n_yaw // 2:
                        c -= n_yaw
                    elif c < -(n_yaw // 2):
                        c += n_yaw
                    lo, hi = 0, k
                    while lo < hi:  # binary search for (a, b, c)
                        mid = (lo + hi) // 2
                        m0, m1, m2 = keys[mid, 0], keys[mid, 1], keys[mid, 2]
                        if m0 < a or (m0 == a and (m1 < b or (m1 == b and m2 < c))):
                            lo = mid + 1
                        else:
                            hi = mid
                    if lo < k and keys[lo, 0] == a and keys[lo, 1] == b and keys[lo, 2] == c:
                        ri, rj = _find(parent, i), _find(parent, lo)
                        if ri != rj:
                            parent[max(ri, rj)] = min(ri, rj)
    return _compact_labels(parent, k, out)


@njit(cache=True)
def bin_clusters_dense_kernel(keys, lo_x, lo_y, nx, ny, n_yaw, out):
    """:func:`bin_clusters_kernel` with an index grid over the bins' bounding box
    (``nx`` x ``ny`` x ``n_yaw``) instead of binary searches; same labels."""
    k = keys.shape[0]
    grid = np.full((nx, ny, n_yaw), -1, dtype=np.int64)
    half = n_yaw // 2
    for i in range(k):
        grid[keys[i, 0] - lo_x, keys[i, 1] - lo_y, keys[i, 2] + half] = i
    parent = np.arange(k)
    for i in range(k):
        gx, gy, gz = keys[i, 0] - lo_x, keys[i, 1] - lo_y, keys[i, 2] + half
        for dx in range(-1, 2):
            ax = gx + dx
            if ax < 0 or ax >= nx:
                continue
            for dy in range(-1, 2):
                ay = gy + dy
                if ay < 0 or ay >= ny:
                    continue
                for dz in range(-1, 2):
                    az = (gz + dz) % n_yaw
                    j = grid[ax, ay, az]
                    if j >= 0 and j != i:
                        ri, rj = _find(parent, i), _find(parent, j)
                        if ri != rj:
                            parent[max(ri, rj)] = min(ri, rj)
    return _compact_labels(parent, k, out)


@njit(cache=True, nogil=True, inline="always")
def _kld_limit(k, pf_err, pf_z, nmin, nmax):
    """KLD-sampling's particle count for ``k`` occupied bins (see
    :func:`depthnav.localization.amcl.kld_limit`, the reference)."""
    if k <= 1:
        return nmax
    bb = 2.0 / (9.0 * (k - 1))
    x = 1.0 - bb + math.sqrt(bb) * pf_z
    lim = int(math.ceil((k - 1) / (2.0 * pf_err) * x * x * x))
    return min(max(lim, nmin), nmax)


@njit(cache=True)
def kld_stop_kernel(keys, lo_x, lo_y, nx, ny, n_yaw, pf_err, pf_z, nmin, nmax):
    """Number of particles KLD sampling keeps: the first count ``n`` with
    ``n > limit(k(n))``, ``k`` the distinct bins among the first ``n`` keys (else ``nmax``)."""
    occ = np.zeros((nx, ny, n_yaw), dtype=np.bool_)
    half = n_yaw // 2
    k = 0
    for i in range(keys.shape[0]):
        a, b, c = keys[i, 0] - lo_x, keys[i, 1] - lo_y, keys[i, 2] + half
        if not occ[a, b, c]:
            occ[a, b, c] = True
            k += 1
        if i + 1 > _kld_limit(k, pf_err, pf_z, nmin, nmax):
            return i + 1
    return keys.shape[0]


@njit(cache=True)
def cluster_estimate_kernel(poses, weights, keys, lo_x, lo_y, nx, ny, n_yaw, out):
    """The heaviest 26-connected cluster of occupied bins (yaw periodic): its weighted mean
    and covariance terms into ``out`` = (x, y, cos, sin, cxx, cxy, cyy, total weight,
    particle count in it)."""
    n = poses.shape[0]
    half = n_yaw // 2
    grid = np.full((nx, ny, n_yaw), -1, dtype=np.int64)
    pbin = np.empty(n, dtype=np.int64)
    nb = 0
    bx = np.empty(n, dtype=np.int64)
    by = np.empty(n, dtype=np.int64)
    bz = np.empty(n, dtype=np.int64)
    for i in range(n):
        a, b, c = keys[i, 0] - lo_x, keys[i, 1] - lo_y, keys[i, 2] + half
        j = grid[a, b, c]
        if j < 0:
            j = nb
            grid[a, b, c] = j
            bx[j], by[j], bz[j] = a, b, c
            nb += 1
        pbin[i] = j
    parent = _merge_neighbour_bins(grid, bx, by, bz, nb, nx, ny, n_yaw)
    cw = np.zeros(nb)
    root = np.empty(n, dtype=np.int64)
    for i in range(n):
        r = _find(parent, pbin[i])
        root[i] = r
        cw[r] += weights[i]
    best = 0
    for j in range(nb):
        if cw[j] > cw[best]:
            best = j
    tw, sx, sy, sc, ss, cnt = 0.0, 0.0, 0.0, 0.0, 0.0, 0
    for i in range(n):
        if root[i] == best:
            w = weights[i]
            tw += w
            sx += w * poses[i, 0]
            sy += w * poses[i, 1]
            sc += w * math.cos(poses[i, 2])
            ss += w * math.sin(poses[i, 2])
            cnt += 1
    uniform = tw <= 0.0
    if uniform:
        tw, sx, sy, sc, ss = 0.0, 0.0, 0.0, 0.0, 0.0
        for i in range(n):
            if root[i] == best:
                tw += 1.0
                sx += poses[i, 0]
                sy += poses[i, 1]
                sc += math.cos(poses[i, 2])
                ss += math.sin(poses[i, 2])
    mx, my = sx / tw, sy / tw
    cxx, cxy, cyy = 0.0, 0.0, 0.0
    for i in range(n):
        if root[i] == best:
            w = 1.0 if uniform else weights[i]
            dx, dy = poses[i, 0] - mx, poses[i, 1] - my
            cxx += w * dx * dx
            cxy += w * dx * dy
            cyy += w * dy * dy
    out[0], out[1], out[2], out[3] = mx, my, sc / tw, ss / tw
    out[4], out[5], out[6] = cxx / tw, cxy / tw, cyy / tw
    out[7], out[8] = tw, cnt


@njit(cache=True, inline="always")
def _wrap(a):
    """``a`` wrapped to ``[-pi, pi]`` without trigonometry (as ``atan2(sin a, cos a)``)."""
    while a > math.pi:
        a -= 2.0 * math.pi
    while a < -math.pi:
        a += 2.0 * math.pi
    return a


@njit(cache=True)
def diff_motion_fast_kernel(p, rot1, trans, rot2, sd1, sdt, sd2, g):
    """:func:`diff_motion_kernel` with two transcendental calls per particle: the sampled
    angles are wrapped once, at the end (equal up to rounding, held by the tests)."""
    for i in range(p.shape[0]):
        a = p[i, 2] + (rot1 - sd1 * g[0, i])
        tr = trans - sdt * g[1, i]
        p[i, 0] += tr * math.cos(a)
        p[i, 1] += tr * math.sin(a)
        p[i, 2] = _wrap(a + (rot2 - sd2 * g[2, i]))


@njit(cache=True, fastmath=True)
def lf_particles_kernel(particles, lx, ly, lth, ox, oy, oth, bx, by, pz_grid, inv_res,
                        pz_out, log_mode, out):
    """:func:`lf_kernel` on base_link particles ``(N, 3)`` in the map frame: the laser pose
    ``(lx, ly, lth)`` in base_link and the grid origin ``(ox, oy, oth)`` are applied per
    particle (no ``(N, 3)`` temporary; one sine / cosine pair per particle)."""
    n = particles.shape[0]
    b = bx.shape[0]
    co, so = math.cos(oth), math.sin(oth)
    cd, sd = math.cos(lth - oth), math.sin(lth - oth)
    h, w = pz_grid.shape
    for i in range(n):
        x, y, th = particles[i, 0], particles[i, 1], particles[i, 2]
        c0, s0 = math.cos(th), math.sin(th)
        dx = x + c0 * lx - s0 * ly - ox
        dy = y + s0 * lx + c0 * ly - oy
        gx = co * dx + so * dy
        gy = -so * dx + co * dy
        c = c0 * cd - s0 * sd  # cos(th + lth - oth)
        s = s0 * cd + c0 * sd
        acc = 0.0
        for j in range(b):
            fx = math.floor((gx + c * bx[j] - s * by[j]) * inv_res)
            fy = math.floor((gy + s * bx[j] + c * by[j]) * inv_res)
            if fx < 0 or fy < 0 or fx >= w or fy >= h:
                pz = pz_out
            else:
                pz = pz_grid[int(fy), int(fx)]
            if log_mode:
                acc += math.log(pz)
            else:
                acc += pz * pz * pz
        out[i] = math.exp(acc) if log_mode else 1.0 + acc


@njit(cache=True, inline="always")
def _yaw_bin(th, bin_th, n_yaw):
    half = n_yaw // 2
    return (int(math.floor(th / bin_th)) + half) % n_yaw  # 0 .. n_yaw - 1


@njit(cache=True)
def kld_resample_kernel(particles, cum, u_pick, w_diff, u_inj, free_xy, res, u_rand,
                        free_lo_x, free_lo_y, free_hi_x, free_hi_y, bin_xy, bin_th, n_yaw,
                        pf_err, pf_z, nmin, nmax, systematic, u_sys, max_cells, out):
    """KLD-sampling resampling (amcl's ``pf_update_resample``) in one pass.

    Draw ``i`` (i = 0 .. nmax-1) is a uniform free-space pose (free cell ``u_rand[i, 0]``,
    jitter ``u_rand[i, 1:3]`` within the cell, yaw ``u_rand[i, 3]``) when
    ``u_inj[i] < w_diff``, else particle ``searchsorted(cum, u_pick[i], 'right')`` (``cum``
    the normalised cumulative weights; the NumPy reference's rule).  Sampling stops at the
    first count ``n`` with ``n > limit(k(n))``, ``k`` the occupied histogram bins
    (``bin_xy`` m x ``bin_xy`` m x ``bin_th`` rad, yaw periodic).  With ``systematic`` the
    ``n`` outputs keep the drawn free-space poses in their slots and fill the other slots by
    systematic (low-variance) resampling of ``cum`` with offset ``u_sys`` in [0, 1)
    instead of the independent draws (same ``n``, less resampling noise).  Writes
    ``out[:n]`` and returns ``n``; returns -1 (nothing drawn) when the bins' bounding box
    (the particles' and, with ``w_diff > 0``, the free space's, given by ``free_lo/hi``)
    exceeds ``max_cells``."""
    m = particles.shape[0]
    lo_x = free_lo_x
    lo_y = free_lo_y
    hi_x = free_hi_x
    hi_y = free_hi_y
    for i in range(m):
        ax = int(math.floor(particles[i, 0] / bin_xy))
        ay = int(math.floor(particles[i, 1] / bin_xy))
        if ax < lo_x:
            lo_x = ax
        if ax > hi_x:
            hi_x = ax
        if ay < lo_y:
            lo_y = ay
        if ay > hi_y:
            hi_y = ay
    nx, ny = hi_x - lo_x + 1, hi_y - lo_y + 1
    if nx * ny * n_yaw > max_cells:
        return -1
    occ = np.zeros((nx, ny, n_yaw), dtype=np.bool_)
    is_rand = np.zeros(nmax, dtype=np.bool_)
    nf = free_xy.shape[0]
    k = 0
    n = nmax
    for i in range(nmax):
        if w_diff > 0.0 and u_inj[i] < w_diff:
            f = min(int(u_rand[i, 0] * nf), nf - 1)
            x = free_xy[f, 0] + (u_rand[i, 1] - 0.5) * res
            y = free_xy[f, 1] + (u_rand[i, 2] - 0.5) * res
            th = -math.pi + 2.0 * math.pi * u_rand[i, 3]
            is_rand[i] = True
        else:
            lo, hi = 0, m
            u = u_pick[i]
            while lo < hi:  # searchsorted(cum, u, side="right")
                mid = (lo + hi) // 2
                if cum[mid] <= u:
                    lo = mid + 1
                else:
                    hi = mid
            j = min(lo, m - 1)
            x, y, th = particles[j, 0], particles[j, 1], particles[j, 2]
        out[i, 0], out[i, 1], out[i, 2] = x, y, th
        a = int(math.floor(x / bin_xy)) - lo_x
        b = int(math.floor(y / bin_xy)) - lo_y
        a = min(max(a, 0), nx - 1)
        b = min(max(b, 0), ny - 1)
        c = _yaw_bin(th, bin_th, n_yaw)
        if not occ[a, b, c]:
            occ[a, b, c] = True
            k += 1
        if i + 1 > _kld_limit(k, pf_err, pf_z, nmin, nmax):
            n = i + 1
            break
    if systematic:
        slots = 0
        for i in range(n):
            if not is_rand[i]:
                slots += 1
        if slots > 0:
            step = 1.0 / slots
            u = u_sys * step
            j = 0
            for i in range(n):
                if is_rand[i]:
                    continue
                while j < m - 1 and cum[j] <= u:
                    j += 1
                out[i, 0], out[i, 1], out[i, 2] = particles[j, 0], particles[j, 1], \
                    particles[j, 2]
                u += step
    return n


@njit(cache=True)
def cluster_estimate_poses_kernel(poses, weights, bin_xy, bin_th, n_yaw, out):
    """:func:`cluster_estimate_kernel` computing the histogram bins itself and summing per
    bin (three passes over the particles); returns False (nothing written) when the bins'
    bounding box exceeds 8e6 cells."""
    n = poses.shape[0]
    kx = np.empty(n, dtype=np.int64)
    ky = np.empty(n, dtype=np.int64)
    kz = np.empty(n, dtype=np.int64)
    lo_x, lo_y = 1 << 60, 1 << 60
    hi_x, hi_y = -(1 << 60), -(1 << 60)
    for i in range(n):
        a = int(math.floor(poses[i, 0] / bin_xy))
        b = int(math.floor(poses[i, 1] / bin_xy))
        kx[i], ky[i], kz[i] = a, b, _yaw_bin(poses[i, 2], bin_th, n_yaw)
        lo_x, hi_x = min(lo_x, a), max(hi_x, a)
        lo_y, hi_y = min(lo_y, b), max(hi_y, b)
    nx, ny = hi_x - lo_x + 1, hi_y - lo_y + 1
    if nx * ny * n_yaw > 8_000_000:
        return False
    grid = np.full((nx, ny, n_yaw), -1, dtype=np.int32)
    pbin = np.empty(n, dtype=np.int32)
    bx = np.empty(n, dtype=np.int64)
    by = np.empty(n, dtype=np.int64)
    bz = np.empty(n, dtype=np.int64)
    acc = np.zeros((n, 5))  # per bin: w, w x, w y, w cos, w sin
    cos_t = np.empty(n)
    sin_t = np.empty(n)
    nb = 0
    for i in range(n):
        a, b, c = kx[i] - lo_x, ky[i] - lo_y, kz[i]
        j = grid[a, b, c]
        if j < 0:
            j = nb
            grid[a, b, c] = j
            bx[j], by[j], bz[j] = a, b, c
            nb += 1
        pbin[i] = j
        w = weights[i]
        ct, st = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        cos_t[i], sin_t[i] = ct, st
        acc[j, 0] += w
        acc[j, 1] += w * poses[i, 0]
        acc[j, 2] += w * poses[i, 1]
        acc[j, 3] += w * ct
        acc[j, 4] += w * st
    parent = _merge_neighbour_bins(grid, bx, by, bz, nb, nx, ny, n_yaw)
    root = np.empty(nb, dtype=np.int64)
    cw = np.zeros(nb)
    for j in range(nb):
        r = _find(parent, j)
        root[j] = r
        cw[r] += acc[j, 0]
    best = 0
    for j in range(nb):
        if cw[j] > cw[best]:
            best = j
    tw, sx, sy, sc, ss = 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(nb):
        if root[j] == best:
            tw += acc[j, 0]
            sx += acc[j, 1]
            sy += acc[j, 2]
            sc += acc[j, 3]
            ss += acc[j, 4]
    uniform = tw <= 0.0
    cnt = 0
    if uniform:
        tw, sx, sy, sc, ss = 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        if root[pbin[i]] == best:
            cnt += 1
            if uniform:
                tw += 1.0
                sx += poses[i, 0]
                sy += poses[i, 1]
                sc += cos_t[i]
                ss += sin_t[i]
    mx, my = sx / tw, sy / tw
    cxx, cxy, cyy = 0.0, 0.0, 0.0
    for i in range(n):
        if root[pbin[i]] == best:
            w = 1.0 if uniform else weights[i]
            dx, dy = poses[i, 0] - mx, poses[i, 1] - my
            cxx += w * dx * dx
            cxy += w * dx * dy
            cyy += w * dy * dy
    out[0], out[1], out[2], out[3] = mx, my, sc / tw, ss / tw
    out[4], out[5], out[6] = cxx / tw, cxy / tw, cyy / tw
    out[7], out[8] = tw, cnt
    return True
