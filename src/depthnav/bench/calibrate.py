"""``depthnav bench calibrate``: accuracy and speed of the floor calibration (issue 4, item 5).

Sweep: heights 0.3, 0.4, 0.5, 0.75, 1.0, 1.25, 1.5 m x tilts 0, 5, 10, 20, 30, 45 deg x roll
0, +3, -3 deg x three scenes (``open``: open floor and far walls; ``furniture``: boxes covering
up to half of the floor in view; ``table``: a table top - or a low platform for low cameras -
in the middle of the lower image).  Frames: a Kinect v1 (640 x 480, fx = fy = 570.3) ray cast
by the simulator (:func:`depthnav.sim.raycast.render_hits` on :mod:`depthnav.sim.scene`
scenes) with the simulator's Kinect noise (:class:`depthnav.sim.depth_camera.DepthCamera`:
sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m in total, disparity quantisation, lateral jitter,
dropouts at depth edges and grazing surfaces, 0.5-8 m), millimetre 16UC1 output.
:func:`kinect_noise` is a simpler stand-in used only when the simulator's camera is missing.

Targets (over the cases where floor nearer than 4 m covers >= 10% of the image): height error
median <= 3 mm, max <= 10 mm; tilt and roll error median <= 0.2 deg, max <= 0.5 deg; no wrong
plane; |error| <= 3 sigma in >= 99% of all cases; <= 10 ms per frame.  Open3D's
``segment_plane`` runs on the same candidate points when Open3D is importable.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from depthnav.bench._load import BusyProcesses
from depthnav.core.deprecation import renamed_fields
from depthnav.core.threads import usable_cpus
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.floor_calibration import (
    FloorCalibrationConfig,
    FloorCalibrator,
    FloorPrior,
    mount_from_plane,
)

__all__ = [
    "HEIGHTS_M",
    "ROLLS_DEG",
    "SCENES",
    "TILTS_DEG",
    "SweepCase",
    "add_arguments",
    "kinect_noise",
    "noise_source",
    "render_case",
    "run",
    "run_sweep",
    "summarize",
]

HEIGHTS_M = (0.3, 0.4, 0.5, 0.75, 1.0, 1.25, 1.5)
TILTS_DEG = (0.0, 5.0, 10.0, 20.0, 30.0, 45.0)
ROLLS_DEG = (0.0, 3.0, -3.0)
SCENES = ("open", "furniture", "table")

#: Kinect v1 disparity: 1/8 px steps, focal 580 px, baseline 7.5 cm -> 8 f b = 348 m
_DISPARITY_M = 348.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--seed", type=int, default=0, help="noise and RANSAC seed (0)")
    p.add_argument("--prior", choices=("ranges", "none"), default="ranges",
                   help="ranges: height 0.2-2 m, tilt -5..60 deg, |roll| <= 10 deg (default); "
                        "none: FloorPrior.none()")
    p.add_argument("--quick", action="store_true",
                   help="a seeded subset (heights 0.4/1.0/1.5, tilts 10/30, roll 0/3)")
    p.add_argument("--no-open3d", action="store_true", help="skip the Open3D comparison")
    p.add_argument("--csv", metavar="OUT.csv", help="write every case to a CSV file")
    p.add_argument("--repeat", type=int, default=3,
                   help="calls per frame; the time is the best of them (3)")


# ---------------------------------------------------------------------- frames
def _scene(kind: str, camera: CameraModel, mount: SensorMount):
    """A simulator scene for one case: walls far away plus the scene's furniture, placed from
    the floor footprint the camera sees (so the furniture is in view at every mount)."""
    from depthnav.geometry.rays import floor_rays
    from depthnav.sim.scene import parse_scene

    rz = floor_rays(camera, mount)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rz[..., 2] < 0, mount.height_m / -rz[..., 2], np.inf)
    x = t * rz[..., 0]
    seen = np.isfinite(t) & (t < 4.0)
    x_near = float(np.min(x[seen])) if seen.any() else 1.0
    x_far = float(np.max(x[seen])) if seen.any() else 4.0
    x_far = max(x_far, x_near + 0.4)
    objects = [{"kind": "room", "name": "walls", "min": [-2.0, -7.0], "max": [9.0, 7.0],
                "height": 3.0}]
    mid = 0.5 * (x_near + x_far)
    span = x_far - x_near
    if kind == "furniture":
        # a cabinet on the left half of the far floor, a box on the right, a bin
        objects += [
            {"kind": "box", "name": "cabinet", "center": [mid + span * 0.3, 1.2],
             "size": [span * 0.6 + 0.6, 2.4, 0.8]},
            {"kind": "box", "name": "box", "center": [mid, -0.5], "size": [0.4, 0.4, 0.45],
             "yaw_deg": 20},
            {"kind": "cylinder", "name": "bin", "center": [x_near + span * 0.2, -0.9],
             "radius": 0.15, "height": 0.35},
        ]
    elif kind == "table":
        top = 0.72 if mount.height_m > 0.9 else round(0.5 * mount.height_m, 3)
        objects.append({"kind": "table", "name": "table", "center": [mid, 0.0],
                        "size": [max(0.6, span * 0.6), 1.6], "height": top,
                        "top_thickness": min(0.04, top / 3), "leg_size": 0.04})
    elif kind != "open":
        raise ValueError(f"unknown bench scene {kind!r}")
    return parse_scene({"name": f"calib_{kind}", "objects": objects})


def kinect_noise(z_m: np.ndarray, cos_incidence: np.ndarray, rng: np.random.Generator
                 ) -> np.ndarray:
    """Kinect v1 reading of true optical depths ``z_m`` (inf: nothing), uint16 millimetres.

    Axial noise sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2, disparity quantisation
    ``348 / round(348 / z)``, no reading (0) outside 0.5-8 m, where |cos incidence| < 0.06,
    and at 1% of the pixels.

    Parameters
    ----------
    z_m : numpy.ndarray
        True depths along the optical axis, m (inf: no surface).
    cos_incidence : numpy.ndarray
        Cosine of the angle between each pixel's ray and the surface normal (same shape).
    rng : numpy.random.Generator
        Source of the noise and of the random dropouts.

    Returns
    -------
    numpy.ndarray
        uint16 depth in millimetres, 0 where there is no reading.
    """
    z = np.where(np.isfinite(z_m), z_m, 0.0)
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    noisy = z + sigma * rng.standard_normal(z.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        disp = np.rint(_DISPARITY_M / noisy)
        q = np.where(disp > 0, _DISPARITY_M / disp, 0.0)
    bad = (z < 0.5) | (z > 8.0) | (np.abs(cos_incidence) < 0.06) | (rng.random(z.shape) < 0.01)
    q = np.where(bad, 0.0, q)
    return np.clip(np.rint(q * 1000.0), 0, 65535).astype(np.uint16)


def render_case(camera: CameraModel, mount: SensorMount, scene: str,
                rng: np.random.Generator | None, *, noise: bool = True
                ) -> tuple[np.ndarray, float]:
    """One frame of a sweep case and the share of the image that is floor between 0.5 m (the
    Kinect's minimum) and 4 m.

    With ``noise`` the frame is uint16 mm from the simulator's depth camera
    (:class:`depthnav.sim.depth_camera.DepthCamera`: Nguyen axial noise, disparity
    quantisation, lateral jitter, edge and grazing dropouts); when that module is not
    importable, :func:`kinect_noise` stands in.  Without noise: float32 metres exactly as ray
    cast (no reading: NaN).

    Parameters
    ----------
    camera : CameraModel
        The depth camera.
    mount : SensorMount
        The true mount of the case: height (m), tilt and roll (rad).
    scene : str
        The bench scene: ``"open"``, ``"furniture"`` or ``"table"``.
    rng : numpy.random.Generator or None
        Source of the noise (needed when ``noise`` is true).
    noise : bool
        Add the Kinect noise and return uint16 mm; false: float32 m, noise-free.

    Returns
    -------
    tuple of (numpy.ndarray, float)
        The depth frame and the share (0-1) of pixels that see floor at 0.5-4 m.

    Raises
    ------
    ValueError
        For an unknown ``scene``.
    """
    from depthnav.sim.raycast import FLOOR, render_hits

    sc = _scene(scene, camera, mount)
    hits = render_hits(sc, camera, mount)
    cover = float(np.mean((hits.part == FLOOR) & (hits.t >= 0.5) & (hits.t < 4.0)))
    if not noise:
        return np.where(np.isfinite(hits.t), hits.t, np.nan).astype(np.float32), cover
    assert rng is not None
    try:
        from depthnav.sim.depth_camera import DepthCamera, DepthCameraConfig
    except ImportError:
        return kinect_noise(hits.t, hits.cos_incidence, rng), cover
    cam = DepthCamera(sc, DepthCameraConfig(camera=camera))
    return cam.frame_from_hits(hits, rng=rng), cover


def noise_source() -> str:
    """Which noise model :func:`render_case` uses."""
    try:
        import depthnav.sim.depth_camera  # noqa: F401
    except ImportError:
        return "depthnav.bench.calibrate.kinect_noise (simulator depth camera not available)"
    return "depthnav.sim.depth_camera.DepthCamera (simulator noise model)"


# ---------------------------------------------------------------------- sweep
@renamed_fields({"floor_cover": "floor_cover_frac", "ms": "time_ms"})
@dataclass
class SweepCase:
    """One case of the calibration sweep: the true mount, the scene, how much of the image
    the floor covers (``floor_cover_frac``, 0-1), the calibrator's status, errors and
    standard errors, and its time per frame (``time_ms``; Open3D's beside it when run)."""

    height_m: float
    tilt_deg: float
    roll_deg: float
    scene: str
    floor_cover_frac: float
    status: str
    err_height_m: float
    err_tilt_deg: float
    err_roll_deg: float
    std_height_m: float
    std_tilt_deg: float
    std_roll_deg: float
    wrong_plane: bool
    time_ms: float
    o3d_err_height_m: float = math.nan
    o3d_err_tilt_deg: float = math.nan
    o3d_ms: float = math.nan

    @property
    def in_target(self) -> bool:
        """Case counted by the accuracy targets (floor < 4 m covers >= 10% of the image)."""
        return self.floor_cover_frac >= 0.10

    @property
    def covered(self) -> bool:
        """|error| <= 3 sigma on height, tilt and roll (or no confident answer given)."""
        if self.status not in ("ok", "ill_conditioned"):
            return True
        return (abs(self.err_height_m) <= 3 * self.std_height_m
                and abs(self.err_tilt_deg) <= 3 * self.std_tilt_deg
                and abs(self.err_roll_deg) <= 3 * self.std_roll_deg)


def bench_prior(kind: str = "ranges") -> FloorPrior:
    """The prior of the sweep: a typical user range, or none."""
    if kind == "none":
        return FloorPrior.none()
    return FloorPrior.ranges(0.2, 2.0, math.radians(-5.0), math.radians(60.0),
                             math.radians(10.0))


def _open3d():
    try:
        import open3d  # noqa: F401
    except Exception:  # noqa: BLE001 - any import failure means "not available"
        return None
    import open3d as o3d

    return o3d


def run_sweep(*, heights=HEIGHTS_M, tilts=TILTS_DEG, rolls=ROLLS_DEG, scenes=SCENES,
              seed: int = 0, prior: FloorPrior | None = None,
              config: FloorCalibrationConfig | None = None, open3d: bool = False,
              progress: bool = False, repeat: int = 3) -> list[SweepCase]:
    """Run the calibration over every case; returns one :class:`SweepCase` per frame.

    The cases are every combination of ``heights`` x ``tilts`` x ``rolls`` x ``scenes``, one
    rendered Kinect v1 frame each (:func:`render_case`).

    Parameters
    ----------
    heights : sequence of float
        Camera heights over the floor, m.
    tilts : sequence of float
        Downward tilts, degrees.
    rolls : sequence of float
        Rolls, degrees.
    scenes : sequence of str
        Bench scenes (``"open"``, ``"furniture"``, ``"table"``).
    seed : int
        Seed of the frames' noise and of the calibration's RANSAC.
    prior : FloorPrior, optional
        The calibration's prior (default: :func:`bench_prior`, the user ranges).
    config : FloorCalibrationConfig, optional
        The calibration's settings (default: the defaults).
    open3d : bool
        Also fit each frame's floor candidates with Open3D's ``segment_plane`` (when it is
        installed), for comparison.
    progress : bool
        Show a progress bar on stderr (when it is a terminal).
    repeat : int
        Calibration calls per frame; the time reported is the best of them.

    Returns
    -------
    list of SweepCase
        One per case, with the errors (m, deg), the status and the time (ms).
    """
    camera = CameraModel.kinect_v1()
    calib = FloorCalibrator(camera, prior or bench_prior(), config)
    rng = np.random.default_rng(seed)
    o3d = _open3d() if open3d else None
    combos = [(h, t, r, s) for h in heights for t in tilts for r in rolls for s in scenes]
    it: Any = combos
    if progress:
        from tqdm import tqdm

        it = tqdm(combos, desc="calibrate sweep", file=sys.stderr,
                  disable=not sys.stderr.isatty())
    out: list[SweepCase] = []
    for h, t, r, s in it:
        true = SensorMount.from_degrees(h, t, r)
        depth, cover = render_case(camera, true, s, rng)
        # best of `repeat` calls: the figure of this code, not of other processes on the box
        times = []
        for _ in range(max(1, repeat)):
            t0 = time.perf_counter()
            res = calib.calibrate(depth, seed=seed)
            times.append(time.perf_counter() - t0)
        ms = min(times) * 1000.0
        if res.has_estimate:
            eh = res.height_m - h
            et = math.degrees(res.tilt_rad) - t
            er = math.degrees(res.roll_rad) - r
            sh, st, sr = (res.height_std_m, math.degrees(res.tilt_std_rad),
                          math.degrees(res.roll_std_rad))
        else:
            eh = et = er = sh = st = sr = math.nan
        # a confident wrong answer: status ok, but not the floor
        wrong = res.status == "ok" and (abs(eh) > 0.05 or abs(et) > 2.0)
        case = SweepCase(h, t, r, s, cover, res.status, eh, et, er, sh, st, sr, wrong, ms)
        if o3d is not None and res.candidate_count >= 3 and res.candidate_mask is not None:
            case.o3d_err_height_m, case.o3d_err_tilt_deg, case.o3d_ms = _open3d_case(
                o3d, camera, depth, res.candidate_mask, true)
        out.append(case)
    return out


def _open3d_case(o3d, camera: CameraModel, depth: np.ndarray, mask: np.ndarray,
                 true: SensorMount) -> tuple[float, float, float]:
    """Open3D segment_plane on the same candidate pixels (threshold 2 cm, 3 points, 200 it)."""
    z = depth[mask].astype(np.float64) / 1000.0
    pts = camera.pixel_rays[mask] * z[:, None]
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    t0 = time.perf_counter()
    plane, _ = pcd.segment_plane(distance_threshold=0.02, ransac_n=3, num_iterations=200)
    ms = (time.perf_counter() - t0) * 1000.0
    try:
        m = mount_from_plane(np.asarray(plane))
    except Exception:  # noqa: BLE001 - a plane that is no floor counts as a miss
        return math.nan, math.nan, ms
    return m.height_m - true.height_m, m.tilt_deg - math.degrees(true.tilt_rad), ms


def numpy_segment_plane_ms(camera: CameraModel, depth: np.ndarray, mask: np.ndarray,
                           rng: np.random.Generator, iterations: int = 200,
                           threshold_m: float = 0.02) -> float:
    """Time of a plain-NumPy 3-point RANSAC on the candidate pixels (Open3D segment_plane's
    settings: 2 cm, 200 hypotheses, all scored at once): the same-run peer of the bench."""
    t0 = time.perf_counter()
    z = depth[mask].astype(np.float64) / 1000.0
    pts = camera.pixel_rays[mask] * z[:, None]
    idx = rng.integers(0, len(pts), size=(iterations, 3))
    p0, p1, p2 = pts[idx[:, 0]], pts[idx[:, 1]], pts[idx[:, 2]]
    n = np.cross(p1 - p0, p2 - p0)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    d = -np.einsum("ij,ij->i", n, p0)
    inliers = (np.abs(pts @ n.T + d) < threshold_m).sum(axis=0)
    best = int(np.argmax(inliers))
    sel = np.abs(pts @ n[best] + d[best]) < threshold_m
    q = pts[sel] - pts[sel].mean(axis=0)
    np.linalg.svd(q, full_matrices=False)  # the final least-squares plane
    return (time.perf_counter() - t0) * 1000.0


#: the loads :func:`speed_pair` times under: (name, other processes spinning; -1: one per CPU)
LOADS = (("alone", 0), ("beside a busy process", 1), ("with every core busy", -1))


def speed_pair(calls: int = 30, seed: int = 0) -> list[tuple[str, dict[str, float]]]:
    """Median / p90 ms per calibration of three frames under each of :data:`LOADS`, with
    the BLAS pool as numpy leaves it (a thread per core: the old behaviour), with depthnav's
    default (one thread) and with ``threads=None`` (the CPUs the load average leaves); plus
    the NumPy RANSAC peer.
    """
    camera = CameraModel.kinect_v1()
    rng = np.random.default_rng(seed)
    frames = [render_case(camera, SensorMount.from_degrees(h, t, 0.0), s, rng)[0]
              for h, t, s in ((0.4, 10.0, SCENES[0]), (1.0, 30.0, SCENES[1]),
                              (1.5, 30.0, SCENES[2]))]
    prior = bench_prior()
    unlimited = FloorCalibrator(camera, prior, FloorCalibrationConfig(threads=usable_cpus()))
    default = FloorCalibrator(camera, prior, FloorCalibrationConfig())  # one thread
    free = FloorCalibrator(camera, prior, FloorCalibrationConfig(threads=None))
    masks = [default.calibrate(f, seed=seed).candidate_mask for f in frames]

    def timed(fn) -> dict[str, float]:
        for f in frames:
            fn(f)  # warm
        ms = []
        for _ in range(calls):
            for f in frames:
                t0 = time.perf_counter()
                fn(f)
                ms.append((time.perf_counter() - t0) * 1000.0)
        return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90))}

    def peer() -> dict[str, float]:
        ms = [numpy_segment_plane_ms(camera, f, m, rng) for _ in range(calls // 3 + 1)
              for f, m in zip(frames, masks, strict=True) if m is not None]
        return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90))}

    rows: list[tuple[str, dict[str, float]]] = []
    for load, n_busy in LOADS:
        n = usable_cpus() if n_busy < 0 else n_busy
        with BusyProcesses(n):
            rows.append((f"{load}: BLAS a thread per core ({usable_cpus()})",
                         timed(lambda f: unlimited.calibrate(f, seed=seed))))
            rows.append((f"{load}: depthnav default (threads=1)",
                         timed(lambda f: default.calibrate(f, seed=seed))))
            rows.append((f"{load}: threads=None (the CPUs the load average leaves)",
                         timed(lambda f: free.calibrate(f, seed=seed))))
            rows.append((f"{load}: peer, NumPy RANSAC 200 it. (no candidate selection)",
                         peer()))
    return rows


