"""The A* kernel against the textbook heapq Dijkstra (planners/_reference.py) on random
grids: ties (few distinct costs), unreachable goals, start == goal, goals on lethal cells,
1-cell-wide corridors, starts and goals on the map border, 4- and 8-connected, and work
arrays reused across calls (the touched-cell reset)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import NoPathFound
from depthnav.nav.costmap import LETHAL_OBSTACLE, Costmap2D
from depthnav.nav.planners import AStarPlanner, GlobalPlannerConfig, _kernels
from depthnav.nav.planners._reference import brute_force_dijkstra

POT_HIGH = float(_kernels.POT_HIGH)
CFG = GlobalPlannerConfig(use_dijkstra=False)
LUT = CFG.cost_lut()
LETHAL = np.float32(CFG.lethal_cost)
HMIN = np.float32(CFG.neutral_cost)
# step costs of 1 .. 2.6 (neutral 1): the queue's buckets (1 cost unit wide) then hold
# cells of different f, which the kernel must re-open to stay exact
FINE_LUT = GlobalPlannerConfig(use_dijkstra=False, neutral_cost=1, cost_factor=0.02).cost_lut()
LUTS = {"default": (LUT, HMIN), "fine": (FINE_LUT, np.float32(1.0))}


def _grid(seed: int, h: int, w: int, kind: str) -> np.ndarray:
    """A costmap array: ``ties`` (free / one inflated value / lethal), ``mixed`` (many
    values) or ``corridor`` (lethal except a 1-cell-wide 4-connected random walk)."""
    rng = np.random.default_rng(seed)
    if kind == "corridor":
        d = np.full((h, w), LETHAL_OBSTACLE, np.uint8)
        y, x = int(rng.integers(h)), int(rng.integers(w))
        for _ in range(h * w):
            d[y, x] = 0
            dx, dy = ((1, 0), (-1, 0), (0, 1), (0, -1))[int(rng.integers(4))]
            y = min(max(y + dy, 0), h - 1)
            x = min(max(x + dx, 0), w - 1)
        return d
    if kind == "ties":
        d = rng.choice(np.array([0, 0, 0, 10, LETHAL_OBSTACLE], np.uint8), size=(h, w))
        return d.astype(np.uint8)
    d = rng.integers(0, 80, (h, w)).astype(np.uint8)
    d[rng.random((h, w)) < 0.4] = 0
    d[rng.random((h, w)) < 0.2] = LETHAL_OBSTACLE
    d[rng.random((h, w)) < 0.05] = 253  # inscribed: impassable
    return d


def _prepared(d: np.ndarray, sx: int, sy: int) -> np.ndarray:
    """global_planner's private copy: start cell free (clearRobotCell), border lethal."""
    p = d.copy()
    p[sy, sx] = 0
    p[0, :] = p[-1, :] = p[:, 0] = p[:, -1] = LETHAL_OBSTACLE
    return p


def _reference(p: np.ndarray, sx: int, sy: int, conn: int, lut=LUT) -> np.ndarray:
    h, w = p.shape
    if sx in (0, w - 1) or sy in (0, h - 1):
        ref = np.full(p.shape, np.inf)  # a border start is blocked (outlineMap)
        ref[sy, sx] = 0.0
        return ref
    return brute_force_dijkstra(lut[p].astype(np.float64), (sx, sy), connectivity=conn,
                                lethal=float(LETHAL))


class _Work:
    """The kernel's work arrays, kept across calls as the planner keeps them."""

    def __init__(self, ns: int, costs: str = "default", dtype=np.float32) -> None:
        self.lut, self.hmin = LUTS[costs]
        self.pot = np.empty(ns, dtype)
        # float64 potentials: exact (the reference's float64 sums); float32: its rounding
        self.rtol = 1e-12 if dtype == np.float64 else 2e-6
        self.closed = np.empty(ns, np.uint8)
        self.touched = np.empty(ns, np.int32)
        self.nt = ns  # unknown contents: the first call resets everything

    def run(self, p: np.ndarray, start: int, goal: int, conn: int) -> tuple[bool, int]:
        h, w = p.shape
        reached, expanded, self.nt = _kernels.astar(
            p.ravel(), self.lut, LETHAL, w, h, start, goal, self.hmin, self.pot, self.closed,
            self.touched, self.nt, conn == 8)
        return reached, expanded


