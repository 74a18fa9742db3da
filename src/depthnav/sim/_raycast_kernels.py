"""Compiled ray-casting kernels (private; see :mod:`depthnav.sim.raycast`).

Rays start at one origin ``(ox, oy, oz)`` (world frame) and are given in a frame yawed by
``yaw`` about z (``(cyaw, syaw)``): the world direction of ray ``(rx, ry, rz)`` is
``(cyaw rx - syaw ry, syaw rx + cyaw ry, rz)``.  The ray parameter ``t`` of a hit is in units
of the ray's length (for camera rays scaled to unit optical z, ``t`` is the depth z).

``prims`` rows: ``(type, cx, cy, z_min, z_max, hx, hy, yaw, r, cos_yaw, sin_yaw)``.
``holes`` rows: ``(cx, cy, hx, hy, yaw, depth, cos_yaw, sin_yaw)``.
Outputs: ``t`` (inf = no hit), ``part`` (primitive index, -1 none, -2 floor, -3 hole wall or
bottom), ``cos_inc`` (|cos| of the angle between the ray and the surface normal).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["FLOOR", "HOLE", "NONE", "collide_kernel", "noise_kernel", "rects_kernel",
           "render_kernel"]

NONE, FLOOR, HOLE = -1, -2, -3
_BIG = 1e300


@njit(cache=True, inline="always")
def _slab(o: float, d: float, lo: float, hi: float):
    """Entry/exit parameters of one slab; (1, 0) when the ray misses it."""
    if d != 0.0:
        inv = 1.0 / d
        t1 = (lo - o) * inv
        t2 = (hi - o) * inv
        if t1 > t2:
            return t2, t1
        return t1, t2
    if o < lo or o > hi:
        return 1.0, 0.0
    return -_BIG, _BIG


@njit(cache=True, inline="always")
def _box_entry(ox, oy, oz, dx, dy, dz, hx, hy, zmin, zmax):
    """First entry t (> 0) into an axis-aligned box centred at x=y=0; axis of the entry face."""
    ax0, ax1 = _slab(ox, dx, -hx, hx)
    ay0, ay1 = _slab(oy, dy, -hy, hy)
    az0, az1 = _slab(oz, dz, zmin, zmax)
    tmin = ax0
    axis = 0
    if ay0 > tmin:
        tmin = ay0
        axis = 1
    if az0 > tmin:
        tmin = az0
        axis = 2
    tmax = min(ax1, ay1, az1)
    if tmax < tmin or tmin <= 0.0:
        return np.inf, -1
    return tmin, axis


@njit(cache=True, inline="always")
def _box_exit(ox, oy, oz, dx, dy, dz, hx, hy, zmin, zmax):
    """Exit t of the ray from a box it is inside of (or passing through); axis of the face."""
    ax0, ax1 = _slab(ox, dx, -hx, hx)
    ay0, ay1 = _slab(oy, dy, -hy, hy)
    az0, az1 = _slab(oz, dz, zmin, zmax)
    tmax = ax1
    axis = 0
    if ay1 < tmax:
        tmax = ay1
        axis = 1
    if az1 < tmax:
        tmax = az1
        axis = 2
    return tmax, axis


@njit(cache=True, inline="always")
def _cyl_hit(ox, oy, oz, dx, dy, dz, r, zmin, zmax):
    """First hit t (> 0) of a vertical cylinder centred at x=y=0, and |cos| of incidence."""
    best = np.inf
    cs = 0.0
    a = dx * dx + dy * dy
    nrm = math.sqrt(a + dz * dz)
    if a > 0.0:
        b = ox * dx + oy * dy
        c = ox * ox + oy * oy - r * r
        disc = b * b - a * c
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / a
            if t > 0.0:
                z = oz + t * dz
                if zmin <= z <= zmax:
                    best = t
                    cs = abs((ox + t * dx) * dx + (oy + t * dy) * dy) / (r * nrm)
    if dz < 0.0 and oz > zmax:
        t = (zmax - oz) / dz
        if t < best:
            px = ox + t * dx
            py = oy + t * dy
            if px * px + py * py <= r * r:
                best = t
                cs = -dz / nrm
    elif dz > 0.0 and oz < zmin:
        t = (zmin - oz) / dz
        if t < best:
            px = ox + t * dx
            py = oy + t * dy
            if px * px + py * py <= r * r:
                best = t
                cs = dz / nrm
    return best, cs


@njit(cache=True, error_model="numpy")
def render_kernel(rays, ox, oy, oz, cyaw, syaw, prims, rects, holes, t_out, part_out, cos_out):
    """Z-buffer ray casting of rays (H, W, 3) against floor, holes and primitives."""
    h_img = rays.shape[0]
    w_img = rays.shape[1]
    n_holes = holes.shape[0]
    # floor and holes
    for v in range(h_img):
        for u in range(w_img):
            rx = rays[v, u, 0]
            ry = rays[v, u, 1]
            rz = rays[v, u, 2]
            t = np.inf
            idx = NONE
            cs = 0.0
            if rz < 0.0 and oz > 0.0:
                dx = cyaw * rx - syaw * ry
                dy = syaw * rx + cyaw * ry
                nrm = math.sqrt(rx * rx + ry * ry + rz * rz)
                t = -oz / rz
                idx = FLOOR
                cs = -rz / nrm
                px = ox + t * dx
                py = oy + t * dy
                for k in range(n_holes):
                    hc = holes[k, 6]
                    hs = holes[k, 7]
                    qx = px - holes[k, 0]
                    qy = py - holes[k, 1]
                    lx = hc * qx + hs * qy
                    ly = -hs * qx + hc * qy
                    if abs(lx) < holes[k, 2] and abs(ly) < holes[k, 3]:
                        sx = ox - holes[k, 0]
                        sy = oy - holes[k, 1]
                        lox = hc * sx + hs * sy
                        loy = -hs * sx + hc * sy
                        ldx = hc * dx + hs * dy
                        ldy = -hs * dx + hc * dy
                        te, axis = _box_exit(lox, loy, oz, ldx, ldy, rz, holes[k, 2],
                                             holes[k, 3], -holes[k, 5], 0.0)
                        t = te
                        idx = HOLE
                        if axis == 0:
                            cs = abs(ldx) / nrm
                        elif axis == 1:
                            cs = abs(ldy) / nrm
                        else:
                            cs = abs(rz) / nrm
                        break
            t_out[v, u] = t
            part_out[v, u] = idx
            cos_out[v, u] = cs
    # primitives, each over its image rectangle
    for p in range(prims.shape[0]):
        u0 = rects[p, 0]
        u1 = rects[p, 1]
        v0 = rects[p, 2]
        v1 = rects[p, 3]
        if u0 > u1 or v0 > v1:
            continue
        pcx = prims[p, 1]
        pcy = prims[p, 2]
        zmin = prims[p, 3] - oz
        zmax = prims[p, 4] - oz
        hx = prims[p, 5]
        hy = prims[p, 6]
        if prims[p, 0] == 0.0:
            cb = prims[p, 9]
            sb = prims[p, 10]
            # rotation from the ray frame into the box frame: yaw_cam - yaw_box
            c = cyaw * cb + syaw * sb
            s = syaw * cb - cyaw * sb
            qx = ox - pcx
            qy = oy - pcy
            lox = cb * qx + sb * qy
            loy = -sb * qx + cb * qy
            for v in range(v0, v1 + 1):
                for u in range(u0, u1 + 1):
                    rx = rays[v, u, 0]
                    ry = rays[v, u, 1]
                    rz = rays[v, u, 2]
                    ldx = c * rx - s * ry
                    ldy = s * rx + c * ry
                    t, axis = _box_entry(lox, loy, 0.0, ldx, ldy, rz, hx, hy, zmin, zmax)
                    if t < t_out[v, u]:
                        t_out[v, u] = t
                        part_out[v, u] = p
                        nrm = math.sqrt(rx * rx + ry * ry + rz * rz)
                        if axis == 0:
                            cos_out[v, u] = abs(ldx) / nrm
                        elif axis == 1:
                            cos_out[v, u] = abs(ldy) / nrm
                        else:
                            cos_out[v, u] = abs(rz) / nrm
        else:
            r = prims[p, 8]
            qx = ox - pcx
            qy = oy - pcy
            for v in range(v0, v1 + 1):
                for u in range(u0, u1 + 1):
                    rx = rays[v, u, 0]
                    ry = rays[v, u, 1]
                    rz = rays[v, u, 2]
                    dx = cyaw * rx - syaw * ry
                    dy = syaw * rx + cyaw * ry
                    t, cs = _cyl_hit(qx, qy, 0.0, dx, dy, rz, r, zmin, zmax)
                    if t < t_out[v, u]:
                        t_out[v, u] = t
                        part_out[v, u] = p
                        cos_out[v, u] = cs


@njit(cache=True, error_model="numpy")
def rects_kernel(prims, ox, oy, oz, cyaw, syaw, rot, fx, fy, cx, cy, width, height, rects):
    """Image rectangle (u0, u1, v0, v1) of every primitive's bounding cuboid, near-clipped.

    ``rot`` is the mount's floor-from-optical rotation (3, 3); empty rect: u0 > u1.
    """
    near = 1e-3
    px = np.empty(8)
    py = np.empty(8)
    pz = np.empty(8)
    for p in range(prims.shape[0]):
        hx = prims[p, 5]
        hy = prims[p, 6]
        if prims[p, 0] == 0.0:
            cb = prims[p, 9]
            sb = prims[p, 10]
        else:
            cb = 1.0
            sb = 0.0
        for i in range(8):
            lx = hx if (i & 1) else -hx
            ly = hy if (i & 2) else -hy
            wz = prims[p, 4] if (i & 4) else prims[p, 3]
            wx = prims[p, 1] + cb * lx - sb * ly - ox
            wy = prims[p, 2] + sb * lx + cb * ly - oy
            fxp = cyaw * wx + syaw * wy
            fyp = -syaw * wx + cyaw * wy
            fzp = wz - oz
            px[i] = rot[0, 0] * fxp + rot[1, 0] * fyp + rot[2, 0] * fzp
            py[i] = rot[0, 1] * fxp + rot[1, 1] * fyp + rot[2, 1] * fzp
            pz[i] = rot[0, 2] * fxp + rot[1, 2] * fyp + rot[2, 2] * fzp
        umin = np.inf
        umax = -np.inf
        vmin = np.inf
        vmax = -np.inf
        n = 0
        for i in range(8):
            if pz[i] >= near:
                n += 1
                uu = fx * px[i] / pz[i] + cx
                vv = fy * py[i] / pz[i] + cy
                umin = min(umin, uu)
                umax = max(umax, uu)
                vmin = min(vmin, vv)
                vmax = max(vmax, vv)
        if n < 8:
            # edges between corners differing in one bit, clipped at the near plane
            for i in range(8):
                for bit in (1, 2, 4):
                    j = i | bit
                    if j == i:
                        continue
                    zi = pz[i]
                    zj = pz[j]
                    if (zi >= near) != (zj >= near):
                        f = (near - zi) / (zj - zi)
                        qx = px[i] + f * (px[j] - px[i])
                        qy = py[i] + f * (py[j] - py[i])
                        uu = fx * qx / near + cx
                        vv = fy * qy / near + cy
                        umin = min(umin, uu)
                        umax = max(umax, uu)
                        vmin = min(vmin, vv)
                        vmax = max(vmax, vv)
                        n += 1
        if n == 0 or umax < -1.0 or vmax < -1.0 or umin > width or vmin > height:
            rects[p, 0] = 1
            rects[p, 1] = 0
            rects[p, 2] = 1
            rects[p, 3] = 0
            continue
        rects[p, 0] = int(max(0.0, math.floor(umin) - 1.0))
        rects[p, 1] = int(min(width - 1.0, math.ceil(umax) + 1.0))
        rects[p, 2] = int(max(0.0, math.floor(vmin) - 1.0))
        rects[p, 3] = int(min(height - 1.0, math.ceil(vmax) + 1.0))


@njit(cache=True, error_model="numpy")
def noise_kernel(z_in, cos_in, uni, gauss, p_lat, edge_m, edge_frac, edge_p, c0, c1, ax_a,
                 ax_b, ax_z0, quant_k, out):
    """Kinect noise on exact depths (see depth_camera.apply_noise); NaN = dropped.

    ``uni`` (4, H, W) uniform [0, 1) and ``gauss`` (H, W) standard normal draws;
    ``quant_k = fx * baseline / disparity_step`` (0: no quantisation).
    """
    h = z_in.shape[0]
    w = z_in.shape[1]
    for v in range(h):
        for u in range(w):
            vv = v
            uu = u
            if p_lat > 0.0:
                r = uni[0, v, u]
                if r < p_lat:
                    vv = max(v - 1, 0)
                elif r > 1.0 - p_lat:
                    vv = min(v + 1, h - 1)
                r = uni[1, v, u]
                if r < p_lat:
                    uu = max(u - 1, 0)
                elif r > 1.0 - p_lat:
                    uu = min(u + 1, w - 1)
            z = z_in[vv, uu]
            if not (z < np.inf):
                out[v, u] = np.nan
                continue
            if edge_p > 0.0:
                jump = 0.0
                if vv > 0:
                    zn = z_in[vv - 1, uu]
                    jump = max(jump, abs(z - zn) if zn < np.inf else z)
                if vv < h - 1:
                    zn = z_in[vv + 1, uu]
                    jump = max(jump, abs(z - zn) if zn < np.inf else z)
                if uu > 0:
                    zn = z_in[vv, uu - 1]
                    jump = max(jump, abs(z - zn) if zn < np.inf else z)
                if uu < w - 1:
                    zn = z_in[vv, uu + 1]
                    jump = max(jump, abs(z - zn) if zn < np.inf else z)
                if jump > max(edge_m, edge_frac * z) and uni[2, v, u] < edge_p:
                    out[v, u] = np.nan
                    continue
            c = cos_in[vv, uu]
            if c < c0:
                pg = 1.0 if c0 <= c1 else min(1.0, (c0 - c) / (c0 - c1))
                if uni[3, v, u] < pg:
                    out[v, u] = np.nan
                    continue
            sigma = ax_a + ax_b * (z - ax_z0) * (z - ax_z0)
            if quant_k > 0.0:
                q = z * z / quant_k
                s2 = sigma * sigma - q * q / 12.0
                sigma = math.sqrt(s2) if s2 > 0.0 else 0.0
            z = z + sigma * gauss[v, u]
            if quant_k > 0.0:
                steps = round(quant_k / z) if z > 0.0 else 0.0
                z = quant_k / steps if steps > 0.0 else np.nan
            out[v, u] = z


@njit(cache=True)
def collide_kernel(x, y, c, s, fp, prims, cands, reach, hits):
    """Mark ``hits[i]`` for candidate primitives overlapping the footprint polygon ``fp``
    (base frame, convex, (N, 2)) at pose (x, y, yaw) with c = cos(yaw), s = sin(yaw)."""
    n = fp.shape[0]
    wx = np.empty(n)
    wy = np.empty(n)
    for k in range(n):
        wx[k] = x + c * fp[k, 0] - s * fp[k, 1]
        wy[k] = y + s * fp[k, 0] + c * fp[k, 1]
    any_hit = False
    bx = np.empty(4)
    by = np.empty(4)
    for j in range(cands.shape[0]):
        p = cands[j]
        dx = prims[p, 1] - x
        dy = prims[p, 2] - y
        rr = prims[p, 8] + reach
        if dx * dx + dy * dy > rr * rr:
            continue
        if prims[p, 0] == 0.0:
            cb = prims[p, 9]
            sb = prims[p, 10]
            hx = prims[p, 5]
            hy = prims[p, 6]
            for k in range(4):
                lx = hx if (k == 0 or k == 3) else -hx
                ly = hy if k < 2 else -hy
                bx[k] = prims[p, 1] + cb * lx - sb * ly
                by[k] = prims[p, 2] + sb * lx + cb * ly
            sep = False
            # axes: normals of the footprint's edges, then of the box's two edge directions
            for k in range(n + 2):
                if k < n:
                    k2 = (k + 1) % n
                    axx = -(wy[k2] - wy[k])
                    axy = wx[k2] - wx[k]
                elif k == n:
                    axx, axy = cb, sb
                else:
                    axx, axy = -sb, cb
                amin = np.inf
                amax = -np.inf
                for q in range(n):
                    d = wx[q] * axx + wy[q] * axy
                    amin = min(amin, d)
                    amax = max(amax, d)
                bmin = np.inf
                bmax = -np.inf
                for q in range(4):
                    d = bx[q] * axx + by[q] * axy
                    bmin = min(bmin, d)
                    bmax = max(bmax, d)
                if amax < bmin or bmax < amin:
                    sep = True
                    break
            if not sep:
                hits[p] = True
                any_hit = True
        else:
            cx = prims[p, 1]
            cy = prims[p, 2]
            r = prims[p, 8]
            inside = True
            sign = 0.0
            best = np.inf
            for k in range(n):
                k2 = (k + 1) % n
                ex = wx[k2] - wx[k]
                ey = wy[k2] - wy[k]
                t = ((cx - wx[k]) * ex + (cy - wy[k]) * ey) / (ex * ex + ey * ey)
                t = min(1.0, max(0.0, t))
                qx = wx[k] + t * ex - cx
                qy = wy[k] + t * ey - cy
                best = min(best, qx * qx + qy * qy)
                cr = ex * (cy - wy[k]) - ey * (cx - wx[k])
                if sign == 0.0:
                    sign = 1.0 if cr >= 0 else -1.0
                elif cr * sign < 0:
                    inside = False
            if best <= r * r or inside:
                hits[p] = True
                any_hit = True
    return any_hit
