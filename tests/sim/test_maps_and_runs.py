"""Ground-truth maps, run recording (folder layout of docs/sim.md), snapshots and the CLI."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import yaml

from depthnav.cli.main import main
from depthnav.core.errors import InputError
from depthnav.sim import (
    DriveConfig,
    TeleopScript,
    WaypointPath,
    load_commands,
    load_scene,
    occupied_mask,
    rasterize_scene,
    record_run,
    robot_preset,
)


def _cell(grid, x, y):
    ix, iy = grid.world_to_cell(np.array([x]), np.array([y]))
    return int(grid.data[iy[0], ix[0]])


def test_laser_plane_map_misses_the_table_top_full_band_does_not():
    s = load_scene("table_room")
    laser = rasterize_scene(s, 0.05, 0.25, 0.25)
    full = rasterize_scene(s, 0.05, 0.0, 1.5)
    assert laser.origin == (-1.6, -2.6, 0.0) and laser.data.shape == (104, 134)
    top_centre = (2.0, 0.3)
    assert _cell(laser, *top_centre) == 0 and _cell(full, *top_centre) == 100
    leg = s.primitives[s.part_names.index("table/leg_fl")]
    assert _cell(laser, leg.cx_m, leg.cy_m) == 100
    chair_leg = s.primitives[s.part_names.index("chair/leg_bl")]  # 3 cm across: still a cell
    assert _cell(laser, chair_leg.cx_m, chair_leg.cy_m) == 100
    shelf = s.primitives[s.part_names.index("shelf/board0")]  # overhang from 0.5 m
    assert _cell(laser, shelf.cx_m, shelf.cy_m) == 0 and _cell(full, shelf.cx_m, shelf.cy_m) == 100
    # walls are closed: the border cells of the room are occupied in both maps
    assert _cell(laser, 4.98, 0.0) == 100


def test_holes_are_occupied_unless_asked_and_map_round_trip(tmp_path):
    s = load_scene("stairs_down")
    assert occupied_mask(s, 0.1)[30, 45]  # (3.5, 0.0) over the stairwell
    assert not occupied_mask(s, 0.1, holes_occupied=False)[30, 45]
    from depthnav.io.map_server import load_map
    from depthnav.sim import save_scene_map

    img = save_scene_map(s, tmp_path / "m.yaml", 0.1, 0.0, 1.5)
    assert img.suffix == ".pgm"
    back = load_map(tmp_path / "m.yaml")
    np.testing.assert_array_equal(back.data, rasterize_scene(s, 0.1, 0.0, 1.5).data)
    raw = np.asarray(__import__("PIL.Image", fromlist=["Image"]).open(img))
    assert set(np.unique(raw)) == {0, 254}


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_recorded_run_follows_the_documented_layout(tmp_path):
    scene = load_scene("table_room")
    cmds = TeleopScript(((0.5, 0.0, 1.0),))
    cfg = DriveConfig(depth_rate_hz=5.0, noise=False, start_stamp_ns=10**18)
    out = tmp_path / "run"
    s = record_run(scene, robot_preset("remedi"), cmds, out, cfg)
    assert s.reached_end and s.steps == 100 and s.depth_frames == 6 and s.laser_scans == 11
    names = sorted(p.name for p in out.iterdir())
    assert names == ["camera_info.yaml", "cmd_vel.csv", "collisions.csv", "depth", "depth.csv",
                     "ground_truth.csv", "imu.csv", "laser.npz", "meta.yaml", "odom.csv",
                     "scene.yaml"]
    meta = yaml.safe_load((out / "meta.yaml").read_text())
    assert meta["format"] == "depthnav-sim-run" and meta["version"] == 2
    assert meta["camera"]["count"] == 6 and meta["laser"]["count"] == 11
    assert meta["camera"]["mount"]["z"] == 1.25
    q = meta["camera"]["T_base_optical"]["rotation_xyzw"]
    assert np.linalg.norm(q) == pytest.approx(1.0)
    depth = _rows(out / "depth.csv")
    assert [int(r["stamp_ns"]) for r in depth] == [10**18 + k * 200_000_000 for k in range(6)]
    from depthnav.io.depth_image import read_depth_file

    f0 = read_depth_file(out / depth[0]["file"])
    assert f0.dtype == np.uint16 and f0.shape == (480, 640)
    gt = _rows(out / "ground_truth.csv")
    assert len(gt) == 101 and float(gt[-1]["x"]) == pytest.approx(0.25)  # 0.5 m/s^2, 1 s
    odom = _rows(out / "odom.csv")
    assert len(odom) == 101 and float(odom[-1]["x"]) == pytest.approx(0.25, abs=2e-4)
    assert int(odom[-1]["left_ticks"]) == math.floor(0.25 / (2 * math.pi * 0.1) * 4096)
    assert len(_rows(out / "imu.csv")) == 100 and _rows(out / "collisions.csv") == []
    lz = np.load(out / "laser.npz")
    assert lz["ranges"].shape == (11, 667) and lz["stamps_ns"][1] == 10**18 + 100_000_000
    assert str(lz["frame_id"]) == "laser" and float(lz["range_max"]) == 4.0
    assert (out / "scene.yaml").read_text() == scene.source
    with pytest.raises(InputError, match="exists"):
        record_run(scene, robot_preset("remedi"), cmds, out, cfg)


def test_waypoint_run_reaches_the_end_and_start_collision_is_refused(tmp_path):
    scene = load_scene("two_rooms_door")
    path = WaypointPath(((3.0, 2.0), (5.0, 2.0), (6.0, 1.5)), speed_mps=0.5)
    cfg = DriveConfig(record_depth=False, seed=1)
    s = record_run(scene, robot_preset("remedi"), path, tmp_path / "w", cfg)
    assert s.reached_end and s.collisions == 0
    assert math.hypot(s.final_pose[0] - 6.0, s.final_pose[1] - 1.5) < 0.15
    with pytest.raises(InputError, match="collides with walls"):
        record_run(scene, robot_preset("remedi"), path, tmp_path / "x", cfg,
                   start_pose=(0.1, 2.0, 0.0))


def test_command_files(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("commands:\n  - {v: 0.2, w: 0.1, duration: 2}\n  - {w: -0.3, duration: 1}\n")
    c = load_commands(p)
    assert isinstance(c, TeleopScript) and c.duration_s == 3.0
    assert c.segments[1] == (0.0, -0.3, 1.0)
    p.write_text("waypoints: [[1, 2], [3, 4]]\nspeed: 0.2\n")
    w = load_commands(p)
    assert isinstance(w, WaypointPath) and w.waypoints == ((1.0, 2.0), (3.0, 4.0))
    p.write_text("commands:\n  - {v: 0.2, speed: 1, duration: 2}\n")
    with pytest.raises(InputError, match="unknown key"):
        load_commands(p)
    p.write_text("commands:\n  - {v: 0.2}\n")
    with pytest.raises(InputError, match="malformed"):
        load_commands(p)
    with pytest.raises(InputError, match="does not exist"):
        load_commands(tmp_path / "none.yaml")


def test_cli_render_drive_map_and_errors(tmp_path, capsys):
    assert main(["sim", "list"]) == 0
    listing = capsys.readouterr().out
    assert "table_room" in listing and "32 primitives" in listing and "skid_steer" in listing
    out = tmp_path / "r"
    assert main(["sim", "render", "--scene", "hospital", "--robot", "remedi", "--pose", "1",
                 "1.1", "0", "-o", str(out), "--no-noise"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "camera_info.yaml", "depth.png", "laser_scan.json", "mount.yaml", "pose.yaml"]
    from depthnav.io.params import load_mount_yaml

    m = load_mount_yaml(out / "mount.yaml")
    assert m.height_m == 1.25 and m.tilt_deg == pytest.approx(30.0)
    assert main(["sim", "render", "--scene", "hospital", "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["sim", "render", "--scene", "nowhere", "-o", str(tmp_path / "q")]) == 2
    assert "unknown scene 'nowhere'" in capsys.readouterr().err
    cmds = tmp_path / "c.yaml"
    cmds.write_text("commands:\n  - {v: 0.3, w: 0.2, duration: 0.5}\n")
    assert main(["sim", "drive", "--scene", "threshold", "--robot", "skid_steer",
                 "--teleop-script", str(cmds), "-o", str(tmp_path / "run"), "--depth-rate",
                 "4", "--quiet"]) == 0
    assert "3 depth frames, no laser" in capsys.readouterr().out
    assert not (tmp_path / "run" / "laser.npz").exists()  # the skid steer has no laser
    assert main(["sim", "map", "--scene", "table_room", "--z-min", "0.25", "--z-max", "0.25",
                 "-o", str(tmp_path / "laser_map.yaml")]) == 0
    assert (tmp_path / "laser_map.pgm").exists()


def test_cli_drive_to_a_bag(tmp_path, capsys):
    pytest.importorskip("rosbags", reason="bag output needs the ros extra (rosbags)")
    pytest.importorskip("depthnav.apps.sim_bag", reason="depthnav.apps.sim_bag not present")
    cmds = tmp_path / "c.yaml"
    cmds.write_text("commands:\n  - {v: 0.3, duration: 0.3}\n")
    out = tmp_path / "run.mcap"
    assert main(["sim", "drive", "--teleop-script", str(cmds), "-o", str(out), "--depth-rate",
                 "10", "--quiet"]) == 0
    assert out.exists() and "bag topics" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".depthnav-run")]


def test_run_ends_when_stuck_or_at_the_first_collision(tmp_path):
    scene = load_scene("table_room")
    cmds = TeleopScript(((0.5, 0.0, 60.0),))  # straight into the east wall
    cfg = DriveConfig(record_depth=False, noise=False, stuck_timeout_s=1.0)
    s = record_run(scene, robot_preset("remedi"), cmds, tmp_path / "a", cfg,
                   start_pose=(4.2, 0.3, 0.0))
    assert s.stop_reason == "stuck" and not s.reached_end
    assert s.collisions == 100  # 1 s held at 100 Hz
    rows = _rows(tmp_path / "a" / "collisions.csv")
    assert rows[0]["object"] == "walls" and rows[0]["part"] == "walls/wall_east"
    cfg = DriveConfig(record_depth=False, noise=False, stop_on_collision=True)
    s = record_run(scene, robot_preset("remedi"), cmds, tmp_path / "b", cfg,
                   start_pose=(4.2, 0.3, 0.0))
    assert s.stop_reason == "collision" and s.collisions == 1
    assert s.final_pose[0] == pytest.approx(4.62, abs=0.006)
