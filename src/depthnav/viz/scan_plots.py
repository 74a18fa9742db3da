"""Pictures of the depth-to-scan conversion.

:func:`debug_image` is pure numpy (an RGB array, like the thesis package's debug image);
:func:`plot_scan_topdown` and :func:`save_scan_plot` need matplotlib (``depthnav[viz]``),
imported only when called.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import InputError
from depthnav.core.laserscan import LaserScan
from depthnav.io.atomic import atomic_path
from depthnav.io.depth_image import depth_to_metres
from depthnav.perception import scan as _scan
from depthnav.viz.figures import save_figure

__all__ = ["debug_image", "depth_view_rgb", "plot_scan_topdown", "save_rgb_png", "save_scan_plot"]

#: RGB tint of each pixel class of DepthToScan.classify()
CLASS_TINT = {
    _scan.FLOOR: (40, 200, 70),  # green: floor removed
    _scan.OBSTACLE: (255, 140, 0),  # orange: obstacle inside range
    _scan.ABOVE_BAND: (150, 80, 255),  # violet: above obstacle_height_max
    _scan.OUT_OF_RANGE: (80, 160, 255),  # light blue: obstacle beyond / before the range
    _scan.BELOW_FLOOR: (0, 60, 255),  # blue: below the floor (cliff evidence)
}


def debug_image(
    depth: np.ndarray,
    converter: _scan.DepthToScan,
    encoding: str | None = None,
    depth_scale: float | None = None,
    alpha: float = 0.35,
) -> np.ndarray:
    """RGB debug picture of one conversion, shape (H, W, 3), uint8.

    Depth in grey (near bright, far dark, no reading black), pixel classes tinted
    (:data:`CLASS_TINT`), the band's first and last rows as yellow lines, and the pixel that
    set each bin's range marked red.

    ``depth``: the frame; ``converter``: the DepthToScan that converts it; ``encoding`` and
    ``depth_scale`` (raw units per metre of 16UC1) as
    :func:`~depthnav.io.depth_image.depth_to_metres` takes them; ``alpha``: the tints'
    opacity, 0 to 1.
    """
    labels = converter.classify(depth, encoding, depth_scale)
    scan, pixel = converter.convert_reference(depth, encoding, depth_scale=depth_scale)

    z = depth_to_metres(depth, encoding, depth_scale)
    zmax = converter.config.range_max_m * 1.5
    with np.errstate(invalid="ignore"):
        g = np.clip(1.0 - np.nan_to_num(z, nan=zmax, posinf=zmax, neginf=0.0) / zmax, 0, 1)
    grey = (40 + 215 * g).astype(np.float32)
    grey[~np.isfinite(z)] = 0
    rgb = np.repeat(grey[..., None], 3, axis=2)
    for cls, tint in CLASS_TINT.items():
        m = labels == cls
        rgb[m] = (1 - alpha) * rgb[m] + alpha * np.array(tint, np.float32)
    out = np.clip(rgb, 0, 255).astype(np.uint8)
    rows = converter.tables.rows
    for r in (rows[0], rows[-1]):
        out[r, :] = (255, 230, 0)
    sel = pixel[:, 0] >= 0
    pr, pc = pixel[sel, 0], pixel[sel, 1]
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            rr = np.clip(pr + dr, 0, out.shape[0] - 1)
            cc = np.clip(pc + dc, 0, out.shape[1] - 1)
            out[rr, cc] = (230, 0, 0)
    return out


def save_rgb_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write ``rgb``, an (H, W, 3) uint8 array, as PNG to ``path``, atomically (InputError for
    another shape or type)."""
    from PIL import Image


    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f"expected an (H, W, 3) uint8 image, got {rgb.dtype} {rgb.shape}")
    with atomic_path(path) as tmp:
        Image.fromarray(rgb).save(tmp, format="PNG")


def plot_scan_topdown(
    ax: Any,
    scan: LaserScan,
    color: str = "tab:blue",
    label: str | None = None,
    pose: tuple[float, float, float] | None = None,
    marker_size: float = 4.0,
    show_rays: bool = False,
) -> None:
    """Draw a scan's finite returns top-down (x right, y up, metres) on a matplotlib axes.

    ``scan``'s points go on ``ax`` as dots of ``color`` and size ``marker_size`` (points^2)
    with legend ``label``; ``show_rays`` also draws a faint ray to each.  ``pose = (x, y,
    yaw)`` places the scan frame in a world frame (default: scan frame).
    """
    pts = scan.to_points()
    x0, y0, yaw = pose if pose is not None else (0.0, 0.0, 0.0)
    c, s = np.cos(yaw), np.sin(yaw)
    wx = x0 + c * pts[:, 0] - s * pts[:, 1]
    wy = y0 + s * pts[:, 0] + c * pts[:, 1]
    if show_rays:
        for px, py in zip(wx, wy, strict=True):
            ax.plot([x0, px], [y0, py], color=color, lw=0.2, alpha=0.3)
    ax.scatter(wx, wy, s=marker_size, c=color, label=label, linewidths=0)
    ax.plot([x0], [y0], marker="o", color="k", ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def save_scan_plot(path: str | Path, scans: dict[str, LaserScan], title: str = "") -> None:
    """Top-down plot of one or more ``scans`` (label -> scan, scan frame), written atomically
    as PNG to ``path`` under ``title`` ("": a default one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    colors = ["tab:blue", "tab:orange", "k", "tab:green", "tab:red"]
    fig, ax = plt.subplots(figsize=(6, 6))
    items = list(zip(scans.items(), colors, strict=False))
    for k, ((label, sc), col) in reversed(list(enumerate(items))):  # first on top
        plot_scan_topdown(ax, sc, color=col, label=label, marker_size=4.0 + 4.0 * k)
        amin, amax, rmax = sc.angle_min, sc.angle_max, sc.range_max
        for a in (amin, amax):
            ax.plot([0, rmax * np.cos(a)], [0, rmax * np.sin(a)], color=col, lw=0.5, ls=":")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper right")
    ax.set_title(title or "scan (top-down, scan frame)")
    save_figure(fig, path, tight=True, fmt="png", close=True)


def depth_view_rgb(depth: np.ndarray, zmax_m: float = 6.0) -> np.ndarray:
    """A uint16 (mm) depth frame as grey RGB, near bright, no reading black, (H, W, 3) uint8.

    ``depth``: the frame; ``zmax_m``: the depth (m) drawn darkest, farther clipped to it."""
    z = depth.astype(np.float32) / 1000.0
    g = np.clip(1.0 - z / zmax_m, 0, 1)
    grey = (40 + 215 * g).astype(np.uint8)
    grey[depth == 0] = 0
    return np.repeat(grey[..., None], 3, axis=2)
