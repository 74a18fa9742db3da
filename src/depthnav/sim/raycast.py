"""Vectorised ray casting against a :class:`~depthnav.sim.scene.Scene` (compiled kernels).

Frames: world frame x forward, y left, z up (metres).  Camera rays come from
:func:`depthnav.geometry.rays.floor_rays` (per metre of optical depth, in the camera's floor
frame) and are yawed into the world inside the kernel, so the ray parameter of a hit *is*
the pixel's optical-axis depth z.  Each primitive is only tested on the pixels of its
projected bounding rectangle (near-plane clipped), which keeps a 640 x 480 frame of a
40-primitive room to a few milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_rays
from depthnav.sim import _raycast_kernels as K
from depthnav.sim.scene import Scene

__all__ = ["FLOOR", "HOLE", "NONE", "Hits", "cast_rays", "kernel_holes", "kernel_prims",
           "render_hits"]

NONE, FLOOR, HOLE = K.NONE, K.FLOOR, K.HOLE


@dataclass(frozen=True)
class Hits:
    """Result of a ray cast.

    Attributes
    ----------
    t : ndarray, float64
        Ray parameter of the first hit (camera: optical depth z in metres; unit directions:
        distance in metres); ``inf`` where nothing was hit.
    part : ndarray, int32
        Index of the primitive hit (into ``scene.primitives``), -1 nothing, -2 floor,
        -3 the wall or bottom of a floor hole.
    cos_incidence : ndarray, float32
        |cos| of the angle between the ray and the surface normal (1 = head on).
    """

    t: np.ndarray
    part: np.ndarray
    cos_incidence: np.ndarray


def kernel_prims(scene: Scene) -> np.ndarray:
    """Scene primitives with cos/sin of yaw appended, (P, 11) float64 (kernel layout)."""
    a = scene.prim_array
    return np.ascontiguousarray(np.column_stack([a, np.cos(a[:, 7]), np.sin(a[:, 7])]))


def kernel_holes(scene: Scene) -> np.ndarray:
    """Scene holes with cos/sin of yaw appended, (K, 8) float64 (kernel layout)."""
    a = scene.hole_array
    return np.ascontiguousarray(np.column_stack([a, np.cos(a[:, 4]), np.sin(a[:, 4])]))


def cast_rays(scene: Scene, origin: np.ndarray | tuple[float, float, float], dirs: np.ndarray, *,
              prims: np.ndarray | None = None, holes: np.ndarray | None = None) -> Hits:
    """Cast rays from one world point.

    Parameters
    ----------
    scene : Scene
        The scene.
    origin : array (3,)
        Ray origin, world frame, metres.
    dirs : ndarray, shape (N, 3) or (H, W, 3)
        Directions in the world frame; ``t`` is in units of their length.
    prims, holes : ndarray, optional
        Precomputed :func:`kernel_prims` / :func:`kernel_holes` (saves ~20 us per call).
    """
    d = np.asarray(dirs, dtype=np.float64)
    shape = d.shape[:-1]
    rays = np.ascontiguousarray(d.reshape(1, -1, 3))
    p = kernel_prims(scene) if prims is None else prims
    h = kernel_holes(scene) if holes is None else holes
    n = rays.shape[1]
    rects = np.zeros((p.shape[0], 4), np.int64)
    rects[:, 1] = n - 1
    t = np.empty((1, n))
    part = np.empty((1, n), np.int32)
    cs = np.empty((1, n), np.float32)
    o = np.asarray(origin, dtype=np.float64)
    K.render_kernel(rays, float(o[0]), float(o[1]), float(o[2]), 1.0, 0.0, p, rects, h,
                    t, part, cs)
    return Hits(t.reshape(shape), part.reshape(shape), cs.reshape(shape))


def render_hits(scene: Scene, camera: CameraModel, mount: SensorMount, x_m: float = 0.0,
                y_m: float = 0.0, yaw_rad: float = 0.0, *, rays: np.ndarray | None = None,
                prims: np.ndarray | None = None, holes: np.ndarray | None = None) -> Hits:
    """Ray-cast a depth camera whose optical centre is at world ``(x_m, y_m, mount.height_m)``.

    ``yaw_rad`` is the heading of the camera's floor frame (the optical axis projected on the
    floor) in the world.  Returns :class:`Hits` of shape (H, W) with ``t`` = optical depth z.
    ``rays`` may pass a cached ``floor_rays(camera, mount)`` (C-contiguous float64), ``prims``
    / ``holes`` the precomputed kernel arrays of ``scene`` (see :func:`cast_rays`).
    """
    if rays is None:
        rays = np.ascontiguousarray(floor_rays(camera, mount), dtype=np.float64)
    p = kernel_prims(scene) if prims is None else prims
    h = kernel_holes(scene) if holes is None else holes
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    oz = mount.height_m
    rects = np.empty((p.shape[0], 4), np.int64)
    if camera.distortion is None:
        K.rects_kernel(p, float(x_m), float(y_m), oz, c, s,
                       np.ascontiguousarray(mount.rotation_floor_from_optical()),
                       camera.fx, camera.fy, camera.cx, camera.cy,
                       float(camera.width), float(camera.height), rects)
    else:  # pinhole bounds do not hold under distortion: test every pixel
        rects[:] = (0, camera.width - 1, 0, camera.height - 1)
    hh, ww = camera.shape
    t = np.empty((hh, ww))
    part = np.empty((hh, ww), np.int32)
    cs = np.empty((hh, ww), np.float32)
    K.render_kernel(rays, float(x_m), float(y_m), oz, c, s, p, rects, h, t, part, cs)
    return Hits(t, part, cs)
