"""Log-log picture of ``depthnav bench scaling`` (matplotlib, imported when called)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from depthnav.viz.figures import save_figure

__all__ = ["save_scaling_plot"]


def save_scaling_plot(path: str | Path, studies: Sequence[dict[str, Any]]) -> None:
    """One log-log panel per study: time (ms) against size, with the fitted exponent.

    ``studies``: dicts with ``name``, ``unit`` (the size's), ``rows`` ((size, ms[, limit ms])
    tuples), optionally ``exponent`` and ``limit`` (the label of the third column); the PNG
    is written atomically to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    n = len(studies)
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, s in zip(axes.ravel(), studies, strict=False):
        x = [r[0] for r in s["rows"]]
        y = [r[1] for r in s["rows"]]
        ax.loglog(x, y, "o-", label=f"measured (~ size^{s.get('exponent', float('nan')):.2f})")
        if s.get("limit"):
            ax.loglog(x, [r[2] for r in s["rows"]], "s--", color="grey", label=s["limit"])
        ax.set_title(s["name"], fontsize=9)
        ax.set_xlabel(s["unit"])
        ax.set_ylabel("ms")
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.tight_layout()
    save_figure(fig, path, fmt="png", close=True)
