"""depthnav batch localize / map on a real local Dask cluster (127.0.0.1, 2 workers).

Inputs are simulator runs recorded here (laser, wheel odometry, IMU; no depth images): two
run folders and their ROS 1 bags.  Truth is independent of the engine: the serial single
commands' output files (bytes), the number of poses / scans the runs hold.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="Dask distributed not installed (extra 'batch')")
pytest.importorskip("rosbags", reason="rosbags not installed (extra 'ros')")

from depthnav.batch.manifest import MANIFEST_NAME  # noqa: E402
from depthnav.cli.main import main  # noqa: E402
from depthnav.io.trajectory import read_tum  # noqa: E402

LASER_HZ = 5.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two seeded 4 s simulator drives (folders and ROS 1 bags) and a corrupt bag."""
    from depthnav.apps.sim_bag import run_folder_to_bag
    from depthnav.sim.recorder import DriveConfig, TeleopScript, record_run
    from depthnav.sim.robots import robot_preset
    from depthnav.sim.scene import load_scene

    root = tmp_path_factory.mktemp("runs")
    robot, scene = robot_preset("remedi"), load_scene("table_room")
    folders, bags = [], []
    (root / "bags").mkdir()
    for i in range(2):
        f = root / "folders" / f"run{i}"
        record_run(scene, robot, TeleopScript(((0.3, 0.0, 3.0), (0.0, 0.4 + 0.1 * i, 1.0))),
                   f, DriveConfig(seed=i, laser_rate_hz=LASER_HZ, record_depth=False))
        run_folder_to_bag(f, root / "bags" / f"run{i}.bag")
        folders.append(f)
        bags.append(root / "bags" / f"run{i}.bag")
    bad = root / "bad" / "corrupt.bag"
    bad.parent.mkdir()
    bad.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 40)
    return {"folders": folders, "bags": bags, "corrupt": bad}


def _summary(out: Path) -> dict[str, dict]:
    with open(out / "batch-summary.csv", newline="") as f:
        return {r["name"]: r for r in csv.DictReader(f)}


def _odom_count(folder: Path) -> int:
    with open(folder / "odom.csv", newline="") as f:
        return sum(1 for _ in csv.DictReader(f))


def test_batch_localize_equals_serial_localize(runs, cluster, tmp_path, capsys):
    c, _ = cluster
    serial = tmp_path / "serial"
    serial.mkdir()
    for b in runs["bags"]:
        assert main(["localize", str(b), "--filter", "ekf", "-o",
                     str(serial / f"{b.stem}.tum"), "--no-progress"]) == 0
    out = tmp_path / "out"
    rc = main(["batch", "localize", *map(str, runs["bags"]), str(runs["corrupt"]),
               "--out-dir", str(out), "--scheduler", c.scheduler_address, "--quiet",
               "--filter", "ekf"])
    assert rc == 1  # the corrupt bag failed, the others completed
    rows = _summary(out)
    for b in runs["bags"]:
        got = (out / f"{b.stem}.tum").read_bytes()
        assert got == (serial / f"{b.stem}.tum").read_bytes()
        traj = read_tum(out / f"{b.stem}.tum")
        r = rows[b.stem]
        assert r["status"] == "ok" and r["filter"] == "ekf" and r["error"] == ""
        assert int(r["frames"]) == len(traj) > 10
        assert int(r["start_ns"]) == round(traj.stamps_s[0] * 1e9)
        assert float(r["recording_s"]) == pytest.approx(traj.stamps_s[-1] - traj.stamps_s[0])
    assert rows["corrupt"]["status"] == "error" and rows["corrupt"]["error"]
    assert not (out / "corrupt.tum").exists()
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [MANIFEST_NAME, "batch-summary.csv", "batch-summary.json", "run0.tum", "run1.tum"])
    # the odom filter's poses are the odometry messages: one per odom.csv row
    out2 = tmp_path / "odom"
    assert main(["batch", "localize", *map(str, runs["bags"]), "--out-dir", str(out2),
                 "--workers", "0", "--quiet", "--filter", "odom"]) == 0
    for b, f in zip(runs["bags"], runs["folders"], strict=True):
        assert int(_summary(out2)[b.stem]["frames"]) == _odom_count(f)
    text = capsys.readouterr().out
    assert "poses" in text and "ekf" in text