def summarize(cases: list[SweepCase]) -> dict[str, float]:
    """Headline figures of a sweep: errors over the target cases that answered ``ok``,
    3-sigma coverage over all cases (a case without an answer counts as covered)."""
    tgt = [c for c in cases if c.in_target]
    ok = [c for c in tgt if c.status == "ok"]

    def arr(f):
        return np.abs(np.array([f(c) for c in ok], dtype=float))

    eh, et, er = arr(lambda c: c.err_height_m), arr(lambda c: c.err_tilt_deg), arr(
        lambda c: c.err_roll_deg)
    return {
        "cases": len(cases),
        "target_cases": len(tgt),
        "target_ok": len(ok),
        "height_med_mm": float(np.median(eh) * 1000) if eh.size else math.nan,
        "height_max_mm": float(np.max(eh) * 1000) if eh.size else math.nan,
        "tilt_med_deg": float(np.median(et)) if et.size else math.nan,
        "tilt_max_deg": float(np.max(et)) if et.size else math.nan,
        "roll_med_deg": float(np.median(er)) if er.size else math.nan,
        "roll_max_deg": float(np.max(er)) if er.size else math.nan,
        "wrong_plane": sum(c.wrong_plane for c in cases),
        "no_answer": sum(c.status not in ("ok", "ill_conditioned") for c in cases),
        "coverage_3sigma": float(np.mean([c.covered for c in cases])) if cases else math.nan,
        "ms_median": float(np.median([c.time_ms for c in cases])) if cases else math.nan,
        "ms_p90": float(np.percentile([c.time_ms for c in cases], 90)) if cases else math.nan,
    }


