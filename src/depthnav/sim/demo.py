"""The thesis' obstacle-detection experiment in the simulator (``depthnav demo``).

ReMeDi stands in ``table_room`` (Kinect at 1.25 m, 30 deg down; Hokuyo laser at 0.25 m).
One depth frame is rendered and converted three ways:

* ``exact``: depthnav's exact per-pixel projection with floor removal and a height band up
  to the robot's height;
* ``no_floor_removal``: the same without floor removal - the floor turns into obstacles;
* ``column``: the thesis' column projection (one bearing per image column) - off-centre
  obstacles in the lower image land at too small bearings;

and compared with the laser scan.  Every scan bin is attributed to the scene part that set
it (through the ray-cast hit of the winning pixel), so the demo can say which sensor saw
which object: the table and desk tops only the depth scan, the chair and table legs the laser.

:func:`run_demo` computes everything (no files, no printing); :func:`save_demo_files` writes
the frame, the scans and the summary; the pictures are drawn in :mod:`depthnav.viz.demo_plots`
(matplotlib stays out of ``sim``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.placement import dead_zone_exact_m
from depthnav.geometry.rays import floor_rays
from depthnav.io.atomic import atomic_path, atomic_write_text
from depthnav.io.scan_files import write_scan
from depthnav.perception.scan import OBSTACLE, DepthToScan, ScanConfig
from depthnav.sim.depth_camera import DepthCamera
from depthnav.sim.laser import Laser
from depthnav.sim.raycast import FLOOR, Hits
from depthnav.sim.recorder import _write_png16
from depthnav.sim.robots import RobotSpec, robot_preset
from depthnav.sim.scene import Box, Scene, load_scene

__all__ = ["DemoResult", "ObjectSighting", "bin_pixels", "part_group",
           "run_demo", "save_demo_files"]

@dataclass(frozen=True)
class ObjectSighting:
    """What each sensor saw of one scene object.

    ``*_parts``: part names (``"table/top"``) that set at least one bin / beam;
    ``*_nearest_m``: nearest return on the object, horizontal distance from base_link
    (inf when unseen); ``true_nearest_m``: distance from base_link to the nearest point of the
    object's footprint between the floor and the robot's height.
    """

    name: str
    laser_parts: tuple[str, ...]
    depth_parts: tuple[str, ...]
    column_parts: tuple[str, ...]
    laser_nearest_m: float
    depth_nearest_m: float
    column_nearest_m: float
    true_nearest_m: float
    in_camera_view: bool
    parts: tuple[str, ...] = ()

    def groups(self) -> list[tuple[str, bool, bool]]:
        """``(group, laser saw it, depth scan saw it)`` per part group ("legs", "top"...)."""
        out: dict[str, list[bool]] = {}
        for p in self.parts:
            g = out.setdefault(part_group(p), [False, False])
            g[0] |= p in self.laser_parts
            g[1] |= p in self.depth_parts
        return [(k, v[0], v[1]) for k, v in out.items()]

    @property
    def laser_saw(self) -> bool:
        return bool(self.laser_parts)

    @property
    def depth_saw(self) -> bool:
        return bool(self.depth_parts)


@dataclass
class DemoResult:
    """Everything the demo computed (see :func:`run_demo`)."""

    scene: Scene
    robot: RobotSpec
    pose: tuple[float, float, float]
    camera_pose: tuple[float, float, float]
    laser_pose: tuple[float, float, float, float]
    depth: np.ndarray
    hits: Hits
    converters: dict[str, DepthToScan]
    scans: dict[str, LaserScan]
    laser_scan: LaserScan
    bin_parts: dict[str, np.ndarray]
    laser_parts: np.ndarray
    objects: list[ObjectSighting]
    floor_false_bins: int
    floor_false_bins_exact: int
    bearing_object: str
    bearing_true_deg: float
    bearing_exact_deg: float
    bearing_column_deg: float
    bearing_range_m: float
    noise: bool
    notes: list[str] = field(default_factory=list)

    def sighting(self, name: str) -> ObjectSighting:
        """The sighting of the scene object ``name`` (KeyError when there is none)."""
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def verdicts(self) -> list[str]:
        """Short statements: parts only the depth scan saw, parts the laser saw."""
        out = []
        for o in self.objects:
            if o.name == "walls":
                continue
            for g, la, de in o.groups():
                if de and not la:
                    out.append(f"{o.name} {g}: depth scan yes, laser no")
                elif la and g == "legs":
                    out.append(f"{o.name} {g}: laser yes"
                               + (", depth scan yes" if de else ""))
        return out

    def summary_lines(self) -> list[str]:
        """The comparison the demo prints (plain text lines)."""
        m = self.robot.camera.mount
        side_cm = (abs(math.radians(self.bearing_column_deg - self.bearing_true_deg))
                   * self.bearing_range_m * 100)
        n_bins = len(self.scans["no_floor_removal"])
        lines = [
            f"scene {self.scene.name}: {len(self.scene.primitives)} primitives; robot "
            f"{self.robot.name} at x={self.pose[0]:g} y={self.pose[1]:g} "
            f"yaw={math.degrees(self.pose[2]):g} deg; Kinect at {m.height_m:g} m, "
            f"{m.tilt_deg:.0f} deg down; laser at {self.laser_pose[2]:g} m; "
            f"noise {'on' if self.noise else 'off'}",
            "",
            "1. floor removal: without it the floor becomes obstacles in "
            f"{self.floor_false_bins} of {n_bins} bins "
            f"(with it: {self.floor_false_bins_exact}).",
            f"2. projection: the off-centre {self.bearing_object} (nearest point "
            f"{self.bearing_range_m:.2f} m away, true bearing {self.bearing_true_deg:+.1f} deg): "
            f"exact {self.bearing_exact_deg:+.1f} deg "
            f"({self.bearing_exact_deg - self.bearing_true_deg:+.1f}), column "
            f"{self.bearing_column_deg:+.1f} deg "
            f"({self.bearing_column_deg - self.bearing_true_deg:+.1f}, "
            f"{side_cm:.0f} cm sideways).",
            "3. detection (nearest return from base_link in m, '-' = not seen):",
            f"   {'object':8s} {'true':>5s} {'laser':>6s} {'depth':>6s} {'column':>6s}  "
            f"{'laser saw':24s} depth scan saw",
        ]

        def f(v: float) -> str:
            return f"{v:6.2f}" if math.isfinite(v) else "     -"

        for o in self.objects:
            if o.name == "walls":
                continue
            gl = ", ".join(g for g, la, _ in o.groups() if la) or "-"
            gd = ", ".join(g for g, _, de in o.groups() if de) or "-"
            if not o.in_camera_view:
                gd += " (not in the camera's view)"
            lines.append(f"   {o.name:8s} {o.true_nearest_m:5.2f} {f(o.laser_nearest_m)} "
                         f"{f(o.depth_nearest_m)} {f(o.column_nearest_m)}  {gl:24s} {gd}")
        lines.append("   => " + "; ".join(self.verdicts()))
        lines.append("")
        lines.extend(self.notes)
        return lines


def part_group(part: str) -> str:
    """``"chair/leg_fl"`` -> ``"legs"``, ``"shelf/board2"`` -> ``"boards"``, ``"table/top"`` ->
    ``"top"``."""
    name = part.split("/", 1)[-1]
    base = name.split("_")[0].rstrip("0123456789")
    return base + "s" if base != name and not base.endswith("s") else base


def _scan_config(robot: RobotSpec, **kw: Any) -> ScanConfig:
    base = ScanConfig(range_min_m=0.5, range_max_m=5.0, obstacle_height_max_m=robot.height_m,
                      output_frame_id="camera_depth_frame")
    return replace(base, **kw)


def _to_base(points: np.ndarray, sensor_pose: tuple[float, float, float],
             pose: tuple[float, float, float]) -> np.ndarray:
    """Sensor-frame (x, y) points -> base_link (x, y) via the world."""
    c, s = math.cos(sensor_pose[2]), math.sin(sensor_pose[2])
    wx = sensor_pose[0] + c * points[:, 0] - s * points[:, 1]
    wy = sensor_pose[1] + s * points[:, 0] + c * points[:, 1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = wx - pose[0], wy - pose[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


def bin_pixels(conv: DepthToScan, depth: np.ndarray, scan: LaserScan) -> np.ndarray:
    """The pixel ``(row, col)`` whose range set each finite bin of ``scan``, (N, 2) int64,
    -1 for bins without a finite range.

    ``conv`` is the converter that made ``scan`` from ``depth``.  Recomputed from public
    geometry (``classify`` and ``floor_rays``): among the obstacle
    pixels, one whose range equals the bin's (within 0.5 mm) and whose bearing lies within
    three degrees of the bin's.
    """

    cam, mount = conv.camera, conv.mount
    labels = conv.classify(depth)
    rows, cols = np.nonzero(labels == OBSTACLE)
    z = depth[rows, cols].astype(np.float64)
    if depth.dtype == np.uint16:
        z = z / 1000.0
    if conv.config.projection == "exact":
        ray = floor_rays(cam, mount, cols.astype(np.float64), rows.astype(np.float64))
        r = z * np.hypot(ray[:, 0], ray[:, 1])
        theta = np.arctan2(ray[:, 1], ray[:, 0])
    else:
        xn, yn = cam.normalized_coords(cols.astype(np.float64), rows.astype(np.float64))
        delta = np.arctan(yn)
        a = mount.tilt_rad
        rowf = np.cos(delta + a) / np.cos(delta) if conv.config.tilt_compensation else 1.0
        r = z * rowf * np.sqrt(1.0 + xn**2)
        theta = np.arctan(-xn)
    order = np.argsort(r)
    r, theta, rows, cols = r[order], theta[order], rows[order], cols[order]
    out = np.full((len(scan), 2), -1, dtype=np.int64)
    angles = scan.angles()
    tol_th = math.radians(3.0)
    for i in np.flatnonzero(np.isfinite(scan.ranges)):
        ri = float(scan.ranges[i])
        lo, hi = np.searchsorted(r, [ri - 5e-4, ri + 5e-4])
        if hi <= lo:
            continue
        d = np.abs(theta[lo:hi] - angles[i])
        k = int(np.argmin(d))
        if d[k] <= tol_th:
            out[i] = (rows[lo + k], cols[lo + k])
    return out


def _bin_parts(conv: DepthToScan, depth: np.ndarray, scan: LaserScan, hits: Hits
               ) -> np.ndarray:
    """Scene part behind each bin: the winning pixel's ray-cast part, or - where the
    measured depth differs from the exact one (lateral jitter at an edge) - the 3 x 3
    neighbour whose exact depth is closest to the measurement."""
    pix = bin_pixels(conv, depth, scan)
    out = np.full(len(pix), -1, dtype=np.int64)
    ok = pix[:, 0] >= 0
    r, c = pix[ok, 0], pix[ok, 1]
    zm = depth[r, c].astype(np.float64) / 1000.0 if depth.dtype == np.uint16 else depth[r, c]
    h, w = hits.t.shape
    best = np.full(len(r), np.inf)
    part = np.full(len(r), -1, dtype=np.int64)
    for dr in (0, -1, 1):
        for dc in (0, -1, 1):
            rr = np.clip(r + dr, 0, h - 1)
            cc = np.clip(c + dc, 0, w - 1)
            err = np.abs(hits.t[rr, cc] - zm) + 1e-3 * (abs(dr) + abs(dc))
            better = err < best
            best[better] = err[better]
            part[better] = hits.part[rr, cc][better]
    out[ok] = part
    return out


def _footprint_distance(scene: Scene, idx: list[int], x: float, y: float) -> float:
    best = math.inf
    p0 = np.array([x, y])
    for i in idx:
        prim = scene.primitives[i]
        if isinstance(prim, Box):
            poly = prim.corners_xy()
            c, s = math.cos(prim.yaw_rad), math.sin(prim.yaw_rad)
            d = p0 - (prim.cx_m, prim.cy_m)
            lx, ly = c * d[0] + s * d[1], -s * d[0] + c * d[1]
            if abs(lx) <= prim.sx_m / 2 and abs(ly) <= prim.sy_m / 2:
                return 0.0
            a, b = poly, np.roll(poly, -1, axis=0)
            ab = b - a
            t = np.clip(np.einsum("ij,ij->i", p0 - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
            best = min(best, float(np.min(np.hypot(*(a + t[:, None] * ab - p0).T))))
        else:
            best = min(best, max(0.0, math.hypot(x - prim.cx_m, y - prim.cy_m) - prim.radius_m))
    return best


def run_demo(scene: str | Scene = "table_room", robot: str | RobotSpec = "remedi",
             pose: tuple[float, float, float] | None = None, *, noise: bool = True,
             seed: int = 0, bearing_object: str = "box") -> DemoResult:
    """Render, convert and compare (no files written).

    Parameters
    ----------
    scene, robot : name or object
        Default ``table_room`` and ``remedi`` (Kinect at 1.25 m, 30 deg down).
    pose : (x, y, yaw), optional
        Robot pose; default the scene's start.
    noise : bool
        Kinect / laser noise (seeded by ``seed``).
    bearing_object : str
        The off-centre object whose bearing the exact and column projections are compared on.
    """
    sc = load_scene(scene) if isinstance(scene, str) else scene
    spec = robot_preset(robot) if isinstance(robot, str) else robot
    if spec.laser is None:
        raise ConfigError(f"the demo compares with a laser; robot {spec.name!r} has none")
    pose = sc.start if pose is None else pose
    rng = np.random.default_rng(seed)
    cam = DepthCamera(sc)
    cpose = spec.camera.world_pose(pose)
    mount = spec.camera.mount
    hits = cam.hits(mount, *cpose)
    depth = cam.frame_from_hits(hits, noise=noise, rng=rng)
    lx, ly, lyaw = spec.laser.world_pose(pose)
    lpose = (lx, ly, spec.laser.z_m, lyaw)
    laser = Laser(sc)
    lhits = laser.hits(*lpose)
    lscan = laser.scan_from_hits(lhits, noise=noise, rng=rng)

    camera = cam.camera
    convs = {
        "exact": DepthToScan(camera, _scan_config(spec), mount),
        "no_floor_removal": DepthToScan(camera, _scan_config(spec, ground_remove=False), mount),
        "column": DepthToScan(camera, _scan_config(spec, projection="column"), mount),
    }
    scans = {k: c.convert(depth) for k, c in convs.items()}
    bins = {k: _bin_parts(c, depth, scans[k], hits) for k, c in convs.items()}
    lparts = np.where(np.isfinite(lscan.ranges), lhits.part, -1)

    floor_false = int(np.sum(bins["no_floor_removal"] == FLOOR))
    floor_false_exact = int(np.sum(bins["exact"] == FLOOR))

    # per-object sightings, distances from base_link
    cam_xy = (cpose[0], cpose[1], cpose[2])
    pts = {k: _to_base(_scan_points(s), cam_xy, pose) for k, s in scans.items()}
    lpts = _to_base(_scan_points(lscan), (lx, ly, lyaw), pose)
    in_view = _objects_in_view(sc, hits.part)
    objects = []
    for oi, obj in enumerate(sc.objects):
        prims = set(obj.primitives)

        def seen(parts: np.ndarray, points: np.ndarray, prims: set[int] = prims
                 ) -> tuple[tuple[str, ...], float]:
            fin = parts >= 0
            sel = np.zeros(len(parts), bool)
            sel[fin] = np.isin(parts[fin], list(prims))
            names = tuple(sorted({sc.part_names[int(p)] for p in parts[sel]}))
            if not sel.any():
                return names, math.inf
            return names, float(np.min(np.hypot(*points[sel].T)))

        lp, ln = seen(lparts[np.isfinite(lscan.ranges)], lpts)
        fin_e = np.isfinite(scans["exact"].ranges)
        dp, dn = seen(bins["exact"][fin_e], pts["exact"])
        fin_c = np.isfinite(scans["column"].ranges)
        cp, cn = seen(bins["column"][fin_c], pts["column"])
        band = [i for i in obj.primitives
                if sc.primitives[i].z_min_m < spec.height_m and sc.primitives[i].z_max_m > 0]
        true_d = _footprint_distance(sc, band, pose[0], pose[1])
        objects.append(ObjectSighting(obj.name, lp, dp, cp, ln, dn, cn, true_d,
                                      bool(in_view[oi]),
                                      tuple(sc.part_names[i] for i in band)))

    # bearing of the off-centre object: true nearest point vs the scans' nearest bins
    obj = sc.object(bearing_object)
    rays = floor_rays(camera, mount)
    z = hits.t
    on = np.isin(hits.part, list(obj.primitives)) & np.isfinite(z)
    p = rays[on] * z[on][:, None]
    rng_h = np.hypot(p[:, 0], p[:, 1])
    k = int(np.argmin(rng_h))
    true_b = math.degrees(math.atan2(p[k, 1], p[k, 0]))
    true_r = float(rng_h[k])

    def nearest_bearing(name: str) -> float:
        s = scans[name]
        sel = np.isin(bins[name], list(obj.primitives)) & np.isfinite(s.ranges)
        if not sel.any():
            return math.nan
        i = np.flatnonzero(sel)[np.argmin(s.ranges[sel])]
        return math.degrees(s.angles()[i])

    notes = [
        "laser (black) sees only its plane at "
        f"{spec.laser.z_m:g} m: legs and panels, not the table or desk tops;",
        "the converted depth scan (blue) sees the tops and seats but only within the Kinect's "
        f"{math.degrees(camera.fov_h_rad):.0f} deg and beyond its "
        f"{dead_zone_exact_m(camera, mount):.2f} m floor dead zone.",
    ]
    return DemoResult(
        scene=sc, robot=spec, pose=pose, camera_pose=cpose, laser_pose=lpose, depth=depth,
        hits=hits, converters=convs, scans=scans, laser_scan=lscan, bin_parts=bins,
        laser_parts=lparts, objects=objects, floor_false_bins=floor_false,
        floor_false_bins_exact=floor_false_exact, bearing_object=bearing_object,
        bearing_true_deg=true_b, bearing_exact_deg=nearest_bearing("exact"),
        bearing_column_deg=nearest_bearing("column"), bearing_range_m=true_r, noise=noise,
        notes=notes,
    )


def _scan_points(scan: LaserScan) -> np.ndarray:
    """(x, y) of every finite bin (same order as the finite bins), scan frame."""
    return scan.to_points()


def _objects_in_view(scene: Scene, part_img: np.ndarray) -> np.ndarray:
    seen = np.unique(part_img[part_img >= 0])
    out = np.zeros(len(scene.objects), bool)
    idx = scene.object_index[seen]
    out[idx[idx >= 0]] = True
    return out


# ====================================================================== files
def save_demo_files(result: DemoResult, out_dir: str | Path) -> list[Path]:
    """Write the demo ``result``: ``depth.png`` (16UC1 mm), ``laser_scan.json``,
    ``depth_scan.json`` (exact) and ``summary.txt`` into ``out_dir`` (created); returns the
    paths.  The pictures are drawn by
    ``depthnav.viz.demo_plots`` (matplotlib lives in viz)."""

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "depth.png") as tmp:
        _write_png16(tmp, result.depth)
    write_scan(out / "laser_scan.json", result.laser_scan)
    write_scan(out / "depth_scan.json", result.scans["exact"])
    atomic_write_text(out / "summary.txt", "\n".join(result.summary_lines()) + "\n")
    return [out / "depth.png", out / "laser_scan.json", out / "depth_scan.json",
            out / "summary.txt"]
