"""Pictures of a batch: the camera calibration of every recording over time.

:func:`save_calibration_overview` draws height, tilt (positive down) and roll of each input
against its recording time: the tracker's estimate over the frames (thin line, one colour per
input) and the final estimate with +-1 sigma (marker with error bar at the recording's end).
A drifting or knocked camera shows as a step or slope across recordings.  matplotlib
(``depthnav[viz]``) is imported only when called.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from depthnav.viz.figures import save_figure

__all__ = ["save_calibration_overview"]


def save_calibration_overview(path: str | Path, series: Sequence[dict[str, Any]],
                              title: str = "") -> None:
    """Write the picture (PNG or any suffix matplotlib knows), atomically.

    Parameters
    ----------
    path : str or Path
        The picture to write (format from the suffix).
    series : sequence of dict
        Per input: ``name``, ``t_ns`` (int64 stamps, ns since the epoch), ``height_m``,
        ``tilt_deg``, ``roll_deg`` (arrays, NaN where not tracked yet) and ``final`` (a
        mapping with ``height_m``, ``tilt_deg``, ``roll_deg`` and their ``*_std_*``).
    title : str
        The figure's title ("": none).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    t0 = min(int(s["t_ns"].min()) for s in series if len(s["t_ns"]))
    span_s = max((int(s["t_ns"].max()) - t0) / 1e9 for s in series if len(s["t_ns"]))
    unit, div = (("h", 3600.0) if span_s > 3 * 3600 else ("min", 60.0) if span_s > 180
                 else ("s", 1.0))
    # (value, sigma, label, smallest y span: noise must not look like drift)
    keys = (("height_m", "height_std_m", "height (m)", 0.02),
            ("tilt_deg", "tilt_std_deg", "tilt (deg, down +)", 1.0),
            ("roll_deg", "roll_std_deg", "roll (deg)", 1.0))
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, s in enumerate(series):
        c = colours[i % len(colours)]
        t = (s["t_ns"] - t0) / 1e9 / div
        f = s["final"]
        for ax, (k, ks, _, _) in zip(axes, keys, strict=True):
            ax.plot(t, s[k], "-", color=c, lw=0.8, alpha=0.7)
            v, e = f.get(k), f.get(ks)
            if v is not None and math.isfinite(v) and len(t):
                ax.errorbar([t[-1]], [v], yerr=[e if e is not None and math.isfinite(e)
                                                else 0.0],
                            fmt="o", color=c, ms=4, capsize=3,
                            label=s["name"] if k == "height_m" else None)
    for ax, (_, _, label, span) in zip(axes, keys, strict=True):
        lo, hi = ax.get_ylim()
        if hi - lo < span:
            mid = 0.5 * (lo + hi)
            ax.set_ylim(mid - span / 2, mid + span / 2)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if len(series) <= 12:
        axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel(f"recording time since the first frame ({unit})")
    fig.suptitle(title or f"camera calibration per recording over time ({len(series)} inputs; "
                 "line: tracker, marker: final +-1 sigma)")
    fig.tight_layout()
    save_figure(fig, path, close=True)
