"""Error-over-time pictures of localization runs (matplotlib, imported lazily), as the
thesis' figs. 6.2-6.5: position and heading error against the true pose, one line per
method, one column per robot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.io.atomic import atomic_path

__all__ = ["plot_localization_errors"]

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
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format=out.suffix.lstrip(".") or "png")
    plt.close(fig)
    return out
