"""Depth noise statistics, seeds, dropouts; the laser's geometry and noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.sim import (
    DepthCamera,
    DepthCameraConfig,
    DepthNoise,
    Laser,
    LaserConfig,
    axial_sigma_m,
    load_scene,
    parse_scene,
)
from depthnav.sim.depth_camera import quantisation_step_m


def _wall_scene(d: float):
    return parse_scene({"objects": [{"kind": "wall", "name": "w", "from": [d + 0.05, -20],
                                     "to": [d + 0.05, 20], "thickness": 0.1, "height": 10}]})


@pytest.mark.parametrize("d", [1.0, 2.0, 3.0])
def test_axial_noise_sigma_within_15_percent_of_the_model(d):
    """Fronto-parallel wall at d: measured std over 40k pixels vs 0.0012 + 0.0019 (z - 0.4)^2."""
    cam = DepthCamera(_wall_scene(d))
    mount = SensorMount.from_degrees(1.0, 0.0)
    z = cam.render(mount, 0.0, 0.0, 0.0, rng=7, encoding="32FC1")[140:340, 220:420]
    z = z[np.isfinite(z)]
    assert z.size > 39000
    model = float(axial_sigma_m(d))
    assert abs(float(np.std(z)) / model - 1.0) < 0.15
    assert abs(float(np.mean(z)) - d) < 0.2 * model + quantisation_step_m(d, 570.3) / 2


def test_model_values():
    assert float(axial_sigma_m(1.0)) == pytest.approx(0.0012 + 0.0019 * 0.36)
    assert float(quantisation_step_m(1.0, 570.3)) == pytest.approx(1 / (8 * 570.3 * 0.075))
    assert float(quantisation_step_m(3.0, 570.3)) == pytest.approx(9 * 0.002922, rel=1e-3)


def test_quantisation_puts_depths_on_disparity_steps():
    noise = DepthNoise(axial_a_m=0.0, axial_b_per_m=0.0, lateral_sigma_px=0.0, edge_dropout=0.0)
    cam = DepthCamera(_wall_scene(2.5), DepthCameraConfig(noise=noise))
    z = cam.render(SensorMount.from_degrees(1.0, 0.0), rng=1, encoding="32FC1")[100:380]
    k = 570.3 * 0.075 / 0.125
    steps = k / z[np.isfinite(z)]
    assert np.allclose(steps, np.round(steps), atol=1e-3)
    assert np.unique(np.round(steps)).size == 1  # one plane, one disparity


def test_seeds_reproduce_frames_and_noise_off_is_exact():
    cam = DepthCamera(load_scene("table_room"))
    m = SensorMount.from_degrees(1.25, 30.0)
    a = cam.render(m, 0.1, 0.0, 0.0, rng=3)
    b = cam.render(m, 0.1, 0.0, 0.0, rng=np.random.default_rng(3))
    c = cam.render(m, 0.1, 0.0, 0.0, rng=4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    exact = cam.render(m, 0.1, 0.0, 0.0, noise=False)
    z = cam.hits(m, 0.1, 0.0, 0.0).t
    assert np.array_equal(exact, np.rint(np.where(z <= 8.0, z, 0) * 1000).astype(np.uint16))


def test_missing_readings_at_depth_edges_and_grazing_floor():
    scene = parse_scene({"objects": [
        {"kind": "box", "name": "b", "center": [1.5, 0.0], "size": [0.3, 0.6, 3.0]},
        {"kind": "wall", "name": "w", "from": [4.0, -9], "to": [4.0, 9], "height": 5}]})
    cam = DepthCamera(scene)
    m = SensorMount.from_degrees(0.8, 0.0)
    hits = cam.hits(m)
    z = cam.frame_from_hits(hits, rng=0, encoding="32FC1")
    part = hits.part
    edge = np.zeros_like(part, bool)
    edge[:, 1:] |= part[:, 1:] != part[:, :-1]
    edge[:, :-1] |= part[:, 1:] != part[:, :-1]
    rows = slice(150, 330)
    on_edge = edge[rows] & (part[rows] >= 0)
    assert np.isnan(z[rows][on_edge]).mean() > 0.4
    inner = (part[rows] == 0) & ~edge[rows]
    inner[:, :2] = False
    assert np.isnan(z[rows][inner]).mean() < 0.01
    # floor seen at more than 85 deg incidence never gives a reading, under 75 deg always
    cam = DepthCamera(_wall_scene(30.0))
    hits = cam.hits(SensorMount.from_degrees(0.3, 0.0))
    z = cam.frame_from_hits(hits, rng=0, encoding="32FC1")
    floor = (hits.part == -2) & (hits.t <= 8.0)
    inc = np.degrees(np.arccos(hits.cos_incidence))
    grazing = floor & (inc > 85.0)
    assert grazing.sum() > 1000 and np.isnan(z[grazing]).all()
    steep = floor & (inc < 74.0) & (hits.t > 0.6)
    steep[:, :2] = steep[:, -2:] = False
    assert steep.sum() > 1000 and np.isfinite(z[steep]).mean() > 0.99


def test_depth_limits():
    cam = DepthCamera(_wall_scene(0.4), DepthCameraConfig(noise=DepthNoise(enabled=False)))
    assert np.all(cam.render(SensorMount.from_degrees(1.0, 0.0))[200:280, 300:340] == 0)
    with pytest.raises(ConfigError, match="min_depth_m"):
        DepthCameraConfig(min_depth_m=9.0)
    with pytest.raises(ConfigError, match="encoding"):
        cam.render(SensorMount.from_degrees(1.0, 0.0), encoding="8UC1")
    with pytest.raises(ConfigError, match="grazing_full_deg"):
        DepthNoise(grazing_start_deg=80, grazing_full_deg=70)


def test_render_for_calibration_mounts_shape_and_roll():
    """Frames for any mount (0.3-1.5 m, 0-45 deg, roll +-3 deg) render and the floor plane of
    a rolled camera tilts the per-row depth across columns as the mount says."""
    cam = DepthCamera(load_scene("calibration_floor"),
                      DepthCameraConfig(camera=CameraModel.kinect_v1()))
    for h, t, r in ((0.3, 0.0, 0.0), (1.5, 45.0, 3.0), (0.9, 20.0, -3.0)):
        m = SensorMount.from_degrees(h, t, r)
        f = cam.render(m, noise=False)
        assert f.shape == (480, 640) and (f > 0).mean() > 0.5
    m = SensorMount.from_degrees(1.0, 30.0, 3.0)
    f = cam.render(m, noise=False).astype(float)
    # roll > 0: the image's right side dips toward the floor -> nearer floor on the right
    assert f[470, 600] < f[470, 40]


def test_laser_wall_ranges_rep117_and_limits():
    scene = _wall_scene(2.0)
    cfg = LaserConfig(noise=False)
    assert cfg.n_beams == 667
    assert math.degrees(cfg.angle_max_rad - cfg.angle_min_rad) == pytest.approx(239.76)
    scan = Laser(scene, cfg).scan(0.0, 0.0, 0.25, 0.0)
    a = scan.angles()
    r = scan.ranges.astype(np.float64)
    with np.errstate(divide="ignore"):
        expect = np.where(np.cos(a) > 0, 2.0 / np.cos(a), np.inf)
    front = expect <= 4.0
    assert front.sum() == 334  # |bearing| <= 60 deg: beams 167..500
    assert np.allclose(r[front], 2.0 / np.cos(a[front]), atol=1e-6)
    assert np.all(np.isposinf(r[~front]))  # beyond range_max or behind: +inf
    close = Laser(_wall_scene(0.01), cfg).scan(0.0, 0.0, 0.25, 0.0)
    assert np.isneginf(close.ranges[333])
    assert scan.frame_id == "laser" and scan.scan_time == pytest.approx(0.1)


def test_laser_sees_only_its_plane():
    scene = load_scene("table_room")
    lz = Laser(scene, LaserConfig(noise=False))
    parts = {scene.part_names[p] for p in lz.hits(0.25, 0.0, 0.25, 0.0).part if p >= 0}
    assert "table/top" not in parts and "desk/top" not in parts
    assert {"table/leg_fr", "chair/leg_fl"} <= parts
    assert not any(p.startswith("shelf/") for p in parts)  # overhang from 0.5 m


def test_laser_noise_statistics():
    scene = _wall_scene(0.8)
    laser = Laser(scene)
    rng = np.random.default_rng(5)
    r = np.stack([laser.scan(0.0, 0.0, 0.25, 0.0, rng=rng).ranges[300:367] for _ in range(200)])
    a = laser.config.angles()[300:367]
    err = r - 0.8 / np.cos(a)
    assert abs(float(err.std()) / 0.015 - 1) < 0.1
    far = Laser(_wall_scene(3.0))
    r = np.stack([far.scan(0.0, 0.0, 0.25, 0.0, rng=rng).ranges[330:337] for _ in range(400)])
    err = r - 3.0 / np.cos(far.config.angles()[330:337])
    assert abs(float(err.std()) / (0.015 * 3.0) - 1) < 0.1
