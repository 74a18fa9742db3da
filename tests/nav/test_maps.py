"""map_server maps: loading every shared map, modes, negate, alpha, round trips, geometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from depthnav.core.errors import ConfigError, InputError, OutOfBounds
from depthnav.io.map_server import load_map, load_map_image, parse_map_yaml, save_map
from depthnav.nav.maps import GridGeometry, OccupancyGrid

SHARED_MAPS = [
    "mit/building_31.yaml",
    "mit/stata_basement.yaml",
    "nav2/100by100_20.yaml",
    "nav2/depot.yaml",
    "nav2/warehouse.yaml",
    "turtlebot3/map.yaml",
    "willow/willow-full.yaml",
]


def _write_map(tmp: Path, pixels: np.ndarray, mode: str | None = None, negate: int = 0,
               image: str = "m.png", **extra) -> Path:
    Image.fromarray(pixels).save(tmp / image)
    doc = {"image": image, "resolution": 0.1, "origin": [1.0, 2.0, 0.0], "negate": negate,
           "occupied_thresh": 0.65, "free_thresh": 0.196}
    if mode:
        doc["mode"] = mode
    doc.update(extra)
    y = tmp / "m.yaml"
    y.write_text(yaml.safe_dump(doc))
    return y


# ---------------------------------------------------------------------------- shared maps
@pytest.mark.parametrize("name", SHARED_MAPS)
def test_every_shared_map_loads_with_its_yaml_geometry(shared_data, name):
    yp = shared_data / "maps" / name
    doc = yaml.safe_load(yp.read_text())
    grid = load_map(yp)
    with Image.open(yp.parent / doc["image"]) as im:
        w, h = im.size
    assert grid.shape == (h, w)
    assert grid.resolution_m == pytest.approx(float(doc["resolution"]))
    assert grid.origin == pytest.approx(tuple(float(v) for v in doc["origin"]))
    assert set(np.unique(grid.data).tolist()) <= {-1, 0, 100}  # all trinary
    # the lower-left corner of cell (0, 0) is the YAML origin, rotated grids included
    x, y = grid.geometry.grid_to_world(0.0, 0.0)
    assert (float(x), float(y)) == pytest.approx(tuple(doc["origin"][:2]))


def test_negated_benchmark_map_marks_the_white_blobs_occupied(shared_data):
    yp = shared_data / "maps" / "nav2" / "100by100_20.yaml"
    grid = load_map(yp)
    pix = np.asarray(Image.open(yp.with_suffix(".pgm")))
    # negate: 1 -> white (255) is occupied, black free; and the image is flipped vertically
    np.testing.assert_array_equal(grid.data == 100, (pix == 255)[::-1])
    # independent truth: map_server's trinary rule on the raw pixels (negate: p = pix / 255)
    doc = yaml.safe_load(yp.read_text())
    p = pix.astype(float)[::-1] / 255.0
    assert (grid.data == 100).mean() == pytest.approx((p > doc["occupied_thresh"]).mean(),
                                                      abs=0.0)
    assert 0.0 < (grid.data == 100).mean() < 1.0


def test_turtlebot3_map_unknown_fraction_and_rotated_stata_origin(shared_data):
    tb_yaml = shared_data / "maps" / "turtlebot3" / "map.yaml"
    tb = load_map(tb_yaml)
    # independent truth: map_server's trinary rule, p = (255 - pix) / 255 without negate
    doc = yaml.safe_load(tb_yaml.read_text())
    pix = np.asarray(Image.open(tb_yaml.with_name(doc["image"])).convert("L"), float)[::-1]
    p = (255.0 - pix) / 255.0
    unknown = (p >= doc["free_thresh"]) & (p <= doc["occupied_thresh"])
    np.testing.assert_array_equal(tb.data == -1, unknown)
    np.testing.assert_array_equal(tb.data == 100, p > doc["occupied_thresh"])
    assert 0.5 < unknown.mean() < 1.0  # mostly unexplored around the TurtleBot3 world
    stata = load_map(shared_data / "maps" / "mit" / "stata_basement.yaml")
    assert stata.origin[2] == pytest.approx(3.14)
    # the grid's x axis points along yaw 3.14: cell (10, 0) lies ~0.5 m in -x of the origin
    x, y = stata.cell_to_world(10, 0)
    assert float(x) == pytest.approx(25.9 - 10.5 * 0.0504 * math.cos(0.0016), abs=1e-3)
    assert float(y) == pytest.approx(48.5 - 0.5 * 0.0504 + 10.5 * 0.0504 * math.sin(3.14),
                                     abs=1e-3)


def test_depot_205_grey_is_free_with_its_free_thresh(shared_data):
    # depot.yaml has free_thresh 0.25 > 50/255 = 0.196: map_server reads its 205 grey as free
    grid = load_map(shared_data / "maps" / "nav2" / "depot.yaml")
    assert (grid.data == -1).sum() == 0
    pix = np.asarray(Image.open(shared_data / "maps" / "nav2" / "depot.pgm"))
    np.testing.assert_array_equal(grid.data[::-1][pix == 205], 0)


@pytest.mark.parametrize("name", SHARED_MAPS)
def test_every_shared_map_round_trips(shared_data, tmp_path, name):
    grid = load_map(shared_data / "maps" / name)
    out = tmp_path / "rt.yaml"
    img = save_map(grid, out)
    assert img == tmp_path / "rt.pgm"
    back = load_map(out)
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.origin == grid.origin and back.resolution_m == grid.resolution_m
    # map_saver values only
    assert set(np.unique(np.asarray(Image.open(img))).tolist()) <= {0, 205, 254}


@pytest.mark.parametrize("name", ["turtlebot3/map.yaml", "mit/stata_basement.yaml"])
def test_shared_maps_plot(shared_data, name):
    matplotlib = pytest.importorskip("matplotlib", reason="plots need matplotlib (viz extra)")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from depthnav.viz.maps import occupancy_grey, plot_map

    grid = load_map(shared_data / "maps" / name)
    fig, ax = plt.subplots()
    plot_map(grid, ax)
    img = ax.get_images()[0].get_array()
    np.testing.assert_array_equal(np.asarray(img), occupancy_grey(grid.data))
    c = grid.geometry.corners_world()
    assert ax.get_xlim() == pytest.approx((c[:, 0].min(), c[:, 0].max()))
    plt.close(fig)


# ---------------------------------------------------------------------------- semantics
def test_rows_are_flipped_and_trinary_thresholds_apply(tmp_path):
    # top image row = highest y
    pix = np.array([[0, 254, 205], [254, 254, 0]], np.uint8)
    g = load_map(_write_map(tmp_path, pix))
    np.testing.assert_array_equal(g.data, [[0, 0, 100], [100, 0, -1]])
    assert g.origin == (1.0, 2.0, 0.0)


def test_negate_swaps_free_and_occupied(tmp_path):
    pix = np.array([[0, 255, 128]], np.uint8)
    a = load_map(_write_map(tmp_path, pix, negate=0)).data
    b = load_map(_write_map(tmp_path, pix, negate=1)).data
    np.testing.assert_array_equal(a, [[100, 0, -1]])
    np.testing.assert_array_equal(b, [[0, 100, -1]])


def test_scale_mode_interpolates_between_the_thresholds(tmp_path):
    pix = np.array([[0, 255, 128, 180]], np.uint8)
    g = load_map(_write_map(tmp_path, pix, mode="scale")).data
    occ = 1.0 - np.array([128, 180]) / 255.0
    mid = np.rint((occ - 0.196) / (0.65 - 0.196) * 100.0)
    np.testing.assert_array_equal(g[0], [100, 0, *mid.astype(int)])


def test_raw_mode_keeps_values_0_to_100(tmp_path):
    pix = np.array([[0, 37, 100, 101, 205, 255]], np.uint8)
    g = load_map(_write_map(tmp_path, pix, mode="raw")).data
    np.testing.assert_array_equal(g[0], [0, 37, 100, -1, -1, -1])


def test_rgb_is_averaged_and_alpha_handled_per_mode(tmp_path):
    rgb = np.array([[[255, 0, 0], [255, 255, 0], [254, 254, 254]]], np.uint8)
    g = load_map(_write_map(tmp_path, rgb)).data
    # red: mean 85 -> occ 0.667 > 0.65 occupied; yellow: mean 170 -> occ 0.333 unknown
    np.testing.assert_array_equal(g[0], [100, -1, 0])
    rgba = np.array([[[254, 254, 254, 255], [254, 254, 254, 0], [0, 0, 0, 128]]], np.uint8)
    tri = load_map(_write_map(tmp_path, rgba, mode="trinary")).data
    # trinary averages alpha in: (3 * 254 + 0) / 4 = 190.5 -> occ 0.253 unknown;
    # (0 + 128) / 4 = 32 -> occ 0.875 occupied
    np.testing.assert_array_equal(tri[0], [0, -1, 100])
    sc = load_map(_write_map(tmp_path, rgba, mode="scale")).data
    # scale: any transparency -> unknown
    np.testing.assert_array_equal(sc[0], [0, -1, -1])


def test_grey_alpha_and_palette_images(tmp_path):
    la = np.array([[[254, 255], [0, 255]]], np.uint8)
    Image.fromarray(la, mode="LA").save(tmp_path / "la.png")
    np.testing.assert_array_equal(load_map_image(tmp_path / "la.png"), [[0, 100]])
    pal = Image.fromarray(np.array([[0, 254]], np.uint8)).convert("P")
    pal.save(tmp_path / "p.png")
    np.testing.assert_array_equal(load_map_image(tmp_path / "p.png"), [[100, 0]])


@pytest.mark.parametrize("mode", ["raw", "scale"])
def test_raw_and_scale_saves_round_trip_every_value(tmp_path, mode):
    vals = np.arange(-1, 101, dtype=np.int8).reshape(6, 17)
    g = OccupancyGrid(vals, 0.05, (0.5, -0.25, 0.3))
    save_map(g, tmp_path / "v.yaml", mode=mode, image_format="png")
    back = load_map(tmp_path / "v.yaml")
    np.testing.assert_array_equal(back.data, vals)
    assert back.origin == pytest.approx((0.5, -0.25, 0.3))


def test_save_thresholds_classify_cells_like_map_saver(tmp_path):
    g = OccupancyGrid(np.array([[0, 25, 26, 64, 65, 100, -1]], np.int8), 0.05)
    img = save_map(g, tmp_path / "t.yaml")
    px = np.asarray(Image.open(img))
    np.testing.assert_array_equal(px[0], [254, 254, 205, 205, 0, 0, 205])
    assert parse_map_yaml(tmp_path / "t.yaml")["free_thresh"] == 0.196


def test_save_refuses_to_overwrite_without_force(tmp_path):
    g = OccupancyGrid(np.zeros((2, 2), np.int8), 0.05)
    save_map(g, tmp_path / "a.yaml")
    with pytest.raises(InputError, match="exists"):
        save_map(g, tmp_path / "a.yaml", force=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pgm", "a.yaml"]  # no temp left


# ---------------------------------------------------------------------------- errors
def test_missing_image_is_a_clear_error(tmp_path):
    (tmp_path / "m.yaml").write_text("image: nope.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match=r"nope\.pgm.*not found"):
        load_map(tmp_path / "m.yaml")


def test_missing_yaml_and_missing_keys(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_map(tmp_path / "absent.yaml")
    Image.fromarray(np.zeros((2, 2), np.uint8)).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="'resolution'"):
        load_map(tmp_path / "m.yaml")


@pytest.mark.parametrize("free,occ", [(0.7, 0.65), (-0.1, 0.65), (0.2, 1.5), (0.5, 0.5)])
def test_bad_thresholds(tmp_path, free, occ):
    y = _write_map(tmp_path, np.zeros((2, 2), np.uint8), free_thresh=free,
                   occupied_thresh=occ)
    with pytest.raises(InputError, match="free_thresh < occupied_thresh"):
        load_map(y)


def test_unknown_mode_and_bad_origin(tmp_path):
    y = _write_map(tmp_path, np.zeros((2, 2), np.uint8), mode="fancy")
    with pytest.raises(InputError, match="mode must be one of trinary, scale, raw"):
        load_map(y)
    y = _write_map(tmp_path, np.zeros((2, 2), np.uint8), origin=[0, "a", 0])
    with pytest.raises(InputError, match="origin"):
        load_map(y)


def test_sixteen_bit_image_is_refused(tmp_path):
    Image.fromarray(np.zeros((2, 2), np.uint16)).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="8-bit"):
        load_map(tmp_path / "m.yaml")


def test_occupancy_values_are_checked():
    with pytest.raises(InputError, match=r"-1 or in \[0, 100\]"):
        OccupancyGrid(np.array([[101]]), 0.05)
    with pytest.raises(ConfigError, match="resolution_m"):
        OccupancyGrid(np.zeros((2, 2), np.int8), -0.05)


# ---------------------------------------------------------------------------- geometry
def test_hand_worked_rotated_origin():
    g = GridGeometry(4, 3, 0.5, 1.0, 2.0, math.pi / 2)
    x, y = g.cell_to_world(0, 0)
    assert (float(x), float(y)) == pytest.approx((1.0 - 0.25, 2.0 + 0.25))
    x, y = g.cell_to_world(3, 0)  # along the grid's x = world +y
    assert (float(x), float(y)) == pytest.approx((0.75, 2.0 + 1.75))
    ix, iy = g.world_to_cell(0.9, 3.9)
    assert (int(ix), int(iy)) == (3, 0)
    assert not bool(g.contains(1.1, 2.1))  # right of the origin = grid y < 0
    with pytest.raises(OutOfBounds, match="outside the grid"):
        g.world_to_cell_checked(5.0, 5.0)


@settings(max_examples=60, deadline=None)
@given(
    ox=st.floats(-50, 50), oy=st.floats(-50, 50), yaw=st.floats(-math.pi, math.pi),
    res=st.floats(0.01, 1.0),
    ix=st.integers(0, 499), iy=st.integers(0, 399),
)
def test_world_cell_identities(ox, oy, yaw, res, ix, iy):
    g = GridGeometry(500, 400, res, ox, oy, yaw)
    x, y = g.cell_to_world(ix, iy)
    jx, jy = g.world_to_cell(x, y)
    assert (int(jx), int(jy)) == (ix, iy)
    gx, gy = g.world_to_grid(*g.grid_to_world(ix + 0.3, iy + 0.8))
    assert float(gx) == pytest.approx(ix + 0.3, abs=1e-6)
    assert float(gy) == pytest.approx(iy + 0.8, abs=1e-6)


def test_vectorised_conversions_and_value_lookup():
    data = np.arange(12, dtype=np.int8).reshape(3, 4)
    g = OccupancyGrid(data, 0.5, (-1.0, -1.0, 0.0))
    ix = np.array([0, 3, 2])
    iy = np.array([0, 2, 1])
    x, y = g.cell_to_world(ix, iy)
    np.testing.assert_allclose(x, [-0.75, 0.75, 0.25])
    np.testing.assert_array_equal(g.value_at(x, y), data[iy, ix])
    np.testing.assert_array_equal(g.value_at(np.array([10.0]), np.array([0.0])), [-1])
    grid = OccupancyGrid.from_occupied_mask(data > 5, 0.5, unknown=data == 0)
    np.testing.assert_array_equal(grid.data[0], [-1, 0, 0, 0])
    assert grid.data[2, 3] == 100


def test_costmap_and_path_plots():
    matplotlib = pytest.importorskip("matplotlib", reason="plots need matplotlib (viz extra)")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from depthnav.nav.costmap import Costmap2D, inflate
    from depthnav.nav.planners import make_planner
    from depthnav.viz.maps import costmap_rgba, plot_costmap, plot_path

    occ = np.zeros((40, 50), bool)
    occ[10:30, 25] = True
    grid = OccupancyGrid.from_occupied_mask(occ, 0.1, (1.0, 2.0, 0.0))
    cm = Costmap2D.from_array(np.where(occ, 254, 0), 0.1, 1.0, 2.0)
    inflate(cm, 0.4, 0.1, 3.0)
    path = make_planner("dijkstra").plan(cm, (1.55, 4.05, 0.0), (5.55, 4.05, 0.0))
    fig, ax = plt.subplots()
    plot_costmap(cm, ax, grid=grid)
    plot_path(path, ax, arrows=5)
    imgs = ax.get_images()
    assert len(imgs) == 2
    np.testing.assert_array_equal(np.asarray(imgs[1].get_array()), costmap_rgba(cm.data))
    np.testing.assert_allclose(np.asarray(ax.get_lines()[0].get_xydata()), path.xy)
    rgba = costmap_rgba(np.array([[0, 100, 253, 254, 255]], np.uint8))
    assert rgba[0, 0, 3] == 0 and rgba[0, 3, 3] == pytest.approx(0.9)
    plt.close(fig)
