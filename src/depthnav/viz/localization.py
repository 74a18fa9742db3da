"""Error-over-time pictures of localization runs (matplotlib, imported lazily), as the
thesis' figs. 6.2-6.5: position and heading error against the true pose, one line per
method, one column per robot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.viz.figures import save_figure

__all__ = ["plot_localization_errors", "plot_loop_map"]

#: one colour per method in every panel
COLORS = {"odom": "tab:blue", "madgwick": "tab:olive", "ukf": "tab:orange",
          "ukf_dn": "tab:cyan", "ukf_acc": "tab:brown",
          "amcl": "tab:green", "amcl_dn": "tab:red", "amcl2": "tab:purple"}


def plot_localization_errors(runs: Sequence[Any], path: str | Path) -> Path:
    """``runs``: objects with ``robot``, ``seed``, ``t_s`` (T,) and ``errors`` {method: (T, 2)
    position m, heading rad}; the first seed of each robot is drawn.  Written atomically to
    ``path`` (format from the suffix), which is returned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    robots = list(dict.fromkeys(r.robot for r in runs))
    fig, axes = plt.subplots(2, len(robots), figsize=(6.5 * len(robots), 6.5), squeeze=False,
                             sharex="col")
    for j, robot in enumerate(robots):
        run = next(r for r in runs if r.robot == robot)
        for m, e in run.errors.items():
            c = COLORS.get(m)
            if np.isfinite(e[:, 0]).any():
                axes[0, j].plot(run.t_s, e[:, 0], lw=1, label=m, color=c)
            axes[1, j].plot(run.t_s, np.degrees(e[:, 1]), lw=1, label=m, color=c)
        axes[0, j].set_title(f"{robot}, seed {run.seed}: {run.distance_m:.0f} m driven")
        axes[0, j].set_ylabel("position error (m)")
        axes[0, j].set_yscale("log")
        axes[1, j].set_ylabel("heading error (deg)")
        axes[1, j].set_xlabel("time (s)")
        axes[0, j].axhline(0.5, color="grey", ls=":", lw=0.8)
        axes[0, j].legend(fontsize=8, loc="upper left")
        axes[1, j].legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return save_figure(fig, path, close=True)


def plot_loop_map(grid: Any, waypoints: np.ndarray, path: str | Path,
                  title: str = "") -> Path:
    """The map ``grid`` (an OccupancyGrid: free white, occupied black, unknown grey) with the
    closed drive loop ``waypoints`` (K, 2; map frame, m), its start and direction; written
    atomically to ``path`` (format from the suffix, titled ``title``), which is returned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = np.asarray(grid.data)
    img = np.where(d < 0, 0.6, np.where(d >= 65, 0.0, 1.0))
    h, w = d.shape
    res = float(grid.resolution_m)
    ox, oy, oth = (float(v) for v in grid.origin)
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * min(2.0, max(0.5, h / w))))
    # the image in the grid frame, placed by the origin (yaw about its corner)
    from matplotlib.transforms import Affine2D

    tr = Affine2D().rotate(oth).translate(ox, oy) + ax.transData
    ax.imshow(img, origin="lower", cmap="gray", vmin=0, vmax=1, interpolation="nearest",
              extent=(0, w * res, 0, h * res), transform=tr)
    p = np.asarray(waypoints, dtype=np.float64)
    ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1.5, label="loop")
    ax.plot(p[0, 0], p[0, 1], "o", color="tab:red", label="start")
    mid = p[0] + (p[1] - p[0]) * 0.5
    ax.annotate("", xy=mid + (p[1] - p[0]) / max(np.hypot(*(p[1] - p[0])), 1e-9),
                xytext=mid, arrowprops={"arrowstyle": "->", "color": "tab:red"})
    corners = grid.geometry.corners_world()
    ax.set_xlim(corners[:, 0].min(), corners[:, 0].max())
    ax.set_ylim(corners[:, 1].min(), corners[:, 1].max())
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return save_figure(fig, path, close=True)
