"""Pictures of SLAM results: the map with the trajectory, and trajectory errors (matplotlib,
the ``viz`` extra, imported lazily inside the functions)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from depthnav.viz.maps import plot_map, save_figure

__all__ = ["plot_mapping_experiment", "plot_slam_map", "plot_trajectory_errors"]


def plot_slam_map(grid: Any, poses: np.ndarray, path: str | Path, *,
                  keyframes: np.ndarray | None = None, title: str | None = None,
                  dpi: int = 120) -> Path:
    """Save the occupancy map with the trajectory ``poses (N, 3)`` (map frame, m).

    ``grid``: the OccupancyGrid; ``path``: the picture (format from the suffix), saved
    atomically at ``dpi`` and returned; ``keyframes``: indices into ``poses`` marked as dots;
    ``title``: the axes' title (None: none)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = grid.data.shape
    size = 8.0 * max(w, h) / max(min(w, h), 1)
    fig, ax = plt.subplots(figsize=(min(size, 14), 8) if w >= h else (8, min(size, 14)))
    try:
        plot_map(grid, ax, title=title, show_origin=False)
        p = np.asarray(poses, np.float64).reshape(-1, 3)
        ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.6, label="trajectory")
        if keyframes is not None and len(keyframes):
            ax.plot(p[keyframes, 0], p[keyframes, 1], ".", color="tab:orange", ms=1.5,
                    label="keyframes")
        ax.legend(loc="upper right", fontsize=8)
        return save_figure(fig, path, dpi=dpi)
    finally:
        plt.close(fig)


def plot_trajectory_errors(stamps_s: np.ndarray, ape_m: np.ndarray, rpe_m: np.ndarray,
                           path: str | Path, dpi: int = 110) -> Path:
    """Save APE (m) over time and the RPE (m) histogram side by side.

    ``ape_m`` (N,) at ``stamps_s`` (N,) seconds (drawn from the first stamp); ``rpe_m``: the
    relative errors, any length; saved atomically to ``path`` at ``dpi``, returned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    try:
        t = np.asarray(stamps_s, np.float64)
        a.plot(t - t[0], ape_m, lw=0.8)
        a.set_xlabel("time (s)")
        a.set_ylabel("APE translation (m)")
        a.grid(alpha=0.3)
        b.hist(rpe_m, bins=50, color="tab:orange")
        b.set_xlabel("RPE translation (m)")
        b.set_ylabel("pose pairs")
        b.grid(alpha=0.3)
        fig.tight_layout()
        return save_figure(fig, path, dpi=dpi)
    finally:
        plt.close(fig)


def plot_mapping_experiment(run: Any, path: str | Path, dpi: int = 110) -> Path:
    """One panel per way of ``run``, a
    :class:`~depthnav.apps.mapping_experiment.MappingExperimentRun`: the estimated map, the
    true walls the laser can see (red), the true path (green) and the estimated one (blue);
    world frame, m.  Saved atomically to ``path`` at ``dpi``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ways = list(run.ways.values())
    fig, axes = plt.subplots(1, len(ways), figsize=(4.2 * len(ways), 3.6), squeeze=False)
    t = run.true_grid
    h, w = np.asarray(t.data).shape
    ext_t = (t.origin[0], t.origin[0] + w * t.resolution_m,
             t.origin[1], t.origin[1] + h * t.resolution_m)
    try:
        for ax, wr in zip(axes[0], ways, strict=True):
            g = wr.grid
            d = np.asarray(g.data)
            img = np.where(d < 0, 0.75, np.where(d >= 65, 0.0, 1.0))
            gh, gw = d.shape
            ax.imshow(img, origin="lower", cmap="gray", vmin=0, vmax=1,
                      extent=(g.origin[0], g.origin[0] + gw * g.resolution_m,
                              g.origin[1], g.origin[1] + gh * g.resolution_m))
            truth = (np.asarray(t.data) >= 65) & run.observable
            ax.contour(truth.astype(float), levels=[0.5], colors="tab:red", linewidths=0.4,
                       extent=ext_t, origin="lower")
            ax.plot(run.true_path[:, 0], run.true_path[:, 1], color="tab:green", lw=0.8)
            ax.plot(wr.poses[:, 0], wr.poses[:, 1], color="tab:blue", lw=0.8)
            ax.set_title(f"{wr.way}: {100 * wr.recall:.0f} % matched, "
                         f"APE {wr.ape_rmse_m:.3f} m", fontsize=8)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
        fig.tight_layout()
        return save_figure(fig, path, dpi=dpi)
    finally:
        plt.close(fig)
