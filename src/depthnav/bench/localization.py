"""``depthnav bench localization``: AMCL updates, EKF / UKF steps, covariance robustness.

Cases (Willow Garage map, ``../shared/data/maps/willow/willow-full.yaml``, 0.1 m cells):

* one AMCL update (motion model, likelihood-field weights, KLD resampling, cluster
  estimate) at 2000 particles x 60 beams and 5000 x 180, next to a plain-NumPy particle
  filter doing the same work (numpy motion, numpy likelihood field, multinomial resampling,
  weighted mean) in the same run;
* the sensor model alone, compiled kernel vs the NumPy reference;
* the first global-localization update with 20 000 particles;
* EKF and UKF predict + update (15 states, an odometry twist of 3 entries) and the planar
  UKF's (5 states; 8 with the calibration states; an odometry twist of 2 entries);
* Madgwick: one sample through the Python update, and per sample in a compiled batch;
* global localization from 5000 uniform particles and recovery from a kidnapping
  (``recovery_alpha_slow`` 0.001 / ``_fast`` 0.1) on the experiment's corridor loop, the robot
  driving along it, with nav2's defaults and with depthnav's tempered global localization
  (:data:`TEMPERED`), and tempered with 2000 alternative hypotheses
  (``hypothesis_particles``); the time column is the wall time per trial
  (``--kidnap-only`` runs only these);
* covariance robustness: random predict / update steps with robot_localization's default
  alpha 1e-3 (15-state UKF and 8-state planar UKF), counting non-finite, asymmetric or
  non-positive-definite covariances; ``--pd-long`` runs 10^6 steps per filter.

Medians and 10th percentiles of wall-clock time.  The machine is shared: figures are slower
than on an idle one.  Targets (issue 11): AMCL <= 1 ms at 2000 x 60, <= 5 ms at 5000 x 180,
global first update <= 50 ms; 15-state UKF predict + update <= 50 us, 5-state <= 20 us;
Madgwick <= 1 us per sample (<= 0.05 us in batch).
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_arguments", "run"]

DEFAULT_MAP = "maps/willow/willow-full.yaml"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--map", type=Path, default=None,
                   help=f"map YAML (default: ../shared/data/{DEFAULT_MAP})")
    p.add_argument("--repeats", type=int, default=30, help="timed runs per case (30)")
    p.add_argument("--pd-steps", type=int, default=20000,
                   help="random UKF steps of the robustness check (20000)")
    p.add_argument("--pd-long", action="store_true",
                   help="the issue's long robustness run: 10^6 random steps per filter "
                        "(several minutes)")
    p.add_argument("--fusion-only", action="store_true",
                   help="only the Kalman / Madgwick cases and the robustness run (no map)")
    p.add_argument("--trials", type=int, default=4,
                   help="global-localization / kidnapping trials (4; 0 skips them)")
    p.add_argument("--kidnap-only", action="store_true",
                   help="run only the global-localization / kidnapping trials (no map needed)")


def _default_map() -> Path:
    here = Path(__file__).resolve()
    for up in here.parents:
        cand = up.parent / "shared" / "data" / DEFAULT_MAP
        if cand.is_file():
            return cand
    return Path("../shared/data") / DEFAULT_MAP


def _time(fn: Callable[[], object], repeats: int, warmup: int = 2) -> tuple[float, float]:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    a = np.array(ts)
    return float(np.median(a)), float(np.percentile(a, 10))


def _scan_at(amap, pose, n_beams: int, range_max: float = 10.0):
    from depthnav.core.laserscan import LaserScan
    from depthnav.localization.amcl_models import expected_ranges_numpy, sensor_poses_in_grid

    ang = np.linspace(-2 * math.pi / 3, 2 * math.pi / 3, n_beams)
    pg = sensor_poses_in_grid(np.array([pose]), (0.0, 0.0, 0.0), amap)
    r = expected_ranges_numpy(pg, ang, amap, range_max)[0]
    r = np.where(r >= range_max, np.inf, r)
    return LaserScan(angle_min=float(ang[0]), angle_max=float(ang[-1]),
                     angle_increment=float(ang[1] - ang[0]), range_min=0.02,
                     range_max=range_max, ranges=r.astype(np.float32))


def _numpy_filter_update(parts, weights, odom, delta, scan, amap, cfg, rng):
    """A straightforward particle filter in NumPy: what the compiled filter competes with."""
    from depthnav.localization.amcl_models import (
        beam_select,
        likelihood_field_numpy,
        sample_motion,
        sensor_poses_in_grid,
    )

    p = sample_motion(parts, odom, delta, cfg.robot_model_type, cfg.alphas, rng)
    r, a = beam_select(scan.ranges, scan.angles(), cfg.max_beams, float(scan.range_max))
    pg = sensor_poses_in_grid(p, (0.0, 0.0, 0.0), amap)
    w = weights * likelihood_field_numpy(pg, r, a, amap, cfg.z_hit, cfg.z_rand,
                                         cfg.sigma_hit_m, float(scan.range_max))
    w /= w.sum()
    c = np.cumsum(w)
    idx = np.minimum(np.searchsorted(c, rng.random(p.shape[0]) * c[-1]), p.shape[0] - 1)
    p = p[idx]
    return p, np.average(p[:, :2], axis=0)


def _loop_pose(path: np.ndarray, s_m: float) -> np.ndarray:
    """Pose at arc length ``s_m`` along the closed polyline ``path`` (heading along it)."""
    seg = np.diff(path, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    s_m = s_m % float(lens.sum())
    i = int(np.searchsorted(np.cumsum(lens), s_m, side="right"))
    i = min(i, len(lens) - 1)
    s0 = float(np.cumsum(lens)[i] - lens[i])
    d = seg[i] / lens[i]
    xy = path[i] + d * (s_m - s0)
    return np.array([xy[0], xy[1], math.atan2(d[1], d[0])])


#: the trials' filter beyond nav2's defaults: depthnav's tempered global localization
TEMPERED: dict[str, Any] = {
    "laser_model_type": "likelihood_field_prob", "resample_method": "systematic",
    "selective_resampling": True, "global_temperature": 100.0, "temperature_decay": 0.95,
    "divergence_reset": 0.1}
#: the trials' variants: (label, tempered, overrides)
TRIAL_VARIANTS: tuple[tuple[str, bool, dict[str, Any]], ...] = (
    ("nav2 defaults", False, {}),
    ("tempered, likelihood_field_prob", True, {}),
    ("tempered + 2000 hypotheses", True, {"hypothesis_particles": 2000}),
)


def _trials(n: int, seed: int = 0, tempered: bool = False,
            overrides: dict[str, Any] | None = None
            ) -> tuple[int, int, list[int | None], list[int | None]]:
    """Global localization from uniform particles (5000) and recovery from a kidnapping on
    the corridor loop of ``depthnav experiment localization``: the robot drives along the
    loop, 0.25 m per update, exact odometry, scans ray cast on the map; converged = estimate
    within 0.5 m and 0.3 rad within 100 updates.  ``tempered``: with :data:`TEMPERED`
    (else nav2's defaults with recovery 0.001 / 0.1), then ``overrides``.  Returns the
    converged counts and, per trial, the updates it took (None: not within 100)."""
    from depthnav.apps.localization_experiment import corridor_loop_grid, loop_waypoints
    from depthnav.geometry.se2 import between, compose
    from depthnav.localization.amcl import Amcl, AmclConfig
    from depthnav.localization.amcl_models import AmclMap

    amap = AmclMap.from_grid(corridor_loop_grid(), 2.0)
    path = loop_waypoints()
    rng = np.random.default_rng(seed)

    def run(am, s0: float, odom0: np.ndarray, steps: int = 100, stop: bool = True
            ) -> tuple[int | None, np.ndarray]:
        prev_truth = _loop_pose(path, s0)
        odom = odom0.copy()
        for k in range(steps):
            truth = _loop_pose(path, s0 + 0.25 * (k + 1))
            odom = compose(odom, between(prev_truth, truth))
            prev_truth = truth
            am.update(odom, [(_scan_at(amap, truth, 240), (0.0, 0.0, 0.0))])
            e = am.pose_at(odom)
            if stop and math.hypot(e[0] - truth[0], e[1] - truth[1]) < 0.5 and \
                    abs(math.remainder(e[2] - truth[2], 2 * math.pi)) < 0.3:
                return k + 1, odom
        return None, odom

    g_ok, k_ok, g_n, k_n = 0, 0, [], []
    for i in range(n):
        cfg = AmclConfig(min_particles=500, max_particles=5000, max_beams=60,
                         laser_max_range_m=-1.0, update_min_d_m=0.2, update_min_a_rad=0.2,
                         recovery_alpha_slow=0.001, recovery_alpha_fast=0.1, seed=seed + i,
                         **{**(TEMPERED if tempered else {}), **(overrides or {})})
        am = Amcl(cfg, amap, global_localization=True)
        r, odom = run(am, float(rng.uniform(0, 96)), np.zeros(3))
        g_ok += r is not None
        g_n.append(r)
        # kidnapping: a filter that tracks the robot (started on its pose, 20 updates), then
        # the robot is teleported to a random place of the loop, the odometry unaware
        s0 = float(rng.uniform(0, 96))
        am = Amcl(cfg, amap, initial_pose=_loop_pose(path, s0))
        _, odom = run(am, s0, np.zeros(3), 20, stop=False)
        r2, _ = run(am, float(rng.uniform(0, 96)), odom)
        k_ok += r2 is not None
        k_n.append(r2)
    return g_ok, k_ok, g_n, k_n


def trial_rows(trials: int) -> list[tuple[str, float, float, str]]:
    """The global-localization and kidnapping rows of every :data:`TRIAL_VARIANTS` entry
    (the time column: wall time per trial)."""
    rows: list[tuple[str, float, float, str]] = []
    for how, tempered, over in TRIAL_VARIANTS if trials > 0 else ():
        t0 = time.perf_counter()
        g_ok, k_ok, g_n, k_n = _trials(trials, tempered=tempered, overrides=over)
        el = (time.perf_counter() - t0) / trials
        rows.append((f"global localization ({how}), 5000 particles: {g_ok} of {trials} "
                     f"converged (updates {g_n})", el, el, "target 4 of 4"))
        rows.append((f"kidnapped robot ({how}): {k_ok} of {trials} recovered within 100 "
                     f"updates (updates {k_n})", el, el, "target 4 of 4"))
    return rows


def measure(map_path: Path, repeats: int, trials: int = 4
            ) -> list[tuple[str, float, float, str]]:
    """The AMCL cases (see the module docstring)."""
    from depthnav.io.map_server import load_map
    from depthnav.localization.amcl import Amcl, AmclConfig
    from depthnav.localization.amcl_models import (
        AmclMap,
        beam_select,
        likelihood_field_numpy,
        sensor_poses_in_grid,
    )
    rows: list[tuple[str, float, float, str]] = []
    grid = load_map(map_path)
    amap = AmclMap.from_grid(grid, 2.0)
    rng = np.random.default_rng(0)
    pose = amap.free_xy[len(amap.free_xy) // 2]
    true_pose = np.array([pose[0], pose[1], 0.3])
    for n, beams in ((2000, 60), (5000, 180)):
        scan = _scan_at(amap, true_pose, max(beams * 4, 181))
        cfg = AmclConfig(min_particles=n, max_particles=n, max_beams=beams,
                         laser_max_range_m=-1.0, update_min_d_m=0.0, update_min_a_rad=0.0)
        am = Amcl(cfg, amap, initial_pose=true_pose)
        odom = [np.zeros(3)]

        def step(am=am, odom=odom, scan=scan):
            odom[0] = odom[0] + np.array([0.05, 0.0, 0.01])
            am.request_nomotion_update()
            am.update(odom[0], [(scan, (0.0, 0.0, 0.0))])

        med, p10 = _time(step, repeats)
        rows.append((f"AMCL update {n} x {beams} (depthnav)", med, p10, "target <= "
                     + ("1.0 ms" if n == 2000 else "5 ms")))
        parts = am.particles.copy()
        wts = np.full(parts.shape[0], 1.0 / parts.shape[0])
        d = np.array([0.05, 0.0, 0.01])

        def numpy_update(parts=parts, wts=wts, scan=scan, cfg=cfg, d=d):
            _numpy_filter_update(parts, wts, d, d, scan, amap, cfg, rng)

        med, p10 = _time(numpy_update, repeats)
        rows.append((f"AMCL update {n} x {beams} (plain NumPy filter)", med, p10, "reference"))

        def sensor_model(am=am, scan=scan):
            am.likelihoods(scan, (0.0, 0.0, 0.0))

        med, p10 = _time(sensor_model, repeats)
        rows.append((f"  sensor model {n} x {beams} (numba kernel)", med, p10, ""))
        r, a = beam_select(scan.ranges, scan.angles(), beams, float(scan.range_max))

        def ref(am=am, r=r, a=a, scan=scan):
            pg = sensor_poses_in_grid(am.particles, (0.0, 0.0, 0.0), amap)
            likelihood_field_numpy(pg, r, a, amap, 0.5, 0.5, 0.2, float(scan.range_max))

        med, p10 = _time(ref, repeats)
        rows.append((f"  sensor model {n} x {beams} (NumPy reference)", med, p10, ""))
    # global localization: the first update from 20 000 uniform particles
    scan = _scan_at(amap, true_pose, 240)
    cfg = AmclConfig(min_particles=500, max_particles=20000, max_beams=60,
                     laser_max_range_m=-1.0)
    ts = []
    for k in range(max(3, repeats // 6)):
        am = Amcl(AmclConfig(**{**cfg.__dict__, "seed": k}), amap, global_localization=True)
        t0 = time.perf_counter()
        am.update(np.zeros(3), [(scan, (0.0, 0.0, 0.0))])
        ts.append(time.perf_counter() - t0)
    rows.append(("AMCL first global update, 20000 particles", float(np.median(ts)),
                 float(np.percentile(ts, 10)), "target <= 50 ms"))
    rows += trial_rows(trials)
    return rows


def fusion_rows(repeats: int) -> list[tuple[str, float, float, str]]:
    """EKF / UKF (15 states) and the planar UKF (5 and 8 states) predict + update of an
    odometry twist, and Madgwick, in one run (the 15-state UKF is the planar one's peer)."""
    from depthnav.localization.kalman import EKF, UKF
    from depthnav.localization.madgwick import MadgwickFilter, madgwick_batch
    from depthnav.localization.planar import PlanarUKF

    rows: list[tuple[str, float, float, str]] = []
    R = np.eye(3) * 0.01
    idx = np.array([6, 7, 11])
    for name, cls in (("EKF", EKF), ("UKF", UKF)):
        f = cls(two_d_mode=True)
        z = np.array([0.3, 0.0, 0.1])

        def kstep(f=f, z=z):
            f.predict(0.02)
            f.update(idx, z, R)

        med, p10 = _time(kstep, repeats * 20)
        rows.append((f"{name} 15-state predict + update (odom vx, vy, vyaw)", med, p10,
                     "target <= 50 us" if name == "UKF" else ""))
    R2 = np.diag([1e-3, 1e-2])
    for n in (5, 8):
        pf = PlanarUKF(np.eye(n) * 1e-2, np.eye(n) * 1e-2)

        def pstep(pf=pf):
            pf.predict(0.02)
            pf.update_odometry(0.3, 0.1, R2)

        med, p10 = _time(pstep, repeats * 20)
        rows.append((f"planar UKF {n}-state predict + update (odom v, w)", med, p10,
                     "target <= 20 us" if n == 5 else "gyro bias, k_w, k_d"))
    # Madgwick: one sample through the Python update, and the compiled batch over a "bag"
    mf = MadgwickFilter()
    tk = [0.0]

    def one():
        tk[0] += 0.01
        mf.update(tk[0], (0.01, -0.02, 0.1), (0.1, 0.2, 9.8))

    med, p10 = _time(one, repeats * 20)
    rows.append(("Madgwick, one sample (Python update)", med, p10, "target <= 1 us"))
    mm = MadgwickFilter()

    def one_step():
        tk[0] += 0.01
        mm.step(tk[0], 0.01, -0.02, 0.1, 0.1, 0.2, 9.8)

    med, p10 = _time(one_step, repeats * 20)
    rows.append(("Madgwick, one sample (Python step, no return)", med, p10, ""))
    m = 200_000
    g = np.tile([0.01, -0.02, 0.1], (m, 1))
    a = np.tile([0.1, 0.2, 9.8], (m, 1))
    med, p10 = _time(lambda: madgwick_batch([1.0, 0, 0, 0], g, a, 0.01, 0.1), 5)
    rows.append(("Madgwick, per sample in a 200 000-sample batch", med / m, p10 / m,
                 "target <= 0.05 us"))
    return rows


def pd_rows(pd_steps: int, progress: bool = False) -> list[tuple[str, float, float, str]]:
    """Covariance robustness: ``pd_steps`` random predict / update steps of the 15-state UKF
    (robot_localization's default alpha 1e-3; 1 to 5 random entries with random, badly
    scaled covariances) and of the 8-state planar UKF (random gyro / odometry / pose
    updates); a step counts when the covariance is not symmetric, not positive definite
    (LAPACK Cholesky) or the state not finite.  Nothing is repaired between steps."""
    from depthnav.localization.kalman import UKF
    from depthnav.localization.planar import PlanarUKF

    def bar(name: str):
        if not progress:
            return range(pd_steps)
        import sys

        from tqdm import tqdm  # progress bar on the long run only

        return tqdm(range(pd_steps), desc=name, file=sys.stderr, mininterval=2.0)

    def bad_state(x: np.ndarray, P: np.ndarray) -> bool:
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))) or not np.array_equal(P, P.T):
            return True
        try:
            np.linalg.cholesky(P)
        except np.linalg.LinAlgError:
            return True
        return False

    rows: list[tuple[str, float, float, str]] = []
    f = UKF()
    rr = np.random.default_rng(7)
    bad = 0
    t0 = time.perf_counter()
    for _ in bar("UKF 15-state"):
        f.predict(float(rr.uniform(1e-3, 0.5)))
        k = int(rr.integers(1, 6))
        ii = np.sort(rr.choice(15, size=k, replace=False))
        A = rr.normal(0, 1, (k, k))
        f.update(ii, rr.normal(0, 3, k), A @ A.T * 10.0 ** rr.uniform(-9, 1))
        bad += bad_state(f.x, f.P)
    el = time.perf_counter() - t0
    rows.append((f"UKF 15-state alpha 1e-3, {pd_steps} random steps: {bad} non-PD / NaN",
                 el / pd_steps, el / pd_steps, "target 0"))
    pf = PlanarUKF(np.diag([1e-3, 1e-3, 1e-3, 0.5, 1.0, 1e-7, 1e-10, 1e-10]), np.eye(8) * 1e-3)
    bad = 0
    t0 = time.perf_counter()
    for _ in bar("planar UKF 8-state"):
        pf.predict(float(rr.uniform(1e-3, 0.5)))
        kind = int(rr.integers(3))
        sc = 10.0 ** rr.uniform(-9, 1)
        if kind == 0:
            pf.update_gyro(float(rr.normal(0, 3)), sc)
        elif kind == 1:
            pf.update_odometry(float(rr.normal(0, 3)), float(rr.normal(0, 3)),
                               np.diag(10.0 ** rr.uniform(-9, 1, 2)))
        else:
            pf.update([0, 1, 2], rr.normal(0, 3, 3), np.eye(3) * sc)
        bad += bad_state(pf.x, pf.P)
    el = time.perf_counter() - t0
    rows.append((f"planar UKF 8-state alpha 1e-3, {pd_steps} random steps: {bad} non-PD / NaN",
                 el / pd_steps, el / pd_steps, "target 0"))
    return rows


