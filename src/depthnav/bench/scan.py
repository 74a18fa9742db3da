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

from depthnav.bench._load import BusyProcesses
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_depth_m, floor_rays, tilt_compensation_factor
from depthnav.perception.scan import DepthToScan, ScanConfig, band_rows

__all__ = ["add_arguments", "run", "synthetic_frames"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--frames", type=int, default=300, help="frames timed per case (300)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--first-scan-runs", type=int, default=10, metavar="N",
                   help="new processes per first-scan row (10; the cold row: 1; 0: no "
                        "first-scan rows)")
    p.add_argument("--alone-only", action="store_true",
                   help="skip the second timing of every case beside a busy process")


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


def _print_cases(load: str, timed: list[tuple[str, np.ndarray]]) -> None:
    """The table of one load (``timed``: the cases of :func:`run` in its order) and the
    costs as multiples of reading the frame once, measured in the same run."""
    print(f"{load}:")
    print(f"{'case':52s} {'median ms':>9s} {'p10 ms':>8s} {'p90 ms':>8s} {'frames/s':>9s}")
    for name, t in timed:
        m = float(np.median(t))
        print(f"{name:52s} {m:9.3f} {np.percentile(t, 10):8.3f} {np.percentile(t, 90):8.3f} "
              f"{1e3 / m:9.0f}")
    med = [float(np.median(t)) for _, t in timed]
    print(f"speed-up of (a) over the NumPy reference: {med[1] / med[0]:.1f}x")
    band, full = med[3], med[4]
    print(f"cost as multiples of reading the frame once (the limit; same run, {load}):")
    print(f"  (a) column / band read: {med[0] / band:.2f}x (without minimum support "
          f"{med[5] / band:.2f}x; without free ranges {med[8] / band:.2f}x)")
    print(f"  (b) exact / full-frame read: {med[2] / full:.2f}x (without minimum support "
          f"{med[6] / full:.2f}x; without free ranges {med[9] / full:.2f}x; without both "
          f"{med[10] / full:.2f}x; issue 15's target <= 2x)")
    print("  (the defaults include minimum support and, floor_only='nan', the free ranges)")


_FIRST_SCAN = """
import time
t0 = time.perf_counter()
import numpy as np
from depthnav import CameraModel, DepthToScan, ScanConfig, SensorMount
t1 = time.perf_counter()
conv = DepthToScan(CameraModel.kinect_v1(), ScanConfig(projection="{projection}"),
                   SensorMount.from_degrees(1.25, 30.0), kernels="{kernels}")
depth = np.full((480, 640), 2000, np.uint16)
conv.convert(depth)
t2 = time.perf_counter()
at_scan = time.time()
t3 = t2
if {second}:
    conv.convert(depth)
    t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, at_scan)
"""

#: issue 15: wall time from process start to the first scan, numba's cache warm
FIRST_SCAN_TARGET_S = 0.3


def first_scan_in_new_process(projection: str, cache_dir: str | None = None,
                              kernels: str = "auto", second: bool = False
                              ) -> tuple[float, float, float, float, float]:
    """One new Python process converting one 640 x 480 frame with ``DepthToScan(...,
    kernels=kernels)`` (with ``second``, a second frame after it).

    Returns ``(wall s from process start to the first scan, import s, first convert s incl.
    the tables, second convert s (0 without second), wall s of the whole process)``.
    ``cache_dir`` set: numba's cache there (empty: the cold, compiling run).  The child
    writes and reads Python's bytecode cache as an installed package does, even when
    PYTHONDONTWRITEBYTECODE is set here.
    """
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    code = _FIRST_SCAN.format(projection=projection, kernels=kernels, second=bool(second))
    start = time.time()
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, timeout=600)
    whole = time.perf_counter() - t0
    imp, conv, conv2, at_scan = (float(x) for x in out.stdout.split())
    return at_scan - start, imp, conv, conv2, whole