def test_batch_localize_user_errors_exit_2_before_running(runs, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", "localize", str(runs["bags"][0]), "--out-dir", str(out),
                 "--workers", "0", "--filter", "amcl"]) == 2
    assert "--map" in capsys.readouterr().err
    assert main(["batch", "localize", str(runs["bags"][0]), "--out-dir", str(out),
                 "--workers", "0", "--filter", "ekf", "--params",
                 str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml" in capsys.readouterr().err
    assert main(["batch", "map", str(runs["bags"][0]), "--out-dir", str(out), "--workers", "0",
                 "--odom-tf", "--no-odometry"]) == 2
    assert "exclude each other" in capsys.readouterr().err
    assert not out.exists()


def test_batch_map_equals_serial_map_on_folders_and_bags(runs, cluster, tmp_path, capsys):
    c, _ = cluster
    serial = tmp_path / "serial"
    serial.mkdir()
    inputs = [runs["folders"][0], runs["bags"][1]]
    for p in inputs:
        stem = p.stem
        assert main(["map", str(p), "-o", str(serial / f"{stem}.yaml"), "--trajectory",
                     str(serial / f"{stem}.tum"), "--quiet"]) == 0
    out = tmp_path / "out"
    rc = main(["batch", "map", *map(str, inputs), str(runs["corrupt"]), "--out-dir", str(out),
               "--scheduler", c.scheduler_address, "--quiet"])
    assert rc == 1
    rows = _summary(out)
    for p in inputs:
        stem = p.stem
        for ext in (".yaml", ".pgm", ".tum", ".png"):
            assert (out / f"{stem}{ext}").read_bytes() == (serial / f"{stem}{ext}").read_bytes()
        r = rows[stem]
        traj = read_tum(out / f"{stem}.tum")
        assert r["status"] == "ok" and r["error"] == ""
        # a pose per scan: the laser ran at LASER_HZ over the drive (4 s)
        assert int(r["frames"]) == len(traj)
        assert abs(len(traj) - 4.0 * LASER_HZ) <= 2
        assert 2 <= int(r["keyframes"]) <= len(traj)  # 0.9 m at 0.5 m travel per keyframe
        assert int(r["loop_closures"]) >= 0
        assert float(r["recording_s"]) == pytest.approx(np.ptp(traj.stamps_s), abs=1e-6)
    assert rows["corrupt"]["status"] == "error" and rows["corrupt"]["error"]
    assert not any(out.glob("corrupt.*"))
    # --no-picture: no PNG, and the map is the same
    out2 = tmp_path / "nopic"
    assert main(["batch", "map", str(inputs[0]), "--out-dir", str(out2), "--workers", "0",
                 "--quiet", "--no-picture"]) == 0
    assert not (out2 / f"{inputs[0].stem}.png").exists()
    assert (out2 / "run0.pgm").read_bytes() == (serial / "run0.pgm").read_bytes()
    capsys.readouterr()


def test_batch_localize_redoes_an_input_when_the_params_file_changes(runs, tmp_path, capsys):
    params = tmp_path / "madgwick.yaml"
    params.write_text("imu_filter_madgwick:\n  ros__parameters:\n    gain: 0.1\n")
    out = tmp_path / "out"
    args = ["batch", "localize", str(runs["bags"][0]), "--out-dir", str(out), "--workers", "0",
            "--quiet", "--filter", "madgwick", "--params", str(params)]
    assert main(args) == 0
    first = (out / "run0.tum").read_bytes()
    assert main(args) == 0
    assert _summary(out)["run0"]["status"] == "skipped"
    # same path, other content: the option's content hash differs, the input is redone
    params.write_text("imu_filter_madgwick:\n  ros__parameters:\n    gain: 0.5\n")
    assert main(args) == 0
    assert _summary(out)["run0"]["status"] == "ok"
    serial = tmp_path / "serial.tum"
    assert main(["localize", str(runs["bags"][0]), "--filter", "madgwick", "--params",
                 str(params), "-o", str(serial), "--no-progress"]) == 0
    assert (out / "run0.tum").read_bytes() == serial.read_bytes() != first
    capsys.readouterr()
