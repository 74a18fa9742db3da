"""depthnav batch on a real local Dask cluster (127.0.0.1, 2 workers) over simulator-made bags.

Truth is independent of the engine: the serial single command's output files (bytes), the
number of depth frames the simulator recorded, the simulated camera mount.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="Dask distributed not installed (extra 'batch')")
pytest.importorskip("rosbags", reason="rosbags not installed (extra 'ros')")

from depthnav.batch.engine import TMP_DIR, check_scheduler_address  # noqa: E402
from depthnav.batch.errors import BatchError, SchedulerError  # noqa: E402
from depthnav.batch.inputs import expand_inputs, name_items  # noqa: E402
from depthnav.batch.manifest import MANIFEST_NAME, Manifest  # noqa: E402
from depthnav.cli.main import main  # noqa: E402

N_BAGS = 5


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """N_BAGS ROS 1 bags of short simulated drives (seeded), the robot and frame counts."""
    from depthnav.apps.sim_bag import run_folder_to_bag
    from depthnav.sim.recorder import DriveConfig, TeleopScript, record_run
    from depthnav.sim.robots import robot_preset
    from depthnav.sim.scene import load_scene

    root = tmp_path_factory.mktemp("bags")
    robot = robot_preset("remedi")
    scene = load_scene("table_room")
    frames = {}
    (root / "bags").mkdir()
    for i in range(N_BAGS):
        s = record_run(scene, robot, TeleopScript(((0.2, 0.0, 0.25 + 0.04 * i),)),
                       root / "runs" / f"run{i}", DriveConfig(seed=i, laser_rate_hz=5.0))
        run_folder_to_bag(root / "runs" / f"run{i}", root / "bags" / f"drive{i}.bag")
        frames[f"drive{i}"] = s.depth_frames
    bags = sorted((root / "bags").glob("*.bag"))
    return {"root": root, "bags": bags, "frames": frames, "mount": robot.camera.mount}


def _mount_args(mount) -> list[str]:
    return ["--height", repr(mount.height_m), "--tilt", repr(mount.tilt_deg)]


def _summary(out: Path) -> dict[str, dict]:
    with open(out / "batch-summary.csv", newline="") as f:
        return {r["name"]: r for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def serial_scans(sim, tmp_path_factory):
    """The single command's outputs: depthnav scan BAG -o NAME.mcap, one by one."""
    out = tmp_path_factory.mktemp("serial_scan")
    for b in sim["bags"]:
        assert main(["scan", str(b), "-o", str(out / f"{b.stem}.mcap"), "--quiet",
                     *_mount_args(sim["mount"])]) == 0
    return out


def test_local_cluster_scan_equals_serial_and_a_corrupt_bag_is_recorded(
        sim, serial_scans, tmp_path, capsys):
    bad = tmp_path / "in" / "corrupt.bag"
    bad.parent.mkdir()
    bad.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 40)
    out = tmp_path / "out"
    rc = main(["batch", "scan", *map(str, sim["bags"]), str(bad), "--out-dir", str(out),
               "--workers", "2", "--quiet", *_mount_args(sim["mount"])])
    text = capsys.readouterr().out
    assert rc == 1  # one input failed, the others completed
    assert "2 worker processes on 127.0.0.1" in text
    for b in sim["bags"]:
        assert (out / f"{b.stem}.mcap").read_bytes() == (serial_scans /
                                                          f"{b.stem}.mcap").read_bytes()
    rows = _summary(out)
    assert rows["corrupt"]["status"] == "error" and rows["corrupt"]["error"]
    assert not (out / "corrupt.mcap").exists()
    for name, n in sim["frames"].items():
        assert rows[name]["status"] == "ok" and int(rows[name]["frames"]) == n > 3
        assert rows[name]["error"] == ""
    js = json.loads((out / "batch-summary.json").read_text())
    assert [r["name"] for r in js["rows"]] == [*sorted(sim["frames"]), "corrupt"]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [MANIFEST_NAME, "batch-summary.csv", "batch-summary.json",
         *(f"{b.stem}.mcap" for b in sim["bags"])])


