"""Ray-cast renderer against closed forms (noise off)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_depth_m, ray_angle_rad
from depthnav.perception.scan import DepthToScan, ScanConfig
from depthnav.sim import DepthCamera, DepthCameraConfig, DepthNoise, Laser, cast_rays, parse_scene
from depthnav.sim.raycast import FLOOR, HOLE

KINECT = CameraModel.kinect_v1()
SMALL = CameraModel(160, 120, 142.575, 142.575, 79.5, 59.5)


def _scene(*objects):
    return parse_scene({"objects": list(objects)})


FAR_BOX = {"kind": "box", "name": "far", "center": [-50, 0], "size": [1, 1, 1]}


def _cam(scene, camera=KINECT, **kw):
    return DepthCamera(scene, DepthCameraConfig(camera=camera, noise=DepthNoise(enabled=False),
                                                **kw))


def test_floor_depth_per_row_matches_the_thesis_formula_to_the_millimetre():
    """z(v) = h cos(delta) / sin(delta + alpha) on every row and column below the horizon."""
    scene = _scene(FAR_BOX)
    mount = SensorMount.from_degrees(1.25, 30.0)
    frame = _cam(scene).render(mount, 0.0, 0.0, 0.0)
    v = np.arange(KINECT.height)
    expect = floor_depth_m(ray_angle_rad(v, KINECT), mount.height_m, mount.tilt_rad)
    ok = expect <= 8.0
    exp_mm = np.rint(expect[ok] * 1000)
    # every column of a row sees the same floor depth (no roll)
    assert np.all(np.abs(frame[ok].astype(np.int64) - exp_mm[:, None]) <= 1)
    assert np.all(frame[~ok] == 0)  # beyond 8 m: no reading
    assert frame[479, 320] == round(1000 * 1.25 * math.cos(math.atan(239.5 / 570.3))
                                    / math.sin(math.atan(239.5 / 570.3) + math.radians(30)))


@pytest.mark.parametrize("h, tilt", [(0.3, 0.0), (0.6, 15.0), (1.0, 45.0), (1.5, 25.0)])
def test_floor_depth_for_other_mounts(h, tilt):
    scene = _scene(FAR_BOX)
    mount = SensorMount.from_degrees(h, tilt)
    z = _cam(scene, SMALL, min_depth_m=0.0, max_depth_m=1e3).hits(mount, 2.0, -1.0, 0.7).t
    expect = floor_depth_m(ray_angle_rad(np.arange(SMALL.height), SMALL), h, mount.tilt_rad)
    fin = np.isfinite(expect)
    assert np.allclose(z[fin], expect[fin][:, None], rtol=1e-9, atol=1e-9)
    assert np.all(np.isinf(z[~fin]))



def _independent_floor_rays(camera, height_m, tilt_rad, roll_rad, pixel_rays=None):
    """Floor-frame rays built by hand, not with the production ``floor_rays``: the rows of
    R (floor axes in optical coordinates) are up = (-sin r cos t, -cos r cos t, -sin t)
    (tilt t down, roll r right side down), left = (-cos r, sin r, 0) (horizontal, so
    orthogonal to the optical axis' vertical plane), forward = left x up."""
    ct, st, cr, sr = math.cos(tilt_rad), math.sin(tilt_rad), math.cos(roll_rad), math.sin(roll_rad)
    up = np.array([-sr * ct, -cr * ct, -st])
    left = np.array([-cr, sr, 0.0])
    fwd = np.cross(left, up)
    if pixel_rays is None:
        v, u = np.mgrid[0:camera.height, 0:camera.width].astype(float)
        pixel_rays = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy,
                               np.ones_like(u)], axis=-1)
    return pixel_rays @ np.stack([fwd, left, up]).T


def test_independent_rays_are_a_rotation_of_the_pinhole_rays():
    r = _independent_floor_rays(SMALL, 1.0, math.radians(25.0), math.radians(4.0))
    v, u = np.mgrid[0:SMALL.height, 0:SMALL.width].astype(float)
    norm = np.sqrt(((u - SMALL.cx) / SMALL.fx) ** 2 + ((v - SMALL.cy) / SMALL.fy) ** 2 + 1)
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), norm, rtol=1e-12)
    # the optical axis points forward and down by the tilt, with no sideways part, and the
    # production rotation agrees with the hand-built one
    t, rr = math.radians(25.0), math.radians(4.0)
    axis = _independent_floor_rays(SMALL, 1.0, t, rr, np.array([[0.0, 0.0, 1.0]]))[0]
    np.testing.assert_allclose(axis, [math.cos(t), 0.0, -math.sin(t)], atol=1e-12)
    from depthnav.geometry.rays import floor_rays

    np.testing.assert_allclose(floor_rays(SMALL, SensorMount(1.0, t, rr)), r, atol=1e-12)

