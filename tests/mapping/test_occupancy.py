"""Occupancy updates against hand-worked cells, REP 117 range handling, kernel parity."""

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError, InputError
from depthnav.mapping._kernels import _trace, trace_cells_ref
from depthnav.mapping.occupancy import (
    OccupancyConfig,
    OccupancyMapper,
    ScanSource,
    logodds,
    map_from_poses,
)

CFG = OccupancyConfig(resolution=1.0, max_laser_range=10.0, hit_probability=0.7,
                      miss_probability=0.4, clamp_min_probability=0.12,
                      clamp_max_probability=0.97)
L_HIT, L_MISS = math.log(0.7 / 0.3), math.log(0.4 / 0.6)


def _one_beam(r, pose=(0.5, 0.5, 0.0), angle=0.0, cfg=CFG, shape=(3, 6), rmax=8.0):
    m = OccupancyMapper(cfg, (0.0, 0.0), shape)
    m.integrate(ScanSource(np.array([pose]), np.array([[r]], np.float32), np.array([angle]),
                           0.1, rmax))
    return m


def test_a_beam_misses_the_cells_it_passes_and_hits_its_end_cell():
    m = _one_beam(3.0)  # from the centre of cell (0, 0) to x = 3.5: cells 0..3 of row 0
    expected = np.zeros((3, 6), np.float32)
    expected[0, 0:3] = L_MISS
    expected[0, 3] = L_HIT
    np.testing.assert_allclose(m.logodds, expected, atol=1e-6)
    g = m.to_grid()
    # p(hit) = 0.7 >= 0.65 occupied; p(miss) = 0.4 is neither free (<= 0.25) nor occupied
    assert g.data[0, 3] == 100 and list(g.data[0, :3]) == [-1, -1, -1]
    assert (g.data[1:] == -1).all() and g.data[0, 4] == -1


def test_plus_inf_clears_to_max_laser_range_without_a_hit():
    cfg = OccupancyConfig(resolution=1.0, max_laser_range=2.0)
    m = _one_beam(np.inf, cfg=cfg)  # 0.5 -> 2.5: cells 0, 1, 2 all free, none hit
    np.testing.assert_allclose(m.logodds[0, :4], [L_MISS, L_MISS, L_MISS, 0.0], atol=1e-6)
    assert m.touched[0, :3].all() and not m.touched[0, 3:].any()


def test_reading_at_range_max_and_beyond_max_laser_range_do_not_hit():
    m = _one_beam(8.0, rmax=8.0)  # == range_max: "no return", cut at max_laser_range 10
    assert (m.logodds[0] <= 0).all() and m.touched[0].all()  # the whole row (x < 6) cleared
    cfg = OccupancyConfig(resolution=1.0, max_laser_range=2.0)
    m2 = _one_beam(4.0, cfg=cfg)  # finite beyond max_laser_range: cut at 2.5, no hit
    np.testing.assert_allclose(m2.logodds[0, :4], [L_MISS, L_MISS, L_MISS, 0.0], atol=1e-6)


@pytest.mark.parametrize("r", [np.nan, -np.inf, 0.05])
def test_nan_minus_inf_and_below_range_min_are_ignored(r):
    m = _one_beam(r)
    assert not m.touched.any() and (m.logodds == 0).all()


def test_repeated_hits_clamp_at_the_clamping_probability():
    m = OccupancyMapper(CFG, (0.0, 0.0), (3, 6))
    src = ScanSource(np.tile([0.5, 0.5, 0.0], (20, 1)), np.full((20, 1), 3.0, np.float32),
                     np.array([0.0]), 0.1, 8.0)
    m.integrate(src)
    assert m.logodds[0, 3] == pytest.approx(logodds(0.97), abs=1e-6)
    assert m.logodds[0, 0] == pytest.approx(logodds(0.12), abs=1e-6)
    g = m.to_grid()
    assert g.data[0, 3] == 100 and list(g.data[0, :3]) == [0, 0, 0]


def test_a_beam_at_90_degrees_walks_up_the_column():
    m = _one_beam(2.0, pose=(1.5, 0.5, math.pi / 2))
    assert m.touched[:, 1].all() and m.touched.sum() == 3
    assert m.logodds[2, 1] == pytest.approx(L_HIT, abs=1e-6)