def test_second_run_skips_complete_outputs_and_redoes_a_damaged_one(
        sim, serial_scans, cluster, tmp_path, capsys):
    c, _ = cluster
    out = tmp_path / "out"
    args = ["batch", "scan", *map(str, sim["bags"]), "--out-dir", str(out), "--scheduler",
            c.scheduler_address, "--quiet", *_mount_args(sim["mount"])]
    assert main(args) == 0
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("*.mcap")}
    assert main(args) == 0
    rows = _summary(out)
    assert {r["status"] for r in rows.values()} == {"skipped"}
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.mcap")} == stamps
    assert int(rows["drive1"]["frames"]) == sim["frames"]["drive1"]
    # same size, one byte changed: only a content check sees it
    victim = out / "drive2.mcap"
    data = bytearray(victim.read_bytes())
    data[len(data) // 2] ^= 0xFF
    victim.write_bytes(bytes(data))
    os.utime(victim, ns=(stamps["drive2.mcap"], stamps["drive2.mcap"]))
    assert main(args) == 0
    rows = _summary(out)
    assert rows["drive2"]["status"] == "ok"
    assert {rows[n]["status"] for n in rows if n != "drive2"} == {"skipped"}
    assert victim.read_bytes() == (serial_scans / "drive2.mcap").read_bytes()
    # other options: every input is redone (the outputs are this batch's own)
    assert main([*args, "--range-max", "3.5"]) == 0
    assert {r["status"] for r in _summary(out).values()} == {"ok"}
    # four runs, one manifest line per input (compacted)
    assert len((out / MANIFEST_NAME).read_text().splitlines()) == N_BAGS
    capsys.readouterr()


def test_existing_foreign_output_needs_force(sim, cluster, tmp_path, capsys):
    c, _ = cluster
    out = tmp_path / "out"
    out.mkdir()
    (out / "drive0.mcap").write_bytes(b"someone else's file")
    args = ["batch", "scan", str(sim["bags"][0]), "--out-dir", str(out), "--scheduler",
            c.scheduler_address, "--quiet", *_mount_args(sim["mount"])]
    assert main(args) == 1
    assert "use --force" in _summary(out)["drive0"]["error"]
    assert (out / "drive0.mcap").read_bytes() == b"someone else's file"
    assert main([*args, "--force"]) == 0
    assert (out / "drive0.mcap").read_bytes()[:8] != b"someone "
    capsys.readouterr()


def test_calibrate_batch_equals_serial_and_finds_the_simulated_mount(
        sim, cluster, tmp_path, capsys):
    c, _ = cluster
    ser = tmp_path / "serial"
    ser.mkdir()
    for b in sim["bags"][:3]:
        assert main(["calibrate", str(b), "--out", str(ser / f"{b.stem}.mount.yaml")]) == 0
    out = tmp_path / "out"
    assert main(["batch", "calibrate", *map(str, sim["bags"][:3]), "--out-dir", str(out),
                 "--scheduler", c.scheduler_address, "--quiet"]) == 0
    mount = sim["mount"]
    rows = _summary(out)
    for b in sim["bags"][:3]:
        assert (out / f"{b.stem}.mount.yaml").read_bytes() == (
            ser / f"{b.stem}.mount.yaml").read_bytes()
        r = rows[b.stem]
        assert abs(float(r["height_m"]) - mount.height_m) < 0.005
        assert abs(float(r["tilt_deg"]) - mount.tilt_deg) < 0.1
        assert abs(float(r["roll_deg"])) < 0.1
        assert 0 < float(r["tilt_std_deg"]) < 0.1 and 0 < float(r["height_std_m"]) < 0.005
        with open(out / f"{b.stem}.calib.csv", newline="") as f:
            series = list(csv.DictReader(f))
        assert len(series) == int(r["frames"]) == sim["frames"][b.stem]
        assert int(r["start_ns"]) == int(series[0]["stamp_ns"])
    assert (out / "batch-calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()


def test_killed_worker_mid_task_is_retried_and_leaves_no_half_output(
        sim, serial_scans, cluster, tmp_path, capsys):
    c, client = cluster
    pids = set(client.run(os.getpid).values())
    out = tmp_path / "out"
    killed: list[tuple[int, str]] = []
    stop = threading.Event()

    def watch() -> None:
        # the first attempt folder that appears: its name carries the worker's pid
        while not stop.is_set() and not killed:
            with contextlib.suppress(FileNotFoundError):
                for d in (out / TMP_DIR).iterdir():
                    name, pid = d.name.split(".")[:2]
                    if int(pid) in pids:
                        os.kill(int(pid), signal.SIGKILL)
                        killed.append((int(pid), name))
                        return
            time.sleep(0.002)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    try:
        rc = main(["batch", "scan", *map(str, sim["bags"]), "--out-dir", str(out),
                   "--scheduler", c.scheduler_address, "--quiet", *_mount_args(sim["mount"])])
    finally:
        stop.set()
        t.join(5)
    assert killed, "no task was seen running"
    assert rc == 0
    rows = _summary(out)
    assert {r["status"] for r in rows.values()} == {"ok"}
    for b in sim["bags"]:
        assert (out / f"{b.stem}.mcap").read_bytes() == (serial_scans /
                                                          f"{b.stem}.mcap").read_bytes()
    # nothing half-written: only the outputs, the manifest and the summary
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [MANIFEST_NAME, "batch-summary.csv", "batch-summary.json",
         *(f"{b.stem}.mcap" for b in sim["bags"])])
    assert killed[0][0] not in set(client.run(os.getpid).values())  # that process is gone
    capsys.readouterr()


def test_cliff_batch_counts_per_frame(sim, cluster, tmp_path, capsys):
    c, _ = cluster
    out = tmp_path / "out"
    assert main(["batch", "cliff", str(sim["bags"][0]), "--out-dir", str(out),
                 "--scheduler", c.scheduler_address, "--quiet",
                 *_mount_args(sim["mount"])]) == 0
    r = _summary(out)["drive0"]
    with open(out / "drive0.cliff.csv", newline="") as f:
        per_frame = list(csv.DictReader(f))
    assert len(per_frame) == int(r["frames"]) == sim["frames"]["drive0"]
    assert int(r["cliff_points"]) == sum(int(x["cliff_pixels"]) for x in per_frame)
    assert int(r["cliff_frames"]) == sum(int(x["cliff_pixels"]) > 0 for x in per_frame)
    capsys.readouterr()


@pytest.mark.parametrize(("extra", "needle"), [
    (["/nonexistent/x.bag", "--out-dir", "{tmp}/o"], "input not found"),
    (["{bag}", "--out-dir", "{tmp}/afile"], "is not a folder"),
    (["{bag}", "--out-dir", "{tmp}/no/such/dir"], "parent folder does not exist"),
    (["{bag}", "--out-dir", "{tmp}/o", "--scheduler", "http://127.0.0.1:8786"],
     "tcp://HOST:PORT"),
    (["{bag}", "--out-dir", "{tmp}/o", "--scheduler", "tcp://127.0.0.1:1",
      "--connect-timeout", "1"], "cannot reach the Dask scheduler"),
    (["{tmp}/empty", "--out-dir", "{tmp}/o"], "no bag found"),
])
def test_cli_errors_are_one_line_exit_2(sim, tmp_path, capsys, extra, needle):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "empty").mkdir()
    args = [a.format(tmp=tmp_path, bag=sim["bags"][0]) for a in extra]
    engine = [] if "--scheduler" in args else ["--workers", "0"]
    rc = main(["batch", "scan", *args, *engine, "--quiet", *_mount_args(sim["mount"])])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_scheduler_address_check():
    assert check_scheduler_address("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    for bad in ("127.0.0.1:8786", "tcp://127.0.0.1", "tcp://127.0.0.1:0",
                "tcp://127.0.0.1:70000", "udp://h:1", ""):
        with pytest.raises(SchedulerError, match="tcp://HOST:PORT"):
            check_scheduler_address(bad)


