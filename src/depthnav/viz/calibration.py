"""Pictures of the floor calibration and the cliff detector.

:func:`calibration_debug_image` and :func:`cliff_debug_image` are pure numpy (RGB arrays);
:func:`save_tracker_plot` and :func:`save_cliff_plot` need matplotlib (``depthnav[viz]``),
imported only when called.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.io.depth_image import depth_to_metres
from depthnav.viz.figures import save_figure

__all__ = [
    "CANDIDATE_TINT",
    "CLIFF_TINT",
    "INLIER_TINT",
    "calibration_debug_image",
    "cliff_debug_image",
    "save_cliff_plot",
    "save_tracker_plot",
]

CANDIDATE_TINT = (80, 160, 255)  # light blue: floor candidate, not an inlier
INLIER_TINT = (40, 200, 70)  # green: inlier of the fitted floor
CLIFF_TINT = (230, 0, 0)  # red: cliff pixel
EVIDENCE_TINT = (255, 170, 0)  # orange: evidence dropped by the block vote


def _grey(depth: np.ndarray, depth_scale: float | None, zmax: float = 6.0) -> np.ndarray:
    z = depth_to_metres(depth, None, depth_scale)
    with np.errstate(invalid="ignore"):
        g = np.clip(1.0 - np.nan_to_num(z, nan=zmax, posinf=zmax, neginf=0.0) / zmax, 0, 1)
    grey = (40 + 215 * g).astype(np.float32)
    grey[~np.isfinite(z)] = 0
    return np.repeat(grey[..., None], 3, axis=2)


def _tint(rgb: np.ndarray, mask: np.ndarray, tint: tuple[int, int, int], alpha: float,
          dilate: int) -> None:
    if dilate > 1:  # grid pixels -> little squares, so a strided mask reads as an area
        m = np.zeros_like(mask)
        for dr in range(dilate):
            for dc in range(dilate):
                m[dr:, dc:] |= mask[: mask.shape[0] - dr, : mask.shape[1] - dc]
        mask = m
    rgb[mask] = (1 - alpha) * rgb[mask] + alpha * np.array(tint, np.float32)


def calibration_debug_image(depth: np.ndarray, result: Any, depth_scale: float | None = None,
                            alpha: float = 0.55, dilate: int = 4) -> np.ndarray:
    """RGB picture of one calibration, shape (H, W, 3), uint8.

    Depth in grey (near bright, far dark, no reading black); floor candidates light blue,
    inliers of the fitted floor green (grid pixels grown into ``dilate``-pixel squares).
    ``result`` is a :class:`~depthnav.perception.floor_calibration.FloorCalibration` of the
    frame ``depth`` (uint16 raw units or float metres); ``depth_scale``: raw units per metre
    of a uint16 frame (None: 1000); ``alpha``: the tints' opacity, 0 to 1.
    """
    rgb = _grey(depth, depth_scale)
    if result.candidate_mask is not None:
        cand = result.candidate_mask
        if result.inlier_mask is not None:
            cand = cand & ~result.inlier_mask
        _tint(rgb, cand, CANDIDATE_TINT, alpha, dilate)
    if result.inlier_mask is not None:
        _tint(rgb, result.inlier_mask, INLIER_TINT, alpha, dilate)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def cliff_debug_image(depth: np.ndarray, result: Any, depth_scale: float | None = None,
                      alpha: float = 0.6) -> np.ndarray:
    """RGB picture of a cliff detection: cliff pixels red, evidence dropped by the vote
    orange, over the grey depth.  ``result`` is a :class:`~depthnav.perception.cliff.
    CliffResult` of the frame ``depth`` (uint16 raw units or float metres); ``depth_scale``:
    raw units per metre of a uint16 frame (None: 1000); ``alpha``: the tints' opacity."""
    rgb = _grey(depth, depth_scale)
    _tint(rgb, result.evidence & ~result.mask, EVIDENCE_TINT, alpha, 1)
    _tint(rgb, result.mask, CLIFF_TINT, alpha, 1)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def save_tracker_plot(path: str | Path, estimates: Sequence[Any], title: str = "") -> None:
    """Height, tilt and roll over the frames of a stream: per-frame results (dots, unusable
    frames marked grey on the axis) and the tracker's smoothed estimate (line).

    ``estimates`` are :class:`~depthnav.perception.floor_tracker.FloorEstimate`; written
    atomically to ``path`` (PNG, or any format matplotlib knows from the suffix), under
    ``title`` ("": none).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    idx = np.array([e.index for e in estimates])
    fr = [e.frame for e in estimates]
    raw = np.array([[f.height_m, math.degrees(f.tilt_rad), math.degrees(f.roll_rad)]
                    if f.ok else [np.nan] * 3 for f in fr])
    sm = np.array([[e.mount.height_m, e.mount.tilt_deg, e.mount.roll_deg]
                   if e.mount is not None else [np.nan] * 3 for e in estimates])
    bad = np.array([not f.ok for f in fr])
    jumps = idx[np.array([e.jump for e in estimates], dtype=bool)]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    labels = ("height (m)", "tilt (deg, down +)", "roll (deg)")
    for k, ax in enumerate(axes):
        if len(idx):
            ax.plot(idx, raw[:, k], ".", color="tab:blue", ms=3, label="frame")
            ax.plot(idx, sm[:, k], "-", color="k", lw=1.2, label="tracker")
            if bad.any():
                lo = np.nanmin(sm[:, k]) if np.isfinite(sm[:, k]).any() else 0.0
                ax.plot(idx[bad], np.full(int(bad.sum()), lo), "|", color="0.6",
                        label="unusable frame")
            for j in jumps:
                ax.axvline(j, color="tab:red", lw=0.8)
        ax.set_ylabel(labels[k])
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("frame")
    fig.suptitle(title or "floor calibration over time (red: jump)")
    fig.tight_layout()
    save_figure(fig, path, close=True)


def save_cliff_plot(path: str | Path, depth: np.ndarray, result: Any,
                    depth_scale: float | None = None, title: str = "") -> None:
    """Two panels: the cliff debug image, and a top view (floor frame, x forward, y left) of the
    cliff points and the nearest-cliff-edge scan.  Written atomically.

    ``path``: the picture (format from the suffix); ``depth``, ``result``, ``depth_scale``:
    as :func:`cliff_debug_image` takes them; ``title``: the figure's title ("": none)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.5))
    a0.imshow(cliff_debug_image(depth, result, depth_scale))
    a0.set_title("cliff pixels (red), dropped evidence (orange)")
    a0.axis("off")
    p = result.points_floor
    if len(p):
        a1.plot(-p[:, 1], p[:, 0], ".", ms=1, color="tab:red", label="cliff points")
    sc = result.scan
    fin = np.isfinite(sc.ranges)
    if fin.any():
        ang = sc.angles()[fin]
        r = sc.ranges[fin].astype(float)
        a1.plot(-r * np.sin(ang), r * np.cos(ang), "-", color="k", lw=1,
                label="nearest edge per bearing")
    a1.plot([0], [0], "^", color="tab:blue", label="camera")
    a1.set_xlabel("-y (m, right)")
    a1.set_ylabel("x (m, forward)")
    a1.set_aspect("equal")
    a1.grid(alpha=0.3)
    a1.legend(loc="best", fontsize=8)
    fig.suptitle(title or f"{len(result)} cliff points, nearest {result.nearest_m:.2f} m")
    fig.tight_layout()
    save_figure(fig, path, close=True)
