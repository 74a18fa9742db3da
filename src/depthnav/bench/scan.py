"""``depthnav bench scan``: ms per 640x480 16UC1 frame of the depth-to-scan conversion.

Cases (issue 2, item 8):
(a) column projection, floor removal + tilt compensation, 400-row band;
(b) exact projection, floor removal + height band, full image;
plus a straightforward NumPy implementation of (a) with per-row tables, as a reference.
Frames: a Kinect v1 at 1.25 m, 30 deg down, seeing floor, a wall and boxes (ray cast here
from the core's floor rays), with depth noise so that no two frames are alike.
"""

from __future__ import annotations

import argparse
import platform
import time
from dataclasses import replace

import numpy as np

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_depth_m, floor_rays, tilt_compensation_factor
from depthnav.perception.scan import DepthToScan, ScanConfig, band_rows

__all__ = ["add_arguments", "run", "synthetic_frames"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--frames", type=int, default=300, help="frames timed per case (300)")
    p.add_argument("--seed", type=int, default=0)


def synthetic_frames(camera: CameraModel, mount: SensorMount, n: int, seed: int = 0):
    """``n`` uint16 (mm) frames: floor, a wall at 3.5 m, two boxes; ~1% noise, 3% holes.

    Parameters
    ----------
    camera : CameraModel
        The depth camera (image size and intrinsics).
    mount : SensorMount
        The camera's height (m) and tilt / roll (rad) over the floor.
    n : int
        Number of frames.
    seed : int
        Seed of the noise and holes.

    Returns
    -------
    list of numpy.ndarray
        (H, W) uint16 depth in millimetres (0: no reading, also beyond 8 m).
    """
    rays = floor_rays(camera, mount)
    h = mount.height_m
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(rays[..., 2] < 0, h / -rays[..., 2], np.inf)
        t_wall = np.where(rays[..., 0] > 0, 3.5 / rays[..., 0], np.inf)
    t = np.minimum(t_floor, t_wall)
    for x0, y0, top in ((1.6, 0.5, 0.75), (2.2, -0.7, 0.4)):
        with np.errstate(divide="ignore", invalid="ignore"):
            tb = x0 / rays[..., 0]
        y = tb * rays[..., 1]
        z = h + tb * rays[..., 2]
        hit = (tb > 0) & (np.abs(y - y0) < 0.3) & (z > 0) & (z < top)
        t = np.where(hit & (tb < t), tb, t)
    rng = np.random.default_rng(seed)
    base = np.where(np.isfinite(t) & (t < 8.0), t, 0.0)
    frames = []
    for _ in range(n):
        noisy = base * (1 + 0.01 * rng.standard_normal(base.shape))
        noisy[rng.random(base.shape) < 0.03] = 0
        frames.append(np.clip(np.rint(noisy * 1000), 0, 65535).astype(np.uint16))
    return frames


class NumpyColumnReference:
    """Plain NumPy version of case (a): per-row tables, per-column minimum, one bin per column."""

    def __init__(self, camera: CameraModel, config: ScanConfig, mount: SensorMount) -> None:
        self.rows = band_rows(camera, config)
        delta = np.arctan((self.rows - camera.cy) / camera.fy)
        self.row_factor = (tilt_compensation_factor(delta, mount.tilt_rad) / 1000.0)[:, None]
        self.floor_mm = ((floor_depth_m(delta, mount.height_m, mount.tilt_rad)
                          - config.ground_margin_m) * 1000.0)[:, None]
        self.col_factor = np.sqrt(1 + ((np.arange(camera.width) - camera.cx) / camera.fx) ** 2)
        self.rmin, self.rmax = config.range_min_m, config.range_max_m

    def convert(self, depth: np.ndarray) -> np.ndarray:
        band = depth[self.rows].astype(np.float32)
        x = band * self.row_factor.astype(np.float32)
        r = x * self.col_factor.astype(np.float32)
        ok = (band > 0) & (band < self.floor_mm) & (r >= self.rmin) & (r <= self.rmax)
        return np.where(ok, r, np.inf).min(axis=0)


def _with_speckle(frames, seed: int, n_stray: int = 200):
    """Copies of ``frames`` with ``n_stray`` isolated readings at 0.5-3 m in 3x3 holes."""
    rng = np.random.default_rng(seed + 1)
    out = []
    for f in frames:
        g = f.copy()
        v = rng.integers(41, 439, n_stray)
        u = rng.integers(1, g.shape[1] - 1, n_stray)
        for dv in (-1, 0, 1):
            for du in (-1, 0, 1):
                g[v + dv, u + du] = 0
        g[v, u] = rng.integers(500, 3000, n_stray)
        out.append(g)
    return out


def _time(fn, frames) -> np.ndarray:
    """ms per call: this thread's CPU time (what the code costs; other processes on the
    cores, or a preemption, do not count), after five warm-up calls."""
    for f in frames[:5]:
        fn(f)  # warm caches (and JIT) outside the timed loop
    out = np.empty(len(frames))
    for i, f in enumerate(frames):
        t0 = time.thread_time_ns()
        fn(f)
        out[i] = time.thread_time_ns() - t0
    return out * 1e-6


_FIRST_SCAN = """
import time
t0 = time.perf_counter()
import numpy as np
from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount
t1 = time.perf_counter()
conv = DepthToScan(CameraModel.kinect_v1(), ScanConfig(projection="{projection}"),
                   SensorMount.from_degrees(1.25, 30.0))
conv.convert(np.full((480, 640), 2000, np.uint16))
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def first_scan_in_new_process(projection: str, cache_dir: str | None = None
                              ) -> tuple[float, float, float]:
    """``(wall s from process start to the first scan, import s, first convert s)`` of a new
    Python process; ``cache_dir`` set: numba's cache there (empty: the cold, compiling run)."""
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _FIRST_SCAN.format(projection=projection)],
                         capture_output=True, text=True, env=env, check=True, timeout=600)
    wall = time.perf_counter() - t0
    imp, conv = (float(x) for x in out.stdout.split())
    return wall, imp, conv