def run(args: argparse.Namespace) -> int:
    """Run the localization bench with the parsed options ``args`` (those of :func:`add_arguments`);
    prints the figures.

    Returns
    -------
    int
        The exit status: 0, or 2 when the map is missing.
    """
    import numba

    if getattr(args, "kidnap_only", False):
        print(f"depthnav bench localization --kidnap-only: {args.trials} trials per variant "
              "on the experiment's corridor loop")
        _print_rows(trial_rows(args.trials))
        return 0
    map_path = args.map or _default_map()
    if not args.fusion_only and not Path(map_path).is_file():
        print(f"map not found: {map_path} (give --map)")
        return 2
    print(f"depthnav bench localization: map {map_path}")
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}")
    print("note: wall-clock on a shared 2-core machine; figures are slower than idle")
    pd_steps = 1_000_000 if args.pd_long else args.pd_steps
    rows = [] if args.fusion_only else measure(Path(map_path), args.repeats, args.trials)
    rows += fusion_rows(args.repeats)
    rows += pd_rows(pd_steps, progress=pd_steps >= 100_000)
    _print_rows(rows)
    return 0


def _print_rows(rows: list[tuple[str, float, float, str]]) -> None:
    print(f"{'case':58s} {'median':>10s} {'p10':>10s}  note")
    for name, med, p10, note in rows:
        unit, k = ("us", 1e6) if med < 1e-3 else ("ms", 1e3)
        print(f"{name:58s} {med * k:8.2f}{unit} {p10 * k:8.2f}{unit}  {note}")
