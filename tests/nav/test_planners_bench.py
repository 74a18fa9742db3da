"""`depthnav bench planners` on a tiny map (one quick run; timings are never asserted)."""

from __future__ import annotations

import argparse

import numpy as np

from depthnav.bench import planning
from depthnav.io.map_server import save_map
from depthnav.nav.maps import OccupancyGrid


def test_bench_planners_runs_on_a_small_map(tmp_path, capsys):
    occ = np.zeros((80, 90), bool)
    occ[20:60, 40:45] = True
    save_map(OccupancyGrid.from_occupied_mask(occ, 0.05), tmp_path / "m.yaml")
    p = argparse.ArgumentParser()
    planning.add_arguments(p)
    args = p.parse_args(["--map", str(tmp_path / "m.yaml"), "--repeats", "1",
                         "--no-alternatives", "--output", str(tmp_path / "t.md")])
    assert planning.run(args) == 0
    out = capsys.readouterr().out
    for case in ("inflate whole grid", "Dijkstra full potential", "A* far corners",
                 "local costmap update", "footprint costs"):
        assert case in out
    md = (tmp_path / "t.md").read_text().splitlines()
    assert md[2] == "| case | median ms | p10 ms | note |"
    assert len(md) == 4 + 11  # (--no-alternatives: no pyastar2d, no busy rows)


def test_ratio_note_is_ours_over_theirs():
    note = planning._ratio(np.array([30.0, 31.0, 29.0]), np.array([60.0, 58.0, 62.0]), "x 8")
    assert note == "; time ratio 0.50 vs x 8 (2.0x its speed)"