def run(args: argparse.Namespace) -> int:
    """Run the depth-to-scan conversion bench with the parsed options ``args`` (those of
    :func:`add_arguments`); prints the figures.

    Returns
    -------
    int
        The exit status: 0, or 2 when ``--frames`` is below 10.
    """
    if args.frames < 10:
        print("depthnav bench scan: --frames must be >= 10")
        return 2
    camera = CameraModel.kinect_v1()
    mount = SensorMount.from_degrees(1.25, 30.0)
    frames = synthetic_frames(camera, mount, args.frames, args.seed)
    t0 = time.perf_counter()
    cfg_a = ScanConfig(projection="column", scan_height=400, ground_remove=True,
                       tilt_compensation=True)
    conv_a = DepthToScan(camera, cfg_a, mount)
    conv_a.convert(frames[0])
    first_a = time.perf_counter() - t0
    t0 = time.perf_counter()
    cfg_b = ScanConfig(projection="exact", ground_remove=True, obstacle_height_max_m=1.5)
    conv_b = DepthToScan(camera, cfg_b, mount)
    conv_b.convert(frames[0])
    first_b = time.perf_counter() - t0
    conv_b0 = DepthToScan(camera, replace(cfg_b, min_neighbors=0), mount)
    conv_a0 = DepthToScan(camera, replace(cfg_a, min_neighbors=0), mount)
    # floor_only="inf": no free ranges (the work the issue-15 limit was stated for)
    conv_bi = DepthToScan(camera, replace(cfg_b, floor_only="inf"), mount)
    conv_ai = DepthToScan(camera, replace(cfg_a, floor_only="inf"), mount)
    conv_bn = DepthToScan(camera, replace(cfg_b, floor_only="inf", min_neighbors=0), mount)
    speckled = _with_speckle(frames, args.seed)
    ref = NumpyColumnReference(camera, cfg_a, mount)
    read = _time(lambda f: f[39:439].sum(dtype=np.uint64), frames)
    read_full = _time(lambda f: f.sum(dtype=np.uint64), frames)
    cases = [
        ("(a) column, floor removal + tilt comp., 400 rows", _time(conv_a.convert, frames)),
        ("(a) plain NumPy reference, per-row tables", _time(ref.convert, frames)),
        ("(b) exact, floor removal + height band, 480 rows", _time(conv_b.convert, frames)),
        ("reading the 400-row band once (sum)", read),
        ("reading the full 640x480 frame once (sum)", read_full),
        ("(a) without minimum support (min_neighbors 0)", _time(conv_a0.convert, frames)),
        ("(b) without minimum support (min_neighbors 0)", _time(conv_b0.convert, frames)),
        ("(b) frames with 200 stray pixels each", _time(conv_b.convert, speckled)),
        ("(a) floor_only='inf' (no free ranges)", _time(conv_ai.convert, frames)),
        ("(b) floor_only='inf' (no free ranges)", _time(conv_bi.convert, frames)),
        ("(b) neither minimum support nor free ranges", _time(conv_bn.convert, frames)),
    ]
    print(f"depthnav bench scan: {args.frames} frames 640x480 16UC1, Kinect at 1.25 m, "
          f"30 deg down; {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print("times: thread CPU time per frame, one core")
    print(f"{'case':52s} {'median ms':>9s} {'p10 ms':>8s} {'p90 ms':>8s} {'frames/s':>9s}")
    for name, t in cases:
        m = float(np.median(t))
        print(f"{name:52s} {m:9.3f} {np.percentile(t, 10):8.3f} {np.percentile(t, 90):8.3f} "
              f"{1e3 / m:9.0f}")
    med = {name: float(np.median(t)) for name, t in cases}
    ratio = med[cases[1][0]] / med[cases[0][0]]
    print(f"speed-up of (a) over the NumPy reference: {ratio:.1f}x")
    full = med["reading the full 640x480 frame once (sum)"]
    band = med["reading the 400-row band once (sum)"]
    print("cost as multiples of reading the frame once (the limit; same run):")
    print(f"  (a) column / band read: {med[cases[0][0]] / band:.2f}x "
          f"(without minimum support {med[cases[5][0]] / band:.2f}x; without free ranges "
          f"{med[cases[8][0]] / band:.2f}x)")
    print(f"  (b) exact / full-frame read: {med[cases[2][0]] / full:.2f}x "
          f"(without minimum support {med[cases[6][0]] / full:.2f}x; without free ranges "
          f"{med[cases[9][0]] / full:.2f}x; without both {med[cases[10][0]] / full:.2f}x; "
          "issue 15's target <= 2x)")
    print("  (the defaults include minimum support and, floor_only='nan', the free ranges)")
    print(f"set-up incl. tables and first call (JIT or cache load): (a) {first_a * 1e3:.0f} ms, "
          f"(b) {first_b * 1e3:.0f} ms")
    import tempfile

    print("first scan in a new Python process (wall s: total / import / first convert):")
    for proj in ("column", "exact"):
        warm = [first_scan_in_new_process(proj) for _ in range(3)]
        best = min(warm)
        print(f"  {proj:6s} warm numba cache (best of 3): {best[0]:.2f} / {best[1]:.2f} / "
              f"{best[2]:.2f}   (issue 15's target: <= 0.3 s total)")
        with tempfile.TemporaryDirectory(prefix="depthnav-cold-") as cold_dir:
            cold = first_scan_in_new_process(proj, cold_dir)
        print(f"  {proj:6s} cold (empty numba cache, compiles): {cold[0]:.2f} / {cold[1]:.2f} / "
              f"{cold[2]:.2f}")
    return 0
