"""The detection experiment behind ``depthnav demo`` and the simulator benchmark."""

from __future__ import annotations

import numpy as np
import pytest

from depthnav.cli.main import main
from depthnav.sim.demo import part_group, run_demo


@pytest.fixture(scope="module", params=[False, True], ids=["exact", "noisy"])
def result(request):
    return run_demo(noise=request.param, seed=0)


def test_table_top_seen_by_depth_not_laser_and_legs_by_laser(result):
    table = result.sighting("table")
    groups = {g: (la, de) for g, la, de in table.groups()}
    assert groups["top"] == (False, True)  # depth scan yes, laser no
    assert groups["legs"][0] is True  # laser yes
    chair = {g: (la, de) for g, la, de in result.sighting("chair").groups()}
    assert chair["legs"][0] is True and chair["seat"] == (False, True)
    desk = {g: (la, de) for g, la, de in result.sighting("desk").groups()}
    assert desk["top"] == (False, True)
    text = "\n".join(result.summary_lines())
    assert "table top: depth scan yes, laser no" in text
    assert "chair legs: laser yes" in text


def test_depth_scan_nearest_ranges_match_the_true_outline(result):
    for name in ("table", "box", "chair"):
        o = result.sighting(name)
        assert abs(o.depth_nearest_m - o.true_nearest_m) < 0.03, name
    # the laser sees the table's legs, 3 cm behind the edge of its top
    t = result.sighting("table")
    assert t.laser_nearest_m - t.true_nearest_m == pytest.approx(0.03 + 0.005, abs=0.03)


def test_floor_removal_and_projection_comparison(result):
    n = len(result.scans["no_floor_removal"])
    assert result.floor_false_bins > 0.9 * n
    assert result.floor_false_bins_exact == 0
    assert abs(result.bearing_exact_deg - result.bearing_true_deg) < 0.3
    # column projection narrows in: the box (lower image, ~23 deg off-centre) lands ~6 deg low
    assert result.bearing_true_deg == pytest.approx(23.2, abs=0.5)
    err = result.bearing_column_deg - result.bearing_true_deg
    assert -8.0 < err < -4.5
    # every finite bin is attributed to the pixel (and so the scene part) that set it
    from depthnav.sim.demo import bin_pixels

    sc = result.scans["exact"]
    pix = bin_pixels(result.converters["exact"], result.depth, sc)
    fin = np.isfinite(sc.ranges)
    assert (pix[fin, 0] >= 0).mean() > 0.99 and np.all(pix[~fin] == -1)


def test_part_groups():
    assert part_group("chair/leg_fl") == "legs"
    assert part_group("shelf/board2") == "boards"
    assert part_group("table/top") == "top"
    assert part_group("desk/panel_left") == "panels"


def test_demo_cli_writes_the_pictures(tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="the demo's pictures need matplotlib")
    assert main(["demo", "-o", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "table top: depth scan yes, laser no" in out
    names = {p.name for p in (tmp_path / "d").iterdir()}
    assert {"demo.png", "topdown.png", "projection.png", "debug.png", "depth_view.png",
            "depth.png", "laser_scan.json", "depth_scan.json", "summary.txt"} <= names
    from PIL import Image

    w, h = Image.open(tmp_path / "d" / "demo.png").size
    assert w > 1200 and h > 400


def test_demo_cli_no_plots(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path / "d"), "--no-plots", "--no-noise"]) == 0
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == [
        "depth.png", "depth_scan.json", "laser_scan.json", "summary.txt"]
    import re

    m = re.search(r"floor becomes obstacles in (\d+) of (\d+) bins", capsys.readouterr().out)
    assert m and int(m.group(1)) > 0.9 * int(m.group(2))


def test_bench_sim_runs_small(capsys):
    from depthnav.bench.sim import measure

    res = measure("table_room", n=3)
    assert res["primitives"] == 32
    for k in ("depth frame, no noise", "depth frame, Kinect noise", "laser scan (667 beams)"):
        med, p10 = res[k]
        assert 0 < p10 <= med
