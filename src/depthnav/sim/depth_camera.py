"""Simulated depth camera (Kinect v1 model) with a seedable noise model.

The camera is a pinhole :class:`~depthnav.geometry.camera.CameraModel` whose optical centre
sits at world ``(x, y, mount.height_m)`` with the mount's tilt and roll; ``yaw_rad`` is the
heading of the camera's floor frame (optical axis projected on the floor).  A frame holds for
every pixel the optical-axis depth z of the first surface its ray hits (not the ray length).

Noise model (:class:`DepthNoise`, each part switchable, all draws from one
``numpy.random.Generator``):

* axial noise with the total standard deviation of Nguyen, Izadi & Lovell (2012)
  ``sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2`` m - the quantisation below is part of that total:
  the Gaussian part is ``sqrt(sigma^2 - q^2 / 12)``;
* depth quantisation in disparity steps of ``1/8`` px with a 7.5 cm baseline, so the depth step
  ``q(z) = z^2 / (8 f b)`` grows with z^2 (2.9 mm at 1 m, 26 mm at 3 m); ``f`` is the focal
  length of the disparity measurement (``disparity_fx_px``, the Kinect's native 570.3 px, so a
  downscaled image keeps the sensor's steps; None: the camera's fx);
* lateral jitter: each pixel reads its left/right (up/down) neighbour with probability
  ``lateral_sigma_px^2 / 2`` per side and axis (standard deviation ``lateral_sigma_px``);
* missing readings at depth edges (a jump to a 4-neighbour above ``max(edge_jump_m,
  edge_jump_frac z)``, dropped with probability ``edge_dropout``) and on grazing surfaces
  (incidence angle from ``grazing_start_deg``, where none drop, rising linearly to all at
  ``grazing_full_deg``);
* no reading under ``min_depth_m`` (0.5) or beyond ``max_depth_m`` (8.0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_positive, require_range
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_rays
from depthnav.sim import _raycast_kernels as K  # numba (sim.raycast loads it too)
from depthnav.sim.raycast import Hits, kernel_holes, kernel_prims, render_hits
from depthnav.sim.scene import Scene

__all__ = ["DepthCamera", "DepthCameraConfig", "DepthNoise", "axial_sigma_m",
           "quantisation_step_m"]

ENCODINGS = ("16UC1", "32FC1")


@dataclass(frozen=True)
class DepthNoise:
    """Kinect v1 noise parameters (see the module docstring); ``enabled=False`` = exact."""

    enabled: bool = True
    axial_a_m: float = 0.0012
    axial_b_per_m: float = 0.0019
    axial_z0_m: float = 0.4
    quantisation: bool = True
    baseline_m: float = 0.075
    disparity_step_px: float = 0.125
    disparity_fx_px: float | None = 570.3
    lateral_sigma_px: float = 0.5
    edge_jump_m: float = 0.05
    edge_jump_frac: float = 0.03
    edge_dropout: float = 0.6
    grazing_start_deg: float = 75.0
    grazing_full_deg: float = 85.0

    def __post_init__(self) -> None:
        for name in ("axial_a_m", "axial_b_per_m", "lateral_sigma_px", "edge_jump_m",
                     "edge_jump_frac"):
            require_positive(name, getattr(self, name), allow_zero=True)
        require_positive("baseline_m", self.baseline_m)
        require_positive("disparity_step_px", self.disparity_step_px)
        if self.disparity_fx_px is not None:
            require_positive("disparity_fx_px", self.disparity_fx_px)
        require_range("edge_dropout", self.edge_dropout, 0.0, 1.0)
        require_range("lateral_sigma_px", self.lateral_sigma_px, 0.0, 1.0)
        require_range("grazing_start_deg", self.grazing_start_deg, 0.0, 90.0)
        require_range("grazing_full_deg", self.grazing_full_deg, 0.0, 90.0)
        if self.grazing_full_deg < self.grazing_start_deg:
            raise ConfigError(
                f"grazing_full_deg ({self.grazing_full_deg}) must be >= grazing_start_deg "
                f"({self.grazing_start_deg})"
            )


@dataclass(frozen=True)
class DepthCameraConfig:
    """A depth camera: intrinsics, rate, depth limits and noise (defaults: Kinect v1)."""

    camera: CameraModel = field(default_factory=CameraModel.kinect_v1)
    rate_hz: float = 30.0
    min_depth_m: float = 0.5
    max_depth_m: float = 8.0
    noise: DepthNoise = field(default_factory=DepthNoise)
    frame_id: str = "camera_depth_optical_frame"

    def __post_init__(self) -> None:
        require_positive("rate_hz", self.rate_hz)
        lo = require_positive("min_depth_m", self.min_depth_m, allow_zero=True)
        hi = require_positive("max_depth_m", self.max_depth_m)
        if lo >= hi:
            raise ConfigError(f"min_depth_m ({lo:g}) must be < max_depth_m ({hi:g})")


def axial_sigma_m(z_m: np.ndarray | float, noise: DepthNoise | None = None) -> np.ndarray:
    """Model standard deviation of depth at depth ``z_m`` (Nguyen et al. 2012), metres, with
    the coefficients of ``noise`` (None: the defaults)."""
    n = noise or DepthNoise()
    z = np.asarray(z_m, dtype=np.float64)
    return n.axial_a_m + n.axial_b_per_m * (z - n.axial_z0_m) ** 2


def quantisation_step_m(z_m: np.ndarray | float, fx: float | None = None,
                        noise: DepthNoise | None = None) -> np.ndarray:
    """Depth step of one disparity quantum at depth ``z_m``, ``z^2 step / (f b)``, metres
    (``f = noise.disparity_fx_px``, or ``fx`` when that is None)."""
    n = noise or DepthNoise()
    if n.disparity_fx_px is not None:
        fx = n.disparity_fx_px
    if fx is None:
        raise ConfigError("quantisation_step_m needs fx when disparity_fx_px is None")
    z = np.asarray(z_m, dtype=np.float64)
    return z * z * n.disparity_step_px / (fx * n.baseline_m)


class DepthCamera:
    """Renders depth frames of a scene.

    Parameters
    ----------
    scene : Scene
    config : DepthCameraConfig, optional
        Defaults to a Kinect v1 with noise on.

    Examples
    --------
    >>> from depthnav.sim import DepthCamera, load_scene
    >>> from depthnav.geometry.mount import SensorMount
    >>> cam = DepthCamera(load_scene("table_room"))
    >>> frame = cam.render(SensorMount.from_degrees(1.25, 30.0), 0.1, 0.0, 0.0, noise=False)
    >>> frame.dtype, frame.shape
    (dtype('uint16'), (480, 640))
    """

    def __init__(self, scene: Scene, config: DepthCameraConfig | None = None) -> None:
        self.scene = scene
        self.config = config or DepthCameraConfig()
        self._prims = kernel_prims(scene)
        self._holes = kernel_holes(scene)
        self._rays: dict[SensorMount, np.ndarray] = {}

    @property
    def camera(self) -> CameraModel:
        return self.config.camera

    def rays(self, mount: SensorMount) -> np.ndarray:
        """``floor_rays(camera, mount)`` as a C-contiguous array, cached for 8 mounts."""
        r = self._rays.get(mount)
        if r is None:
            if len(self._rays) >= 8:
                self._rays.pop(next(iter(self._rays)))
            r = np.ascontiguousarray(floor_rays(self.camera, mount), dtype=np.float64)
            self._rays[mount] = r
        return r

    def hits(self, mount: SensorMount, x_m: float = 0.0, y_m: float = 0.0,
             yaw_rad: float = 0.0) -> Hits:
        """Exact ray-cast result (depth z, part index, incidence) for the camera at ``mount``
        on a robot at world ``(x_m, y_m)`` heading ``yaw_rad``."""
        return render_hits(self.scene, self.camera, mount, x_m, y_m, yaw_rad,
                           rays=self.rays(mount), prims=self._prims, holes=self._holes)

    def render(self, mount: SensorMount, x_m: float = 0.0, y_m: float = 0.0,
               yaw_rad: float = 0.0, *, noise: bool | None = None,
               rng: np.random.Generator | int | None = None,
               encoding: str = "16UC1") -> np.ndarray:
        """Render one frame for the optical centre at world ``(x_m, y_m, mount.height_m)``.

        Parameters
        ----------
        mount : SensorMount
            Height, tilt and roll of the camera above the floor.
        x_m, y_m, yaw_rad : float
            World position of the optical centre and heading of its floor frame.
        noise : bool, optional
            Override ``config.noise.enabled``.
        rng : Generator or int seed, optional
            Source of the noise draws (seed 0 when omitted: frames are reproducible).
        encoding : {"16UC1", "32FC1"}
            uint16 millimetres with 0 = no reading, or float32 metres with NaN = no reading.

        Returns
        -------
        ndarray, shape (H, W), uint16 or float32
        """
        return self.frame_from_hits(self.hits(mount, x_m, y_m, yaw_rad), noise=noise, rng=rng,
                                    encoding=encoding)

    def frame_from_hits(self, hits: Hits, *, noise: bool | None = None,
                        rng: np.random.Generator | int | None = None,
                        encoding: str = "16UC1") -> np.ndarray:
        """Turn the ray-cast result ``hits`` into a depth frame: ``noise`` (None: the config's)
        drawn from ``rng`` (a generator or a seed), the range limits, ``encoding`` 16UC1 (mm)
        or 32FC1 (m)."""
        if encoding not in ENCODINGS:
            raise ConfigError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
        cfg = self.config
        use_noise = cfg.noise.enabled if noise is None else bool(noise)
        z = hits.t.astype(np.float32)
        if use_noise:
            g = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
                0 if rng is None else rng)
            z = apply_noise(z, hits.cos_incidence, cfg.noise, self.camera.fx, g)
        valid = (z >= cfg.min_depth_m) & (z <= cfg.max_depth_m)
        if encoding == "32FC1":
            return np.where(valid, z, np.float32(np.nan)).astype(np.float32)
        mm = np.rint(np.where(valid, z, 0.0) * 1000.0)
        return np.clip(mm, 0, 65535).astype(np.uint16)


def apply_noise(z: np.ndarray, cos_inc: np.ndarray, noise: DepthNoise, fx: float,
                rng: np.random.Generator) -> np.ndarray:
    """Apply the Kinect noise model to exact depths ``z`` (metres, inf = no hit).

    ``cos_inc`` is the |cos| of each pixel's incidence angle; ``fx`` is used for the disparity
    steps only when ``noise.disparity_fx_px`` is None.  The draws come from ``rng``
    (four uniform planes and one normal plane per frame), so a seed gives a frame.
    Returns float32 metres with NaN for dropped readings.
    """

    z = np.ascontiguousarray(z, dtype=np.float32)
    cos_inc = np.ascontiguousarray(cos_inc, dtype=np.float32)
    out = np.empty(z.shape, np.float32)
    c0 = math.cos(math.radians(noise.grazing_start_deg))
    c1 = math.cos(math.radians(noise.grazing_full_deg))
    f = noise.disparity_fx_px if noise.disparity_fx_px is not None else fx
    quant_k = f * noise.baseline_m / noise.disparity_step_px if noise.quantisation else 0.0
    uni = rng.random((4, *z.shape), dtype=np.float32)
    gauss = rng.standard_normal(z.shape, dtype=np.float32)
    K.noise_kernel(z, cos_inc, uni, gauss, noise.lateral_sigma_px**2 / 2.0, noise.edge_jump_m,
                   noise.edge_jump_frac, noise.edge_dropout, c0, c1, noise.axial_a_m,
                   noise.axial_b_per_m, noise.axial_z0_m, quant_k, out)
    return out