def test_cell_walk_matches_dense_sampling_on_random_segments():
    rng = np.random.default_rng(3)
    for _ in range(200):
        x0, y0, x1, y1 = rng.uniform(0.01, 19.99, 4)
        lo = np.zeros((20, 20), np.float32)
        touched = np.zeros((20, 20), bool)
        _trace(lo, touched, x0, y0, x1, y1, True, 1.0, -1.0, -10.0, 10.0)
        ref = trace_cells_ref(x0, y0, x1, y1)
        got = {(ix, iy) for iy, ix in zip(*np.nonzero(touched), strict=True)}
        assert got == set(ref), (x0, y0, x1, y1)
        ex, ey = ref[-1]
        assert lo[ey, ex] == 1.0  # the end cell is the hit


def test_two_sources_share_one_grid_covering_both():
    a = ScanSource(np.array([[0.0, 0.0, 0.0]]), np.array([[2.0]], np.float32), np.array([0.0]),
                   0.1, 8.0)
    b = ScanSource(np.array([[0.0, 0.0, math.pi]]), np.array([[3.0]], np.float32),
                   np.array([0.0]), 0.1, 8.0)
    g = map_from_poses(OccupancyConfig(resolution=0.5, max_laser_range=10.0), [a, b])
    occ_x, _ = g.cell_to_world(*np.nonzero(g.data.T == 100))
    np.testing.assert_allclose(sorted(occ_x), [-2.75, 2.25])


def test_config_and_input_errors_name_the_field():
    with pytest.raises(ConfigError, match="hit_probability"):
        OccupancyConfig(hit_probability=0.4)
    with pytest.raises(ConfigError, match="resolution"):
        OccupancyConfig(resolution=0.0)
    with pytest.raises(InputError, match="ranges must be"):
        ScanSource(np.zeros((2, 3)), np.zeros((2, 4), np.float32), np.zeros(3), 0.1, 5.0)


def test_a_nan_beam_with_a_free_range_clears_up_to_it_only():
    # a converted depth scan's bin that saw only the floor to 2 m: NaN with free range 2.0
    def beams(r, free, cfg=CFG):
        m = OccupancyMapper(cfg, (0.0, 0.0), (3, 6))
        m.integrate(ScanSource(np.array([[0.5, 0.5, 0.0]]), np.array([[r]], np.float32),
                               np.array([0.0]), 0.1, 8.0,
                               free_ranges=np.array([[free]], np.float32)))
        return m

    m = beams(np.nan, 2.0)  # 0.5 -> 2.4 (margin 0.1): cells 0, 1, 2 missed, no hit
    np.testing.assert_allclose(m.logodds[0], [L_MISS, L_MISS, L_MISS, 0, 0, 0], atol=1e-6)
    assert m.touched[0, :3].all() and not m.touched[0, 3:].any()
    # the margin: free 2.0 less 0.6 ends at 1.9, in cell 1; cell 2 (the floor point's) kept
    mm = beams(np.nan, 2.0, OccupancyConfig(resolution=1.0, free_range_margin_m=0.6))
    np.testing.assert_allclose(mm.logodds[0], [L_MISS, L_MISS, 0, 0, 0, 0], atol=1e-6)
    # a free range beyond max_laser_range is cut there; 0 / NaN clear nothing
    far = OccupancyConfig(resolution=1.0, max_laser_range=1.0)
    mf = OccupancyMapper(far, (0.0, 0.0), (3, 6))
    mf.integrate(ScanSource(np.array([[0.5, 0.5, 0.0]]), np.array([[np.nan]], np.float32),
                            np.array([0.0]), 0.1, 8.0, free_ranges=np.array([[5.0]], np.float32)))
    np.testing.assert_allclose(mf.logodds[0, :3], [L_MISS, L_MISS, 0.0], atol=1e-6)
    for free in (0.0, np.nan):
        assert not beams(np.nan, free).touched.any()
    # a finite or +inf beam ignores its free range
    np.testing.assert_allclose(beams(3.0, 1.0).logodds[0, :4], [L_MISS] * 3 + [L_HIT], atol=1e-6)
    with pytest.raises(InputError, match="free_ranges"):
        ScanSource(np.zeros((2, 3)), np.zeros((2, 4), np.float32), np.zeros(4), 0.1, 5.0,
                   free_ranges=np.zeros((2, 3), np.float32))
