"""Pictures of ``depthnav demo`` (matplotlib, imported lazily by the caller's first use)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from depthnav.viz.figures import save_figure
from depthnav.viz.scan_plots import depth_view_rgb

if TYPE_CHECKING:
    from depthnav.sim.demo import DemoResult

__all__ = ["save_demo_figures"]


def _draw_scene(ax, result: DemoResult) -> None:
    from matplotlib.patches import Polygon

    sc = result.scene
    zl = result.laser_pose[2]
    for prim, (_, poly) in zip(sc.primitives, sc.outline(), strict=True):
        if prim.z_min_m > result.robot.height_m:
            continue
        crosses = prim.z_min_m <= zl <= prim.z_max_m
        if crosses:
            ax.add_patch(Polygon(poly, closed=True, fc="0.75", ec="0.45", lw=0.6, zorder=1))
        else:
            ax.add_patch(Polygon(poly, closed=True, fc="none", ec="0.55", lw=0.8, ls="--",
                                 zorder=1))
    for h in sc.holes:
        ax.add_patch(Polygon(h.corners_xy(), closed=True, fc="none", ec="tab:red", lw=0.8,
                             hatch="//", zorder=1))
    for o in sc.objects:
        if o.name == "walls" or not o.primitives:
            continue
        xs = [sc.primitives[i].cx_m for i in o.primitives]
        ys = [sc.primitives[i].cy_m for i in o.primitives]
        ax.annotate(o.name, (float(np.mean(xs)), float(np.mean(ys))), fontsize=7,
                    color="0.25", ha="center", va="center", zorder=5)


def _draw_robot(ax, result: DemoResult) -> None:
    from matplotlib.patches import Polygon

    x, y, yaw = result.pose
    c, s = math.cos(yaw), math.sin(yaw)
    fp = result.robot.footprint_array @ np.array([[c, s], [-s, c]]) + (x, y)
    ax.add_patch(Polygon(fp, closed=True, fc="none", ec="tab:green", lw=1.2, zorder=3))
    cx, cy, cyaw = result.camera_pose
    cam = result.converters["exact"].camera
    half = cam.fov_h_rad / 2
    for a in (cyaw - half, cyaw + half):
        ax.plot([cx, cx + 4.5 * math.cos(a)], [cy, cy + 4.5 * math.sin(a)], color="tab:blue",
                lw=0.5, ls=":", zorder=2)


def _topdown(ax, result: DemoResult, which: dict[str, tuple[str, str]]) -> None:
    from depthnav.viz.scan_plots import plot_scan_topdown

    _draw_scene(ax, result)
    _draw_robot(ax, result)
    for key, (color, label) in which.items():
        if key == "laser":
            lx, ly, _, lyaw = result.laser_pose
            plot_scan_topdown(ax, result.laser_scan, color=color, label=label,
                              pose=(lx, ly, lyaw), marker_size=6)
        else:
            plot_scan_topdown(ax, result.scans[key], color=color, label=label,
                              pose=result.camera_pose, marker_size=5)
    b = result.scene.bounds
    ax.set_xlim(b[0], b[2])
    ax.set_ylim(b[1], b[3])
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower left", fontsize=7, markerscale=3)


def save_demo_figures(result: DemoResult, out_dir: Path) -> list[Path]:
    """Draw the pictures of the demo ``result`` into ``out_dir`` (needs matplotlib); returns
    the paths.

    ``demo.png`` (overview: top-down laser in black and depth scan in blue over the scene
    outline, the depth image and the converter's debug image), ``topdown.png``,
    ``projection.png`` (exact vs column vs no floor removal), ``depth_view.png``, ``debug.png``.
    """

    out = Path(out_dir)
    written: list[Path] = []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from depthnav.viz.scan_plots import debug_image, save_rgb_png

    dbg = debug_image(result.depth, result.converters["exact"])
    view = depth_view_rgb(result.depth)
    save_rgb_png(out / "debug.png", dbg)
    save_rgb_png(out / "depth_view.png", view)
    written += [out / "debug.png", out / "depth_view.png"]

    def save(fig, name: str) -> None:
        save_figure(fig, out / name, tight=True, fmt="png", close=True)
        written.append(out / name)

    det = {"laser": ("k", "laser (0.25 m plane)"), "exact": ("tab:blue", "depth scan (exact)")}
    fig, ax = plt.subplots(figsize=(7, 5.5))
    _topdown(ax, result, det)
    ax.set_title("laser (black) vs converted depth scan (blue); dashed: above the laser plane",
                 fontsize=9)
    save(fig, "topdown.png")

    fig, ax = plt.subplots(figsize=(7, 5.5))
    _topdown(ax, result, {"no_floor_removal": ("tab:red", "exact, no floor removal"),
                          "column": ("tab:orange", "column projection (thesis)"),
                          "exact": ("tab:blue", "exact + floor removal")})
    ax.set_title(f"projection: column method narrows in ({result.bearing_object}: "
                 f"{result.bearing_column_deg - result.bearing_true_deg:+.1f} deg)", fontsize=9)
    save(fig, "projection.png")

    fig = plt.figure(figsize=(15, 5.4))
    gs = fig.add_gridspec(2, 3, width_ratios=[1.2, 1, 1], height_ratios=[1, 0.22],
                          hspace=0.05, wspace=0.08)
    ax0 = fig.add_subplot(gs[:, 0])
    _topdown(ax0, result, det)
    ax0.set_title("laser (black) vs depth scan (blue)\ngrey: crosses the laser plane, "
                  "dashed: above it", fontsize=9)
    ax1 = fig.add_subplot(gs[0, 1])
    ax1.imshow(view)
    m = result.robot.camera.mount
    ax1.set_title(f"simulated Kinect depth ({m.height_m:g} m, {m.tilt_deg:.0f} deg down)",
                  fontsize=9)
    ax1.axis("off")
    ax2 = fig.add_subplot(gs[0, 2])
    ax2.imshow(dbg)
    ax2.set_title("converter: floor green, obstacles orange, chosen pixels red", fontsize=9)
    ax2.axis("off")
    ax3 = fig.add_subplot(gs[1, 1:])
    ax3.axis("off")
    ver = result.verdicts()
    half = (len(ver) + 1) // 2
    ax3.text(0.0, 0.95, "; ".join(ver[:half]) + ";\n" + "; ".join(ver[half:]), fontsize=8,
             va="top", transform=ax3.transAxes)
    ax3.text(0.0, 0.25, f"without floor removal the floor fills {result.floor_false_bins} bins; "
             f"column projection puts the {result.bearing_object} at "
             f"{result.bearing_column_deg:+.1f} deg (truly {result.bearing_true_deg:+.1f} deg, "
             f"exact {result.bearing_exact_deg:+.1f} deg)", fontsize=8, va="top",
             transform=ax3.transAxes)
    fig.suptitle(f"depthnav demo: {result.robot.name} in {result.scene.name} "
                 "(the thesis' detection experiment, fig. 6.9-6.10)", fontsize=11)
    fig.subplots_adjust(top=0.9, bottom=0.04, left=0.04, right=0.99)
    save(fig, "demo.png")
    return written