def test_floor_with_roll_matches_the_mount_plane():
    """With roll, a pixel's floor depth is -h / ray_z of its floor-frame ray."""
    scene = _scene(FAR_BOX)
    mount = SensorMount.from_degrees(0.8, 20.0, 3.0)
    rays = _independent_floor_rays(SMALL, 0.8, math.radians(20.0), math.radians(3.0))
    expect = np.where(rays[..., 2] < 0, 0.8 / -np.minimum(rays[..., 2], -1e-300), np.inf)
    z = _cam(scene, SMALL).hits(mount).t
    assert np.allclose(z, expect, rtol=1e-9)


def test_box_face_at_its_distance():
    """A level camera facing a box face 2.0 m ahead reads exactly 2.0 m on the whole face."""
    scene = _scene({"kind": "box", "name": "b", "center": [2.5, 0.0], "size": [1.0, 1.0, 1.0]})
    mount = SensorMount.from_degrees(0.5, 0.0)
    frame = _cam(scene).render(mount, 0.0, 0.0, 0.0)
    # the face spans |y| <= 0.5 and 0 <= z <= 1: pixels with |u - cx| < fx * 0.5 / 2 etc.
    assert frame[239, 319] == 2000
    half_u = int(570.3 * 0.5 / 2.0) - 1
    assert np.all(frame[100:380, 320 - half_u:320 + half_u] == 2000)
    hits = _cam(scene).hits(mount)
    assert hits.cos_incidence[239, 319] == pytest.approx(1.0)
    assert scene.part_names[hits.part[239, 319]] == "b/box"
    assert hits.part[479, 0] == FLOOR


def test_yawed_box_corner_is_nearest():
    """A cube yawed 45 deg shows its vertical edge at distance d - s/sqrt(2)."""
    scene = _scene({"kind": "box", "name": "b", "center": [3.0, 0.0], "size": [0.5, 0.5, 2.0],
                    "yaw_deg": 45})
    z = _cam(scene).hits(SensorMount.from_degrees(1.0, 0.0)).t
    # pixel centres sit half a pixel beside the edge, where the faces recede by |y| (45 deg)
    d0 = 3.0 - 0.5 / math.sqrt(2)
    assert z[239, 319:321].min() == pytest.approx(d0 / (1 - 0.5 / 570.3), abs=1e-6)


def test_cylinder_silhouette_and_depth():
    """Cylinder radius r at distance D: centre depth D - r; silhouette
    |u - cx| <= fx tan(asin(r / D))."""
    r, d = 0.2, 2.0
    scene = _scene({"kind": "cylinder", "name": "c", "center": [d, 0.0], "radius": r,
                    "height": 2.0})
    hits = _cam(scene).hits(SensorMount.from_degrees(1.0, 0.0))
    row = hits.part[239] == 0
    cols = np.flatnonzero(row)
    half = 570.3 * math.tan(math.asin(r / d))
    assert cols.min() == math.ceil(319.5 - half) and cols.max() == math.floor(319.5 + half)
    # pixel centres nearest the axis: depth D - r to 1e-4
    assert hits.t[239, 319] == pytest.approx(d - r, abs=1e-4)
    # the top cap is above the camera: rows above the horizon see the cylinder side only
    assert np.all(hits.part[:, 100] != 0)


def test_culling_keeps_every_hit_of_a_full_scan():
    """The projected-rectangle culling gives the same image as testing every pixel."""
    from depthnav.sim import _raycast_kernels as K
    from depthnav.sim import load_scene
    from depthnav.sim.raycast import kernel_holes, kernel_prims
    scene = load_scene("table_room")
    cam = _cam(scene)
    mount = SensorMount.from_degrees(1.25, 30.0)
    for pose in ((0.1, 0.0, 0.0), (2.0, -1.5, 2.0), (-1.0, 2.0, -0.8), (4.4, 0.0, 3.1)):
        fast = cam.hits(mount, *pose)
        prims, holes = kernel_prims(scene), kernel_holes(scene)
        rects = np.tile(np.array([0, 639, 0, 479], np.int64), (len(prims), 1))
        t = np.empty((480, 640))
        part = np.empty((480, 640), np.int32)
        cs = np.empty((480, 640), np.float32)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        K.render_kernel(cam.rays(mount), pose[0], pose[1], 1.25, c, s, prims, rects, holes,
                        t, part, cs)
        assert np.array_equal(fast.part, part)
        assert np.array_equal(fast.t, t)


