"""``depthnav bench sim``: simulator speed on table_room.

Times, one core, on ``table_room`` with ReMeDi's Kinect (1.25 m, 30 deg down) at poses along
a 360 deg turn: a 640 x 480 depth frame without noise (ray cast + uint16 conversion) and with
the Kinect noise model, a laser scan (667 beams), and a robot step without rendering.
Reports median and p10 (the faster tail) in ms; targets (issue 3): frame <= 30 ms, scan
<= 2 ms.  The first call compiles / loads the numba kernels (reported separately).
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np

__all__ = ["add_arguments", "run", "measure"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of this bench to ``p`` (its ``depthnav bench`` subcommand parser)."""
    p.add_argument("--frames", type=int, default=100, help="frames / scans timed per case (100)")
    p.add_argument("--scene", default="table_room", help="scene (table_room)")
    p.add_argument("--seed", type=int, default=0)


def _stats(ts: list[float]) -> tuple[float, float]:
    a = np.asarray(ts) * 1e3
    return float(np.median(a)), float(np.percentile(a, 10))


def measure(scene_name: str = "table_room", n: int = 100, seed: int = 0) -> dict[str, object]:
    """Run the timings; returns ``{case: (median_ms, p10_ms)}`` plus ``first_call_s`` and
    ``primitives``.

    Parameters
    ----------
    scene_name : str
        The simulator scene (:func:`depthnav.sim.scene.load_scene`).
    n : int
        Poses (frames, scans, steps) timed per case, along a 360 deg turn.
    seed : int
        Seed of the noise.
    """
    from depthnav.sim.depth_camera import DepthCamera
    from depthnav.sim.laser import Laser
    from depthnav.sim.robots import RobotSim, robot_preset
    from depthnav.sim.scene import load_scene

    t0 = time.perf_counter()
    scene = load_scene(scene_name)
    spec = robot_preset("remedi")
    cam = DepthCamera(scene)
    laser = Laser(scene)
    mount = spec.camera.mount
    cam.render(mount, 0.1, 0.0, 0.0, noise=True)
    laser.scan(0.25, 0.0, 0.25, 0.0)
    first = time.perf_counter() - t0
    x0, y0, _ = scene.start
    yaws = np.linspace(0, 2 * math.pi, n, endpoint=False)
    rng = np.random.default_rng(seed)
    res: dict[str, object] = {"first_call_s": first, "primitives": len(scene.primitives)}
    for name, noise in (("depth frame, no noise", False), ("depth frame, Kinect noise", True)):
        ts = []
        for yaw in yaws:
            t = time.perf_counter()
            cam.render(mount, x0, y0, float(yaw), noise=noise, rng=rng)
            ts.append(time.perf_counter() - t)
        res[name] = _stats(ts)
    ts = []
    for yaw in yaws:
        t = time.perf_counter()
        laser.scan(x0 + 0.25, y0, 0.25, float(yaw), rng=rng)
        ts.append(time.perf_counter() - t)
    res["laser scan (667 beams)"] = _stats(ts)
    # the same camera rays cast by the compiled kernel and by the plain-NumPy peer
    from depthnav.geometry.rays import floor_rays
    from depthnav.sim._reference import cast_rays_reference
    from depthnav.sim.raycast import render_hits

    model = cam.config.camera
    rays = floor_rays(model, mount)
    poses = yaws[:: max(1, n // 3)][:3]  # the peer takes ~1-2 s a frame
    ts, tp = [], []
    for yaw in poses:
        c, s = math.cos(float(yaw)), math.sin(float(yaw))
        world = np.stack([c * rays[..., 0] - s * rays[..., 1],
                          s * rays[..., 0] + c * rays[..., 1], rays[..., 2]], axis=-1)
        t = time.perf_counter()
        render_hits(scene, model, mount, x0, y0, float(yaw))
        ts.append(time.perf_counter() - t)
        t = time.perf_counter()
        cast_rays_reference(scene, (x0, y0, mount.height_m), world)
        tp.append(time.perf_counter() - t)
    res["ray cast of the frame (depthnav kernel)"] = _stats(ts)
    res["peer: plain-NumPy ray cast, same rays"] = _stats(tp)
    sim = RobotSim(spec, scene, seed=seed)
    ts = []
    for i in range(max(n, 100) * 10):
        t = time.perf_counter()
        sim.step(0.2, 0.3 * math.sin(i * 0.01), 0.01)
        ts.append(time.perf_counter() - t)
    res["robot step (collision check, no rendering)"] = _stats(ts)
    return res


def run(args: argparse.Namespace) -> int:
    """Run the simulator bench with the parsed options ``args`` (those of :func:`add_arguments`);
    prints the figures.

    Returns
    -------
    int
        The exit status: 0.
    """
    import numba

    res = measure(args.scene, args.frames, args.seed)
    print(f"depthnav bench sim: scene {args.scene} ({res['primitives']} primitives), "
          f"640x480 Kinect v1, {args.frames} poses")
    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}")
    print(f"first call (kernel compile/cache load + scene load): {res['first_call_s']:.2f} s")
    print(f"{'case':45s} {'median ms':>10s} {'p10 ms':>8s}")
    for k, v in res.items():
        if isinstance(v, tuple):
            print(f"{k:45s} {v[0]:10.3f} {v[1]:8.3f}")
    ours = res["ray cast of the frame (depthnav kernel)"]
    peer = res["peer: plain-NumPy ray cast, same rays"]
    assert isinstance(ours, tuple) and isinstance(peer, tuple)
    print(f"ray cast: depthnav / NumPy peer = {ours[0] / peer[0]:.3f} "
          f"({peer[0] / ours[0]:.0f}x faster; same run)")
    print("targets: depth frame <= 30 ms median, laser scan <= 2 ms median (one core)")
    return 0