def _check_goal(work: _Work, p, sx, sy, gx, gy, conn, ref) -> None:
    h, w = p.shape
    reached, expanded = work.run(p, sx + w * sy, gx + w * gy, conn)
    want = ref[gy, gx]
    assert reached == bool(np.isfinite(want))
    assert expanded >= 1
    if reached:
        # optimal: the textbook Dijkstra's cost (float64) up to the float32 storage of g
        assert float(work.pot[gx + w * gy]) == pytest.approx(want, rel=work.rtol, abs=1e-9)
    # every reached cell holds the cost of a real path: never below the optimum
    pot = work.pot.reshape(h, w)
    hit = pot < POT_HIGH
    assert np.all(np.isfinite(ref[hit]))
    assert np.all(pot[hit] >= ref[hit] * (1 - work.rtol) - 1e-9)


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), h=st.integers(3, 24), w=st.integers(3, 24),
       kind=st.sampled_from(["ties", "mixed", "corridor"]), conn=st.sampled_from([8, 4]),
       costs=st.sampled_from(["default", "fine"]), dtype=st.sampled_from([np.float32, np.float64]),
       ends=st.lists(st.tuples(st.floats(0, 1, exclude_max=True),
                               st.floats(0, 1, exclude_max=True)), min_size=2, max_size=5))
def test_astar_kernel_goal_cost_equals_dijkstra(seed, h, w, kind, conn, ends, costs, dtype):
    d = _grid(seed, h, w, kind)
    cells = [(int(fx * w), int(fy * h)) for fx, fy in ends]
    (sx, sy), goals = cells[0], [*cells[1:], cells[0]]  # the last goal: start == goal
    p = _prepared(d, sx, sy)
    work = _Work(h * w, costs, dtype)
    ref = _reference(p, sx, sy, conn, work.lut)
    for gx, gy in goals:  # the same work arrays for every goal (touched-cell reset)
        _check_goal(work, p, sx, sy, gx, gy, conn, ref)
    assert work.run(p, sx + w * sy, sx + w * sy, conn) == (True, 1)  # start == goal
    assert work.pot[sx + w * sy] == 0.0


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), h=st.integers(3, 20), w=st.integers(3, 20),
       kind=st.sampled_from(["ties", "mixed", "corridor"]), conn=st.sampled_from([8, 4]),
       costs=st.sampled_from(["default", "fine"]), dtype=st.sampled_from([np.float32, np.float64]),
       fs=st.floats(0, 1, exclude_max=True), gs=st.floats(0, 1, exclude_max=True))
def test_astar_kernel_full_expansion_equals_dijkstra(seed, h, w, kind, conn, fs, gs, costs, dtype):
    d = _grid(seed, h, w, kind)
    sx, sy = 1 + int(fs * (w - 2)), 1 + int(fs * (h - 2))  # interior (made free)
    p = _prepared(d, sx, sy)
    work = _Work(h * w, costs, dtype)
    ref = _reference(p, sx, sy, conn, work.lut)
    # first a goal-directed search (leaves touched cells), then the full expansion
    gy, gx = int(gs * h), int(gs * w)
    work.run(p, sx + w * sy, gx + w * gy, conn)
    reached, expanded = work.run(p, sx + w * sy, -1, conn)
    assert not reached
    pot = work.pot.reshape(h, w)
    reach = np.isfinite(ref)
    np.testing.assert_array_equal(pot < POT_HIGH, reach)
    np.testing.assert_allclose(pot[reach], ref[reach], rtol=work.rtol, atol=1e-9)
    assert expanded >= int(reach.sum())  # every reachable cell, re-openings counted