def test_hole_bottom_walls_and_steps_straight_down():
    scene = _scene({"kind": "stairs_down", "name": "s", "center": [0, 0], "width": 1.0,
                    "steps": 3, "rise": 0.2, "run": 0.3, "landing": 0.5})
    down = np.array([[0.0, 0.0, -1.0]])
    for x, expect, part in ((-0.5, 1.0, FLOOR), (0.15, 1.2, 0), (0.45, 1.4, 1), (1.1, 1.6, HOLE)):
        h = cast_rays(scene, (x, 0.0, 1.0), down)
        assert h.t[0] == pytest.approx(expect)
        assert h.part[0] == part
    # a ray into the pit toward its far wall hits the wall (a hole wall, not the floor)
    h = cast_rays(scene, (1.0, 0.0, 0.1), np.array([[1.0, 0.0, -0.5]]))
    assert h.part[0] == HOLE and h.t[0] == pytest.approx(0.4)


def test_laser_and_depth_camera_agree_on_a_wall():
    """Level camera and laser at the same height: converted depth scan = laser ranges."""
    scene = _scene({"kind": "wall", "name": "w", "from": [3.0, -5.0], "to": [3.0, 5.0],
                    "thickness": 0.1})
    mount = SensorMount.from_degrees(0.25, 0.0)
    depth = _cam(scene).render(mount, 0.0, 0.0, 0.0)
    conv = DepthToScan(KINECT, ScanConfig(range_max_m=6.0, scan_height=1), mount)
    dscan = conv.convert(depth)
    from depthnav.sim import LaserConfig

    lscan = Laser(scene, LaserConfig(noise=False)).scan(0.0, 0.0, 0.25, 0.0)
    fin = np.isfinite(dscan.ranges)
    assert fin.sum() > 500
    a = dscan.angles()[fin]
    laser_r = np.interp(a, lscan.angles(), lscan.ranges.astype(np.float64))
    true_r = 2.95 / np.cos(a)
    assert np.abs(laser_r - true_r).max() < 2e-3  # interpolation between beams
    assert np.abs(dscan.ranges[fin] - laser_r).max() < 0.01


def test_float32_and_uint16_frames_agree():
    from depthnav.sim import load_scene

    cam = DepthCamera(load_scene("table_room"))
    m = SensorMount.from_degrees(1.25, 30.0)
    u16 = cam.render(m, 0.1, 0.0, 0.0, noise=False)
    f32 = cam.render(m, 0.1, 0.0, 0.0, noise=False, encoding="32FC1")
    assert f32.dtype == np.float32 and u16.dtype == np.uint16
    assert np.array_equal(np.isnan(f32), u16 == 0)
    ok = u16 > 0
    assert np.abs(f32[ok] * 1000 - u16[ok]).max() <= 0.5 + 1e-3


def _reference_render(scene, origin, dirs):
    """Plain NumPy ray cast (slab test for boxes, quadratic for cylinders, floor + holes)."""
    from depthnav.sim import Box

    o = np.asarray(origin, dtype=np.float64)
    d = dirs.reshape(-1, 3)
    n = d.shape[0]
    best = np.full(n, np.inf)
    part = np.full(n, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
    px, py = o[0] + tf * d[:, 0], o[1] + tf * d[:, 1]
    in_hole = np.zeros(n, bool)
    for h in scene.holes:
        in_hole |= h.contains(px, py) & np.isfinite(tf)
    floor = np.isfinite(tf) & ~in_hole
    best[floor], part[floor] = tf[floor], FLOOR
    for i, p in enumerate(scene.primitives):
        if isinstance(p, Box):
            c, s = math.cos(p.yaw_rad), math.sin(p.yaw_rad)
            lo = np.array([c * (o[0] - p.cx_m) + s * (o[1] - p.cy_m),
                           -s * (o[0] - p.cx_m) + c * (o[1] - p.cy_m), o[2]])
            ld = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)
            lo_b = np.array([-p.sx_m / 2, -p.sy_m / 2, p.z_min_m])
            hi_b = np.array([p.sx_m / 2, p.sy_m / 2, p.z_max_m])
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (lo_b - lo) / ld
                t2 = (hi_b - lo) / ld
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
            t = np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)
        else:
            qx, qy = o[0] - p.cx_m, o[1] - p.cy_m
            a = d[:, 0] ** 2 + d[:, 1] ** 2
            b = qx * d[:, 0] + qy * d[:, 1]
            cc = qx * qx + qy * qy - p.radius_m**2
            disc = b * b - a * cc
            with np.errstate(invalid="ignore", divide="ignore"):
                ts = (-b - np.sqrt(disc)) / a
            z = o[2] + ts * d[:, 2]
            t = np.where((disc >= 0) & (ts > 0) & (z >= p.z_min_m) & (z <= p.z_max_m), ts, np.inf)
            with np.errstate(invalid="ignore", divide="ignore"):
                tc = np.where(d[:, 2] < 0, (p.z_max_m - o[2]) / d[:, 2], np.inf)
            inside = (qx + tc * d[:, 0]) ** 2 + (qy + tc * d[:, 1]) ** 2 <= p.radius_m**2
            t = np.where(inside & (tc > 0) & (tc < t), tc, t)
        closer = t < best
        best[closer], part[closer] = t[closer], i
    return best.reshape(dirs.shape[:-1]), part.reshape(dirs.shape[:-1])


