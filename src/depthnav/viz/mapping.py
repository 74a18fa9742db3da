"""Pictures of SLAM results: the map with the trajectory, and trajectory errors (matplotlib,
the ``viz`` extra, imported lazily inside the functions)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from depthnav.viz.maps import plot_map, save_figure

__all__ = ["plot_slam_map", "plot_trajectory_errors"]


def plot_slam_map(grid: Any, poses: np.ndarray, path: str | Path, *,
                  keyframes: np.ndarray | None = None, title: str | None = None,
                  dpi: int = 120) -> Path:
    """Save the occupancy map with the trajectory ``poses (N, 3)`` (map frame, m)."""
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
    """Save APE (m) over time and the RPE (m) histogram side by side."""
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
