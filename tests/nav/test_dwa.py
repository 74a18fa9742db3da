"""DWA local planner: dynamic window, collision-free choices, scoring, goal handling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import ConfigError
from depthnav.nav.controllers import DWAConfig, DWAPlanner, GridView, LocalController
from depthnav.nav.controllers._dwa_kernels import (
    bfs_distance,
    bfs_distance_ref,
    footprint_costs,
    footprint_costs_ref,
)
from depthnav.nav.controllers.dwa import (
    _OscillationFlags,
    dynamic_window,
    footprint_samples,
    simulate_rollouts,
    velocity_iterator,
    velocity_samples,
)

RES = 0.05


def empty_grid(n: int = 120) -> GridView:
    return GridView(np.zeros((n, n), np.uint8), -n * RES / 2, -n * RES / 2, RES)


def straight_plan(length: float = 3.0, yaw: float = 0.0) -> np.ndarray:
    s = np.linspace(0.0, length, int(length / 0.05) + 1)
    return np.column_stack([s * math.cos(yaw), s * math.sin(yaw), np.full(len(s), yaw)])


def footprint_hits(cfg: DWAConfig, traj: np.ndarray, grid: GridView) -> bool:
    """Independent check: any footprint sample of any pose on a lethal / off-map cell."""
    fp = footprint_samples(cfg.footprint, grid.resolution_m)
    for x, y, th in traj:
        c, s = math.cos(th), math.sin(th)
        wx = x + c * fp[:, 0] - s * fp[:, 1]
        wy = y + s * fp[:, 0] + c * fp[:, 1]
        ix, iy = grid.world_to_cell(wx, wy)
        ny, nx = grid.costs.shape
        if ((ix < 0) | (iy < 0) | (ix >= nx) | (iy >= ny)).any():
            return True
        if (grid.costs[iy, ix] >= 254).any():
            return True
    return False


def test_dwa_is_a_local_controller():
    assert isinstance(DWAPlanner(), LocalController)


def test_velocity_iterator_inserts_zero_and_keeps_ends():
    v = velocity_iterator(-0.05, 0.05, 20)
    assert len(v) == 21 and v[0] == -0.05 and v[-1] == 0.05
    assert np.count_nonzero(v == 0.0) == 1
    assert np.all(np.diff(v) > 0)
    np.testing.assert_array_equal(velocity_iterator(0.2, 0.2, 5), [0.2])
    np.testing.assert_allclose(velocity_iterator(0.1, 0.2, 3), [0.1, 0.15, 0.2])


def test_dynamic_window_closed_form_thesis_values():
    cfg = DWAConfig()  # thesis: acc 0.1 / 0.4, 8 Hz -> 0.0125 m/s and 0.05 rad/s per period
    lo, hi = dynamic_window(np.array([0.1, 0.0, 0.2]), cfg)
    np.testing.assert_allclose(lo, [0.0875, 0.0, 0.15])
    np.testing.assert_allclose(hi, [0.1125, 0.0, 0.25])
    # at rest: vx clipped up to min_vel_x (0.05 > 0 + 0.0125), as DWAPlannerROS does
    lo, hi = dynamic_window(np.zeros(3), cfg)
    np.testing.assert_allclose(lo, [0.05, 0.0, -0.05])
    np.testing.assert_allclose(hi, [0.05, 0.0, 0.05])


@settings(max_examples=60, deadline=None)
@given(vx=st.floats(0.0, 0.3), wz=st.floats(-0.6, 0.6))
def test_samples_respect_the_dynamic_window_and_limits(vx, wz):
    cfg = DWAConfig()
    s = velocity_samples(np.array([vx, 0.0, wz]), cfg)
    lo, hi = dynamic_window(np.array([vx, 0.0, wz]), cfg)
    assert len(s) > 0
    assert np.all(s >= lo - 1e-12) and np.all(s <= hi + 1e-12)
    assert np.all(s[:, 0] <= cfg.max_vel_x_mps + 1e-12)
    assert np.all(s[:, 0] >= cfg.min_vel_x_mps - 1e-12)
    assert np.all(np.abs(s[:, 2]) <= cfg.max_vel_theta_radps + 1e-12)
    assert np.all(s[:, 1] == 0.0)  # non-holonomic: no strafing
    # within the window's reach from the current velocity
    assert np.all(np.abs(s[:, 2] - np.clip(wz, -0.5, 0.5)) <= 0.05 + 1e-9) or abs(wz) > 0.5


def test_rollout_step_count_and_endpoint_follow_ros():
    cfg = DWAConfig()
    ro = simulate_rollouts(np.zeros(3), np.array([[0.25, 0.0, 0.0], [0.0, 0.0, 0.5]]), cfg)
    # ceil(0.25 * 1.7 / 0.025) = 17 steps; ceil(0.5 * 1.7 / 0.1) = 9 steps
    np.testing.assert_array_equal(ro.n_score, [17, 9])
    # points at t = 0 .. (n - 1) dt: the straight one ends at 16/17 * 0.425 m
    assert ro.x[0, 16] == pytest.approx(0.25 * 1.7 * 16 / 17)
    assert ro.yaw[1, 8] == pytest.approx(0.5 * 1.7 * 8 / 9)
    # by time: ceil(1.7 / 0.025) = 68 steps for every sample
    ro2 = simulate_rollouts(np.zeros(3), np.array([[0.25, 0.0, 0.0]]),
                            DWAConfig(discretize_by_time=True))
    assert ro2.n_score[0] == 68


def test_stop_time_buffer_extends_the_collision_horizon():
    # sim_time 0.5 s at 0.25 m/s reaches 0.125 m; braking at 0.1 m/s^2 needs 1.25 s + 0.2 s
    cfg = DWAConfig(sim_time_s=0.5, stop_time_buffer_s=0.2)
    ro = simulate_rollouts(np.zeros(3), np.array([[0.25, 0.0, 0.0]]), cfg)
    dt = ro.dt[0]
    assert ro.n_check[0] == math.ceil(1.45 / dt - 1e-9) > ro.n_score[0]
    grid = empty_grid()
    costs = grid.costs.copy()
    ix, _ = grid.world_to_cell(np.array([0.28 + 0.25]), np.array([0.0]))
    costs[:, ix[0]] = 254  # a wall 0.25 m ahead of the footprint's front edge
    g = GridView(costs, *grid[1:])
    p = DWAPlanner(cfg)
    _, hit = p.check_rollouts(ro, g)
    assert hit[0]
    p0 = DWAPlanner(DWAConfig(sim_time_s=0.5, stop_time_buffer_s=0.0))
    ro0 = simulate_rollouts(np.zeros(3), np.array([[0.25, 0.0, 0.0]]), p0.config)
    assert ro0.n_check[0] == ro0.n_score[0]
    assert not p0.check_rollouts(ro0, g)[1][0]


def test_straight_plan_picks_full_speed_ahead():
    p = DWAPlanner()
    plan = straight_plan() + np.array([0.0, 0.025, 0.0])  # along a row of cell centres
    r = p.compute_command((0, 0.025, 0), (0.2, 0, 0), plan, empty_grid())
    assert r.ok and r.mode == "dwa"
    assert r.command.vx_mps == pytest.approx(0.2125)  # top of the window (0.2 + 0.0125)
    assert r.command.wz_radps == pytest.approx(0.0)


def test_plan_to_the_left_turns_left():
    # a wide window (ROS' default acc_lim_theta 3.2 -> +-0.4 rad/s per period)
    cfg = DWAConfig(acc_lim_theta_radps2=3.2)
    for sign in (1.0, -1.0):
        r = DWAPlanner(cfg).compute_command((0, 0, 0), (0.1, 0, 0.0),
                                            straight_plan(yaw=sign * math.pi / 2), empty_grid())
        assert r.ok
        assert sign * r.command.wz_radps >= 0.3
        costs, w = r.extras["costs"], r.extras["samples"][:, 2]
        ok = costs >= 0
        # the best turn toward the plan beats the best turn away from it
        assert costs[ok & (sign * w > 0)].min() < costs[ok & (sign * w < 0)].min()


def test_wall_ahead_means_no_valid_trajectory():
    grid = empty_grid()
    costs = grid.costs.copy()
    ix, _ = grid.world_to_cell(np.array([0.35]), np.array([0.0]))
    costs[:, ix[0]:] = 254
    r = DWAPlanner().compute_command((0, 0, 0), (0.2, 0, 0), straight_plan(),
                                     GridView(costs, *grid[1:]))
    assert not r.ok and r.command == (0.0, 0.0, 0.0)
    assert "no valid trajectory" in r.reason


@pytest.mark.parametrize("seed", range(6))
def test_never_picks_a_colliding_trajectory(seed):
    rng = np.random.default_rng(seed)
    grid = empty_grid()
    costs = grid.costs.copy()
    # random lethal blobs, but none under the robot's start footprint
    for _ in range(25):
        cx, cy = rng.integers(0, 120, 2)
        costs[max(0, cy - 2):cy + 2, max(0, cx - 2):cx + 2] = 254
    costs[48:72, 48:72] = 0
    g = GridView(costs, *grid[1:])
    cfg = DWAConfig()
    p = DWAPlanner(cfg)
    vel = np.array([0.2, 0.0, rng.uniform(-0.3, 0.3)])
    r = p.compute_command((0, 0, rng.uniform(-3, 3)), vel,
                          straight_plan(yaw=rng.uniform(-3, 3)), g)
    samples = r.extras["samples"]
    assert r.n_valid <= len(samples)
    if r.ok:
        assert not footprint_hits(cfg, r.trajectory, g)
    # no rollout marked valid collides, and the kernel's verdict matches the independent check
    valid, collides = r.extras["valid"], r.extras["collides"]
    assert not np.any(valid & collides)
    ro = simulate_rollouts(np.array([0.0, 0.0, r.extras["pose"][2]]), samples, cfg)
    for k in np.flatnonzero(~collides)[:10]:
        n = int(ro.n_check[k])
        traj = np.column_stack([ro.x[k, :n], ro.y[k, :n], ro.yaw[k, :n]])
        assert not footprint_hits(cfg, traj, g)


def test_occdist_prefers_the_low_cost_side():
    grid = empty_grid()
    costs = grid.costs.copy()
    # inflated cost (200) on y < -0.30: the footprint's right edge (y = -0.28) is 2 cm away
    _, iy = grid.world_to_cell(np.array([0.0]), np.array([-0.30]))
    costs[: iy[0], :] = 200
    g = GridView(costs, *grid[1:])
    cfg = DWAConfig(path_distance_bias=0.0, goal_distance_bias=0.0, occdist_scale=1.0)
    r = DWAPlanner(cfg).compute_command((0, 0, 0), (0.1, 0, 0), straight_plan(), g)
    e = r.extras
    w = e["samples"][:, 2]
    hard_right = np.isclose(w, -0.05)
    assert np.all(e["max_cost"][hard_right] == 200)  # the front-right corner dips in
    assert r.ok and r.command.wz_radps > -0.05
    best = int(np.argmin(np.where(e["valid"], e["costs"], np.inf)))
    assert e["max_cost"][best] == 0 and e["costs"][best] == 0.0


def test_rotate_to_goal_then_reached():
    cfg = DWAConfig()
    p = DWAPlanner(cfg)
    plan = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 1.0]])
    r = p.compute_command((0, 0, 0), (0, 0, 0), plan, empty_grid())
    assert r.ok and r.mode == "rotate" and not r.goal_reached
    # from rest: min(max(|err|, min_vel_theta), max_vel_theta) = 0.5 limited to 0 + 0.05
    assert r.command.wz_radps == pytest.approx(0.05)
    r = p.compute_command((0, 0, 0.95), (0, 0, 0.0), plan, empty_grid())
    assert r.goal_reached and r.mode == "reached"
    # inside tolerances but still moving: zero command, not yet reached
    r = p.compute_command((0, 0, 0.95), (0.05, 0, 0.0), plan, empty_grid())
    assert r.ok and not r.goal_reached and r.command == (0.0, 0.0, 0.0)


def test_moving_robot_brakes_before_rotating():
    p = DWAPlanner()
    plan = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 1.0]])
    r = p.compute_command((0, 0, 0), (0.2, 0, 0.1), plan, empty_grid())
    assert r.mode == "stop"
    assert r.command.vx_mps == pytest.approx(0.2 - 0.1 * 0.125)
    assert r.command.wz_radps == pytest.approx(0.1 - 0.4 * 0.125)


def test_latched_tolerance_keeps_rotating_outside_the_radius():
    p = DWAPlanner(DWAConfig(latch_xy_goal_tolerance=True))
    plan = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 1.0]])
    assert p.compute_command((0, 0, 0), (0, 0, 0), plan, empty_grid()).mode == "rotate"
    r = p.compute_command((-0.2, 0, 0.2), (0, 0, 0.05), plan, empty_grid())
    assert r.mode == "rotate"  # 0.3 m from the goal, still latched


def test_oscillation_flags_forbid_reversing_rotation_until_moved():
    cfg = DWAConfig()
    f = _OscillationFlags()
    f.update(np.zeros(3), np.array([0.0, 0.0, 0.3]), cfg)
    f.update(np.zeros(3), np.array([0.0, 0.0, -0.3]), cfg)
    vel = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, -0.3]])
    np.testing.assert_array_equal(f.forbidden(vel), [True, False])
    f.update(np.array([0.06, 0.0, 0.0]), np.array([0.0, 0.0, -0.3]), cfg)  # moved 6 cm
    np.testing.assert_array_equal(f.forbidden(vel), [False, False])


def test_bad_configs_are_config_errors():
    with pytest.raises(ConfigError, match="footprint"):
        DWAConfig(footprint=((0, 0), (1, 0)))
    with pytest.raises(ConfigError, match="vth_samples"):
        DWAConfig(vth_samples=0)
    with pytest.raises(ConfigError, match="min_vel_x"):
        DWAConfig(min_vel_x_mps=0.5, max_vel_x_mps=0.2)
    with pytest.raises(ConfigError, match="sim_time_s"):
        DWAConfig(sim_time_s=-1.0)


def test_footprint_kernel_matches_reference():
    rng = np.random.default_rng(3)
    costs = np.where(rng.random((80, 80)) < 0.3, 100, 0).astype(np.uint8)
    costs[45:, 50:53] = 254  # a wall left-ahead of the robot: the left turns hit it
    cfg = DWAConfig()
    vel = velocity_samples(np.array([0.2, 0.0, 0.0]), cfg)
    ro = simulate_rollouts(np.array([0.1, -0.2, 0.3]), vel, cfg)
    fp = footprint_samples(cfg.footprint, 0.05)
    args = (ro.x, ro.y, ro.yaw, ro.n_check, ro.n_score, np.ones(len(vel)),
            fp[:, 0].copy(), fp[:, 1].copy(), costs, -2.0, -2.0, 0.05)
    m1, h1 = footprint_costs(*args)
    m2, h2 = footprint_costs_ref(*args)
    np.testing.assert_array_equal(h1, h2)
    free = h1 < 0
    assert free.any() and (~free).any()
    np.testing.assert_array_equal(m1[free], m2[free])


def test_bfs_kernel_matches_reference_and_manhattan():
    costs = np.zeros((30, 40), np.uint8)
    d = bfs_distance(costs, np.array([5]), np.array([7]))
    yy, xx = np.mgrid[:30, :40]
    np.testing.assert_array_equal(d, np.abs(xx - 5) + np.abs(yy - 7))
    rng = np.random.default_rng(0)
    costs = ((rng.random((30, 40)) < 0.25) * 254).astype(np.uint8)
    sx, sy = np.array([0, 10, 11]), np.array([0, 20, 20])
    costs[sy, sx] = 0
    np.testing.assert_array_equal(bfs_distance(costs, sx, sy), bfs_distance_ref(costs, sx, sy))


def test_benchmark_fixture_runs_the_thesis_cycle():
    from depthnav.bench.navigation import time_dwa

    ts, k = time_dwa(3)
    assert len(ts) == 3 and all(t > 0 for t in ts)
    # 3 vx samples x (20 theta samples + the inserted 0) = 63 minus the slow ones dropped
    assert 0 < k <= 63
