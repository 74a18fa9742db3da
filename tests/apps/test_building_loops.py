"""The localization experiment's building worlds: the loops keep clear of the map's walls
(brute force on the map's pixels), the extruded walls are where the map has them (ray cast
against a march on the grid), short drives on the real maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.apps.building_loops import (
    BUILDING_LOOPS,
    check_loop_clearance,
    crop_grid,
    load_building_loop,
)
from depthnav.apps.localization_experiment import run_localization
from depthnav.core.errors import ConfigError
from depthnav.core.grid import OccupancyGrid
from depthnav.io.map_server import load_map
from depthnav.sim import RobotSim, robot_preset
from depthnav.sim.map_scene import scene_from_grid
from depthnav.sim.raycast import cast_rays

RADIUS_M = robot_preset("remedi").radius_m  # the larger robot (0.357 m)


def _loop_points(p: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step_m`` along the closed polyline and the heading of their segment."""
    pts, yaw = [], []
    for a, b in zip(p[:-1], p[1:], strict=True):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / step_m)))
        pts.append(a + (b - a) * (np.arange(n) / n)[:, None])
        yaw.append(np.full(n, math.atan2(b[1] - a[1], b[0] - a[0])))
    return np.concatenate(pts), np.concatenate(yaw)


def _wall_distance(grid: OccupancyGrid, q: np.ndarray, unknown: bool = True) -> np.ndarray:
    """Brute force: distance from each point of ``q`` to the nearest occupied (or, with
    ``unknown``, unknown) cell (its square), over every such cell of the (axis-aligned)
    grid."""
    assert grid.origin[2] == 0.0
    d = grid.data
    iy, ix = np.nonzero((d >= 65) | ((d < 0) & unknown))
    res, (ox, oy, _) = grid.resolution_m, grid.origin
    cx, cy, h = ox + (ix + 0.5) * res, oy + (iy + 0.5) * res, res / 2
    out = np.empty(len(q))
    for k, (x, y) in enumerate(q):
        dx = np.maximum(np.abs(cx - x) - h, 0.0)
        dy = np.maximum(np.abs(cy - y) - h, 0.0)
        out[k] = np.sqrt(np.min(dx * dx + dy * dy))
    return out


@pytest.mark.parametrize("world", sorted(BUILDING_LOOPS))
def test_loop_clear_of_the_walls(world, shared_data):
    loop = BUILDING_LOOPS[world]
    full = load_map(shared_data / loop.map_path)
    p = loop.waypoints
    assert np.array_equal(p[0], p[-1])  # closed
    assert 40.0 < loop.length_m < 110.0 and 170.0 < loop.laps * loop.length_m < 200.0
    q, yaw = _loop_points(p, full.resolution_m / 2)
    clear = _wall_distance(full, q)  # on the uncropped map's pixels
    assert clear.min() >= RADIUS_M, q[np.argmin(clear)]
    # the footprint (ReMeDi's octagon) along the loop touches none of the extruded walls
    _, grid = load_building_loop(world, shared_data)
    sim = RobotSim(robot_preset("remedi"), scene_from_grid(grid), loop.start)
    hit = [k for k in range(0, len(q), 4) if sim.collisions_at((*q[k], yaw[k]))]
    assert hit == []
    # the module's own check agrees and rejects a bigger robot
    assert check_loop_clearance(grid, p, RADIUS_M) == pytest.approx(clear.min(), abs=1e-9)
    with pytest.raises(ConfigError, match="below the robot's radius"):
        check_loop_clearance(grid, p, clear.min() + grid.resolution_m, name=world)


