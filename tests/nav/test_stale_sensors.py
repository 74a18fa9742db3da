"""expected_update_rate (issue 10, item 11): costmap currentness from hand-made stamps, and
the navigator's zero velocity while the controller costmap is not current (move_base)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.laserscan import LaserScan
from depthnav.nav.costmap import (
    CostmapConfig,
    LayeredCostmap,
    ObservationSource,
    ObstacleLayer,
    ObstacleLayerConfig,
)
from depthnav.nav.navigator import NavState
from tests.nav.test_navigator import FakeCostmaps, StraightPlanner, UnicycleRobot, make


def _scan() -> LaserScan:
    return LaserScan(angle_min=-0.5, angle_max=0.5, angle_increment=0.5, range_min=0.1,
                     range_max=5.0, ranges=np.array([1.0, 1.0, 1.0], np.float32))


def _layer(**rates: float) -> ObstacleLayer:
    srcs = tuple(ObservationSource(n, topic=f"/{n}", expected_update_rate_s=r)
                 for n, r in rates.items())
    return ObstacleLayer(ObstacleLayerConfig(observation_sources=srcs), name="obstacles")


def test_source_current_until_expected_update_rate_passes():
    ly = _layer(laser=0.2)
    ly.add_scan("laser", _scan(), (0, 0, 0.3, 0), time_s=10.0)
    # current while now - last <= 0.2 (observation_buffer.cpp isCurrent), stale after
    assert ly.is_current(10.0) and ly.is_current(10.2)
    assert not ly.is_current(10.2001)
    (st,) = ly.stale_sources(10.5)
    assert (st.name, st.topic, st.expected_update_rate_s) == ("laser", "/laser", 0.2)
    assert st.age_s == pytest.approx(0.5)
    assert "laser (/laser): last observation 0.50 s ago, expected every 0.2 s" == str(st)
    ly.add_scan("laser", _scan(), (0, 0, 0.3, 0), time_s=10.6)  # the data returns
    assert ly.is_current(10.7)


def test_zero_rate_is_never_checked_and_each_source_counts():
    ly = _layer(laser=0.0, camera=1.0)
    ly.add_scan("laser", _scan(), (0, 0, 0.3, 0), time_s=0.0)
    ly.add_scan("camera", _scan(), (0, 0, 1.0, 0), time_s=0.0)
    assert ly.is_current(1.0)          # camera exactly 1.0 s old: still current
    assert [s.name for s in ly.stale_sources(1000.0)] == ["camera"]  # laser: rate 0
    ly.enabled = False
    assert ly.is_current(1000.0)       # a disabled layer is not checked


def test_clock_starts_at_first_check_and_restarts_on_reset():
    ly = _layer(laser=0.5)
    assert ly.is_current(3.0)          # never received: the clock starts now
    assert ly.is_current(3.5) and not ly.is_current(3.6)
    ly.reset()
    assert ly.is_current(7.0) and not ly.is_current(7.51)


def test_layered_costmap_reports_not_current():
    ly = _layer(laser=0.25)
    cm = LayeredCostmap(CostmapConfig(width_m=4.0, height_m=4.0, rolling_window=True), [ly])
    ly.add_scan("laser", _scan(), (0, 0, 0.3, 0), time_s=1.0)
    cm.update_map((0.0, 0.0, 0.0))
    assert cm.is_current(1.25)
    assert not cm.is_current(1.3)
    assert [s.name for s in cm.stale_sources(1.3)] == ["laser"]


class StaleCostmaps(FakeCostmaps):
    """Open floor; the laser's data is stale in [t0, t1)."""

    def __init__(self, t0: float, t1: float):
        super().__init__()
        self.t0, self.t1 = t0, t1

    def stale_sources(self, t_s: float) -> list:
        if self.t0 <= t_s < self.t1:
            return [type("S", (), {"name": "laser_scan_sensor",
                                   "__str__": lambda s: "laser_scan_sensor (/scan)"})()]
        return []


