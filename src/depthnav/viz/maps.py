"""Pictures of maps, costmaps and plans (matplotlib, the ``viz`` extra, imported lazily).

Everything is drawn top-down in the world (map) frame, metres; a grid with an origin yaw
is drawn rotated about its origin.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from depthnav.viz import figures

__all__ = ["costmap_rgba", "occupancy_grey", "plot_costmap", "plot_map", "plot_path",
           "save_figure"]


def occupancy_grey(data: np.ndarray) -> np.ndarray:
    """Occupancy (int8, -1..100) -> grey in [0, 1] like map_saver's image (unknown 0.8)."""
    d = np.asarray(data).astype(np.float64)
    g = 1.0 - np.clip(d, 0, 100) / 100.0
    g[d < 0] = 205.0 / 255.0
    return g


def costmap_rgba(data: np.ndarray) -> np.ndarray:
    """Cost values (uint8) -> RGBA: free transparent, inflation orange (alpha ~ cost),
    inscribed red, lethal dark red, unknown light blue."""
    c = np.asarray(data).astype(np.float64)
    rgba = np.zeros((*c.shape, 4))
    infl = (c > 0) & (c < 253)
    rgba[infl] = (1.0, 0.55, 0.0, 0.0)
    rgba[infl, 3] = 0.1 + 0.5 * c[infl] / 252.0
    rgba[c == 253] = (0.9, 0.1, 0.1, 0.7)
    rgba[c == 254] = (0.45, 0.0, 0.0, 0.9)
    rgba[c == 255] = (0.6, 0.75, 0.95, 0.5)
    return rgba


def _imshow_grid(ax: Any, img: np.ndarray, geometry: Any, **kw: Any) -> Any:
    """Draw a [iy, ix] image with the grid's origin, resolution and yaw."""
    from matplotlib.transforms import Affine2D

    g = geometry
    ext = (0.0, g.size_x_m, 0.0, g.size_y_m)
    im = ax.imshow(img, origin="lower", extent=ext, interpolation="nearest", **kw)
    tr = Affine2D().rotate(g.origin_yaw_rad).translate(g.origin_x_m, g.origin_y_m)
    im.set_transform(tr + ax.transData)
    c = g.corners_world()
    ax.set_xlim(c[:, 0].min(), c[:, 0].max())
    ax.set_ylim(c[:, 1].min(), c[:, 1].max())
    return im


def plot_map(grid: Any, ax: Any = None, *, title: str | None = None, show_origin: bool = True,
             ) -> Any:
    """Draw an OccupancyGrid (grey: white free, black occupied, grey unknown); returns ax.

    ``grid``: the map (world frame, m); ``ax``: the matplotlib axes (None: a new figure);
    ``title``: the axes' title; ``show_origin``: mark the map origin and its yaw (arrow)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 7))
    _imshow_grid(ax, occupancy_grey(grid.data), grid.geometry, cmap="gray", vmin=0, vmax=1)
    if show_origin:
        ox, oy, yaw = grid.origin
        L = 0.05 * max(grid.geometry.size_x_m, grid.geometry.size_y_m)
        ax.annotate("", xy=(ox + L * np.cos(yaw), oy + L * np.sin(yaw)), xytext=(ox, oy),
                    arrowprops={"arrowstyle": "->", "color": "crimson"})
        ax.plot([ox], [oy], "o", color="crimson", ms=4, label="origin (cell 0, 0)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return ax


def plot_costmap(costmap: Any, ax: Any = None, *, grid: Any = None,
                 title: str | None = None) -> Any:
    """Draw ``costmap`` (a Costmap2D) over an optional OccupancyGrid ``grid``; returns ax.

    ``ax``: the matplotlib axes (None: a new figure); ``title``: the axes' title."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 7))
    if grid is not None:
        plot_map(grid, ax, show_origin=False)
    _imshow_grid(ax, costmap_rgba(costmap.data), costmap.geometry)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return ax


def plot_path(path: Any, ax: Any, *, color: str = "tab:green", label: str | None = "plan",
              arrows: int = 0) -> Any:
    """Draw ``path``, a planner Path (poses (N, 3), world frame, m), on the axes ``ax``:
    start dot, goal star, in ``color`` with legend ``label``; ``arrows`` > 0 draws that many
    headings."""
    xy = path.poses[:, :2]
    ax.plot(xy[:, 0], xy[:, 1], "-", color=color, lw=1.5, label=label)
    ax.plot(xy[:1, 0], xy[:1, 1], "o", color=color, ms=5)
    ax.plot(xy[-1:, 0], xy[-1:, 1], "*", color=color, ms=9)
    if arrows > 0 and len(xy) > 1:
        k = np.linspace(0, len(xy) - 1, arrows).astype(int)
        yaw = path.poses[k, 2]
        ax.quiver(xy[k, 0], xy[k, 1], np.cos(yaw), np.sin(yaw), color=color, width=0.003)
    return ax


def save_figure(fig: Any, path: str | Path, dpi: int = 100) -> Path:
    """Save the figure ``fig`` to ``path`` at ``dpi``, atomically (the format from the
    suffix, PNG without one), cropped to the drawing; returns the path
    (:func:`depthnav.viz.figures.save_figure`)."""
    return figures.save_figure(fig, path, dpi, tight=True)
