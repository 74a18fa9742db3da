"""Global planners: optimality against brute force, path validity, allow_unknown, tolerance,
orientation modes, errors and the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import ConfigError, NoPathFound, OutOfBounds, StartOccupied
from depthnav.nav.costmap import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D, inflate
from depthnav.nav.planners import (
    AStarPlanner,
    DijkstraPlanner,
    GlobalPlannerConfig,
    _kernels,
    apply_orientation,
    make_planner,
)
from depthnav.nav.planners._reference import brute_force_dijkstra

POT_HIGH = float(_kernels.POT_HIGH)


def _random_costmap(seed: int, shape=(40, 50), p_lethal=0.2, p_unknown=0.0, res=0.1,
                    origin=(0.0, 0.0, 0.0)) -> Costmap2D:
    rng = np.random.default_rng(seed)
    data = rng.integers(0, 80, shape).astype(np.uint8)
    data[rng.random(shape) < 0.5] = 0
    data[rng.random(shape) < p_lethal] = LETHAL_OBSTACLE
    data[rng.random(shape) < p_unknown] = NO_INFORMATION
    return Costmap2D.from_array(data, res, *origin)


def _free_cell(cm: Costmap2D, rng, lut) -> tuple[int, int]:
    ok = lut[cm.data] < 253
    ok[0, :] = ok[-1, :] = ok[:, 0] = ok[:, -1] = False
    cells = np.argwhere(ok)
    iy, ix = cells[rng.integers(len(cells))]
    return int(ix), int(iy)


def _pose(cm, ix, iy, yaw=0.0):
    x, y = cm.cell_to_world(ix, iy)
    return (float(x), float(y), yaw)


def _step_costs(cm: Costmap2D, cfg: GlobalPlannerConfig) -> np.ndarray:
    return cfg.cost_lut()[cm.data].astype(np.float64)


# ---------------------------------------------------------------------------- optimality
@pytest.mark.parametrize("seed", range(6))
def test_dijkstra_full_potential_equals_brute_force(seed):
    cfg = GlobalPlannerConfig(use_quadratic=False)
    cm = _random_costmap(seed)
    rng = np.random.default_rng(100 + seed)
    sx, sy = _free_cell(cm, rng, cfg.cost_lut())
    pot = DijkstraPlanner(cfg).potential(cm, _pose(cm, sx, sy)).values
    ref = brute_force_dijkstra(_step_costs(cm, cfg), (sx, sy), connectivity=4)
    reach = np.isfinite(ref)
    np.testing.assert_array_equal(pot < POT_HIGH, reach)
    np.testing.assert_allclose(pot[reach], ref[reach], rtol=0, atol=1e-3)


@pytest.mark.parametrize("seed,conn", [(s, c) for s in range(4) for c in (8, 4)])
def test_astar_cost_equals_brute_force(seed, conn):
    cfg = GlobalPlannerConfig(use_dijkstra=False, connectivity=conn)
    cm = _random_costmap(seed, p_lethal=0.15)
    rng = np.random.default_rng(200 + seed)
    lut = cfg.cost_lut()
    sx, sy = _free_cell(cm, rng, lut)
    ref = brute_force_dijkstra(_step_costs(cm, cfg), (sx, sy), connectivity=conn)
    for _ in range(5):
        gx, gy = _free_cell(cm, rng, lut)
        planner = AStarPlanner(cfg)
        if not np.isfinite(ref[gy, gx]):
            with pytest.raises(NoPathFound):
                planner.plan(cm, _pose(cm, sx, sy), _pose(cm, gx, gy))
            continue
        path = planner.plan(cm, _pose(cm, sx, sy), _pose(cm, gx, gy))
        # exact: the optimum up to the float32 storage of the potential
        assert path.cost == pytest.approx(ref[gy, gx], rel=2e-6, abs=1e-3)


def test_astar_full_expansion_equals_brute_force():
    cfg = GlobalPlannerConfig(use_dijkstra=False)
    cm = _random_costmap(11, p_lethal=0.1)
    sx, sy = _free_cell(cm, np.random.default_rng(1), cfg.cost_lut())
    pot = AStarPlanner(cfg).potential(cm, _pose(cm, sx, sy)).values
    ref = brute_force_dijkstra(_step_costs(cm, cfg), (sx, sy), connectivity=8)
    reach = np.isfinite(ref)
    np.testing.assert_array_equal(pot < POT_HIGH, reach)
    np.testing.assert_allclose(pot[reach], ref[reach], rtol=2e-6, atol=1e-3)


def test_dijkstra_early_exit_goal_potential_is_close_to_optimal():
    cfg = GlobalPlannerConfig(use_quadratic=False)
    cm = _random_costmap(3, shape=(60, 60), p_lethal=0.1)
    rng = np.random.default_rng(9)
    lut = cfg.cost_lut()
    sx, sy = _free_cell(cm, rng, lut)
    ref = brute_force_dijkstra(_step_costs(cm, cfg), (sx, sy), connectivity=4)
    for _ in range(5):
        gx, gy = _free_cell(cm, rng, lut)
        if not np.isfinite(ref[gy, gx]):
            continue
        path = DijkstraPlanner(cfg).plan(cm, _pose(cm, sx, sy), _pose(cm, gx, gy))
        # global_planner stops in the cycle the goal is reached: within one priority band
        assert ref[gy, gx] - 1e-3 <= path.cost <= ref[gy, gx] + 2 * cfg.neutral_cost


def test_quadratic_potential_approximates_euclidean_distance_in_free_space():
    cm = Costmap2D(120, 120, 0.05)
    pot = DijkstraPlanner().potential(cm, _pose(cm, 20, 20)).values
    for dx, dy in ((60, 0), (30, 40), (50, 50), (0, 90)):
        d = math.hypot(dx, dy) * 50.0
        assert pot[20 + dy, 20 + dx] == pytest.approx(d, rel=0.04)


# ---------------------------------------------------------------------------- validity
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), planner=st.sampled_from(["dijkstra", "astar"]),
       grid_path=st.booleans(), quadratic=st.booleans())
def test_paths_never_cross_blocked_cells(seed, planner, grid_path, quadratic):
    cfg = GlobalPlannerConfig(use_grid_path=grid_path, use_quadratic=quadratic)
    cm = _random_costmap(seed, shape=(30, 30), p_lethal=0.1)
    inflate(cm, 0.25, 0.1, 3.0)
    rng = np.random.default_rng(seed)
    lut = cfg.cost_lut()
    s = _free_cell(cm, rng, lut)
    g = _free_cell(cm, rng, lut)
    try:
        path = make_planner(planner, cfg).plan(cm, _pose(cm, *s, 0.3), _pose(cm, *g, -1.0))
    except NoPathFound:
        ref = brute_force_dijkstra(_step_costs(cm, cfg), s, connectivity=8)
        assert not np.isfinite(ref[g[1], g[0]])
        return
    costs = cm.cost_at(path.xy[:, 0], path.xy[:, 1])
    assert (lut[costs] < cfg.lethal_cost).all()
    assert path.poses[0, :2] == pytest.approx(_pose(cm, *s)[:2])
    assert path.poses[-1] == pytest.approx(_pose(cm, *g, -1.0))
    steps = np.hypot(*np.diff(path.xy, axis=0).T)
    # grid steps and snapping near obstacles jump less than 2 cells along each axis
    assert steps.max() < 2.0 * math.sqrt(2) * cm.resolution_m


def _wall_costmap(wall_value: int) -> Costmap2D:
    data = np.zeros((30, 40), np.uint8)
    data[:, 20] = wall_value
    return Costmap2D.from_array(data, 0.1)


@pytest.mark.parametrize("name", ["dijkstra", "astar"])
def test_allow_unknown(name):
    cm = _wall_costmap(NO_INFORMATION)
    start, goal = _pose(cm, 5, 15), _pose(cm, 35, 15)
    path = make_planner(name, GlobalPlannerConfig(allow_unknown=True)).plan(cm, start, goal)
    assert (cm.cost_at(path.xy[:, 0], path.xy[:, 1]) == NO_INFORMATION).any()
    with pytest.raises(NoPathFound, match="no path"):
        make_planner(name, GlobalPlannerConfig(allow_unknown=False)).plan(cm, start, goal)
    with pytest.raises(NoPathFound):
        make_planner(name).plan(_wall_costmap(LETHAL_OBSTACLE), start, goal)


def test_cost_model_lut():
    lut = GlobalPlannerConfig().cost_lut()
    assert lut[0] == 50 and lut[10] == 80 and lut[67] == 251 and lut[68] == 252
    assert lut[251] == 252 and lut[252] == 253 and lut[253] == 253 and lut[254] == 253
    assert lut[255] == 252
    assert GlobalPlannerConfig(allow_unknown=False).cost_lut()[255] == 253


def test_start_occupied_and_out_of_bounds():
    cm = _wall_costmap(LETHAL_OBSTACLE)
    with pytest.raises(StartOccupied, match="lethal cell"):
        DijkstraPlanner().plan(cm, _pose(cm, 20, 10), _pose(cm, 5, 5))
    with pytest.raises(OutOfBounds, match="goal .* outside the costmap"):
        DijkstraPlanner().plan(cm, _pose(cm, 5, 5), (100.0, 0.0, 0.0))
    # an inscribed start cell is planned from (clearRobotCell), the caller's map untouched
    cm2 = Costmap2D(30, 30, 0.1)
    cm2.data[10, 10] = 253
    path = DijkstraPlanner().plan(cm2, _pose(cm2, 10, 10), _pose(cm2, 20, 20))
    assert len(path) > 2 and cm2.data[10, 10] == 253


@pytest.mark.parametrize("name", ["dijkstra", "astar"])
def test_goal_tolerance(name):
    data = np.zeros((40, 40), np.uint8)
    data[15:26, 15:26] = LETHAL_OBSTACLE
    cm = Costmap2D.from_array(data, 0.1)
    goal = _pose(cm, 20, 20, 1.0)
    with pytest.raises(NoPathFound, match="obstacle"):
        make_planner(name).plan(cm, _pose(cm, 3, 3), goal)
    with pytest.raises(NoPathFound, match="default_tolerance"):
        make_planner(name, GlobalPlannerConfig(default_tolerance_m=0.3)).plan(
            cm, _pose(cm, 3, 3), goal)
    path = make_planner(name, GlobalPlannerConfig(default_tolerance_m=0.6)).plan(
        cm, _pose(cm, 3, 3), goal)
    end = path.poses[-1]
    assert max(abs(end[0] - goal[0]), abs(end[1] - goal[1])) <= 0.6 + 1e-9
    assert cm.cost_at(end[0], end[1]) == 0 and end[2] == 1.0
    # nearest reachable cell: the centre of the block's edge, 0.6 m away along an axis
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) == pytest.approx(0.6)


# ---------------------------------------------------------------------------- orientation
def test_orientation_modes():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    none = apply_orientation(xy, 0.5, 1.2, "none")
    assert none.tolist() == [0, 0, 0, 0, 1.2]
    fwd = apply_orientation(xy, 0.5, 1.2, "forward")
    np.testing.assert_allclose(fwd, [0, 0, math.atan2(1, 1), math.pi / 2, 1.2])
    back = apply_orientation(xy, 0.5, 1.2, "backward")
    np.testing.assert_allclose(back[:2], [-math.pi, -math.pi])
    # ROS global_planner orientation_filter.cpp: LEFTWARD = path direction - pi/2 (the robot
    # travels towards its own left side), RIGHTWARD = + pi/2
    left = apply_orientation(xy, 0.5, 1.2, "leftward")
    np.testing.assert_allclose(left[:4], [-math.pi / 2, -math.pi / 2,
                                          math.atan2(1, 1) - math.pi / 2, 0.0], atol=1e-12)
    right = apply_orientation(xy, 0.5, 1.2, "rightward")
    np.testing.assert_allclose(right[:3], [math.pi / 2, math.pi / 2,
                                           math.atan2(1, 1) + math.pi / 2], atol=1e-12)
    assert abs(math.cos(right[3]) + 1.0) < 1e-12  # pi (either wrap)
    # moving along +x with yaw -pi/2: the body's +y (left) axis points along the motion
    assert math.cos(left[0] + math.pi / 2) == pytest.approx(1.0)
    interp = apply_orientation(xy, 0.5, 1.3, "interpolate")
    np.testing.assert_allclose(interp, [0.5, 0.7, 0.9, 1.1, 1.3])
    wrap = apply_orientation(xy, 3.0, -3.0, "interpolate")  # the short way through pi
    assert np.all(np.abs(wrap) >= 3.0 - 1e-9)
    fti = apply_orientation(xy, 0.5, 1.2, "forward_then_interpolate")
    assert fti[-1] == 1.2 and fti[0] == 0.5


def test_planned_path_orientation_forward():
    cm = Costmap2D(40, 40, 0.1)
    cfg = GlobalPlannerConfig(orientation_mode=1)
    path = make_planner("dijkstra", cfg).plan(cm, (0.55, 0.55, 0.0), (3.55, 0.55, 2.0))
    assert cfg.orientation_mode == "forward"
    np.testing.assert_allclose(path.yaw[:-1], 0.0, atol=1e-6)
    assert path.yaw[-1] == 2.0
    assert path.length_m == pytest.approx(3.0, abs=0.01)


def test_plan_on_a_rotated_costmap():
    data = np.zeros((40, 40), np.uint8)
    data[10:30, 20] = LETHAL_OBSTACLE
    cm = Costmap2D.from_array(data, 0.1, 5.0, 5.0, math.pi / 2)
    start = _pose(cm, 10, 20)
    goal = _pose(cm, 30, 20)
    for name in ("dijkstra", "astar"):
        path = make_planner(name).plan(cm, start, goal)
        assert (cm.cost_at(path.xy[:, 0], path.xy[:, 1]) < 253).all()
        assert path.length_m > 2.0  # around the wall, not through it


# ---------------------------------------------------------------------------- config
def test_registry_and_bad_configs():
    assert isinstance(make_planner("dijkstra"), DijkstraPlanner)
    assert isinstance(make_planner("A*"), AStarPlanner)
    assert isinstance(make_planner("global_planner/GlobalPlanner",
                                   GlobalPlannerConfig(use_dijkstra=False)), AStarPlanner)
    with pytest.raises(ConfigError, match="unknown planner name 'rrt'"):
        make_planner("rrt")
    with pytest.raises(ConfigError, match="orientation_mode"):
        GlobalPlannerConfig(orientation_mode=9)
    with pytest.raises(ConfigError, match="orientation_mode"):
        GlobalPlannerConfig(orientation_mode="sideways")
    with pytest.raises(ConfigError, match="neutral_cost must be < lethal_cost"):
        GlobalPlannerConfig(neutral_cost=200, lethal_cost=150)
    with pytest.raises(ConfigError, match="connectivity must be 4 or 8"):
        GlobalPlannerConfig(connectivity=6)
    with pytest.raises(ConfigError, match="default_tolerance_m must be >= 0"):
        GlobalPlannerConfig(default_tolerance_m=-1.0)


# ---------------------------------------------------------------------------- kernels
@pytest.mark.parametrize("quadratic", [True, False])
def test_compiled_wavefront_matches_its_pure_python_execution(quadratic):
    """The numba kernel against the same source run by the interpreter (no JIT)."""
    cm = _random_costmap(21, shape=(14, 17), p_lethal=0.15)
    planner = DijkstraPlanner(GlobalPlannerConfig(use_quadratic=quadratic))
    start_pose = _pose(cm, 3, 4)
    data, _ = planner._prepare(cm, start_pose)
    ns = data.size
    bufs = [np.empty(ns, np.int32) for _ in range(3)]
    args = (data, planner._lut, planner._ilut, np.float32(253), cm.size_x, cm.size_y,
            3 + cm.size_x * 4, 0, quadratic, np.float32(50), True)
    pot_jit = np.empty(ns, np.float32)
    pot_py = np.empty(ns, np.float32)
    r1 = _kernels.dijkstra(*args, pot_jit, np.empty(ns, np.bool_), *bufs)
    r2 = _kernels.dijkstra.py_func(*args, pot_py, np.empty(ns, np.bool_),
                                   *[np.empty(ns, np.int32) for _ in range(3)])
    assert r1 == r2
    np.testing.assert_allclose(pot_jit, pot_py, rtol=1e-6)
