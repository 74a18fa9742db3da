"""The bad-input suite (issue 10): hostile inputs, impossible options, unwritable outputs.

Every case must end with exit code 2 and one ``depthnav: error:`` line on stderr, no
traceback, no hang (each case runs under a timeout), nothing written and every input byte
unchanged. Cases are table-driven; a fixture lays out the good files each case starts from.
"""

from __future__ import annotations

import hashlib
import os
import struct
import subprocess
import sys
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest

from depthnav.cli.main import main
from depthnav.geometry.camera import CameraModel
from depthnav.io.camera_info import save_camera_info_yaml
from depthnav.io.depth_image import write_depth_png

CAM = CameraModel(64, 48, 57.0, 57.0, 31.5, 23.5)


def _png_header(width, height):
    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, 0,
                                                             0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b""))


ALIAS_BOMB = "\n".join(
    ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    + [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 10)]) + "\n"


@pytest.fixture
def files(tmp_path):
    d = tmp_path
    save_camera_info_yaml(CAM, d / "cam.yaml")
    write_depth_png(d / "f.png", np.full((48, 64), 1500, np.uint16))
    (d / "garbage.yaml").write_bytes(b"\x00\xff\xfe\x89 binary \x01\x02" * 20)
    (d / "bomb.yaml").write_text(ALIAS_BOMB)
    (d / "empty.npy").write_bytes(b"")
    (d / "trunc.npy").write_bytes(b"\x93NUMPY\x01\x00")
    (d / "bomb.png").write_bytes(_png_header(100_000, 100_000))
    (d / "bad.pgm").write_bytes(b"P5\n64 abc\n255\n")
    write_depth_png(d / "small.png", np.full((24, 32), 1500, np.uint16))
    os.mkfifo(d / "fifo.png")
    os.mkfifo(d / "fifo.yaml")
    (d / "taken.json").write_text("{}")
    (d / "scene_garbage.yaml").write_bytes(b"\xff\xfe\x00\x01" * 50)
    (d / "scene_bomb.yaml").write_text(ALIAS_BOMB)
    (d / "map_garbage.yaml").write_bytes(b"\x89PNG garbage \xff" * 10)
    (d / "out").mkdir()
    (d / "side").mkdir()  # side outputs already there: trip.png beside trip.mcap, m.pgm ...
    for name in ("trip.png", "trip.report.yaml", "rep.report.yaml", "m.pgm", "plot.png"):
        (d / "side" / name).write_text("keep me\n")
    (d / "way.yaml").write_text("waypoints: [[1.0, 0.0]]\nspeed: 0.3\n")
    (d / "taken.mcap").write_bytes(b"an existing bag")
    return d


SCAN = ["scan", "{d}/f.png", "--camera-info", "{d}/cam.yaml", "--height", "1", "--tilt", "30"]
OUT = ["-o", "{d}/out/s.json"]

