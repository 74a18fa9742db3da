"""Side view of a camera mount: camera, field-of-view wedge, floor dead zone, minimum range."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from depthnav.geometry import placement as pl
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.viz.figures import save_figure

__all__ = ["save_side_view"]


def save_side_view(
    path: str | Path,
    camera: CameraModel,
    mount: SensorMount,
    min_depth_m: float = 0.5,
    max_depth_m: float = 4.0,
) -> None:
    """Write a PNG side view (x forward, z up, metres), atomically, to ``path``.

    The ``camera``'s vertical field of view at the ``mount`` (height, tilt), its rays cut at
    the floor or at ``max_depth_m`` (m), the floor dead zone, and the minimum range
    ``min_depth_m`` (m) as an arc.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    up, down = pl.fov_edges_rad(camera)
    h, a = mount.height_m, mount.tilt_rad
    fig, ax = plt.subplots(figsize=(7, 3.6))
    reach = min(max_depth_m, 5.0)
    ax.axhline(0, color="k", lw=1)
    angles = np.linspace(-a - down, -a + up, 50)  # elevation of rays
    pts = [(0.0, h)]
    for e in angles:
        # each ray ends on the floor or at the maximum depth
        t = max_depth_m
        if math.sin(e) < 0:
            t = min(t, h / -math.sin(e))
        pts.append((t * math.cos(e), h + t * math.sin(e)))
    xs, zs = zip(*pts, strict=True)
    ax.fill(xs, zs, color="tab:blue", alpha=0.15, label="field of view")
    for e in (-a - down, -a + up):
        t = max_depth_m if math.sin(e) >= 0 else min(max_depth_m, h / -math.sin(e))
        ax.plot([0, t * math.cos(e)], [h, h + t * math.sin(e)], color="tab:blue", lw=1)
    dz = pl.dead_zone_exact_m(camera, mount)
    if math.isfinite(dz):
        ax.plot([0, dz], [0, 0], color="tab:red", lw=4, label=f"floor dead zone {dz:.2f} m")
    th = np.linspace(-a - down, -a + up, 30)
    ax.plot(min_depth_m * np.cos(th), h + min_depth_m * np.sin(th), color="tab:orange",
            ls="--", label=f"minimum range {min_depth_m:.1f} m")
    ax.plot([0], [h], marker="s", color="k", ms=7)
    ax.annotate(f"h = {h:.2f} m, tilt {math.degrees(a):.1f} deg", (0, h), xytext=(5, 8),
                textcoords="offset points")
    ax.set_xlim(-0.2, reach)
    ax.set_ylim(-0.1, max(h + 0.6, 1.0))
    ax.set_aspect("equal")
    ax.set_xlabel("forward [m]")
    ax.set_ylabel("height [m]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper right", fontsize=8)
    save_figure(fig, path, tight=True, fmt="png", close=True)
