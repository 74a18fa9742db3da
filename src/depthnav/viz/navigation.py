"""Pictures of simulated navigation runs (matplotlib, imported lazily).

:func:`plot_navigation` draws, top-down in the scene frame: the laser-plane map (grey), the
final global costmap (inflation in orange, lethal in dark red), the first and last global
plans (green), the driven ground-truth path (blue) with the footprint at the end, the true
outlines of every obstacle below the robot's height (black; parts above the laser plane
dashed red), the converted depth scans' returns (blue, as in the thesis' figures) and the
last laser scan (black dots), start, goal and collisions (red crosses).
:func:`plot_experiment` puts several runs' paths side by side (one panel per sensor set).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.nav.footprint import footprint_polygons
from depthnav.viz.figures import save_figure

__all__ = ["plot_experiment", "plot_navigation"]


def _draw(ax: Any, result: Any, *, costmap: bool = True, legend: bool = True,
          title: str | None = None) -> None:
    from matplotlib.patches import Polygon

    grid = result.static_map
    occ = grid.occupied_mask() if hasattr(grid, "occupied_mask") else None
    g = grid.geometry
    ext = (g.origin_x_m, g.origin_x_m + g.size_x_m, g.origin_y_m, g.origin_y_m + g.size_y_m)
    if occ is not None:
        ax.imshow(np.where(occ, 0.35, 1.0), cmap="gray", vmin=0, vmax=1, origin="lower",
                  extent=ext, interpolation="nearest")
    if costmap:
        cm = result.global_costmap
        c = cm.data.astype(float)
        rgba = np.zeros((*c.shape, 4))
        infl = (c > 0) & (c < 253)
        rgba[infl] = (1.0, 0.55, 0.0, 0.0)
        rgba[infl, 3] = 0.08 + 0.4 * c[infl] / 252.0
        rgba[(c >= 253) & (c < 255)] = (0.55, 0.0, 0.0, 0.75)
        ce = (cm.origin_x_m, cm.origin_x_m + cm.size_x * cm.resolution_m,
              cm.origin_y_m, cm.origin_y_m + cm.size_y * cm.resolution_m)
        ax.imshow(rgba, origin="lower", extent=ce, interpolation="nearest")
    band = (result.robot.ground_clearance_m, result.robot.height_m)
    tops_labelled = False
    for p in result.scene.primitives:
        if not (p.z_max_m > band[0] and p.z_min_m < band[1]):
            continue
        if hasattr(p, "corners_xy"):
            xy = p.corners_xy()
        else:
            a = np.linspace(0, 2 * np.pi, 25)
            xy = np.stack([p.cx_m + p.radius_m * np.cos(a), p.cy_m + p.radius_m * np.sin(a)], 1)
        above_laser = (result.robot.laser is not None
                       and p.z_min_m > result.robot.laser.z_m)
        if above_laser:
            ax.add_patch(Polygon(xy, closed=True, fill=False, ec="crimson", lw=1.2, ls="--",
                                 label=None if tops_labelled else "true outline above laser"))
            tops_labelled = True
        else:
            ax.add_patch(Polygon(xy, closed=True, fill=False, ec="black", lw=0.7))
    if result.depth_scans:
        dp = result.scan_points("scan2", every=2)
        ax.plot(dp[:, 0], dp[:, 1], ".", color="dodgerblue", ms=1.2, alpha=0.5,
                label="depth scan (all)")
    if result.laser_scans:
        lp = result.scan_points("scan")[-len(result.laser_scans[-1][1].ranges):]
        ax.plot(lp[:, 0], lp[:, 1], ".", color="black", ms=1.5, label="laser scan (last)")
    if result.plans:
        p0 = result.plans[0][1]
        ax.plot(p0[:, 0], p0[:, 1], color="limegreen", lw=1.0, ls=":", label="first plan")
        p1 = result.plans[-1][1]
        ax.plot(p1[:, 0], p1[:, 1], color="green", lw=1.5, label="last plan")
    tr = result.trajectory
    ax.plot(tr[:, 1], tr[:, 2], color="royalblue", lw=1.8, label="driven")

    fp = footprint_polygons(np.asarray(result.robot.footprint_array), tr[-1:, 1:4])[0]
    ax.add_patch(Polygon(fp, closed=True, fill=False, ec="royalblue", lw=1.0))
    ax.plot(*result.start[:2], "o", color="royalblue", ms=5)
    ax.plot(*result.goal[:2], "*", color="gold", mec="k", ms=12, label="goal")
    if result.collisions:
        c = np.array([pose for _, _, pose in result.collisions])
        ax.plot(c[:, 0], c[:, 1], "x", color="red", ms=9, mew=2, label="collision")
    ax.set_aspect("equal")
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    rep = result.report()
    ax.set_title(title or f"{rep['sensors']}: {rep['outcome']} ({rep['reason']})", fontsize=9)
    if legend:
        ax.legend(loc="lower left", fontsize=6, framealpha=0.8)


def plot_navigation(result: Any, path: str | Path | None = None, *, dpi: int = 90) -> Any:
    """The picture of one run ``result`` (a NavRunResult); saved (atomically) to ``path`` at
    ``dpi`` when given.  Returns the figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    _draw(ax, result)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, dpi, close=True)
    return fig


def plot_experiment(results: Sequence[Sequence[Any]], titles: Sequence[str],
                    path: str | Path | None = None, *, dpi: int = 80) -> Any:
    """Panels of runs: ``results[i]`` are the runs drawn in panel ``i`` (the first one with
    its costmap, the others' paths on top) under ``titles[i]``.  Saved (atomically) to
    ``path`` at ``dpi`` when given.  Returns the figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(results)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.4), squeeze=False)
    for ax, runs, title in zip(axes[0], results, titles, strict=True):
        if not runs:
            continue
        _draw(ax, runs[0], title=title)
        for r in runs[1:]:
            tr = r.trajectory
            ax.plot(tr[:, 1], tr[:, 2], color="royalblue", lw=0.8, alpha=0.6)
            if r.collisions:
                c = np.array([pose for _, _, pose in r.collisions])
                ax.plot(c[:1, 0], c[:1, 1], "x", color="red", ms=8, mew=2)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, dpi, close=True)
    return fig