CASES = {
    # class 5: inputs that crashed or hung
    "camera info of binary garbage": (["scan", "{d}/f.png", "--camera-info", "{d}/garbage.yaml",
                                       "--height", "1", "--tilt", "30", *OUT], "not a text file"),
    "camera info alias bomb": (["scan", "{d}/f.png", "--camera-info", "{d}/bomb.yaml",
                                "--height", "1", "--tilt", "30", *OUT], "alias bomb"),
    "camera info is a FIFO": (["scan", "{d}/f.png", "--camera-info", "{d}/fifo.yaml",
                               "--height", "1", "--tilt", "30", *OUT], "FIFO"),
    "frame is a FIFO": ([*SCAN[:1], "{d}/fifo.png", *SCAN[2:], *OUT], "FIFO"),
    "zero-byte .npy": ([*SCAN[:1], "{d}/empty.npy", *SCAN[2:], *OUT], ".npy"),
    "truncated .npy": ([*SCAN[:1], "{d}/trunc.npy", *SCAN[2:], *OUT], ".npy"),
    "PNG header claiming 10^10 pixels": ([*SCAN[:1], "{d}/bomb.png", *SCAN[2:], *OUT],
                                         "bomb|larger than|camera is"),
    "malformed PGM header": ([*SCAN[:1], "{d}/bad.pgm", *SCAN[2:], *OUT], "cannot read image"),
    "frame size differs from camera info": ([*SCAN[:1], "{d}/small.png", *SCAN[2:], *OUT],
                                            "image size"),
    "angle increment far too fine": ([*SCAN, "--angle-increment", "1e-7", *OUT], "bins"),
    "tilt beyond 90 deg": ([*SCAN[:-1], "95", *OUT], "tilt"),
    "negative height": ([*SCAN[:5], "-1", *SCAN[6:], *OUT], "height"),
    "mount --fov-v 0": (["mount", "--height", "1", "--tilt", "30", "--fov-v", "0"], "fov"),
    "cliff block size beyond the image": (["cliff", "{d}/f.png", "--camera-info", "{d}/cam.yaml",
                                           "--height", "1", "--tilt", "30", "--block-size",
                                           "100000", "-o", "{d}/out/c.json"], "block_size"),
    "calibrate a FIFO": (["calibrate", "{d}/fifo.png", "--camera-info", "{d}/cam.yaml"],
                         "FIFO"),
    "info on binary garbage": (["info", "{d}/garbage.yaml"], "binary|not something"),
    "scene of binary garbage": (["sim", "render", "--scene", "{d}/scene_garbage.yaml",
                                 "--robot", "remedi", "--pose", "0", "0", "0", "-o",
                                 "{d}/out/r"], "not a text file"),
    "scene alias bomb": (["sim", "render", "--scene", "{d}/scene_bomb.yaml", "--robot",
                          "remedi", "--pose", "0", "0", "0", "-o", "{d}/out/r"], "alias bomb"),
    # class B / 8: outputs
    "output exists without --force": ([*SCAN, "-o", "{d}/taken.json"], "--force"),
    "debug image would replace the input frame": ([*SCAN, "-o", "{d}/out/s.json",
                                                   "--debug-image", "{d}/f.png", "--force"],
                                                  "also an input"),
    "output folder missing": ([*SCAN, "-o", "{d}/nowhere/s.json"], "does not exist"),
    "output in an unwritable folder": ([*SCAN, "-o", "/proc/depthnav-test.json"],
                                       "cannot write|permission|not permitted|No such"),
    # class 8: every output of every command checked before the work starts
    "navigate bag beside an existing picture": (["navigate", "--goal", "4", "0.3", "-o",
                                                 "{d}/side/trip.mcap"], "trip.png exists"),
    "navigate bag beside an existing report": (["navigate", "--goal", "4", "0.3", "-o",
                                                "{d}/side/rep.mcap"], "rep.report.yaml exists"),
    "navigate goal outside the map": (["navigate", "--goal", "40", "0.3", "-o", "{d}/out/t"],
                                      "outside the map"),
    "navigate start outside the map": (["navigate", "--goal", "4", "0.3", "--start", "-9",
                                        "0", "0", "-o", "{d}/out/t"], "outside the map"),
    "navigate bag into a missing folder": (["navigate", "--goal", "4", "0.3", "-o",
                                            "{d}/nowhere/t.mcap"], "does not exist"),
    "navigate onto an existing file": (["navigate", "--goal", "4", "0.3", "-o",
                                        "{d}/taken.json"], "exists"),
    "navigate onto its own nav config": (["navigate", "--goal", "4", "0.3", "--nav-config",
                                          "{d}/way.yaml", "-o", "{d}/way.yaml", "--force"],
                                         "also an input"),
    "sim drive onto an existing bag": (["sim", "drive", "--path", "{d}/way.yaml", "-o",
                                        "{d}/taken.mcap"], "exists"),
    "sim drive onto its waypoints": (["sim", "drive", "--path", "{d}/way.yaml", "-o",
                                      "{d}/way.yaml", "--force"], "also an input"),
    "sim drive bag into a missing folder": (["sim", "drive", "--path", "{d}/way.yaml", "-o",
                                             "{d}/nowhere/r.mcap"], "does not exist"),
    "sim render onto an existing file": (["sim", "render", "--pose", "0", "0", "0", "-o",
                                          "{d}/taken.json"], "exists"),
    "calibrate result onto its input frame": (["calibrate", "{d}/f.png", "--camera-info",
                                               "{d}/cam.yaml", "--out", "{d}/f.png",
                                               "--force"], "also an input"),
    "calibrate plot over an existing file": (["calibrate", "{d}/f.png", "--camera-info",
                                              "{d}/cam.yaml", "--out", "{d}/out/m.yaml",
                                              "--plot", "{d}/side/plot.png"], "exists"),
    "map beside an existing PGM": (["map", "{d}/taken.mcap", "-o", "{d}/side/m.yaml"],
                                   "m.pgm exists"),
    "map trajectory onto the input bag": (["map", "{d}/taken.mcap", "-o", "{d}/out/m.yaml",
                                           "--trajectory", "{d}/taken.mcap", "--force"],
                                          "also an input"),
    "localize onto the input bag": (["localize", "{d}/taken.mcap", "--filter", "odom", "-o",
                                     "{d}/taken.mcap", "--force"], "also an input"),
    "evaluate plot over an existing file": (["evaluate", "{d}/taken.json", "--reference",
                                             "{d}/taken.json", "--plot", "{d}/side/plot.png"],
                                            "exists"),
    "evaluate plot onto the reference": (["evaluate", "{d}/taken.json", "--reference",
                                          "{d}/way.yaml", "--plot", "{d}/way.yaml", "--force"],
                                         "also an input"),
}