def format_table(cases: list[SweepCase]) -> str:
    """Markdown table: per height, errors (median / max) over the target cases answered ok."""
    lines = [
        "| height m | cases (target) | ok | height err mm med / max | tilt err deg med / max "
        "| roll err deg med / max | wrong plane | 3-sigma cover | ms med |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    heights = sorted({c.height_m for c in cases})
    for h in [*heights, None]:
        sub = [c for c in cases if h is None or c.height_m == h]
        tgt = [c for c in sub if c.in_target and c.status == "ok"]

        def mm(f, scale=1.0, tgt=tgt):
            a = np.abs(np.array([f(c) for c in tgt], dtype=float)) * scale
            return f"{np.median(a):.2f} / {np.max(a):.2f}" if a.size else "-"

        label = "all" if h is None else f"{h:.2f}"
        lines.append(
            f"| {label} | {len(sub)} ({sum(c.in_target for c in sub)}) "
            f"| {sum(c.status == 'ok' for c in sub)} "
            f"| {mm(lambda c: c.err_height_m, 1000.0)} | {mm(lambda c: c.err_tilt_deg)} "
            f"| {mm(lambda c: c.err_roll_deg)} | {sum(c.wrong_plane for c in sub)} "
            f"| {100 * np.mean([c.covered for c in sub]):.1f}% "
            f"| {np.median([c.time_ms for c in sub]):.1f} |")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the calibration sweep with the parsed options ``args`` (those of :func:`add_arguments`);
    prints the figures (summary tables, optionally a CSV of every case).

    Returns
    -------
    int
        The exit status: 0.
    """
    kw: dict[str, Any] = {}
    if args.quick:
        kw = {"heights": (0.4, 1.0, 1.5), "tilts": (10.0, 30.0), "rolls": (0.0, 3.0)}
    t0 = time.perf_counter()
    cases = run_sweep(seed=args.seed, prior=bench_prior(args.prior),
                      open3d=not args.no_open3d, progress=True, repeat=args.repeat, **kw)
    wall = time.perf_counter() - t0
    s = summarize(cases)
    print(f"depthnav bench calibrate: {s['cases']} frames ({wall:.1f} s), prior "
          f"{args.prior}, seed {args.seed}")
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"frames: simulator ray cast (depthnav.sim.raycast.render_hits), noise: "
          f"{noise_source()}")
    print()
    print(format_table(cases))
    print()
    print(f"target cases (floor < 4 m covers >= 10%): {s['target_cases']}, status ok in "
          f"{s['target_ok']}")
    print(f"height error median {s['height_med_mm']:.2f} mm, max {s['height_max_mm']:.2f} mm "
          "(targets 3 / 10)")
    print(f"tilt error median {s['tilt_med_deg']:.3f} deg, max {s['tilt_max_deg']:.3f} deg; "
          f"roll median {s['roll_med_deg']:.3f}, max {s['roll_max_deg']:.3f} (targets 0.2 / 0.5)")
    print(f"wrong plane (status ok, height off > 5 cm or tilt > 2 deg): {s['wrong_plane']} "
          f"(target 0); |error| <= 3 sigma in {100 * s['coverage_3sigma']:.1f}% of all cases "
          f"(target >= 99%; cases without an answer count as covered: {s['no_answer']})")
    print(f"time per frame (best of {args.repeat} calls): median {s['ms_median']:.2f} ms, "
          f"p90 {s['ms_p90']:.2f} ms (target <= 10 ms)")
    print()
    print("speed alone and loaded (3 frames x 30 calls each, ms per frame; the issue's target: "
          "<= 5 ms median with other work running):")
    pair = speed_pair(seed=args.seed)
    for name, r in pair:
        print(f"  {name:62s} median {r['median_ms']:6.2f}  p90 {r['p90_ms']:6.2f}")
    base = dict(pair)
    for load, _ in LOADS:
        ours = base[f"{load}: depthnav default (threads=1)"]["median_ms"]
        peer = base[f"{load}: peer, NumPy RANSAC 200 it. (no candidate selection)"]["median_ms"]
        print(f"  {load}: depthnav / NumPy RANSAC peer = {ours / peer:.2f}")
    statuses: dict[str, int] = {}
    for c in cases:
        statuses[c.status] = statuses.get(c.status, 0) + 1
    print("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))
    o3 = [c for c in cases if np.isfinite(c.o3d_ms)]
    if args.no_open3d:
        print("Open3D comparison skipped (--no-open3d)")
    elif not o3:
        print("Open3D comparison skipped: open3d is not installed (pip install open3d, "
              "~400 MB wheel)")
    else:
        import open3d

        tg = [c for c in o3 if c.in_target]
        eh = np.abs(np.nan_to_num([c.o3d_err_height_m for c in tg], nan=np.inf)) * 1000
        et = np.abs(np.nan_to_num([c.o3d_err_tilt_deg for c in tg], nan=np.inf))
        wrong = int(np.sum((eh > 50) | (et > 2.0)))
        good = (eh <= 50) & (et <= 2.0)
        print(f"Open3D {open3d.__version__} segment_plane (2 cm, 200 iterations) on the same "
              f"candidate points, {len(tg)} target cases: wrong plane in {wrong}; on the "
              f"others height err median {np.median(eh[good]):.2f} / max "
              f"{np.max(eh[good]):.2f} mm, tilt median {np.median(et[good]):.3f} / max "
              f"{np.max(et[good]):.3f} deg; {np.median([c.o3d_ms for c in o3]):.2f} ms median "
              f"(depthnav: {s['ms_median']:.2f} ms incl. candidate selection)")
    if args.csv:
        import csv
        import dataclasses

        from depthnav.io.atomic import atomic_path

        with atomic_path(args.csv) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            names = [f.name for f in dataclasses.fields(SweepCase)]
            w.writerow(names)
            for c in cases:
                w.writerow([getattr(c, n) for n in names])
        print(f"wrote {args.csv}")
    return 0
