"""move_base-like navigator with fake planner / costmaps / robot: goals, recovery, aborts."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from depthnav.core.errors import NoPathFound
from depthnav.nav.config import load_preset
from depthnav.nav.controllers import DWAPlanner, GridView
from depthnav.nav.navigator import Localizer, Navigator, NavState, rotation_collides

RES = 0.05


class FakeCostmaps:
    """Static global grid, a local grid, and a log of clear requests."""

    def __init__(self, local: np.ndarray | None = None, blocked_until_clear: bool = False):
        n = 200
        self.global_costmap = GridView(np.zeros((n, n), np.uint8), -5.0, -5.0, RES)
        self._local = local
        self.clears: list[float] = []
        self.blocked_until_clear = blocked_until_clear

    @property
    def local_costmap(self) -> GridView:
        if self._local is None:
            return self.global_costmap
        return GridView(self._local, -5.0, -5.0, RES)

    def clear_outside(self, pose, reset_distance_m, layer_names):
        self.clears.append(reset_distance_m)
        if self.blocked_until_clear:
            self._local = None


class StraightPlanner:
    def __init__(self, fail: bool = False):
        self.fail = fail
        self.calls = 0

    def plan(self, costmap, start, goal):
        self.calls += 1
        if self.fail:
            raise NoPathFound("goal unreachable (fake)")
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        n = max(2, int(math.hypot(*(goal[:2] - start[:2])) / 0.05) + 1)
        t = np.linspace(0, 1, n)[:, None]
        xy = start[None, :2] + t * (goal[None, :2] - start[None, :2])
        return np.column_stack([xy, np.full(n, goal[2])])


class UnicycleRobot:
    """Perfect unicycle; also a Localizer (ground truth)."""

    def __init__(self, pose=(0.0, 0.0, 0.0)):
        self.p = np.array(pose, float)
        self.v = np.zeros(3)

    def pose(self, t_s: float) -> np.ndarray:
        return self.p.copy()

    def drive(self, cmd, dt):
        self.v = np.array([cmd[0], 0.0, cmd[2]])
        n = 10
        for _ in range(n):
            self.p[0] += cmd[0] * math.cos(self.p[2]) * dt / n
            self.p[1] += cmd[0] * math.sin(self.p[2]) * dt / n
            self.p[2] += cmd[2] * dt / n


def run(nav: Navigator, robot: UnicycleRobot, goal, t_max=120.0):
    dt = 1.0 / nav.params.controller_frequency_hz
    nav.set_goal(goal, 0.0)
    t = 0.0
    states = []
    while t < t_max:
        step = nav.step(t, robot.pose(t), robot.v)
        states.append(step.state)
        if step.outcome is not None:
            return step.outcome, states
        robot.drive(step.command, dt)
        t += dt
    raise AssertionError("no outcome")


def make(costmaps, planner, preset="remedi", **mb_changes):
    cfg = load_preset(preset)
    mb = replace(cfg.move_base, **mb_changes)
    return Navigator(mb, planner, DWAPlanner(cfg.local_planner), costmaps, cfg.footprint,
                     min_rot_vel_radps=cfg.local_planner.min_vel_theta_radps, time_limit_s=200)


def test_reaches_a_goal_on_open_floor():
    robot = UnicycleRobot()
    assert isinstance(robot, Localizer)
    nav = make(FakeCostmaps(), StraightPlanner())
    out, states = run(nav, robot, (1.5, 0.5, math.pi / 2))
    assert out.reached and out.reason == "Goal reached."
    assert math.hypot(robot.p[0] - 1.5, robot.p[1] - 0.5) <= 0.2
    yaw_err = (robot.p[2] - math.pi / 2 + math.pi) % (2 * math.pi) - math.pi
    assert abs(yaw_err) <= 0.17
    assert NavState.CLEARING not in states and out.recoveries == ()


def test_blocked_robot_runs_every_recovery_then_aborts():
    local = np.zeros((200, 200), np.uint8)
    local[95:106, 104:106] = 254  # a wall 0.2-0.3 m ahead: no forward move, rotation free
    local[95:106, 94:96] = 254
    local[94:96, 95:106] = 254
    local[105:107, 95:106] = 254
    cm = FakeCostmaps(local)
    nav = make(cm, StraightPlanner())
    out, states = run(nav, UnicycleRobot(), (2.0, 0.0, 0.0))
    assert out.status == "aborted"
    assert out.reason == ("Failed to find a valid control. Even after executing recovery "
                          "behaviors.")
    assert out.recoveries == ("conservative_reset", "rotate_recovery", "aggressive_reset",
                              "rotate_recovery")
    assert cm.clears == [2.5, pytest.approx(4 * math.hypot(0.29, 0.29))]
    # recovery starts only after controller_patience (4 s at 8 Hz)
    first_clear = states.index(NavState.CLEARING)
    assert first_clear / 8.0 > 4.0


def test_planner_failure_aborts_after_patience_and_recoveries():
    planner = StraightPlanner(fail=True)
    nav = make(FakeCostmaps(), planner)
    out, states = run(nav, UnicycleRobot(), (2.0, 0.0, 0.0))
    assert out.status == "aborted"
    assert out.reason == "Failed to find a valid plan. Even after executing recovery behaviors."
    assert len(out.recoveries) == 4
    assert states.index(NavState.CLEARING) / 8.0 > 3.0  # planner_patience 3 s
    assert planner.calls > 10


def test_recovery_that_clears_the_obstacle_lets_the_goal_succeed():
    local = np.zeros((200, 200), np.uint8)
    local[:, 108:110] = 254  # a phantom wall 0.4 m ahead, gone after the first clear
    cm = FakeCostmaps(local, blocked_until_clear=True)
    nav = make(cm, StraightPlanner())
    out, _ = run(nav, UnicycleRobot(), (1.0, 0.0, 0.0))
    assert out.reached and out.recoveries == ("conservative_reset",)


def test_no_recovery_when_disabled():
    local = np.zeros((200, 200), np.uint8)
    local[:, 105:107] = 254
    nav = make(FakeCostmaps(local), StraightPlanner(), recovery_behavior_enabled=False)
    out, _ = run(nav, UnicycleRobot(), (2.0, 0.0, 0.0))
    assert out.status == "aborted" and out.recoveries == ()


def test_rotation_collision_check():
    local = np.zeros((200, 200), np.uint8)
    grid = GridView(local, -5.0, -5.0, RES)
    fp = ((0.28, 0.28), (0.28, -0.28), (-0.28, -0.28), (-0.28, 0.28))
    assert not rotation_collides(np.zeros(3), 2 * math.pi, fp, grid)
    local[100, 107] = 254  # at (0.35, 0.0): beyond the square's edge, inside its sweep
    assert rotation_collides(np.zeros(3), 2 * math.pi, fp, grid)
    assert not rotation_collides(np.zeros(3), 0.0, fp, grid)


def test_odometry_localizer_composes_onto_the_start_pose():
    from depthnav.localization.sim_pose import GroundTruthLocalizer, OdometryLocalizer

    class Sim:
        pose = (5.0, 5.0, 0.0)
        odom_pose = (1.0, 0.5, 0.25)
        v, w = 0.2, 0.1

    loc = OdometryLocalizer(Sim(), (1.0, 2.0, math.pi / 2))
    assert isinstance(loc, Localizer) and isinstance(GroundTruthLocalizer(Sim()), Localizer)
    np.testing.assert_allclose(loc.pose(0.0), [1.0 - 0.5, 2.0 + 1.0, math.pi / 2 + 0.25])
    loc.velocity(0.0)
    Sim.odom_pose = (1.1, 0.5, 0.35)  # 0.1 m forward in the odom frame, turned 0.1 rad
    v = loc.velocity(0.5)
    assert v[0] == pytest.approx(0.1 / 0.5 * math.cos(0.25), rel=1e-9)
    assert v[2] == pytest.approx(0.2)
    np.testing.assert_allclose(GroundTruthLocalizer(Sim()).velocity(0.0), [0.2, 0.0, 0.1])
