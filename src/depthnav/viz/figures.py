"""Writing matplotlib figures: one atomic save for every plot of depthnav.viz."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from depthnav.io.atomic import atomic_path

__all__ = ["save_figure"]


def save_figure(fig: Any, path: str | Path, dpi: int = 110, *, tight: bool = False,
                fmt: str | None = None, close: bool = False) -> Path:
    """Write the matplotlib figure ``fig`` to ``path`` atomically (a temporary file renamed
    into place: a reader never sees half a picture) and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
    dpi : int
        Resolution, dots per inch.
    tight : bool
        Crop to the drawn area (``bbox_inches="tight"``).
    fmt : str, optional
        Image format; default: from the suffix of ``path``, PNG without one.
    close : bool
        Close the figure afterwards (frees its memory in pyplot's figure registry).
    """
    p = Path(path)
    kw: dict[str, Any] = {"bbox_inches": "tight"} if tight else {}
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt or p.suffix.lstrip(".") or "png", **kw)
    if close:
        import matplotlib.pyplot as plt  # the figure exists, so matplotlib is loaded

        plt.close(fig)
    return p
