"""AMCL: hand-computed likelihoods, kernels vs NumPy references, KLD, motion models,
a brute-force posterior, tracking, recovery from a kidnapping, the jump detector."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.core.grid import OccupancyGrid
from depthnav.core.laserscan import LaserScan
from depthnav.localization import _amcl_kernels as K
from depthnav.localization.amcl import Amcl, AmclConfig, JumpDetector, kld_limit
from depthnav.localization.amcl_models import (
    AmclMap,
    beam_model_numpy,
    beam_select,
    cluster_labels_numpy,
    likelihood_field_numpy,
    likelihood_field_prob_numpy,
    motion_parameters,
    sample_motion,
    sensor_poses_in_grid,
)

sys.path.insert(0, str(Path(__file__).parent))
from _maps import room_grid, room_scan  # noqa: E402


def _tiny() -> AmclMap:
    """5 x 5 cells of 1 m, one occupied cell (2, 2), origin at (0, 0)."""
    occ = np.zeros((5, 5), dtype=bool)
    occ[2, 2] = True
    return AmclMap.from_grid(OccupancyGrid.from_occupied_mask(occ, 1.0), max_dist_m=2.0)


def test_tiny_map_distance_field_and_likelihood_by_hand():
    m = _tiny()
    assert m.dist_m[2, 0] == 2.0 and m.dist_m[3, 3] == pytest.approx(math.sqrt(2))
    assert m.dist_m[0, 0] == 2.0  # sqrt(8) capped at 2
    # laser at grid (0.5, 2.5) looking +x; beams end in cells (1, 2) [d = 1] and (2, 2) [d = 0]
    poses_g = np.array([[0.5, 2.5, 0.0]])
    ranges, angles = np.array([1.0, 2.0]), np.array([0.0, 0.0])
    zh, zr, s, rmax = 0.5, 0.5, 0.2, 4.0
    pz1 = zh * math.exp(-1.0 / (2 * s * s)) + zr / rmax
    pz0 = zh + zr / rmax
    hand = 1 + pz1 ** 3 + pz0 ** 3
    assert likelihood_field_numpy(poses_g, ranges, angles, m, zh, zr, s, rmax)[0] == \
        pytest.approx(hand, rel=1e-12)
    am = Amcl(AmclConfig(z_hit=zh, z_rand=zr, sigma_hit_m=s, laser_likelihood_max_dist_m=2.0,
                         laser_max_range_m=-1.0,
                         max_particles=10, min_particles=1), m)
    scan = LaserScan(angle_min=0.0, angle_max=0.0, angle_increment=0.01, range_min=0.0,
                     range_max=rmax, ranges=np.array([1.0], np.float32))
    # via the filter: base_link at world (0.5, 2.5), laser 1 m ahead in base -> d = 0
    p = am.likelihoods(scan, (1.0, 0.0, 0.0), np.array([[0.5, 2.5, 0.0]]))
    assert p[0] == pytest.approx(1 + pz0 ** 3, rel=1e-12)
    # prob model: exp(log pz1 + log pz0); an end point off the map uses the cap (d = 2)
    prob = likelihood_field_prob_numpy(poses_g, np.array([1.0, 10.0]), np.zeros(2), m,
                                       zh, zr, s, rmax)
    pz_cap = zh * math.exp(-4.0 / (2 * s * s)) + zr / rmax
    assert prob[0] == pytest.approx(pz1 * pz_cap, rel=1e-12)


def test_beam_model_by_hand():
    m = _tiny()
    # laser at (0.25, 2.5) +x: samples every 0.5 m, first in cell ix = 2 at t = 2.0
    poses_g = np.array([[0.25, 2.5, 0.0]])
    zh, zs, zm, zr, s, lam, rmax = 0.8, 0.1, 0.05, 0.05, 0.2, 0.1, 4.0
    obs = np.array([1.9, 4.0])
    out = beam_model_numpy(poses_g, obs, np.zeros(2), m, zh, zs, zm, zr, s, lam, rmax)
    pz_a = zh * math.exp(-0.01 / (2 * s * s)) + zs * lam * math.exp(-lam * 1.9) + zr / rmax
    pz_b = zh * math.exp(-4.0 / (2 * s * s)) + zm
    assert out[0] == pytest.approx(1 + pz_a ** 3 + pz_b ** 3, rel=1e-12)
    k = np.empty(1)
    K.beam_kernel(poses_g, obs, np.zeros(2), m.occ, 1.0, rmax, zh, zs, zm, zr, s, lam, k)
    assert k[0] == pytest.approx(out[0], rel=1e-12)


def test_beam_skipping_by_hand():
    m = _tiny()
    # 4 particles; beam 0 ends on the obstacle for all, beam 1 far from it for 3 of 4
    poses_g = np.array([[0.5, 2.5, 0.0]] * 3 + [[1.5, 2.5, 0.0]])
    ranges, angles = np.array([2.0, 1.0]), np.array([0.0, math.pi / 2])
    zh, zr, s, rmax = 0.5, 0.5, 0.2, 4.0
    out = likelihood_field_prob_numpy(poses_g, ranges, angles, m, zh, zr, s, rmax, True,
                                      0.5, 0.3, 0.9)
    # beam 1 ends at (0.5, 3.5) [d = 1.414 .. 2] for 3 particles, (1.5, 3.5) for the 4th:
    # 1/4 of particles see it near an obstacle <= 0.3 -> skipped; only beam 0 counts
    d0 = [m.dist_m[2, 2], m.dist_m[2, 2], m.dist_m[2, 2], m.dist_m[2, 3]]
    hand = [zh * math.exp(-d * d / (2 * s * s)) + zr / rmax for d in d0]
    np.testing.assert_allclose(out, hand, rtol=1e-12)
    k = np.empty(4)
    K.lf_prob_beamskip_kernel(poses_g, ranges * np.cos(angles), ranges * np.sin(angles),
                              zh * np.exp(-m.dist_m ** 2 / (2 * s * s)) + zr / rmax,
                              m.dist_m, 1.0, zh * math.exp(-4 / (2 * s * s)) + zr / rmax,
                              2.0, 0.5, 0.3, 0.9, k)
    np.testing.assert_allclose(k, out, rtol=1e-12)


@pytest.mark.parametrize("model", ["likelihood_field", "likelihood_field_prob", "beam",
                                   "beamskip"])
def test_kernels_match_numpy_reference(model):
    grid = room_grid()
    rng = np.random.default_rng(5)
    n = 300
    parts = np.column_stack([rng.uniform(-1, 9, n), rng.uniform(-1, 6, n),
                             rng.uniform(-math.pi, math.pi, n)])
    scan = room_scan((2.0, 2.5, 0.3), n_beams=121, range_max=6.0)
    kw = dict(laser_model_type="beam" if model == "beam" else
              ("likelihood_field_prob" if model == "beamskip" else model),
              do_beamskip=model == "beamskip", max_beams=30, max_particles=n, min_particles=1,
              laser_max_range_m=-1.0)
    am = Amcl(AmclConfig(**kw), grid)
    got = am.likelihoods(scan, (0.1, 0.0, 0.0), parts)
    c = am.cfg
    r, a = beam_select(scan.ranges, scan.angles(), 30, 6.0, skip_max=model != "beam")
    pg = sensor_poses_in_grid(parts, (0.1, 0.0, 0.0), am.map)
    if model == "beam":
        ref = beam_model_numpy(pg, r, a, am.map, c.z_hit, c.z_short, c.z_max, c.z_rand,
                               c.sigma_hit_m, c.lambda_short, 6.0)
    elif model == "likelihood_field":
        ref = likelihood_field_numpy(pg, r, a, am.map, c.z_hit, c.z_rand, c.sigma_hit_m, 6.0)
    else:
        ref = likelihood_field_prob_numpy(pg, r, a, am.map, c.z_hit, c.z_rand, c.sigma_hit_m,
                                          6.0, model == "beamskip")
    np.testing.assert_allclose(got, ref, rtol=1e-10)


def test_beam_select_like_amcl():
    r = np.array([1.0, np.nan, 2.0, np.inf, 3.0, 7.0, -np.inf, 4.0, 5.0])
    a = np.arange(9.0)
    # step = (9 - 1) // (5 - 1) = 2 -> beams 0, 2, 4, 6, 8; -inf dropped; 7.0 not picked
    rr, aa = beam_select(r, a, 5, 6.0)
    np.testing.assert_array_equal(aa, [0, 2, 4, 8])
    rr, aa = beam_select(r, a, 9, 6.0, skip_max=False)
    np.testing.assert_array_equal(rr, [1, 2, 6, 3, 6, 4, 5])  # inf and 7 -> range_max


def test_kld_limit_hand_values():
    # k = 10: b = 2/81, x = 1 - b + sqrt(b) 0.99 = 1.130869...; n = ceil(9 / 0.1 * x^3) = 131
    assert kld_limit(10, 0.05, 0.99, 1, 10**6) == 131
    assert kld_limit(10, 0.05, 0.99, 500, 5000) == 500
    assert kld_limit(1, 0.05, 0.99, 500, 5000) == 5000
    assert kld_limit(2000, 0.05, 0.99, 500, 5000) == 5000


@pytest.mark.parametrize("model", ["diff", "diff-corrected", "omni", "omni-corrected"])
def test_motion_models_noise_free(model):
    parts = np.array([[0.0, 0.0, math.pi / 2], [1.0, 1.0, 0.0]])
    # odometry: from (2, 0, 0) to (3, 0, 0.1)
    out = sample_motion(parts, np.array([3.0, 0.0, 0.1]), np.array([1.0, 0.0, 0.1]), model,
                        (0, 0, 0, 0, 0), np.random.default_rng(0))
    np.testing.assert_allclose(out, [[0.0, 1.0, math.pi / 2 + 0.1], [2.0, 1.0, 0.1]],
                               atol=1e-12)


def test_legacy_diff_uses_variance_as_sigma():
    parts = np.zeros((40000, 3))
    rng = np.random.default_rng(1)
    d = np.array([0.5, 0.0, 0.0])
    a = (0.0, 0.0, 0.4, 0.0, 0.0)
    legacy = sample_motion(parts, d, d, "diff", a, rng)
    fixed = sample_motion(parts, d, d, "diff-corrected", a, rng)
    assert np.std(legacy[:, 0]) == pytest.approx(0.4 * 0.25, rel=0.03)
    assert np.std(fixed[:, 0]) == pytest.approx(math.sqrt(0.4) * 0.5, rel=0.03)


def test_brute_force_posterior_matches_particles():
    """One likelihood_field_prob update from a uniform prior: the particle-weighted mean
    equals the posterior mean of a brute-force grid over (x, y, yaw)."""
    grid = room_grid()
    truth = (2.0, 3.5, 0.4)
    scan = room_scan(truth, n_beams=61, range_max=10.0)
    cfg = AmclConfig(laser_model_type="likelihood_field_prob", max_beams=20, sigma_hit_m=0.3,
                     z_rand=0.05, z_hit=0.95, max_particles=60000, min_particles=100, seed=2)
    am = Amcl(cfg, grid, initial_pose=truth)
    # brute force on a regular grid around the truth (the likelihood is negligible elsewhere)
    xs = np.arange(1.0, 3.0001, 0.05)
    ys = np.arange(2.5, 4.5001, 0.05)
    ts = np.arange(-0.2, 1.0001, 0.02)
    X, Y, T = np.meshgrid(xs, ys, ts, indexing="ij")
    G = np.column_stack([X.ravel(), Y.ravel(), T.ravel()])
    r, a = beam_select(scan.ranges, scan.angles(), 20, 10.0)
    pg = sensor_poses_in_grid(G, (0.0, 0.0, 0.0), am.map)
    lik = likelihood_field_prob_numpy(pg, r, a, am.map, 0.95, 0.05, 0.3, 10.0)
    post = lik / lik.sum()
    bf_mean = post @ G
    # particles: uniform over the same box, weighted by one sensor update
    rng = np.random.default_rng(3)
    n = 60000
    am.particles = np.column_stack([rng.uniform(1.0, 3.0, n), rng.uniform(2.5, 4.5, n),
                                    rng.uniform(-0.2, 1.0, n)])
    am.weights = np.full(n, 1.0 / n)
    am._sensor_update(scan, (0.0, 0.0, 0.0))
    pf_mean = am.weights @ am.particles
    np.testing.assert_allclose(pf_mean, bf_mean, atol=0.02)
    np.testing.assert_allclose(bf_mean, truth, atol=0.15)  # a broad posterior (sigma 0.3)


def _drifting_odometry(poses):
    """Odometry that integrates the true body motion with a 3 % scale error and a yaw-rate
    bias of 0.01 rad per step (it drifts without bound)."""
    from depthnav.geometry.se2 import between, compose

    rel = between(poses[:-1], poses[1:])
    rel[:, :2] *= 1.03
    rel[:, 2] += 0.01
    odom = [np.zeros(3)]
    for r in rel:
        odom.append(compose(odom[-1], r))
    return np.array(odom)


def _loop_poses(n=240):
    t = np.linspace(0, 4 * math.pi, n)
    return np.column_stack([4 + 2.5 * np.cos(t), 2.5 + 1.6 * np.sin(t), t + math.pi / 2])


def test_tracking_with_drifting_odometry():
    grid = room_grid()
    poses = _loop_poses()
    odom = _drifting_odometry(poses)
    cfg = AmclConfig(max_particles=1000, min_particles=200, update_min_d_m=0.1,
                     update_min_a_rad=0.1, seed=1)
    am = Amcl(cfg, grid, initial_pose=poses[0])
    est = []
    for i, p in enumerate(poses):
        am.update(odom[i], [(room_scan(p, n_beams=121, range_max=10.0), (0.0, 0.0, 0.0))], i)
        est.append(am.pose_at(odom[i]))
    est = np.array(est)
    err = np.hypot(*(est[:, :2] - poses[:, :2]).T)
    drift = np.hypot(*(odom[:, :2] - (poses[:, :2] - poses[0, :2])).T)
    assert drift.max() > 2.0  # the odometry alone is lost
    assert err[20:].mean() < 0.15 and err.max() < 0.4  # bounded, the odometry is not
    assert not am.jumps.events


def test_global_localization_and_kidnapping_recovery():
    grid = room_grid()
    truth = np.array([1.5, 1.2, 0.3])
    cfg = AmclConfig(max_particles=5000, min_particles=500, recovery_alpha_slow=0.001,
                     recovery_alpha_fast=0.1, laser_model_type="likelihood_field",
                     max_beams=40, seed=4)
    am = Amcl(cfg, grid, global_localization=True)
    for _ in range(15):
        am.request_nomotion_update()
        am.update(np.zeros(3), [(room_scan(truth, 121, range_max=10.0), (0, 0, 0))])
    assert np.hypot(*(am.estimate.pose[:2] - truth[:2])) < 0.2
    # kidnap: the robot is now elsewhere, odometry did not notice; it turns in place
    kid = np.array([6.8, 3.8, -2.0])
    odom = np.zeros(3)
    recovered_after = None
    for k in range(100):
        kid[2] += 0.25
        odom[2] += 0.25
        am.update(odom.copy(), [(room_scan(kid, 121, range_max=10.0), (0, 0, 0))])
        if np.hypot(*(am.estimate.pose[:2] - kid[:2])) < 0.15:
            recovered_after = k + 1
            break
    assert recovered_after is not None and recovered_after <= 100


def test_jump_detector_by_hand():
    jd = JumpDetector(distance_m=0.5, angle_rad=0.5)
    assert jd.check(0.0, (0, 0, 0), (10, 10, 0)) is None
    # odometry moved 1 m forward, estimate too: no jump
    assert jd.check(1.0, (1, 0, 0), (11, 10, 0)) is None
    # estimate leaps 2 m sideways while odometry moved 0.1 m forward
    ev = jd.check(2.0, (1.1, 2.0, 0), (11.1, 10, 0))
    assert ev is not None and ev.distance_m == pytest.approx(2.0) and len(jd.events) == 1


def test_config_errors():
    with pytest.raises(ConfigError, match="min_particles"):
        AmclConfig(min_particles=10, max_particles=5)
    with pytest.raises(ConfigError, match="laser_model_type"):
        AmclConfig(laser_model_type="gaussian")
    with pytest.raises(ConfigError, match="robot_model_type"):
        AmclConfig(robot_model_type="ackermann")
    with pytest.raises(ConfigError, match="sigma_hit_m"):
        AmclConfig(sigma_hit_m=0.0)


@pytest.mark.parametrize("model", ["diff", "diff-corrected", "omni", "omni-corrected"])
def test_motion_kernels_match_numpy(model):
    rng = np.random.default_rng(9)
    parts = np.column_stack([rng.normal(0, 1, 500), rng.normal(0, 1, 500),
                             rng.uniform(-math.pi, math.pi, 500)])
    g = rng.standard_normal((3, 500))
    odom, delta = np.array([1.0, 2.0, 0.4]), np.array([0.15, -0.05, 0.12])
    ref = sample_motion(parts, odom, delta, model, (0.2, 0.1, 0.3, 0.1, 0.2), rng, g)
    kind, prm = motion_parameters(odom, delta, model, (0.2, 0.1, 0.3, 0.1, 0.2))
    got = parts.copy()
    (K.diff_motion_kernel if kind == "diff" else K.omni_motion_kernel)(got, *prm, g)
    np.testing.assert_allclose(got, ref, atol=1e-12)


def test_bin_clusters_kernel_matches_brute_force():
    rng = np.random.default_rng(2)
    keys = np.unique(np.column_stack([rng.integers(0, 8, 80), rng.integers(0, 8, 80),
                                      rng.integers(-18, 18, 80)]), axis=0)
    lab = np.empty(keys.shape[0], dtype=np.int64)
    n = K.bin_clusters_kernel(keys, 36, lab)
    ref = cluster_labels_numpy(keys, 36)
    assert n == ref.max() + 1
    np.testing.assert_array_equal(lab, ref)
    lab2 = np.empty_like(lab)
    lo = keys[:, :2].min(axis=0)
    span = keys[:, :2].max(axis=0) - lo + 1
    assert K.bin_clusters_dense_kernel(keys, lo[0], lo[1], span[0], span[1], 36, lab2) == n
    np.testing.assert_array_equal(lab2, ref)
    # corner-touching bins join; two apart do not; yaw bins -18 and 17 are neighbours
    two = np.array([[0, 0, -18], [0, 0, 17], [1, 1, 16], [3, 3, 3]])
    two = two[np.lexsort(two.T[::-1])]
    lab = np.empty(4, dtype=np.int64)
    assert K.bin_clusters_kernel(two, 36, lab) == 2
    assert lab.tolist() == [0, 0, 0, 1]


def test_estimate_across_pi_is_not_split():
    grid = room_grid()
    am = Amcl(AmclConfig(max_particles=2000, min_particles=100, seed=3), grid,
              initial_pose=(4.0, 2.5, math.pi))
    am.set_pose((4.0, 2.5, math.pi), (0.01, 0.01, math.radians(6) ** 2))
    # half the particles at yaw > 170 deg, half < -170 deg: one cluster, mean at pi
    assert abs(math.remainder(am.estimate.pose[2] - math.pi, 2 * math.pi)) < math.radians(1)


def test_compiled_estimate_and_kld_match_reference():
    from depthnav.localization.amcl import _kld_count_numpy

    grid = room_grid()
    am = Amcl(AmclConfig(max_particles=3000, min_particles=10, seed=1), grid,
              global_localization=True)
    rng = np.random.default_rng(8)
    for trial in range(5):
        if trial:  # a few blobs, one across +-pi
            c = rng.choice(4, 3000)
            centres = np.array([[2, 2, 3.1], [6, 3, 0.0], [3, 4, -3.1], [7, 1, 1.0]])
            am.particles = centres[c] + rng.normal(0, [0.3, 0.3, 0.1], (3000, 3))
            am.particles[:, 2] = np.arctan2(np.sin(am.particles[:, 2]),
                                            np.cos(am.particles[:, 2]))
        am.weights = rng.random(3000)
        am.weights /= am.weights.sum()
        am._estimate()
        got = am.estimate
        am._estimate_reference()
        ref = am.estimate
        np.testing.assert_allclose(got.pose, ref.pose, atol=1e-9)
        np.testing.assert_allclose(got.covariance, ref.covariance, atol=1e-9)
        assert got.weight == pytest.approx(ref.weight)
        keys = np.floor(am.particles / [0.5, 0.5, math.radians(10)]).astype(np.int64)
        keys[:, 2] = (keys[:, 2] + 18) % 36 - 18
        lo = keys[:, :2].min(axis=0)
        span = keys[:, :2].max(axis=0) - lo + 1
        for nmin in (10, 500):
            assert K.kld_stop_kernel(keys, lo[0], lo[1], span[0], span[1], 36, 0.05, 0.99,
                                     nmin, 3000) == \
                _kld_count_numpy(am.particles, 0.05, 0.99, nmin, 3000)


@pytest.mark.parametrize("model", ["likelihood_field", "likelihood_field_prob"])
def test_fused_likelihood_kernel_with_rotated_origin_and_laser_yaw(model):
    """The fused kernel applies laser pose and grid origin itself: equal to the NumPy
    reference on poses made by ``sensor_poses_in_grid`` (rotated origin, yawed laser)."""
    rng = np.random.default_rng(12)
    occ = rng.random((40, 50)) < 0.08
    grid = OccupancyGrid.from_occupied_mask(occ, 0.1, (1.0, -2.0, 0.4))
    amap = AmclMap.from_grid(grid, 1.5)
    parts = np.column_stack([rng.uniform(-1, 6, 400), rng.uniform(-2, 4, 400),
                             rng.uniform(-math.pi, math.pi, 400)])
    laser = (0.2, -0.05, 0.7)
    r = rng.uniform(0.1, 4.0, 45)
    a = np.linspace(-2.0, 2.0, 45)
    out = np.empty(400)
    grid_pz = 0.5 * np.exp(-(amap.dist_m ** 2) / (2 * 0.2 ** 2)) + 0.5 / 5.0
    pz_out = 0.5 * math.exp(-(1.5 ** 2) / (2 * 0.2 ** 2)) + 0.5 / 5.0
    K.lf_particles_kernel(parts, *laser, *amap.origin, r * np.cos(a), r * np.sin(a),
                          grid_pz, 10.0, pz_out, model == "likelihood_field_prob", out)
    pg = sensor_poses_in_grid(parts, laser, amap)
    f = likelihood_field_numpy if model == "likelihood_field" else likelihood_field_prob_numpy
    np.testing.assert_allclose(out, f(pg, r, a, amap, 0.5, 0.5, 0.2, 5.0), rtol=1e-10)


def test_fast_diff_motion_kernel_matches_numpy():
    rng = np.random.default_rng(10)
    parts = np.column_stack([rng.normal(0, 1, 500), rng.normal(0, 1, 500),
                             rng.uniform(-math.pi, math.pi, 500)])
    g = rng.standard_normal((3, 500)) * 3.0  # large draws: angles leave [-pi, pi]
    for model in ("diff", "diff-corrected"):
        odom, delta = np.array([1.0, 2.0, 3.0]), np.array([0.3, -0.2, 2.9])
        ref = sample_motion(parts, odom, delta, model, (0.5, 0.1, 0.3, 0.1, 0.2), rng, g)
        kind, prm = motion_parameters(odom, delta, model, (0.5, 0.1, 0.3, 0.1, 0.2))
        got = parts.copy()
        K.diff_motion_fast_kernel(got, *prm, g)
        np.testing.assert_allclose(got[:, :2], ref[:, :2], atol=1e-12)
        dth = np.abs(np.remainder(got[:, 2] - ref[:, 2] + math.pi, 2 * math.pi) - math.pi)
        assert dth.max() < 1e-12 and np.all(np.abs(got[:, 2]) <= math.pi)


@pytest.mark.parametrize("systematic", [False, True])
@pytest.mark.parametrize("w_diff", [0.0, 0.3])
def test_kld_resample_kernel_matches_numpy(systematic, w_diff):
    from depthnav.localization.amcl import (
        BIN_TH_RAD,
        BIN_XY_M,
        _kld_count_numpy,
        kld_resample_numpy,
    )

    grid = room_grid()
    am = Amcl(AmclConfig(max_particles=3000, min_particles=50), grid, global_localization=True)
    rng = np.random.default_rng(3)
    m = 1200
    parts = np.column_stack([rng.normal(3, 0.4, m), rng.normal(2, 0.3, m),
                             rng.normal(3.0, 0.2, m)])
    parts[:, 2] = np.arctan2(np.sin(parts[:, 2]), np.cos(parts[:, 2]))
    w = rng.random(m) ** 4
    cum = np.cumsum(w)
    cum /= cum[-1]
    nmax = 3000
    u_pick, u_inj, u_rand = rng.random(nmax), rng.random(nmax), rng.random((nmax, 4))
    u_sys = 0.37
    fb = am._free_bins
    out = np.empty((nmax, 3))
    n = K.kld_resample_kernel(parts, cum, u_pick, w_diff, u_inj, am.map.free_xy, 0.1, u_rand,
                              *fb, BIN_XY_M, BIN_TH_RAD, 36, 0.05, 0.99, 50, nmax,
                              systematic, u_sys, 8_000_000, out)
    ref = kld_resample_numpy(parts, cum, u_pick, w_diff, u_inj, am.map.free_xy, 0.1, u_rand,
                             0.05, 0.99, 50, nmax, systematic, u_sys)
    assert n == ref.shape[0] and 50 <= n <= nmax
    assert w_diff > 0 or n < nmax  # a compact cloud stops early
    np.testing.assert_array_equal(out[:n], ref)
    if not systematic:  # the stop rule, checked on the kept draws by the reference counter
        assert _kld_count_numpy(out[:n], 0.05, 0.99, 50, nmax) == n
    if w_diff > 0:  # recovery particles: uniform over the free cells
        fresh = ~np.isin(out[:n, 0], parts[:, 0])
        assert abs(fresh.mean() - w_diff) < 0.1
    if systematic and w_diff == 0:  # low variance: every count within 1 of n w
        counts = np.bincount(np.searchsorted(parts[:, 0], out[:n, 0], sorter=np.argsort(
            parts[:, 0])), minlength=m)
        expect = np.sort(w / w.sum() * n)[::-1]
        assert np.all(np.abs(np.sort(counts)[::-1] - expect) < 1.0 + 1e-9)


def test_kld_resample_kernel_refuses_a_too_large_box():
    parts = np.array([[0.0, 0.0, 0.0], [1e6, 1e6, 0.0]])
    out = np.empty((10, 3))
    n = K.kld_resample_kernel(parts, np.array([0.5, 1.0]), np.full(10, 0.2), 0.0, np.empty(0),
                              np.zeros((1, 2)), 0.1, np.empty((0, 4)), 1 << 40, 1 << 40,
                              -(1 << 40), -(1 << 40), 0.5, math.radians(10), 36, 0.05, 0.99,
                              1, 10, False, 0.0, 8_000_000, out)
    assert n == -1


def test_selective_resampling_keeps_weights_until_neff_halves():
    grid = room_grid()
    cfg = AmclConfig(max_particles=500, min_particles=500, selective_resampling=True,
                     update_min_d_m=0.0, update_min_a_rad=0.0, seed=2)
    am = Amcl(cfg, grid, initial_pose=(2.0, 2.5, 0.3))
    am.set_pose((2.0, 2.5, 0.3), (1e-6, 1e-6, 1e-8))  # nearly identical particles
    before = am.particles.copy()
    am.update(np.zeros(3), [(room_scan((2.0, 2.5, 0.3), 61, range_max=10.0), (0, 0, 0))])
    # equal likelihoods -> N_eff stays ~N -> no resampling: same particles, weights kept
    assert am.effective_sample_size() > 0.5 * 500
    np.testing.assert_array_equal(am.particles, before)
    w = np.zeros(500)
    w[:10] = 0.1
    am.weights = w
    assert am.effective_sample_size() == pytest.approx(10.0)


def test_tempered_global_localization_weights_and_schedule():
    """After global localization the weights are p^(1/T) (T = global_temperature, times
    temperature_decay per update, down to 1); the recovery averages restart at T = 1."""
    grid = room_grid()
    cfg = AmclConfig(max_particles=800, min_particles=800, global_temperature=8.0,
                     temperature_decay=0.5, resample_interval=1000,
                     laser_model_type="likelihood_field_prob", recovery_alpha_slow=0.001,
                     recovery_alpha_fast=0.1, seed=5)
    am = Amcl(cfg, grid, global_localization=True)
    assert am.temperature == 8.0
    scan = room_scan((2.0, 2.5, 0.3), 61, range_max=10.0)
    p = am.likelihoods(scan, (0.0, 0.0, 0.0))
    am.update(np.zeros(3), [(scan, (0.0, 0.0, 0.0))])
    expect = p ** (1 / 8.0)
    np.testing.assert_allclose(am.weights, expect / expect.sum(), rtol=1e-9)
    temps = [am.temperature]
    for _ in range(3):
        am.request_nomotion_update()
        am.update(np.zeros(3), [(scan, (0.0, 0.0, 0.0))])
        temps.append(am.temperature)
    assert temps == [4.0, 2.0, 1.0, 1.0]
    # the averages restarted when T reached 1 and were seeded by the next update only
    am2 = Amcl(cfg, grid, global_localization=True)
    for _ in range(3):
        am2.request_nomotion_update()
        am2.update(np.zeros(3), [(scan, (0.0, 0.0, 0.0))])
    assert am2.temperature == 1.0 and am2.w_slow == 0.0 and am2.w_fast == 0.0
    am.set_pose((1.0, 1.0, 0.0))
    assert am.temperature == 1.0



def test_divergence_ratio_is_the_bias_corrected_average_ratio():
    am = Amcl(AmclConfig(recovery_alpha_slow=0.5, recovery_alpha_fast=0.25,
                         divergence_reset=0.3, max_particles=100, min_particles=100),
              room_grid(), initial_pose=(2.0, 2.5, 0.0))
    assert am.divergence_ratio() == 1.0  # nothing averaged yet
    am._div = [0.3, 0.2, 2]
    # slow: 0.3 / (1 - 0.5^2) = 0.4; fast: 0.2 / (1 - 0.75^2) = 0.457142...
    assert am.divergence_ratio() == pytest.approx((0.2 / 0.4375) / (0.3 / 0.75), rel=1e-12)
    assert not am._diverged()  # fewer than 10 averaged updates
    am._div = [0.3, 0.05, 10]
    slow, fast = 0.3 / (1 - 0.5 ** 10), 0.05 / (1 - 0.75 ** 10)
    assert am.divergence_ratio() == pytest.approx(fast / slow, rel=1e-12)
    assert am._diverged() == (1 - fast / slow > 0.3)


def test_divergence_reset_restarts_global_localization_after_a_kidnapping():
    grid = room_grid()
    truth = np.array([1.5, 1.2, 0.3])
    cfg = AmclConfig(max_particles=2000, min_particles=300, max_beams=40,
                     laser_model_type="likelihood_field_prob", recovery_alpha_slow=0.01,
                     recovery_alpha_fast=0.3, divergence_reset=0.1, global_temperature=20.0,
                     update_min_d_m=0.0, update_min_a_rad=0.0, seed=6)
    am = Amcl(cfg, grid, initial_pose=truth)
    for _ in range(25):  # tracking: the per-beam likelihood stays at its average
        am.request_nomotion_update()
        am.update(np.zeros(3), [(room_scan(truth, 121, range_max=10.0), (0, 0, 0))])
    assert am.resets == 0 and am.divergence_ratio() > 0.9
    kid = np.array([6.8, 3.8, -2.0])
    for _ in range(15):
        am.request_nomotion_update()
        am.update(np.zeros(3), [(room_scan(kid, 121, range_max=10.0), (0, 0, 0))])
        if am.resets:
            break
    assert am.resets == 1
    assert am.temperature == 20.0 and am.particles.shape[0] == 2000  # uniform, tempered
