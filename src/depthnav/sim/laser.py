"""Simulated 2D laser scanner (defaults: Hokuyo URG-04LX).

The scanner's beams lie in the horizontal plane at the mount height, so it sees exactly what
crosses that plane.  Beam ``i`` points at ``angle_min + i * angle_increment`` about z from the
scanner's heading (counter-clockwise positive, REP 103).  Ranges follow REP 117: ``+inf``
nothing within ``range_max``, ``-inf`` closer than ``range_min``.

Noise (seedable, switchable): Gaussian with standard deviation ``accuracy_m / 2`` up to 1 m
and ``accuracy_frac / 2`` of the range beyond (the data sheet's +-30 mm / 3 % read as a
2-sigma bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.laserscan import LaserScan
from depthnav.core.validate import require_int_range, require_positive
from depthnav.sim.raycast import Hits, cast_rays, kernel_holes, kernel_prims
from depthnav.sim.scene import Scene

__all__ = ["Laser", "LaserConfig"]


@dataclass(frozen=True)
class LaserConfig:
    """Scanner geometry, limits, rate and noise (defaults: URG-04LX, 240 deg, 0.36 deg)."""

    angle_min_rad: float = -math.radians(120.0)
    angle_increment_rad: float = math.radians(0.36)
    n_beams: int = 667
    range_min_m: float = 0.02
    range_max_m: float = 4.0
    rate_hz: float = 10.0
    accuracy_m: float = 0.03
    accuracy_frac: float = 0.03
    noise: bool = True
    frame_id: str = "laser"

    def __post_init__(self) -> None:
        require_positive("angle_increment_rad", self.angle_increment_rad)
        require_int_range("n_beams", self.n_beams, 1, 100000)
        if self.angle_increment_rad * (self.n_beams - 1) > 2 * math.pi + 1e-9:
            raise ConfigError("n_beams * angle_increment_rad must not exceed one turn")
        lo = require_positive("range_min_m", self.range_min_m, allow_zero=True)
        hi = require_positive("range_max_m", self.range_max_m)
        if lo >= hi:
            raise ConfigError(f"range_min_m ({lo:g}) must be < range_max_m ({hi:g})")
        require_positive("rate_hz", self.rate_hz)
        require_positive("accuracy_m", self.accuracy_m, allow_zero=True)
        require_positive("accuracy_frac", self.accuracy_frac, allow_zero=True)

    @property
    def angle_max_rad(self) -> float:
        return self.angle_min_rad + (self.n_beams - 1) * self.angle_increment_rad

    def angles(self) -> np.ndarray:
        """Beam bearings in the scanner frame, rad, shape (n_beams,)."""
        return self.angle_min_rad + self.angle_increment_rad * np.arange(self.n_beams)


class Laser:
    """A 2D laser scanner in a scene.

    Examples
    --------
    >>> from depthnav.sim import Laser, load_scene
    >>> scan = Laser(load_scene("table_room")).scan(0.25, 0.0, 0.25, 0.0, noise=False)
    >>> len(scan), scan.frame_id
    (667, 'laser')
    """

    def __init__(self, scene: Scene, config: LaserConfig | None = None) -> None:
        self.scene = scene
        self.config = config or LaserConfig()
        self._prims = kernel_prims(scene)
        self._holes = kernel_holes(scene)
        a = self.config.angles()
        self._cos, self._sin = np.cos(a), np.sin(a)

    def hits(self, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> Hits:
        """Exact beam hits (distance in metres, part index) for a scanner at world
        ``(x_m, y_m, z_m)`` heading ``yaw_rad``."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        dirs = np.empty((self.config.n_beams, 3))
        dirs[:, 0] = c * self._cos - s * self._sin
        dirs[:, 1] = s * self._cos + c * self._sin
        dirs[:, 2] = 0.0
        return cast_rays(self.scene, (x_m, y_m, z_m), dirs, prims=self._prims,
                         holes=self._holes)

    def scan(self, x_m: float, y_m: float, z_m: float, yaw_rad: float, *,
             noise: bool | None = None, rng: np.random.Generator | int | None = None,
             stamp: int | None = None) -> LaserScan:
        """One scan from a scanner at world ``(x_m, y_m, z_m)`` heading ``yaw_rad``: ``noise``
        (None: the config's) drawn from ``rng`` (a generator or a seed), header ``stamp``
        (ns)."""
        return self.scan_from_hits(self.hits(x_m, y_m, z_m, yaw_rad), noise=noise, rng=rng,
                                   stamp=stamp)

    def scan_from_hits(self, hits: Hits, *, noise: bool | None = None,
                       rng: np.random.Generator | int | None = None,
                       stamp: int | None = None) -> LaserScan:
        """The scan of the beam ``hits`` (:meth:`hits`); ``noise``, ``rng`` and ``stamp`` as
        :meth:`scan` takes them."""
        cfg = self.config
        r = hits.t.astype(np.float64)
        if cfg.noise if noise is None else noise:
            g = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
                0 if rng is None else rng)
            sigma = np.where(r <= 1.0, cfg.accuracy_m / 2, cfg.accuracy_frac / 2 * r)
            fin = np.isfinite(r)
            r = r.copy()
            r[fin] += sigma[fin] * g.standard_normal(int(fin.sum()))
        out = np.where(r > cfg.range_max_m, np.inf, r)
        out = np.where(r < cfg.range_min_m, -np.inf, out)
        return LaserScan(
            angle_min=cfg.angle_min_rad,
            angle_max=cfg.angle_max_rad,
            angle_increment=cfg.angle_increment_rad,
            time_increment=1.0 / cfg.rate_hz / (2 * math.pi / cfg.angle_increment_rad),
            scan_time=1.0 / cfg.rate_hz,
            range_min=cfg.range_min_m,
            range_max=cfg.range_max_m,
            ranges=out.astype(np.float32),
            frame_id=cfg.frame_id,
            stamp=stamp,
        )
