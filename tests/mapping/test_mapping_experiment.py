"""The mapping experiment: the agreement metric on hand-made grids, and a short drive."""

from __future__ import annotations

import numpy as np
import pytest

from depthnav.apps.mapping_experiment import (
    align_poses,
    building_grid,
    map_agreement,
    run_mapping_experiment,
)
from depthnav.core.errors import ConfigError, InputError
from depthnav.core.grid import OccupancyGrid


def _grid(cells: list[tuple[int, int]], origin=(0.0, 0.0), shape=(6, 6), res=0.1,
          unknown: list[tuple[int, int]] = ()) -> OccupancyGrid:
    d = np.zeros(shape, np.int8)
    for ix, iy in unknown:
        d[iy, ix] = -1
    for ix, iy in cells:
        d[iy, ix] = 100
    return OccupancyGrid(d, res, (origin[0], origin[1], 0.0))


TRUTH = _grid([(1, 2), (2, 2), (3, 2), (4, 2)])  # a wall along row 2, cells 1..4


def test_agreement_shift_by_one_cell_and_a_stray_cell() -> None:
    # the wall one row up (within one cell of every true cell) plus a stray cell far away
    est = _grid([(1, 3), (2, 3), (3, 3), (4, 3), (5, 0)])
    recall, precision = map_agreement(TRUTH, est)
    assert recall == 1.0
    assert precision == pytest.approx(4 / 5)


def test_agreement_two_cells_off_matches_nothing() -> None:
    est = _grid([(1, 4), (2, 4)])
    assert map_agreement(TRUTH, est) == (0.0, 0.0)
    # with a tolerance of two cells, every estimated cell is near the truth and the true
    # cells 1..4 lie within two cells of cell 1 or 2
    assert map_agreement(TRUTH, est, tolerance_cells=2) == (1.0, 1.0)


def test_agreement_across_different_origins_and_unknown_cells() -> None:
    # estimate grid shifted by (-0.2, +0.1) m: its cell (ix, iy) is the true cell (ix-2, iy+1)
    est = _grid([(3, 1), (4, 1)], origin=(-0.2, 0.1), unknown=[(5, 1), (0, 0)])
    # true cells 1 and 2 are estimated; true cell 3 is one cell from 2, cell 4 is two away
    recall, precision = map_agreement(TRUTH, est)
    assert recall == pytest.approx(3 / 4)
    assert precision == 1.0
    assert map_agreement(TRUTH, est, tolerance_cells=0) == (pytest.approx(0.5), 1.0)
    # only the true cells in truth_cells count
    only4 = np.zeros((6, 6), bool)
    only4[2, 4] = True
    assert map_agreement(TRUTH, est, truth_cells=only4)[0] == 0.0


def test_agreement_rejects_mismatched_grids() -> None:
    with pytest.raises(InputError, match="resolution"):
        map_agreement(TRUTH, _grid([(1, 1)], res=0.05))
    rot = OccupancyGrid(np.zeros((6, 6), np.int8), 0.1, (0.0, 0.0, 0.3))
    with pytest.raises(InputError, match="unrotated"):
        map_agreement(TRUTH, rot)


def test_align_poses_undoes_a_rigid_motion() -> None:
    rng = np.random.default_rng(3)
    truth = np.column_stack([rng.uniform(-5, 5, (20, 2)), rng.uniform(-3, 3, 20)])
    a, t = 0.4, np.array([1.5, -2.0])
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    moved = np.column_stack([truth[:, :2] @ r.T + t, truth[:, 2] + a])
    back = align_poses(moved, truth)
    np.testing.assert_allclose(back[:, :2], truth[:, :2], atol=1e-9)
    np.testing.assert_allclose(np.cos(back[:, 2] - truth[:, 2]), 1.0, atol=1e-12)


def test_building_has_walls_and_validates_size() -> None:
    g = building_grid(10.0, 8.0)
    occ = np.asarray(g.data) >= 65
    assert occ.shape == (160, 200)
    assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
    assert not occ[20, 100]  # the bottom corridor's centre line (y = 1 m) is free
    with pytest.raises(ConfigError, match="building"):
        building_grid(5.0, 8.0)


def test_short_drive_maps_the_building() -> None:
    run = run_mapping_experiment(0, ways=["laser@truth", "odometry", "laser+loop"],
                                 laps=1.1, width_m=10.0, height_m=8.0)
    assert run.distance_m > 28.0
    truth = run.ways["laser@truth"]
    # the noisy laser at the true poses: the metric's ceiling is near 100 %
    assert truth.recall > 0.95 and truth.precision > 0.95
    slam = run.ways["laser+loop"]
    assert slam.loop_closures >= 1
    assert slam.recall > 0.85 and slam.precision > 0.85
    assert slam.ape_rmse_m < 0.1
    odo = run.ways["odometry"]
    assert odo.ape_rmse_m > 0.0 and odo.recall < truth.recall


def test_cli_accepts_mapping_and_refuses_bad_seeds(capsys, tmp_path) -> None:
    from depthnav.cli.main import main

    assert main(["experiment", "mapping", "--seeds", "0"]) == 2
    assert "--seeds" in capsys.readouterr().err
    out = tmp_path / "m.png"
    out.write_bytes(b"keep")
    # an existing --plot is refused before any drive, and left alone
    assert main(["experiment", "mapping", "--seeds", "1", "--plot", str(out)]) == 2
    assert out.read_bytes() == b"keep"