def test_astar_kernel_hand_worked_corner_and_ties():
    """3 x 3 interior, a lethal centre: the corner-to-corner cost is 4 straight steps
    (diagonals would cut the centre's corners); with the centre free, 2 diagonals."""
    d = np.zeros((5, 5), np.uint8)
    d[2, 2] = LETHAL_OBSTACLE
    p = _prepared(d, 1, 1)
    work = _Work(25)
    assert work.run(p, 1 + 5 * 1, 3 + 5 * 3, 8)[0]
    assert work.pot[3 + 5 * 3] == pytest.approx(4 * 50.0)
    d[2, 2] = 0
    p = _prepared(d, 1, 1)
    assert work.run(p, 1 + 5 * 1, 3 + 5 * 3, 8)[0]
    assert work.pot[3 + 5 * 3] == pytest.approx(2 * np.sqrt(2) * 50.0, rel=1e-6)
    assert work.run(p, 1 + 5 * 1, 3 + 5 * 3, 4)[0]
    assert work.pot[3 + 5 * 3] == pytest.approx(4 * 50.0)
    # a goal on the lethal border and a goal walled in: unreachable, nothing left stale
    assert not work.run(p, 1 + 5 * 1, 0 + 5 * 3, 8)[0]
    d2 = d.copy()
    d2[2, 1:4] = LETHAL_OBSTACLE
    p2 = _prepared(d2, 1, 1)
    assert not work.run(p2, 1 + 5 * 1, 3 + 5 * 3, 8)[0]
    assert np.count_nonzero(work.pot < POT_HIGH) == 3  # the start's row only


def test_astar_kernel_matches_its_pure_python_execution():
    """The numba kernel against the same source run by the interpreter (no JIT)."""
    d = _grid(5, 13, 16, "mixed")
    p = _prepared(d, 3, 4)
    args = (p.ravel(), LUT, LETHAL, 16, 13, 3 + 16 * 4, 14 + 16 * 10, HMIN)
    outs = []
    for fn in (_kernels.astar, _kernels.astar.py_func):
        pot = np.empty(13 * 16, np.float32)
        closed = np.empty(13 * 16, np.uint8)
        r = fn(*args, pot, closed, np.empty(13 * 16, np.int32), 13 * 16, True)
        outs.append((r, pot))
    assert outs[0][0] == outs[1][0]
    np.testing.assert_array_equal(outs[0][1], outs[1][1])


@pytest.mark.parametrize("seed", range(3))
def test_planner_reuses_its_work_arrays_across_costmaps(seed):
    """Plans on different costmaps of one shape with one planner == fresh planners."""
    rng = np.random.default_rng(seed)
    shared = AStarPlanner(CFG)
    for k in range(4):
        d = _grid(seed * 10 + k, 30, 40, "mixed" if k % 2 else "ties")
        cm = Costmap2D.from_array(d, 0.1)
        free = np.argwhere(LUT[_prepared(d, 1, 1)] < 253)
        (sy, sx), (gy, gx) = free[rng.integers(len(free), size=2)]
        s = (float(cm.cell_to_world(sx, sy)[0]), float(cm.cell_to_world(sx, sy)[1]), 0.0)
        g = (float(cm.cell_to_world(gx, gy)[0]), float(cm.cell_to_world(gx, gy)[1]), 0.0)
        ref = _reference(_prepared(d, int(sx), int(sy)), int(sx), int(sy), 8)[gy, gx]
        for planner in (shared, AStarPlanner(CFG)):
            if not np.isfinite(ref):
                with pytest.raises(NoPathFound):
                    planner.plan(cm, s, g)
                continue
            path = planner.plan(cm, s, g)
            assert path.cost == pytest.approx(ref, rel=2e-6, abs=1e-3)