def test_crop_keeps_cells_in_place(shared_data):
    loop = BUILDING_LOOPS["mit"]
    full = load_map(shared_data / loop.map_path)
    crop = crop_grid(full, loop.waypoints, 2.0)
    assert crop.data.shape < full.data.shape
    rng = np.random.default_rng(3)
    (x0, y0), (x1, y1) = crop.geometry.corners_world()[0], crop.geometry.corners_world()[2]
    xs, ys = rng.uniform(x0, x1, 500), rng.uniform(y0, y1, 500)
    np.testing.assert_array_equal(crop.value_at(xs, ys), full.value_at(xs, ys))
    # a rotated origin: the crop's corner is the full grid's cell corner in the world
    rot = OccupancyGrid(full.data, full.resolution_m, (1.0, 2.0, 0.7))
    c2 = crop_grid(rot, loop.waypoints, 2.0)
    xs, ys = rot.geometry.grid_to_world(rng.uniform(0, rot.width, 500),
                                        rng.uniform(0, rot.height, 500))
    inside = c2.geometry.contains(xs, ys)
    assert inside.sum() > 20
    np.testing.assert_array_equal(c2.value_at(xs[inside], ys[inside]),
                                  rot.value_at(xs[inside], ys[inside]))


def _march(grid: OccupancyGrid, x: float, y: float, ang: np.ndarray, step_m: float,
           max_m: float) -> np.ndarray:
    """First occupied cell along each bearing, marching ``step_m`` at a time (brute force)."""
    s = np.arange(0.0, max_m, step_m)
    px = x + np.cos(ang)[:, None] * s[None, :]
    py = y + np.sin(ang)[:, None] * s[None, :]
    occ = grid.value_at(px, py, outside=0) >= 65
    first = np.where(occ.any(axis=1), occ.argmax(axis=1), -1)
    return np.where(first >= 0, s[np.maximum(first, 0)], np.inf)


@pytest.mark.parametrize("world", sorted(BUILDING_LOOPS))
def test_extruded_walls_match_the_map(world, shared_data):
    loop, grid = load_building_loop(world, shared_data)
    scene = scene_from_grid(grid, wall_height_m=2.0)
    ang = np.linspace(-math.pi, math.pi, 1440, endpoint=False)
    dirs = np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)])
    q, _ = _loop_points(loop.waypoints, 7.0)
    step = 0.003
    for x, y in q[:4]:
        t = cast_rays(scene, (x, y, 0.25), dirs).t
        ref = _march(grid, x, y, ang, step, 5.0)
        near = ref < 5.0
        t5 = np.where(t < 5.0 - step, t, np.inf)  # the cast, cut at the march's reach
        # every beam: the cast is the march's first wall within one march step, or both see
        # none within 5 m (a beam that only grazes a cell corner the march may step over)
        with np.errstate(invalid="ignore"):  # inf - inf where both see nothing
            ok = (t5 == ref) | (np.abs(t5 - ref) <= step + 1e-9)
        assert ok.mean() > 0.99 and near.mean() > 0.5
        # the shortest beam is the distance to the nearest wall (brute force over the
        # occupied cells: the walls extruded; the 1440 beams miss the normal by <= 0.125 deg)
        wall = _wall_distance(grid, np.array([[x, y]]), unknown=False)[0]
        assert t.min() == pytest.approx(wall, abs=0.01)


def test_short_drive_ground_truth_and_amcl(shared_data):
    # 20 m of the Willow loop, odometry only: the drive follows the loop without a contact
    r = run_localization("remedi", 0, methods=("odom",), world="willow",
                         data_dir=str(shared_data), distance_m=20.0)
    assert 20.0 <= r.distance_m < 20.1 and r.collisions == 0
    assert r.t_s[-1] > 20.0 / 0.4  # at most the commanded 0.4 m/s
    # AMCL (depthnav preset, laser) on MIT building 31 stays within a loose bound
    r = run_localization("remedi", 1, methods=("amcl_dn",), world="mit",
                         data_dir=str(shared_data), distance_m=12.0)
    e = r.errors["amcl_dn"]
    assert r.collisions == 0 and len(e) > 12.0 / 0.4 * 5
    assert np.nanmax(e[:, 0]) < 0.5 and np.nanmax(e[:, 1]) < math.radians(10)


def test_unknown_world():
    with pytest.raises(ConfigError, match="unknown world"):
        run_localization("remedi", 0, methods=("odom",), world="mars")


def test_cli_missing_map_is_one_line_exit_2(tmp_path, capsys):
    from depthnav.cli.main import main

    plot = tmp_path / "e.png"
    rc = main(["experiment", "localization", "--world", "willow", "--seeds", "1",
               "--data-dir", str(tmp_path), "--plot", str(plot), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "not found" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and not plot.exists()
