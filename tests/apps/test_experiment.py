"""End to end in the simulator: the thesis' table experiment on a fixed seed, the run folder,
the clearance geometry, the CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from depthnav.apps.experiment import EXPERIMENTS, format_table, summarize
from depthnav.apps.navigation import NavRunConfig, run_navigation, write_run
from depthnav.apps.navigation.clearance import _convex_distance, _point_polygon_distance
from depthnav.cli.main import main
from depthnav.core.errors import ConfigError

TABLE = EXPERIMENTS["table"]


def table_run(sensors: str, **kw) -> object:
    return run_navigation(NavRunConfig(
        goal=TABLE.goal, scene=TABLE.scene, start=TABLE.start, sensors=sensors, seed=1,
        preset=TABLE.preset, footprint=TABLE.footprint, time_limit_s=60.0, **kw))


@pytest.fixture(scope="module")
def laser_run():
    return table_run("laser")


@pytest.fixture(scope="module")
def depth_run():
    return table_run("laser+depth")


def test_laser_alone_plans_under_the_table_and_hits_it(laser_run):
    r = laser_run
    assert r.outcome.status == "aborted" and "collision with table" in r.outcome.reason
    assert {name.split("/")[0] for _, name, _ in r.collisions} == {"table"}
    assert any(name == "table/top" for _, name, _ in r.collisions)
    # the plan runs under the table top (distance 0 from its outline)
    assert r.plan_clearance_m["table"] == 0.0
    assert r.clearance_m["table"] < 0.01


def test_laser_and_depth_reach_the_goal_clear_of_the_table(depth_run):
    r = depth_run
    assert r.reached and not r.collisions
    final = r.trajectory[-1, 1:3]
    assert math.hypot(*(final - np.array(TABLE.goal[:2]))) <= 0.2 + 1e-9
    # keeps more than the robot's half-width (0.33 m) from the table top
    assert r.clearance_m["table"] > 0.33
    assert r.plan_clearance_m["table"] > 0.33
    # no timing assertion here: speed is reported by `depthnav bench navigation`, never gated


def test_summary_table(laser_run, depth_run):
    rows = summarize({"laser": [laser_run], "laser+depth": [depth_run]}, "table")
    assert [(r.reached, r.collided) for r in rows] == [(0, 1), (1, 0)]
    text = format_table(rows, "table")
    assert "| laser | 1 | 0/1 | 1 (table) |" in text
    assert "| laser+depth | 1 | 1/1 | 0 |" in text


def test_run_folder_layout(depth_run, tmp_path):
    out = write_run(depth_run, tmp_path / "run", picture=False)
    names = {p.name for p in out.iterdir()}
    assert {"meta.yaml", "scene.yaml", "report.yaml", "ground_truth.csv", "odom.csv", "imu.csv",
            "cmd_vel.csv", "collisions.csv", "laser.npz", "depth_scan.npz", "plans.npz",
            "costmaps.npz", "events.csv", "camera_info.yaml"} <= names
    meta = yaml.safe_load((out / "meta.yaml").read_text())
    assert meta["format"] == "depthnav-sim-run" and meta["navigation"]["outcome"] == "reached"
    rep = yaml.safe_load((out / "report.yaml").read_text())
    assert rep["outcome"] == "reached" and rep["collisions"] == 0
    assert rep["path_length_m"] == pytest.approx(depth_run.path_length_m, abs=1e-3)
    gt = np.loadtxt(out / "ground_truth.csv", delimiter=",", skiprows=1)
    assert gt.shape[0] == depth_run.trajectory.shape[0]
    laser = np.load(out / "laser.npz")
    assert laser["ranges"].shape[0] == len(depth_run.laser_scans)
    assert (out / "collisions.csv").read_text().strip() == "stamp_ns,object,part,x,y,yaw"
    with pytest.raises(Exception, match="exists"):
        write_run(depth_run, out, picture=False)


def test_navigate_scans_carry_their_sensor_rate(tmp_path):
    """issue 9: a navigate run with laser_rate_hz=5 recorded scan_time=0.1 (the laser's
    default) in every scan; the scans, laser.npz and meta.yaml now agree on 1/5 s."""
    r = run_navigation(NavRunConfig(goal=(1.0, 0.0), scene="table_room", sensors="laser",
                                    laser_rate_hz=5.0, time_limit_s=1.0, seed=2))
    assert r.laser_scans
    assert all(sc.scan_time == pytest.approx(0.2) for _, sc in r.laser_scans)
    stamps = np.array([t for t, _ in r.laser_scans])
    np.testing.assert_allclose(np.diff(stamps), 0.2, atol=1e-9)
    out = write_run(r, tmp_path / "run", picture=False)
    with np.load(out / "laser.npz") as z:
        assert float(z["scan_time"]) == pytest.approx(0.2)
    meta = yaml.safe_load((out / "meta.yaml").read_text())
    assert meta["laser"]["rate_hz"] == 5.0 and meta["version"] == 2


def test_convex_distance_closed_forms():
    sq = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])
    other = sq + np.array([3.0, 0.0])  # 2 m gap along x
    moved = np.stack([sq, sq + np.array([1.0, 0.0]), sq + np.array([2.0, 4.0])])  # (3, 4, 2)
    d = _convex_distance(moved, other)
    np.testing.assert_allclose(d, [2.0, 1.0, math.hypot(0.0, 3.0)], atol=1e-12)
    # a thin wall crossing the square with no vertex inside either: overlap -> 0
    wall = np.array([[-2.0, 0.05], [2.0, 0.05], [2.0, -0.05], [-2.0, -0.05]])
    assert _convex_distance(sq[None], wall)[0] == 0.0
    assert _point_polygon_distance(sq[None], np.array([0.1, 0.2]))[0] == 0.0
    assert _point_polygon_distance(sq[None], np.array([1.5, 0.0]))[0] == pytest.approx(1.0)


def test_run_config_errors():
    with pytest.raises(ConfigError, match="sensors must be one of"):
        NavRunConfig(goal=(1, 1), sensors="sonar")
    with pytest.raises(ConfigError, match="goal must be"):
        NavRunConfig(goal=(1,))
    with pytest.raises(ConfigError, match="has no laser"):
        run_navigation(NavRunConfig(goal=(1.0, 0.0), robot="skid_steer", sensors="laser"))


def test_cli_navigate_writes_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["navigate", "--scene", "table_room", "--robot", "remedi", "--goal", "1.0", "0.0",
               "--sensors", "laser", "--seed", "2", "--no-depth-frames", "--quiet",
               "-o", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "outcome: reached (Goal reached.)" in text
    assert "collisions: 0" in text
    assert (out / "navigation.png").stat().st_size > 10_000
    rep = yaml.safe_load((out / "report.yaml").read_text())
    assert rep["goal_distance_m"] <= 0.2
    rc = main(["navigate", "--goal", "1.0", "0.0", "-o", str(out)])
    assert rc == 2  # exists, no --force: one-line error
    assert "exists" in capsys.readouterr().err


def test_teleop_overrides_navigation_in_the_loop():
    # a joystick turn in place from 2 s to 4 s: the robot stops translating and turns left
    r = run_navigation(NavRunConfig(goal=(1.0, 0.0), sensors="laser", seed=0, time_limit_s=30.0,
                                    teleop=((2.0, 0.0, 0.4, 2.0),)))
    tr, cmd = r.trajectory, r.commands
    during = (cmd[:, 0] >= 2.0) & (cmd[:, 0] < 4.0)
    v, w = cmd[during, 1], cmd[during, 2]
    # the filter ramps toward the joystick's (0, 0.4): v falls, w rises, within the limits
    assert np.all(np.diff(v) <= 1e-12) and np.all(np.diff(w) >= -1e-12)
    assert np.all(np.abs(np.diff(v)) <= 0.1 * 0.025 + 1e-12)
    assert v[-1] < 0.01 and w[-1] > 0.3
    assert [e for _, e in r.events if "mux" in e] == [
        "velocity mux: teleop selected", "velocity mux: navigation selected"]
    assert r.reached  # navigation resumes after the teleop command times out
    assert tr[-1, 0] > 4.5


def test_door_experiment_passes_the_door():
    spec = EXPERIMENTS["door"]
    r = run_navigation(NavRunConfig(goal=spec.goal, scene=spec.scene, start=spec.start,
                                    sensors="laser+depth", seed=0, preset=spec.preset,
                                    footprint=spec.footprint, overrides=spec.overrides,
                                    time_limit_s=60.0))
    assert r.nav_config.local_costmap.inflation_radius_m == 0.6  # the thesis' door value
    assert r.reached and not r.collisions
    assert 0.0 < r.clearance_m["door"] < 0.2  # a 0.66 m robot through a 0.9 m door
    # the robot ends in the other room (east of the wall at x = 4)
    assert r.trajectory[0, 1] < 4.0 < r.trajectory[-1, 1]


def test_cli_navigate_records_a_bag(tmp_path, capsys):
    pytest.importorskip("rosbags", reason="bag output needs the optional rosbags package")
    out = tmp_path / "run.mcap"
    rc = main(["navigate", "--goal", "1.0", "0.0", "--sensors", "laser", "--no-depth-frames",
               "--quiet", "-o", str(out)])
    assert rc == 0, capsys.readouterr().out
    assert out.stat().st_size > 10_000
    rep = yaml.safe_load(out.with_suffix(".report.yaml").read_text())
    assert rep["outcome"] == "reached"
    from depthnav.io.bags import summarize_bag

    summary = summarize_bag(out)
    counts = {t.topic: t.count for t in summary.topics}
    assert counts["/scan"] >= 10 * rep["time_s"] - 1  # the laser at 10 Hz
    assert counts["/cmd_vel"] >= 40 * rep["time_s"] - 1


def test_cli_navigate_bag_and_side_files_appear_together_or_not(tmp_path, capsys,
                                                                 monkeypatch):
    """Issue 10, item 8: when the report cannot be moved into place, neither the bag nor the
    picture is left behind."""
    pytest.importorskip("rosbags", reason="bag output needs the optional rosbags package")
    from depthnav.io import atomic

    real = atomic._finish

    def finish(tmp, out, *args, **kw):
        if out.name.endswith(".report.yaml"):
            raise OSError(28, "No space left on device", str(out))
        return real(tmp, out, *args, **kw)

    monkeypatch.setattr(atomic, "_finish", finish)
    out = tmp_path / "trip.mcap"
    rc = main(["navigate", "--goal", "1.0", "0.0", "--sensors", "laser", "--no-depth-frames",
               "--quiet", "-o", str(out)])
    assert rc == 2 and "No space left" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == []  # no hidden temp or lock either


def test_a_pluggable_localizer_drives_the_navigator():
    calls = []

    class Shifted:
        """A biased pose source (a stand-in for AMCL): the truth shifted 0.3 m in y."""

        def __init__(self, sim, start):
            self.sim = sim

        def pose(self, t):
            calls.append(t)
            x, y, yaw = self.sim.pose
            return np.array([x, y + 0.3, yaw])

    r = run_navigation(NavRunConfig(goal=(1.0, 0.0), sensors="laser", seed=0, time_limit_s=30),
                       localizer=Shifted)
    assert calls and r.reached
    # the navigator believed it reached (1, 0): the true robot stopped 0.3 m to the right
    est, true = r.estimated[-1, 1:3], r.trajectory[-1, 1:3]
    assert est[1] - true[1] == pytest.approx(0.3, abs=1e-9)
    assert math.hypot(est[0] - 1.0, est[1]) <= 0.2
    with pytest.raises(ConfigError, match="has no pose"):
        run_navigation(NavRunConfig(goal=(1.0, 0.0), sensors="laser"),
                       localizer=lambda sim, start: object())


def test_planner_ros_names_reach_the_unit_named_fields():
    """The file's ``default_tolerance`` (a ROS name) sets ``default_tolerance_m``, with no
    'no effect' warning and no DeprecationWarning (the mapping is a table, not an alias)."""
    import warnings

    from depthnav.apps.navigation.costmaps import _PlannerAdapter
    from depthnav.nav.config import nav_config_from_mapping

    cfg = nav_config_from_mapping({"base_global_planner": "global_planner/GlobalPlanner",
                                   "GlobalPlanner": {"default_tolerance": 0.3}})
    assert not any("default_tolerance" in w for w in cfg.warnings)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        adapter = _PlannerAdapter(cfg.move_base.base_global_planner, cfg.global_planner)
    assert adapter.planner.config.default_tolerance_m == 0.3


@pytest.mark.parametrize("localizer", ["ukf", "amcl"])
def test_navigate_with_an_estimator_uses_its_pose(localizer):
    """Issue 11, 5: --localizer puts an estimator in the loop; the navigator's poses are the
    estimate (not the truth) and stay close to it on a short drive."""
    r = run_navigation(NavRunConfig(goal=(1.0, 0.0), scene="table_room", sensors="laser",
                                    seed=1, time_limit_s=40.0, pose_source=localizer))
    assert r.outcome.status == "reached", r.outcome.reason
    est = r.estimated
    truth = r.trajectory
    # the estimate at the truth's stamps (both start at the start pose)
    ex = np.interp(truth[:, 0], est[:, 0], est[:, 1])
    ey = np.interp(truth[:, 0], est[:, 0], est[:, 2])
    err = np.hypot(ex - truth[:, 1], ey - truth[:, 2])
    assert err.max() < 0.25
    assert np.any(err > 1e-4)  # really an estimate, not the simulator's true pose
    with pytest.raises(ConfigError, match="--localizer"):
        NavRunConfig(goal=(1.0, 0.0), pose_source="gps")