def _snapshot(d: Path) -> dict[str, str]:
    out = {}
    for p in sorted(d.rglob("*")):
        if p.is_fifo():
            out[str(p)] = "fifo"
        elif p.is_file():
            out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[str(p)] = "dir"
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_exit_2_nothing_written(files, capsys, name):
    argv_t, says = CASES[name]
    argv = [a.format(d=files) for a in argv_t]
    before = _snapshot(files)
    result = {}

    def run():
        try:
            result["rc"] = main(argv)
        except SystemExit as e:  # argparse
            result["rc"] = e.code
        except BaseException as e:  # a traceback the user would see
            result["exc"] = e

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout=120)
    assert not t.is_alive(), f"{name}: depthnav hung"
    assert "exc" not in result, f"{name}: uncaught {result.get('exc')!r}"
    err = capsys.readouterr().err
    assert result["rc"] == 2, f"{name}: exit {result['rc']}, stderr {err!r}"
    lines = [ln for ln in err.splitlines() if ln.startswith("depthnav: error:")]
    assert len(lines) == 1, err
    import re

    assert re.search(says, lines[0]), lines[0]
    assert "Traceback" not in err
    assert _snapshot(files) == before, f"{name}: something was written or changed"


def test_file_size_limit_is_one_line_not_a_signal(tmp_path):
    """`ulimit -f` exceeded while writing: one line, exit 2, no temporary file left."""
    import resource

    save_camera_info_yaml(CAM, tmp_path / "cam.yaml")
    write_depth_png(tmp_path / "f.png", np.full((48, 64), 1500, np.uint16))
    out = tmp_path / "out"
    out.mkdir()

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (200, 200))

    p = subprocess.run([sys.executable, "-m", "depthnav.cli.main", "scan", str(tmp_path / "f.png"),
                        "--camera-info", str(tmp_path / "cam.yaml"), "--height", "1", "--tilt",
                        "30", "-o", str(out / "s.json")], capture_output=True, text=True,
                       timeout=120, preexec_fn=limit)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and "File too large" in p.stderr
    assert list(out.iterdir()) == []