def test_navigator_stops_while_stale_and_resumes():
    robot = UnicycleRobot()
    nav = make(StaleCostmaps(2.0, 6.0), StraightPlanner())
    dt = 1.0 / nav.params.controller_frequency_hz
    nav.set_goal((2.0, 0.0, 0.0), 0.0)
    t, cmds, out = 0.0, [], None
    while t < 60.0:
        step = nav.step(t, robot.pose(t), robot.v)
        cmds.append((t, step.command[0], step.command[2], step.state))
        if step.outcome is not None:
            out = step.outcome
            break
        robot.drive(step.command, dt)
        t += dt
    assert out is not None and out.reached
    c = np.array([(a, b, w) for a, b, w, _ in cmds])
    during = (c[:, 0] >= 2.0) & (c[:, 0] < 6.0)
    assert during.sum() == 32 and np.all(c[during, 1:] == 0.0)   # 8 Hz x 4 s, all zero
    assert np.any(c[(c[:, 0] < 2.0), 1] > 0.0)                    # it was driving before
    assert np.any(c[(c[:, 0] >= 6.0), 1] > 0.0)                   # and drives again after
    texts = [(ts, e) for ts, e in nav.events if "sensor data" in e]
    assert texts[0][0] == 2.0 and "laser_scan_sensor (/scan)" in texts[0][1]
    assert "zero velocity" in texts[0][1]
    assert texts[1][0] == 6.0 and "current again after 4.00 s (laser_scan_sensor)" in texts[1][1]
    assert len(texts) == 2  # one event per transition, not per cycle
    # move_base: an outage alone triggers no recovery
    assert NavState.CLEARING not in [s for *_, s in cmds] and out.recoveries == ()


def test_long_outage_waits_and_time_limit_names_the_sensor():
    robot = UnicycleRobot()
    nav = make(StaleCostmaps(1.0, math.inf), StraightPlanner())
    nav.time_limit_s = 30.0
    dt = 1.0 / nav.params.controller_frequency_hz
    nav.set_goal((2.0, 0.0, 0.0), 0.0)
    t, out, x_at_1 = 0.0, None, None
    while out is None:
        step = nav.step(t, robot.pose(t), robot.v)
        out = step.outcome
        if t >= 1.0 and x_at_1 is None:
            x_at_1 = robot.p[0]
        robot.drive(step.command, dt)
        t += dt
    # no recovery, no abort by move_base during the outage (controller_patience 4 s and
    # planner_patience 3 s long passed); the robot stood still until depthnav's time limit
    assert out.status == "aborted" and out.recoveries == ()
    assert out.reason == ("time limit of 30 s exceeded while sensor data was out of date "
                          "(laser_scan_sensor)")
    assert robot.p[0] == x_at_1


class BlockedDuringOutage(StaleCostmaps):
    """Stale in [1, 10) s; from 5 s the local costmap is lethal everywhere (something moved
    in front of the blind robot) until a clear recovery runs."""

    def __init__(self):
        super().__init__(1.0, 10.0)
        self.now = 0.0
        self.cleared = False

    def stale_sources(self, t_s):
        self.now = t_s
        return super().stale_sources(t_s)

    @property
    def local_costmap(self):
        from depthnav.nav.controllers import GridView

        if self.now >= 5.0 and not self.cleared:
            return GridView(np.full((200, 200), 254, np.uint8), -5.0, -5.0, 0.05)
        return self.global_costmap

    def clear_outside(self, pose, reset_distance_m, layer_names):
        self.cleared = True


def test_after_a_long_outage_the_patience_has_run_out():
    # move_base: last_valid_control is not refreshed while the costmap is not current, so a
    # controller failure on the first cycle after the outage starts recovery at once
    robot = UnicycleRobot()
    cm = BlockedDuringOutage()
    nav = make(cm, StraightPlanner())
    dt = 1.0 / nav.params.controller_frequency_hz
    nav.set_goal((2.0, 0.0, 0.0), 0.0)
    t, out = 0.0, None
    while out is None and t < 60.0:
        step = nav.step(t, robot.pose(t), robot.v)
        out = step.outcome
        robot.drive(step.command, dt)
        t += dt
    ev = [(ts, e) for ts, e in nav.events if "valid control" in e or "recovery 1/" in e]
    assert ev[0][0] == 10.0 and ev[0][1].startswith("no valid control for 9.1 s")
    assert ev[1] == (10.125, "recovery 1/4: conservative_reset")
    assert out is not None and out.reached and out.recoveries == ("conservative_reset",)