def test_inputs_folders_globs_and_unique_names(tmp_path):
    for rel in ("a/r1/day.bag", "a/r2/day.bag", "a/r2/x.mcap", "a/r3/meta/metadata.yaml",
                "a/r3/meta/d.db3", "a/.hidden/h.bag", "a/notes.txt"):
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"")
    found = expand_inputs([str(tmp_path / "a")])
    rel = [str(p.relative_to(tmp_path)) for p in found]
    assert rel == ["a/r1/day.bag", "a/r2/day.bag", "a/r2/x.mcap", "a/r3/meta"]
    names = [it.name for it in name_items(found)]
    assert names == ["r1__day", "r2__day", "r2__x", "r3__meta"]
    assert [p.name for p in expand_inputs([str(tmp_path / "a" / "*" / "*.bag")])] == [
        "day.bag", "day.bag"]
    with pytest.raises(BatchError, match="no input matches"):
        expand_inputs([str(tmp_path / "*.nothing")])


def test_manifest_ignores_a_torn_line_and_checks_content(tmp_path):
    (tmp_path / "x.out").write_bytes(b"abc")
    m = Manifest(tmp_path)
    import hashlib

    m.record("scan", "x", "/in/x.bag", "fp", "opts", {"x.out": hashlib.sha256(b"abc")
                                                       .hexdigest()}, {"frames": 3})
    with open(tmp_path / MANIFEST_NAME, "a") as f:
        f.write('{"task": "scan", "name": "y", "inp')  # a crash while appending
    m2 = Manifest(tmp_path)
    assert m2.complete("scan", "x", "/in/x.bag", "fp", "opts")["row"] == {"frames": 3}
    assert m2.complete("scan", "x", "/in/x.bag", "fp2", "opts") is None
    assert m2.complete("scan", "x", "/in/x.bag", "fp", "other") is None
    assert m2.complete("scan", "y", "/in/y.bag", "fp", "opts") is None
    (tmp_path / "x.out").write_bytes(b"abd")
    assert m2.complete("scan", "x", "/in/x.bag", "fp", "opts") is None


