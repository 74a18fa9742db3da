"""Costmaps: cost values, inflation profile, layers, ray-trace clearing, rolling window,
footprints and footprint costs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from depthnav.core.errors import ConfigError, InputError
from depthnav.core.laserscan import LaserScan
from depthnav.nav.costmap import (
    COLLISION,
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    OFF_MAP,
    CliffLayer,
    CliffLayerConfig,
    Costmap2D,
    CostmapConfig,
    FootprintCostChecker,
    InflationLayer,
    InflationLayerConfig,
    LayeredCostmap,
    ObservationSource,
    ObstacleLayer,
    ObstacleLayerConfig,
    StaticLayer,
    StaticLayerConfig,
    _kernels,
    inflate,
    inflation_cost,
    make_costmap,
)
from depthnav.nav.costmap._reference import bresenham_cells, inflation_reference
from depthnav.nav.costmap.costmap2d import update_with_max
from depthnav.nav.footprint import Footprint, parse_footprint
from depthnav.nav.maps import OccupancyGrid

SQUARE = ((0.28, 0.28), (0.28, -0.28), (-0.28, -0.28), (-0.28, 0.28))


def _scan(ranges, angle_min=-math.pi / 2, inc=None, range_min=0.1, range_max=5.0):
    r = np.asarray(ranges, np.float32)
    inc = inc if inc is not None else (math.pi / max(len(r) - 1, 1))
    return LaserScan(angle_min, angle_min + inc * (len(r) - 1), inc, range_min, range_max, r)


# ---------------------------------------------------------------------------- inflation
def test_cost_values_are_costmap_2d_s():
    assert (FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION) == (
        0, 253, 254, 255)


def test_inflation_profile_matches_the_formula_around_one_obstacle():
    res, r_infl, r_ins, k = 0.05, 0.8, 0.28, 3.0
    cm = Costmap2D(81, 81, res)
    cm.data[40, 40] = LETHAL_OBSTACLE
    inflate(cm, r_infl, r_ins, k)
    jj, ii = np.mgrid[0:81, 0:81]
    d = np.hypot(ii - 40, jj - 40) * res
    expect = np.floor(252 * np.exp(-k * (d - r_ins)))
    expect[d <= r_ins] = 253
    expect[d == 0] = 254
    expect[d / res > math.ceil(r_infl / res)] = 0
    np.testing.assert_array_equal(cm.data, expect.astype(np.uint8))
    # spot values by hand: 0.5 m away -> floor(252 exp(-3 * 0.22)) = 130
    assert cm.data[40, 50] == math.floor(252 * math.exp(-3 * 0.22)) == 130
    assert cm.data[40, 45] == 253 and cm.data[40, 46] < 253  # 0.25 m inside, 0.30 outside


def test_inflation_cost_function_closed_form():
    c = inflation_cost(np.array([0.0, 0.1, 0.28, 0.3, 1.0]), 0.28, 10.0)
    assert c.tolist() == [254, 253, 253, math.floor(252 * math.exp(-0.2)),
                          math.floor(252 * math.exp(-7.2))]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_inflation_matches_an_exact_distance_transform(seed):
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((90, 70)) < 0.03, 254, 0).astype(np.uint8)
    data[rng.random(data.shape) < 0.05] = 255
    data[rng.random(data.shape) < 0.05] = 40
    cm = Costmap2D.from_array(data, 0.05)
    inflate(cm, 0.55, 0.2, 4.0)
    np.testing.assert_array_equal(cm.data, inflation_reference(data, 0.05, 0.55, 0.2, 4.0))


def test_inflation_of_a_window_sees_obstacles_outside_it_and_parallel_kernel_agrees():
    rng = np.random.default_rng(5)
    data = np.where(rng.random((300, 280)) < 0.01, 254, 0).astype(np.uint8)
    full = Costmap2D.from_array(data, 0.05)
    inflate(full, 0.5, 0.1, 3.0)
    win = Costmap2D.from_array(data, 0.05)
    inflate(win, 0.5, 0.1, 3.0, window=(100, 120, 180, 200))
    np.testing.assert_array_equal(win.data[120:200, 100:180], full.data[120:200, 100:180])
    np.testing.assert_array_equal(win.data[:120], data[:120])  # outside untouched
    par = data.copy()
    from depthnav.nav.costmap.inflation_layer import _Kernel

    k = _Kernel(0.05, 0.5, 0.1, 3.0)
    _kernels.inflate_window_parallel(par, 0, 0, 280, 300, k.radius_cells, k.lut, False)
    np.testing.assert_array_equal(par, full.data)


def test_unknown_cells_only_take_inscribed_costs_unless_inflate_unknown():
    data = np.full((21, 21), NO_INFORMATION, np.uint8)
    data[10, 10] = LETHAL_OBSTACLE
    a = Costmap2D.from_array(data, 0.1)
    inflate(a, 0.5, 0.2, 1.0)
    assert a.data[10, 12] == 253 and a.data[10, 14] == 255
    b = Costmap2D.from_array(data, 0.1)
    inflate(b, 0.5, 0.2, 1.0, inflate_unknown=True)
    assert b.data[10, 14] == math.floor(252 * math.exp(-0.2))


def test_inflation_kernel_is_cached_until_a_parameter_changes():
    lay = InflationLayer(InflationLayerConfig(0.5, 3.0), inscribed_radius_m=0.2)
    cm = Costmap2D(40, 40, 0.05)
    cm.data[20, 20] = LETHAL_OBSTACLE
    for _ in range(3):
        lay.update_costs(cm, (0, 0, 40, 40))
    assert lay.kernel_builds == 1
    lay.set_inscribed_radius(0.25)
    lay.update_costs(cm, (0, 0, 40, 40))
    assert lay.kernel_builds == 2
    assert lay.lut[0] == 254 and lay.lut[25] == 253  # 5 cells = 0.25 m


def test_bad_inflation_parameters():
    with pytest.raises(ConfigError, match="inflation_radius_m must be >= 0"):
        InflationLayerConfig(inflation_radius_m=-0.1)
    with pytest.raises(ConfigError, match="cost_scaling_factor"):
        InflationLayerConfig(cost_scaling_factor=float("nan"))


# ---------------------------------------------------------------------------- footprint
def test_square_footprint_radii_and_padding():
    fp = Footprint(SQUARE)
    assert fp.inscribed_radius_m == pytest.approx(0.28)
    assert fp.circumscribed_radius_m == pytest.approx(0.28 * math.sqrt(2))
    padded = Footprint(SQUARE, footprint_padding_m=0.02)
    assert padded.inscribed_radius_m == pytest.approx(0.30)
    circ = Footprint(None, robot_radius_m=0.5)
    assert circ.is_circular and circ.inscribed_radius_m == 0.5
    assert len(circ.polygon) == 16
    assert parse_footprint("[[0.3, 0.2], [-0.3, 0.2], [0, -0.4]]")[2] == (0.0, -0.4)
    assert parse_footprint("[]") is None


def test_bad_footprints_are_clear_errors():
    with pytest.raises(ConfigError, match="at least 3 points"):
        Footprint(((0.1, 0.1), (0.2, 0.2)))
    with pytest.raises(ConfigError, match="robot_radius_m must be > 0"):
        Footprint(None, robot_radius_m=-0.2)
    with pytest.raises(ConfigError, match=r"\[x, y\]"):
        parse_footprint("[[1, 2, 3], [1, 2], [3, 4]]")
    with pytest.raises(ConfigError, match="at least 3 points"):
        CostmapConfig(footprint=((0.1, 0.1), (0.2, 0.2)))
    with pytest.raises(ConfigError, match="robot_radius"):
        CostmapConfig(robot_radius_m=-1.0)
    with pytest.raises(ConfigError, match="resolution_m must be > 0"):
        CostmapConfig(resolution_m=0.0)


def _brute_footprint_cost(cm, pose, pts):
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    ix, iy = cm.world_to_cell(x, y)
    if not cm.in_bounds(ix, iy):
        return OFF_MAP
    if cm.data[int(iy), int(ix)] in (254, 255):
        return COLLISION  # the centre is checked first
    vals = [int(cm.data[int(iy), int(ix)])]
    for px, py in pts:
        ix, iy = cm.world_to_cell(x + c * px - s * py, y + s * px + c * py)
        if not cm.in_bounds(ix, iy):
            return OFF_MAP
        vals.append(int(cm.data[int(iy), int(ix)]))
    if 254 in vals or 255 in vals:
        return COLLISION
    return max(vals)


def test_footprint_costs_match_a_brute_force_check():
    rng = np.random.default_rng(3)
    data = np.zeros((60, 60), np.uint8)
    data[rng.random(data.shape) < 0.01] = LETHAL_OBSTACLE
    cm = Costmap2D.from_array(data, 0.05, -1.5, -1.5)
    inflate(cm, 0.3, 0.0, 5.0)
    chk = FootprintCostChecker(Footprint(SQUARE), 0.05)
    poses = np.column_stack([rng.uniform(-1.6, 1.6, 300), rng.uniform(-1.6, 1.6, 300),
                             rng.uniform(-math.pi, math.pi, 300)])
    got = chk.costs(cm, poses)
    want = [_brute_footprint_cost(cm, p, chk.outline_points) for p in poses]
    np.testing.assert_array_equal(got, want)
    assert (got == COLLISION).any() and (got == OFF_MAP).any() and (got >= 0).any()
    np.testing.assert_array_equal(chk.collides(cm, poses), np.asarray(want) < 0)


def test_circular_footprint_collides_in_the_inscribed_zone():
    cm = Costmap2D(40, 40, 0.05)
    cm.data[20, 20] = LETHAL_OBSTACLE
    inflate(cm, 0.6, 0.3, 3.0)
    chk = FootprintCostChecker(Footprint(None, robot_radius_m=0.3), 0.05)
    c = chk.costs(cm, np.array([[1.025, 1.025 + 0.2, 0.0], [1.025, 1.025 + 0.45, 0.0]]))
    assert c[0] == COLLISION and 0 < c[1] < 253


# ---------------------------------------------------------------------------- layers
def test_static_layer_interprets_map_values():
    data = np.array([[-1, 0, 50, 99, 100]], np.int8)
    grid = OccupancyGrid(np.repeat(data, 3, axis=0), 0.05)
    tri = StaticLayer(grid, StaticLayerConfig())
    assert tri.costs[0].tolist() == [255, 0, 0, 0, 254]
    scale = StaticLayer(grid, StaticLayerConfig(trinary_costmap=False, track_unknown_space=False,
                                                lethal_cost_threshold=100))
    assert scale.costs[0].tolist() == [0, 0, 127, 251, 254]
    low = StaticLayer(grid, StaticLayerConfig(lethal_cost_threshold=50))
    assert low.costs[0].tolist() == [255, 0, 254, 254, 254]
    with pytest.raises(ConfigError, match="lethal_cost_threshold"):
        StaticLayerConfig(lethal_cost_threshold=300)


def test_global_costmap_takes_the_map_geometry_and_inflates_it():
    occ = np.zeros((50, 60), bool)
    occ[25, 30] = True
    grid = OccupancyGrid.from_occupied_mask(occ, 0.05, (2.0, -1.0, 0.0))
    lc = make_costmap(CostmapConfig(footprint=SQUARE, footprint_padding_m=0.0), grid,
                      inflation=InflationLayerConfig(0.55, 10.0))
    lc.update_map((3.0, 0.0, 0.0))
    cm = lc.costmap
    assert cm.geometry == grid.geometry
    assert cm.data[25, 30] == LETHAL_OBSTACLE
    assert cm.data[25, 35] == 253  # 0.25 m < inscribed 0.28
    assert cm.data[25, 40] == math.floor(252 * math.exp(-10 * (0.5 - 0.28)))
    assert cm.data[0, 0] == 0


def _obstacle_costmap(**src):
    cfg = CostmapConfig(rolling_window=False, width_m=6.0, height_m=6.0, resolution_m=0.05,
                        origin_x_m=-3.0, origin_y_m=-3.0, robot_radius_m=0.2,
                        footprint_padding_m=0.0)
    source = ObservationSource("scan", **{"clearing": True, **src})
    lay = ObstacleLayer(ObstacleLayerConfig(observation_sources=(source,),
                                            footprint_clearing_enabled=False))
    return LayeredCostmap(cfg, [lay]), lay


def test_marking_respects_obstacle_range_and_heights():
    lc, lay = _obstacle_costmap(obstacle_range_m=2.5, raytrace_range_m=3.0)
    lay.add_scan("scan", _scan([2.0, 2.6], angle_min=0.0, inc=math.pi / 2), (0.0, 0.0, 0.3, 0.0))
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(2.0, 0.0) == LETHAL_OBSTACLE      # 2.0 m < obstacle_range
    assert lc.cost_at(0.0, 2.6) == FREE_SPACE           # 2.6 m: cleared, not marked
    lc2, lay2 = _obstacle_costmap(min_obstacle_height_m=0.5)
    lay2.add_scan("scan", _scan([2.0], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.3, 0.0))
    lc2.update_map((0.0, 0.0, 0.0))
    assert lc2.cost_at(2.0, 0.0) == FREE_SPACE           # sensor below min_obstacle_height


def test_ray_trace_clearing_removes_an_obstacle_that_moved_away():
    lc, lay = _obstacle_costmap()
    lay.add_scan("scan", _scan([1.0], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.3, 0.0))
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(1.0, 0.0) == LETHAL_OBSTACLE
    lay.add_scan("scan", _scan([2.0], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.3, 0.0))
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(1.0, 0.0) == FREE_SPACE
    assert lc.cost_at(2.0, 0.0) == LETHAL_OBSTACLE


def test_inf_is_valid_clears_to_raytrace_range_without_marking():
    for valid, expect in ((True, FREE_SPACE), (False, LETHAL_OBSTACLE)):
        lc, lay = _obstacle_costmap(inf_is_valid=valid, raytrace_range_m=2.0)
        lay.grid.data[60, 60 + 30] = LETHAL_OBSTACLE  # (1.5, 0) m
        lay.grid.data[60, 60 + 59] = LETHAL_OBSTACLE  # (2.95, 0) m: beyond raytrace_range
        lay.add_scan("scan", _scan([np.inf], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.3, 0.0))
        lc.update_map((0.0, 0.0, 0.0))
        assert lc.cost_at(1.525, 0.0) == expect
        assert (lc.costmap.data == LETHAL_OBSTACLE).sum() == (1 if valid else 2)


def test_raytrace_kernel_matches_costmap_2d_bresenham():
    rng = np.random.default_rng(7)
    for _ in range(200):
        grid = np.full((50, 50), 9, np.uint8)
        ox, oy = rng.uniform(5, 45, 2)
        ex, ey = rng.uniform(-20, 70, 2)
        max_len = float(rng.integers(3, 60))
        _kernels.raytrace_clear(grid, ox, oy, np.array([ex]), np.array([ey]), max_len, 0)
        # reference: clip like raytraceFreespace, then Bresenham on cells
        a, b = ex - ox, ey - oy
        wx, wy = ex, ey
        if wx < 0:
            t = -ox / a
            wx, wy = 0.0, oy + b * t
        if wy < 0:
            t = -oy / b
            wx, wy = ox + a * t, 0.0
        if wx > 50:
            t = (50 - ox) / a
            wx, wy = 50 - 0.001, oy + b * t
        if wy > 50:
            t = (50 - oy) / b
            wx, wy = ox + a * t, 50 - 0.001
        ref = np.full((50, 50), 9, np.uint8)
        if 0 <= wx < 50 and 0 <= wy < 50:
            for cx, cy in bresenham_cells(int(ox), int(oy), int(wx), int(wy), max_len):
                ref[cy, cx] = 0
        np.testing.assert_array_equal(grid, ref)


def test_two_sources_and_footprint_clearing():
    cfg = CostmapConfig(rolling_window=True, width_m=6.0, height_m=6.0, resolution_m=0.05,
                        footprint=SQUARE, footprint_padding_m=0.0)
    srcs = (ObservationSource("laser", clearing=True), ObservationSource("depth", clearing=True,
                                                                          inf_is_valid=True))
    lay = ObstacleLayer(ObstacleLayerConfig(observation_sources=srcs))
    lc = LayeredCostmap(cfg, [lay, InflationLayer(InflationLayerConfig(0.8, 3.0))])
    lay.add_scan("laser", _scan([1.0], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.2, 0.0))
    lay.add_scan("depth", _scan([1.2], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.8, math.pi / 2))
    lay.grid.data[60, 60] = LETHAL_OBSTACLE  # a ghost under the robot
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(1.0, 0.0) == LETHAL_OBSTACLE
    assert lc.cost_at(0.0, 1.2) == LETHAL_OBSTACLE
    assert lc.cost_at(0.0, 0.0) < LETHAL_OBSTACLE  # footprint cleared the ghost
    with pytest.raises(ConfigError, match="unknown observation source 'sonar'"):
        lay.add_scan("sonar", _scan([1.0]), (0, 0, 0, 0))


def test_rolling_window_follows_the_robot_and_keeps_world_marks():
    cfg = CostmapConfig(rolling_window=True, width_m=6.0, height_m=6.0, resolution_m=0.05,
                        robot_radius_m=0.2, footprint_padding_m=0.0)
    lay = ObstacleLayer(ObstacleLayerConfig(observation_sources=(ObservationSource("scan"),)))
    lc = LayeredCostmap(cfg, [lay])
    lay.add_scan("scan", _scan([1.0], angle_min=0.0, inc=0.1), (0.0, 0.0, 0.2, 0.0))
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.costmap.size_x == 120 and lc.costmap.origin_x_m == pytest.approx(-3.0)
    lay.clear_observations()
    lc.update_map((1.0, 0.5, 0.0))
    assert lc.costmap.origin_x_m == pytest.approx(-2.0)
    assert lc.costmap.origin_y_m == pytest.approx(-2.5)
    assert lc.cost_at(1.0, 0.0) == LETHAL_OBSTACLE  # the mark stayed at its world position
    lc.update_map((4.5, 0.0, 0.0))  # the mark leaves the window
    assert (lc.costmap.data == LETHAL_OBSTACLE).sum() == 0


def test_clear_outside_keeps_only_the_square_around_the_robot():
    lc, lay = _obstacle_costmap()
    lay.grid.data[60, 62] = LETHAL_OBSTACLE   # 0.1 m from the robot
    lay.grid.data[60, 110] = LETHAL_OBSTACLE  # 2.5 m away
    lc.clear_obstacles_outside(0.0, 0.0, 1.0)
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(0.125, 0.025) == LETHAL_OBSTACLE
    assert lc.cost_at(2.525, 0.025) == FREE_SPACE


def test_update_with_max_semantics():
    m = Costmap2D.from_array(np.array([[0, 100, 255, 255, 50]]), 0.1)
    update_with_max(m, np.array([[10, 50, 255, 7, 255]], np.uint8))
    assert m.data[0].tolist() == [10, 100, 255, 7, 50]


def test_cliff_layer_marks_points_and_decays():
    cfg = CostmapConfig(width_m=4.0, height_m=4.0, origin_x_m=-2.0, origin_y_m=-2.0,
                        robot_radius_m=0.2)
    cliff = CliffLayer(CliffLayerConfig(clearing="decay", cliff_persistence_s=2.0))
    lc = LayeredCostmap(cfg, [cliff])
    cliff.add_points(np.array([[1.0, 1.0], [1.05, 1.0], [np.nan, 0.0]]), time_s=0.0)
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(1.0, 1.0) == LETHAL_OBSTACLE and len(cliff.points) == 2
    cliff.advance_time(3.0)
    lc.update_map((0.0, 0.0, 0.0))
    assert lc.cost_at(1.0, 1.0) == FREE_SPACE
    with pytest.raises(InputError, match=r"shape \(N, 2\)"):
        cliff.add_points(np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="clearing must be one of"):
        CliffLayerConfig(clearing="never")


def test_costmap_update_origin_shifts_cells():
    cm = Costmap2D(10, 10, 1.0, default_value=255)
    cm.data[5, 5] = 7
    cm.update_origin(2.0, -1.0)
    assert cm.data[6, 3] == 7 and cm.data[0, 9] == 255
    assert (cm.origin_x_m, cm.origin_y_m) == (2.0, -1.0)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-2.9, 2.9), y=st.floats(-2.9, 2.9), yaw=st.floats(-math.pi, math.pi))
def test_footprint_cost_is_lethal_whenever_an_obstacle_is_under_the_outline(x, y, yaw):
    cm = Costmap2D(120, 120, 0.05, -3.0, -3.0)
    fp = Footprint(SQUARE)
    corners = fp.transformed(x, y, yaw)
    cix, ciy = cm.world_to_cell(corners[:, 0], corners[:, 1])
    c = FootprintCostChecker(fp, 0.05).costs(cm, np.array([[x, y, yaw]]))
    if not cm.in_bounds(cix, ciy).all():
        assert c[0] == OFF_MAP
        return
    ix, iy = cix[0], ciy[0]
    assert c[0] >= 0
    cm.data[int(iy), int(ix)] = LETHAL_OBSTACLE
    c = FootprintCostChecker(fp, 0.05).costs(cm, np.array([[x, y, yaw]]))
    assert c[0] in (COLLISION, OFF_MAP)


def test_one_costmap_config_old_names_warn():
    """issue 9: CostmapParams / ObservationSourceParams are the validated classes; the ROS
    names without units still work for one release, with a DeprecationWarning."""
    from depthnav.nav.config import CostmapParams, ObservationSourceParams

    assert CostmapParams is CostmapConfig and ObservationSourceParams is ObservationSource
    with pytest.warns(DeprecationWarning, match="width_m"):
        cfg = CostmapConfig(width=4.0, resolution_m=0.1)
    assert (cfg.width_m, cfg.resolution_m) == (4.0, 0.1)
    with pytest.warns(DeprecationWarning, match="resolution_m"):
        assert cfg.resolution == 0.1
    with pytest.warns(DeprecationWarning, match="obstacle_range_m"):
        src = ObservationSource("scan", obstacle_range=1.5)
    assert src.obstacle_range_m == 1.5
    with pytest.raises(TypeError, match="not both"), pytest.warns(DeprecationWarning):
        CostmapConfig(width=4.0, width_m=5.0)
    with pytest.raises(ConfigError, match="width_m"):
        CostmapConfig(width_m=0.0)
    # one default: costmap_2d's transform_tolerance 0.3 s, whether from a file or not
    from depthnav.nav.config import nav_config_from_mapping

    assert nav_config_from_mapping({}).global_costmap.transform_tolerance_s == 0.3
    assert CostmapConfig().transform_tolerance_s == 0.3
