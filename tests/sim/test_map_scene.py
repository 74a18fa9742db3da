"""Scenes from map_server maps: rectangles cover the occupied cells exactly; the laser sees
the extruded walls where the map has them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import SceneError
from depthnav.core.grid import OccupancyGrid
from depthnav.sim import Laser, LaserConfig, RobotSim, robot_preset
from depthnav.sim.map_scene import grid_rectangles, scene_from_grid, scene_from_map_yaml


def test_rectangles_cover_mask_exactly():
    rng = np.random.default_rng(0)
    m = rng.random((30, 40)) < 0.3
    m[5:15, 10:20] = True
    cover = np.zeros_like(m, dtype=int)
    for x0, y0, x1, y1 in grid_rectangles(m):
        cover[y0:y1, x0:x1] += 1
    np.testing.assert_array_equal(cover, m.astype(int))  # every cell once, nothing else


def test_room_walls_seen_by_the_laser():
    occ = np.zeros((40, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    grid = OccupancyGrid.from_occupied_mask(occ, 0.1, (-1.0, -2.0, 0.0))
    scene = scene_from_grid(grid, wall_height_m=1.0)
    assert len(scene.primitives) == 4  # two rows, two column stubs
    # interior x in [-0.9, 4.9], y in [-1.9, 1.9]: the start is the free cell nearest to the
    # walls' centroid (2.0, 0.0)
    assert scene.start[:2] == pytest.approx((1.95, -0.05), abs=0.06)
    laser = Laser(scene, LaserConfig(range_max_m=10.0))
    scan = laser.scan(2.0, 0.0, 0.25, 0.0, noise=False)
    ang = scan.angles()
    r = scan.ranges
    assert r[np.argmin(np.abs(ang))] == pytest.approx(2.9, abs=1e-4)
    assert r[np.argmin(np.abs(ang - math.pi / 2))] == pytest.approx(1.9, abs=1e-4)
    sim = RobotSim(robot_preset("remedi"), scene, (2.0, 0.0, 0.0))
    assert not sim.collisions_at((2.0, 0.0, 0.0))
    assert sim.collisions_at((-0.8, 0.0, 0.0))


def test_rotated_origin_and_errors():
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 9] = True
    grid = OccupancyGrid.from_occupied_mask(occ, 0.1, (0.0, 0.0, math.pi / 2))
    scene = scene_from_grid(grid)
    b = scene.primitives[0]
    # the column x in [0.9, 1.0] of the grid lies at world y in [0.9, 1.0]
    assert (b.cx_m, b.cy_m) == pytest.approx((-0.5, 0.95))
    with pytest.raises(SceneError, match="no occupied"):
        scene_from_grid(OccupancyGrid.from_occupied_mask(np.zeros((3, 3), bool), 0.1))


def test_willow_map(shared_data):
    scene = scene_from_map_yaml(str(shared_data / "maps/willow/willow-full.yaml"))
    assert 100 < len(scene.primitives) < 20000
    scan = Laser(scene).scan(*scene.start[:2], 0.25, 0.0, noise=False)
    assert np.isfinite(scan.ranges).mean() > 0.1
