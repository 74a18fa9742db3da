"""Pose graph: Jacobians against finite differences, a drifted loop closed, outliers."""

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError, InputError
from depthnav.geometry.se2 import between, compose
from depthnav.mapping.pose_graph import PoseGraph


def _graph(poses, edges):
    g = PoseGraph()
    for p in poses:
        g.add_node(p)
    for i, j, z, info, robust in edges:
        g.add_edge(i, j, z, info, robust)
    return g


def test_edge_jacobians_match_finite_differences():
    rng = np.random.default_rng(0)
    x = rng.uniform(-2, 2, (2, 3))
    z = rng.uniform(-1, 1, 3)
    g = _graph(x, [(0, 1, z, np.eye(3), False)])
    _, ja, jb = g._linearize(x)
    eps = 1e-6
    for node, jac in ((0, ja[0]), (1, jb[0])):
        for k in range(3):
            xp, xm = x.copy(), x.copy()
            xp[node, k] += eps
            xm[node, k] -= eps
            num = (g.errors(xp)[0] - g.errors(xm)[0]) / (2 * eps)
            np.testing.assert_allclose(jac[:, k], num, atol=1e-6)


def test_error_is_zero_for_a_consistent_edge():
    a, b = np.array([1.0, 2.0, 0.5]), np.array([-0.5, 0.3, -2.0])
    g = _graph([a, b], [(0, 1, between(a, b), np.eye(3), False)])
    np.testing.assert_allclose(g.errors(), 0.0, atol=1e-12)


def _drifted_square(n_side=10, yaw_bias=0.017453292519943295):  # 1 deg
    """True poses on a 10 m square, odometry with a yaw bias per step (drifts ~40 deg)."""
    truth = []
    p = np.zeros(3)
    for side in range(4):
        for _ in range(n_side):
            truth.append(p.copy())
            p = compose(p, [1.0, 0.0, 0.0])
        p = compose(p, [0.0, 0.0, math.pi / 2])
        _ = side
    truth = np.array(truth)
    bias = np.array([0.0, 0.0, yaw_bias])
    odo = [between(truth[k], truth[k + 1]) + bias for k in range(len(truth) - 1)]
    init = [truth[0]]
    for z in odo:
        init.append(compose(init[-1], z))
    return truth, np.array(odo), np.array(init)


def test_a_loop_closure_pulls_a_drifted_square_back_onto_the_truth():
    truth, odo, init = _drifted_square()
    info_odo = np.diag([100.0, 100.0, 400.0])
    edges = [(k, k + 1, odo[k], info_odo, False) for k in range(len(odo))]
    n = len(truth)
    # loop closures: the last side's poses against the first side's (true relative poses)
    for k in range(3):
        edges.append((k, n - 1 - k + 0, between(truth[k], truth[n - 1 - k]),
                      np.diag([1e4, 1e4, 1e4]), True))
    g = _graph(init, edges)
    before = np.hypot(*(init[:, :2] - truth[:, :2]).T).max()
    rep = g.optimize(iterations=50, kernel="cauchy", delta=3.0)
    after = np.hypot(*(g.pose_array()[:, :2] - truth[:, :2]).T).max()
    assert before > 3.0  # 40 deg of heading drift over 40 m
    assert after < 0.05 and rep.final_cost < 0.05 * rep.initial_cost
    np.testing.assert_allclose(g.pose_array()[0], truth[0], atol=1e-12)  # the gauge


def test_a_robust_kernel_shrugs_off_a_false_loop_closure():
    truth, _, _ = _drifted_square(yaw_bias=0.0)
    n = len(truth)
    info = np.diag([100.0, 100.0, 400.0])
    edges = [(k, k + 1, between(truth[k], truth[k + 1]), info, False) for k in range(n - 1)]
    edges.append((0, n - 1, between(truth[0], truth[n - 1]), info, True))
    false = (5, 25, np.array([0.5, 0.0, 0.0]), np.diag([1e4, 1e4, 1e4]), True)
    for kernel, ok in (("cauchy", True), ("none", False)):
        g = _graph(truth, [*edges, false])
        g.optimize(iterations=50, kernel=kernel, delta=1.0)
        err = np.hypot(*(g.pose_array()[:, :2] - truth[:, :2]).T).max()
        assert (err < 0.05) == ok, (kernel, err)


def test_bad_inputs_raise():
    g = PoseGraph()
    g.add_node([0, 0, 0])
    with pytest.raises(InputError, match="distinct nodes"):
        g.add_edge(0, 0, [0, 0, 0], np.eye(3))
    g.add_node([1, 0, 0])
    with pytest.raises(InputError, match="positive definite"):
        g.add_edge(0, 1, [0, 0, 0], -np.eye(3))
    g.add_edge(0, 1, [1, 0, 0], np.eye(3))
    with pytest.raises(ConfigError, match="robust kernel"):
        g.optimize(kernel="tukey")