@pytest.mark.parametrize("scene_name, pose", [
    ("table_room", (0.1, 0.0, 0.0)), ("table_room", (3.0, 1.0, -2.5)),
    ("hospital", (8.0, 1.1, 1.4)), ("two_rooms_door", (1.0, 2.0, 0.1))])
def test_kernel_matches_a_numpy_reference(scene_name, pose):
    from depthnav.sim import load_scene

    scene = load_scene(scene_name)
    mount = SensorMount.from_degrees(1.25, 30.0, 2.0)
    hits = _cam(scene, SMALL).hits(mount, *pose)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    r = _independent_floor_rays(SMALL, 1.25, math.radians(30.0), math.radians(2.0))
    world = np.stack([c * r[..., 0] - s * r[..., 1], s * r[..., 0] + c * r[..., 1], r[..., 2]],
                     axis=-1)
    t_ref, part_ref = _reference_render(scene, (pose[0], pose[1], 1.25), world)
    assert np.allclose(hits.t, t_ref, rtol=1e-9, atol=1e-9)
    same = hits.part == part_ref
    # parts may differ only where two surfaces meet at the same depth (shared faces, edges)
    assert same.mean() > 0.995


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(h=st.floats(0.3, 1.5), tilt=st.floats(0.0, 45.0), roll=st.floats(-3.0, 3.0),
       yaw=st.floats(-math.pi, math.pi), noise=st.booleans())
def test_floor_only_frames_give_no_obstacle_for_any_mount(h, tilt, roll, yaw, noise):
    """Rendered floor -> exact converter with the true mount: no obstacle without noise; with
    Kinect noise only rare outliers (a 4-5 sigma depth error lifts a far floor pixel above the
    5 cm margin)."""
    scene = _scene(FAR_BOX)
    mount = SensorMount.from_degrees(h, tilt, roll)
    cam = DepthCamera(scene, DepthCameraConfig(camera=SMALL))
    frame = cam.render(mount, 0.0, 0.0, yaw, noise=noise, rng=1)
    conv = DepthToScan(SMALL, ScanConfig(range_max_m=4.0), mount)
    r = conv.convert(frame).ranges
    if noise:
        assert np.isfinite(r).mean() < 0.05
    else:
        assert not np.isfinite(r).any()


def test_distorted_camera_rays_follow_the_lens_model():
    """With plumb_bob distortion every pixel is ray cast along its undistorted ray."""
    cam = CameraModel(160, 120, 142.575, 142.575, 79.5, 59.5, distortion=(0.1, -0.05, 0, 0, 0))
    mount = SensorMount.from_degrees(0.9, 35.0)
    z = _cam(_scene(FAR_BOX), cam).hits(mount).t
    # the lens model's undistorted pixel rays, rotated by hand (not by floor_rays)
    rz = _independent_floor_rays(cam, 0.9, math.radians(35.0), 0.0, cam.pixel_rays)[..., 2]
    expect = np.where(rz < 0, 0.9 / -np.minimum(rz, -1e-300), np.inf)
    assert np.allclose(z, expect, rtol=1e-9)
    plain = _cam(_scene(FAR_BOX), SMALL).hits(mount).t
    assert np.abs(z - plain)[np.isfinite(z)].max() > 0.05  # the lens model matters