def test_intents_make_an_unrecorded_output_this_batchs_own(tmp_path):
    # a run stopped between an output's rename and its record: the next run may replace it
    Manifest(tmp_path).record_intents("scan", {"z": ("z.mcap",)})
    m = Manifest(tmp_path)
    assert m.owned_outputs("scan", "z") == {"z.mcap"}
    assert m.complete("scan", "z", "/in/z.bag", "fp", "opts") is None
    assert m.owned_outputs("calibrate", "z") == set()


def test_ctrl_c_leaves_only_complete_outputs_and_the_rerun_finishes(
        sim, serial_scans, tmp_path, capsys):
    import subprocess
    import sys

    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "depthnav.cli.main", "batch", "scan",
           *map(str, sim["bags"]), "--out-dir", str(out), "--workers", "2", "--quiet",
           *_mount_args(sim["mount"])]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300  # a hang guard, not a speed check
        manifest = out / MANIFEST_NAME

        def recorded() -> bool:  # a completion line (not only the intents) is on disk
            return manifest.is_file() and '"fingerprint"' in manifest.read_text()

        while not recorded() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        assert recorded() or proc.poll() is not None, "no output was recorded (hung?)"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    done = sorted(p.name for p in out.glob("*.mcap"))
    if proc.returncode == 130:
        assert "interrupted" in err and "Traceback" not in err
    else:  # the batch had finished before the signal arrived
        assert proc.returncode == 0
    for name in done:
        assert (out / name).read_bytes() == (serial_scans / name).read_bytes()
    assert not [p for p in out.iterdir() if p.name.startswith(".") and p.name != MANIFEST_NAME]
    assert main(["batch", "scan", *map(str, sim["bags"]), "--out-dir", str(out),
                 "--workers", "0", "--quiet", *_mount_args(sim["mount"])]) == 0
    rows = _summary(out)
    assert all(r["status"] in ("ok", "skipped") for r in rows.values())
    assert sum(r["status"] == "skipped" for r in rows.values()) >= 1
    for b in sim["bags"]:
        assert (out / f"{b.stem}.mcap").read_bytes() == (serial_scans /
                                                          f"{b.stem}.mcap").read_bytes()
    capsys.readouterr()


def test_scheduler_without_workers_is_a_one_line_error(sim, tmp_path, capsys):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1",
                      scheduler_port=0,
                      dashboard_address=":0") as empty:
        rc = main(["batch", "scan", str(sim["bags"][0]), "--out-dir", str(tmp_path / "o"),
                   "--scheduler", empty.scheduler_address, "--connect-timeout", "1",
                   *_mount_args(sim["mount"])])
    err = capsys.readouterr().err
    assert rc == 2 and "has no worker" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_cliff_on_one_frame_equals_the_single_command(sim, tmp_path, capsys):
    run = sim["root"] / "runs" / "run0"
    frame = sorted((run / "depth").glob("*.png"))[2]
    cam = run / "camera_info.yaml"
    ref = tmp_path / "ref.json"
    assert main(["cliff", str(frame), "--camera-info", str(cam), "-o", str(ref),
                 *_mount_args(sim["mount"])]) == 0
    out = tmp_path / "out"
    assert main(["batch", "cliff", str(frame), "--camera-info", str(cam), "--out-dir",
                 str(out), "--workers", "0", "--quiet", *_mount_args(sim["mount"])]) == 0
    assert (out / f"{frame.stem}.cliff.json").read_bytes() == ref.read_bytes()
    r = _summary(out)[frame.stem]
    assert int(r["frames"]) == 1
    assert int(r["cliff_points"]) == json.loads(ref.read_text())["count"]
    capsys.readouterr()


def test_interrupt_stops_the_workers_before_the_attempt_folder_is_removed(tmp_path):
    """A task still running on a worker when the driver is interrupted writes into the attempt
    folder until the worker is stopped; the clean-up must come after that (a CI run once kept a
    re-created ``.depthnav-batch-tmp`` after Ctrl-C)."""
    from depthnav.batch.engine import run_batch
    from depthnav.batch.inputs import BatchItem
    from depthnav.batch.tasks import ScanOptions

    bag = tmp_path / "in.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n")
    out = tmp_path / "out"
    calls = []

    class InterruptedEngine:
        description = "fake"

        def map_unordered(self, fn, calls_, label=""):
            calls.append("map")
            raise KeyboardInterrupt
            yield  # a generator, like the real engine

        def close(self):  # the running task's last write, just before its worker stops
            calls.append("close")
            (out / TMP_DIR / "in.123.abcd").mkdir(parents=True, exist_ok=True)
            (out / TMP_DIR / "in.123.abcd" / "in.mcap.part").write_bytes(b"half")

    with pytest.raises(KeyboardInterrupt):
        run_batch("scan", [BatchItem(bag, "in")], out, ScanOptions(scan_config=None),
                  options_key="k", engine=InterruptedEngine(), progress=False)
    assert calls == ["map", "close"]
    assert not (out / TMP_DIR).exists()