def _first_scan_rows(n_runs: int) -> None:
    """Print the first-scan rows: medians (and min-max) of ``n_runs`` new processes."""
    import tempfile

    def stats(xs: list[float]) -> str:
        a = np.asarray(xs)
        return f"{np.median(a):5.2f} ({a.min():.2f}-{a.max():.2f})"

    print(f"first scan in a new Python process, 640x480, median (min-max) of {n_runs} runs, "
          "wall s; target <= 0.3 s to the first scan, numba's cache warm (issue 15):")
    print(f"  {'kernels':34s} {'to first scan':>17s} {'whole process':>17s} {'import':>6s} "
          f"{'convert':>7s} {'x target':>8s}")
    for proj in ("column", "exact"):
        for label, kernels, runs, cold in (
                (f"{proj} auto (NumPy first frame)", "auto", n_runs, False),
                (f"{proj} compiled, numba cache warm", "compiled", max(3, n_runs // 2), False),
                (f"{proj} compiled, cold (compiles)", "compiled", 1, True)):
            rows = []
            for _ in range(runs):
                if cold:
                    with tempfile.TemporaryDirectory(prefix="depthnav-cold-") as d:
                        rows.append(first_scan_in_new_process(proj, d, kernels))
                else:
                    rows.append(first_scan_in_new_process(proj, None, kernels))
            first = [r[0] for r in rows]
            print(f"  {label:34s} {stats(first):>17s} {stats([r[4] for r in rows]):>17s} "
                  f"{np.median([r[1] for r in rows]):6.2f} "
                  f"{np.median([r[2] for r in rows]):7.3f} "
                  f"{np.median(first) / FIRST_SCAN_TARGET_S:7.2f}x")
        second = [first_scan_in_new_process(proj, None, "auto", second=True)[3]
                  for _ in range(3)]
        print(f"  {proj} auto: its second frame loads the compiled kernels (warm cache): "
              f"{np.median(second):.2f} s (median of 3)")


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
    cases = [
        ("(a) column, floor removal + tilt comp., 400 rows", conv_a.convert, frames),
        ("(a) plain NumPy reference, per-row tables", ref.convert, frames),
        ("(b) exact, floor removal + height band, 480 rows", conv_b.convert, frames),
        ("reading the 400-row band once (sum)", lambda f: f[39:439].sum(dtype=np.uint64),
         frames),
        ("reading the full 640x480 frame once (sum)", lambda f: f.sum(dtype=np.uint64),
         frames),
        ("(a) without minimum support (min_neighbors 0)", conv_a0.convert, frames),
        ("(b) without minimum support (min_neighbors 0)", conv_b0.convert, frames),
        ("(b) frames with 200 stray pixels each", conv_b.convert, speckled),
        ("(a) floor_only='inf' (no free ranges)", conv_ai.convert, frames),
        ("(b) floor_only='inf' (no free ranges)", conv_bi.convert, frames),
        ("(b) neither minimum support nor free ranges", conv_bn.convert, frames),
    ]
    print(f"depthnav bench scan: {args.frames} frames 640x480 16UC1, Kinect at 1.25 m, "
          f"30 deg down; {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print("times: thread CPU time per frame, one core; every case alone, then again beside "
          "one busy process (python -c 'while True: pass') unless --alone-only")
    loads = [("alone", 0)] + ([] if args.alone_only else [("beside a busy process", 1)])
    for load, n_busy in loads:
        with BusyProcesses(n_busy):
            timed = [(name, _time(fn, fs)) for name, fn, fs in cases]
        _print_cases(load, timed)
    print(f"set-up incl. tables and first call (kernels='auto': the NumPy kernels unless the "
          f"compiled ones are loaded): (a) {first_a * 1e3:.0f} ms, (b) {first_b * 1e3:.0f} ms")
    # the NumPy kernels the first frame of a process takes (DepthToScan(kernels="auto"))
    np_a = DepthToScan(camera, cfg_a, mount, kernels="numpy")
    np_b = DepthToScan(camera, cfg_b, mount, kernels="numpy")
    for name, t in (("(a) NumPy kernels (a process's first frame)", _time(np_a.convert, frames)),
                    ("(b) NumPy kernels (a process's first frame)", _time(np_b.convert, frames))):
        print(f"{name:52s} {float(np.median(t)):9.3f} {np.percentile(t, 10):8.3f} "
              f"{np.percentile(t, 90):8.3f} {1e3 / float(np.median(t)):9.0f}")
    if args.first_scan_runs > 0:
        _first_scan_rows(args.first_scan_runs)
    return 0
