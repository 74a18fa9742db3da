"""Negative obstacles (stairs down, holes, platform edges) from one depth frame and a known mount.

The idea of the thesis' follow-up ``cliff_detector`` (digest section 2), on depthnav's exact
geometry.  Frames: the floor frame of :mod:`depthnav.geometry.mount` (origin on the floor below
the optical centre, x forward, y left, z up, metres).

Evidence, per pixel whose ray descends (``floor_rays(...)[..., 2] < 0``, i.e. the floor should
be visible there):

* the reading lies below the floor by more than ``ground_margin_m + margin_sigmas * sigma_z``
  (``sigma_z`` = the depth noise seen in the point's height), or
* the reading is ``+inf`` ("too far", 32FC1) where the floor would be within ``range_max_m``,
* optionally (``missing_is_cliff``) there is no reading at all where the floor would be within
  ``range_max_m`` (off by default: black floors and sunlight also give no reading).

The image is cut into ``block_size`` x ``block_size`` pixel blocks; a block with at least
``block_points_thresh`` evidence pixels is a cliff block (the thesis' vote), other evidence is
dropped as noise.  Each cliff pixel yields the point where its ray crosses the floor plane
(``z = 0``): the nearest place the drop can begin along that ray, the conservative cliff edge.
The result also carries a LaserScan of the nearest cliff edge per bearing, on the same angle
grid as :class:`depthnav.perception.scan.DepthToScan` (exact projection) for the same camera
and mount, ready for a costmap layer: finite = nearest cliff edge, ``+inf`` = the bin saw
floor and no cliff, NaN = the bin had no usable pixel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.laserscan import LaserScan
from depthnav.core.validate import require_int_range, require_positive
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_rays
from depthnav.io.depth_image import depth_to_metres, infer_encoding
from depthnav.io.params import MOUNT_KEYS, ParamKey, dataclass_keys, key_table, read_ros_params
from depthnav.perception.floor_calibration import depth_sigma_m
from depthnav.perception.scan import ScanConfig, build_tables

__all__ = ["CliffConfig", "CliffDetector", "CliffResult", "parse_cliff_params"]


@renamed_fields({"angle_increment": "angle_increment_rad"})
@dataclass(frozen=True)
class CliffConfig:
    """Parameters of :class:`CliffDetector` (cliff_detector's ROS names in brackets).

    Parameters
    ----------
    range_min_m, range_max_m : float
        Depth readings used, metres; also the scan's range limits [range_min, range_max].
    ground_margin_m : float
        A point this far below the floor (plus the noise term) is evidence [ground_margin].
    margin_sigmas : float
        Noise term: this many standard deviations of the point's height.
    block_size : int
        Side of the voting blocks, pixels [block_size].
    block_points_thresh : int
        Evidence pixels a block needs to count [block_points_thresh].
    row_step, col_step : int
        Use every n-th row / column [depth_img_step_row, depth_img_step_col].
    used_rows : int or None
        Only this many rows from the image bottom [used_depth_height]; None: all.
    missing_is_cliff : bool
        Count pixels without a reading where the floor should be as evidence.
    angle_increment_rad : float or None
        Scan bin width, rad (None: the converter's default, ``2 atan(1 / (2 fx))``).
    output_frame_id : str
        ``frame_id`` of the cliff scan.
    noise_sigma0_m, noise_quad_per_m, noise_z0_m : float
        Depth noise model (see :func:`depthnav.perception.floor_calibration.depth_sigma_m`).
    radial_tolerance_m : float
        Extra drop a pixel needs, growing with the square of its distance from the principal
        point (0 at the centre, this value at the image corners): real depth images are least
        accurate in the corners (lens distortion, depth bias; a flat real floor reads up to
        9 cm low there), and a false cliff is lethal in the costmap.  0 turns it off.
    """

    range_min_m: float = 0.4
    range_max_m: float = 4.0
    ground_margin_m: float = 0.05
    margin_sigmas: float = 3.0
    block_size: int = 8
    block_points_thresh: int = 10
    row_step: int = 1
    col_step: int = 1
    used_rows: int | None = None
    missing_is_cliff: bool = False
    angle_increment_rad: float | None = None
    output_frame_id: str = "camera_depth_frame"
    noise_sigma0_m: float = 0.0012
    noise_quad_per_m: float = 0.0019
    noise_z0_m: float = 0.4
    radial_tolerance_m: float = 0.05

    def __post_init__(self) -> None:
        lo = require_positive("range_min_m", self.range_min_m, allow_zero=True)
        hi = require_positive("range_max_m", self.range_max_m)
        if lo >= hi:
            raise ConfigError(f"range_min_m ({lo}) must be < range_max_m ({hi})")
        object.__setattr__(self, "range_min_m", lo)
        object.__setattr__(self, "range_max_m", hi)
        for name in ("ground_margin_m", "margin_sigmas", "noise_sigma0_m", "noise_quad_per_m",
                     "radial_tolerance_m"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name),
                                                            allow_zero=True))
        for name in ("block_size", "block_points_thresh", "row_step", "col_step"):
            object.__setattr__(self, name, require_int_range(name, getattr(self, name), 1))
        if self.used_rows is not None:
            object.__setattr__(self, "used_rows",
                               require_int_range("used_rows", self.used_rows, 1))
        if self.angle_increment_rad is not None:
            inc = require_positive("angle_increment_rad", self.angle_increment_rad)
            if inc > math.pi / 4:
                raise ConfigError(f"angle_increment_rad must be <= pi/4 rad, got {inc}")
            object.__setattr__(self, "angle_increment_rad", inc)
        if not isinstance(self.missing_is_cliff, bool):
            raise ConfigError(f"missing_is_cliff must be true or false, got "
                              f"{self.missing_is_cliff!r}")

    @classmethod
    def from_ros_params(cls, params: Mapping[str, Any], source: str = ""
                        ) -> tuple[CliffConfig, list[str]]:
        """Config from cliff_detector parameters (ROS 1 flat or ROS 2 layout).

        ``range_min``, ``range_max``, ``ground_margin``, ``block_size``,
        ``block_points_thresh``, ``depth_img_step_row/col``, ``used_depth_height``; depthnav's
        field names too.  ``sensor_mount_height`` / ``sensor_tilt_angle`` are recognised (use
        :meth:`CliffDetector.from_ros_params` to get the mount as well).  Returns the config
        and the warnings (unknown or ineffective keys); a wrong type raises ConfigError.

        Parameters
        ----------
        params : mapping
            The parameter file's mapping.
        source : str
            The file's name, named in warnings and errors.
        """
        values, _, warnings = parse_cliff_params(params, source)
        return cls(**values), warnings

    def sigma_m(self, z_m: np.ndarray | float) -> np.ndarray:
        """The config's depth noise model at depth ``z_m``, metres."""
        return depth_sigma_m(z_m, self.noise_sigma0_m, self.noise_quad_per_m, self.noise_z0_m)


#: cliff_detector keys (the thesis' node) -> CliffConfig fields; depthnav's own field names
#: are accepted too; the mount keys go to ``mount`` (degrees as in the file).
CLIFF_KEYS: dict[str, ParamKey] = key_table(
    dataclass_keys(CliffConfig),
    ParamKey("range_min", "range_min_m", float, "m"),
    ParamKey("range_max", "range_max_m", float, "m"),
    ParamKey("ground_margin", "ground_margin_m", float, "m"),
    ParamKey("block_size", "block_size", int),
    ParamKey("block_points_thresh", "block_points_thresh", int),
    ParamKey("depth_img_step_row", "row_step", int),
    ParamKey("depth_img_step_col", "col_step", int),
    ParamKey("used_depth_height", "used_rows", int, nullable=True),
    ParamKey("angle_increment", "angle_increment_rad", float, "rad", nullable=True),
    MOUNT_KEYS.values(),
)


def parse_cliff_params(params: Mapping[str, Any], source: str = ""
                       ) -> tuple[dict[str, Any], dict[str, float], list[str]]:
    """cliff_detector parameters -> (CliffConfig fields, mount values, warnings).

    Mount values are keyed ``height_m``, ``tilt_deg``, ``roll_deg`` (degrees as in the file).
    Warnings name ``source`` (the file) and the key.

    Parameters
    ----------
    params : mapping
        The parameter file's mapping (ROS 1 flat or ROS 2 layout).
    source : str
        The file's name.
    """
    read = read_ros_params(params, CLIFF_KEYS, source=source)
    return read.group("config"), read.group("mount"), read.warnings


@dataclass(frozen=True)
class CliffResult:
    """Cliff evidence of one frame.

    Attributes
    ----------
    points_floor : ndarray, shape (N, 3), float64
        Where each cliff pixel's ray crosses the floor plane, floor frame, metres (z = 0).
    measured_points : ndarray, shape (N, 3), float64
        The measured points below the floor, floor frame (NaN rows for ``+inf`` / missing).
    pixels : ndarray, shape (N, 2), int64
        ``(u, v)`` of the cliff pixels.
    mask : ndarray, shape (H, W), bool
        Cliff pixels (evidence in voted blocks).
    evidence : ndarray, shape (H, W), bool
        All evidence pixels before the vote.
    scan : LaserScan
        Nearest cliff edge per bearing (see the module docstring).
    n_blocks : int
        Blocks that passed the vote.
    """

    points_floor: np.ndarray
    measured_points: np.ndarray
    pixels: np.ndarray
    mask: np.ndarray = field(repr=False)
    evidence: np.ndarray = field(repr=False)
    scan: LaserScan = field(repr=False)
    n_blocks: int = 0

    def __len__(self) -> int:
        return int(self.points_floor.shape[0])

    @property
    def nearest_m(self) -> float:
        """Horizontal distance of the nearest cliff point, metres (inf when none)."""
        if len(self) == 0:
            return math.inf
        return float(np.min(np.hypot(self.points_floor[:, 0], self.points_floor[:, 1])))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: points (floor frame, m), pixels and the scan."""
        return {
            "frame": "floor (x forward, y left, z up, m)",
            "count": len(self),
            "nearest_m": None if len(self) == 0 else self.nearest_m,
            "points_floor": np.round(self.points_floor, 4).tolist(),
            "pixels": self.pixels.tolist(),
            "n_blocks": self.n_blocks,
            "scan": self.scan.to_dict(),
        }


class CliffDetector:
    """Cliff (negative obstacle) detection for one camera, mount and config.

    Per-pixel rays, bearings and bins are computed once here.

    Parameters
    ----------
    camera : CameraModel
    mount : SensorMount
    config : CliffConfig, optional

    Examples
    --------
    >>> import numpy as np
    >>> from depthnav import CameraModel, SensorMount
    >>> from depthnav.geometry.rays import floor_rays
    >>> cam = CameraModel(160, 120, 142.6, 142.6, 79.5, 59.5)
    >>> mount = SensorMount.from_degrees(0.5, 30.0)
    >>> rays = floor_rays(cam, mount)
    >>> z_floor = 0.5 / -rays[..., 2]                      # flat floor everywhere ...
    >>> x = z_floor * rays[..., 0]
    >>> depth = np.where(x > 1.2, 0.8 / -rays[..., 2], z_floor)  # ... dropping 0.3 m at 1.2 m
    >>> res = CliffDetector(cam, mount).detect(depth.astype(np.float32))
    >>> round(res.nearest_m, 2)
    1.2
    """

    def __init__(self, camera: CameraModel, mount: SensorMount,
                 config: CliffConfig | None = None) -> None:
        self.camera = camera
        self.mount = mount
        self.config = config if config is not None else CliffConfig()
        self._build()

    @classmethod
    def from_ros_params(cls, camera: CameraModel, params: Mapping[str, Any],
                        mount: SensorMount | None = None
                        ) -> tuple[CliffDetector, list[str]]:
        """Detector from cliff_detector parameters; the mount from ``sensor_mount_height``
        (m), ``sensor_tilt_angle`` (deg, positive down) and optional ``sensor_roll_angle``
        unless ``mount`` is given.  Returns the detector and the warnings.

        Parameters
        ----------
        camera : CameraModel
            Intrinsics of the depth images.
        params : mapping
            The cliff_detector parameter mapping.
        mount : SensorMount, optional
            The camera mount; read from ``params`` when None.
        """
        values, m, warnings = parse_cliff_params(params)
        if mount is None:
            if "height_m" not in m or "tilt_deg" not in m:
                raise ConfigError("cliff parameters lack sensor_mount_height / "
                                  "sensor_tilt_angle and no mount was given")
            mount = SensorMount.from_degrees(m["height_m"], m["tilt_deg"],
                                             m.get("roll_deg", 0.0))
        return cls(camera, mount, CliffConfig(**values)), warnings

    def with_mount(self, mount: SensorMount) -> CliffDetector:
        """The same detector for another ``mount`` (tables rebuilt)."""
        return CliffDetector(self.camera, mount, self.config)

    # ------------------------------------------------------------------ tables
    def _build(self) -> None:
        cam, cfg, mount = self.camera, self.config, self.mount
        h, w = cam.shape
        if cfg.block_size > max(h, w):
            raise ConfigError(f"block_size {cfg.block_size} px is larger than the image "
                              f"({w} x {h})")
        r0 = 0 if cfg.used_rows is None else max(0, h - cfg.used_rows)
        self._rows = np.arange(r0, h, cfg.row_step)
        self._cols = np.arange(0, w, cfg.col_step)
        vv, uu = np.meshgrid(self._rows.astype(np.float64), self._cols.astype(np.float64),
                             indexing="ij")
        rays = floor_rays(cam, mount, uu, vv)
        self._rays = rays
        rz = rays[..., 2]
        self._descends = rz < -1e-9
        with np.errstate(divide="ignore"):
            self._z_floor = np.where(self._descends, mount.height_m / np.where(
                self._descends, -rz, 1.0), np.inf)
        self._k = np.hypot(rays[..., 0], rays[..., 1])  # horizontal range per metre of depth
        # squared distance from the principal point, 1 at the farthest image corner
        half_diag2 = max(cam.cx + 0.5, w - 0.5 - cam.cx) ** 2 + \
            max(cam.cy + 0.5, h - 0.5 - cam.cy) ** 2
        self._radial_m = cfg.radial_tolerance_m * (
            (uu - cam.cx) ** 2 + (vv - cam.cy) ** 2) / half_diag2
        self._floor_in_range = self._descends & (self._z_floor * self._k <= cfg.range_max_m)
        # the converter's angle grid (exact projection) for the same camera and mount
        t = build_tables(cam, ScanConfig(range_min_m=cfg.range_min_m, range_max_m=cfg.range_max_m,
                                         angle_increment_rad=cfg.angle_increment_rad), mount)
        self._angle_min, self._inc, self._n_bins = t.angle_min, t.angle_increment, t.n_bins
        # every pixel covers the bins between its left and right edges (as the converter);
        # b0 > b1 marks a pixel that looks backward
        self._b0 = t.b0[np.ix_(self._rows, self._cols)].astype(np.int64)
        self._b1 = t.b1[np.ix_(self._rows, self._cols)].astype(np.int64)
        self._span = int(max(0, (self._b1 - self._b0).max())) if self._b0.size else 0

    # ------------------------------------------------------------------ per frame
    def detect(self, depth: np.ndarray, depth_scale: float | None = None, *,
               encoding: str | None = None, stamp_ns: int | None = None) -> CliffResult:
        """Find cliff evidence in one depth frame (16UC1 / 32FC1, see the module docstring).

        Raises InputError for a frame of the wrong size or dtype.

        Parameters
        ----------
        depth : ndarray, shape (H, W)
            The depth image (uint16 raw units or float32 metres).
        depth_scale : float
            Raw units per metre of a 16UC1 image.
        encoding : str, optional
            ``16UC1`` / ``32FC1`` (inferred from the dtype when None).
        stamp_ns : int
            The frame's stamp, copied into the result's scan.
        """
        cam, cfg, mount = self.camera, self.config, self.mount
        depth = np.asarray(depth)
        cam.check_frame(depth.shape)
        enc = infer_encoding(depth, encoding)
        sub = depth[np.ix_(self._rows, self._cols)]
        z = depth_to_metres(sub, enc, depth_scale).astype(np.float64)
        rz = self._rays[..., 2]
        finite = np.isfinite(z) & (z >= cfg.range_min_m)
        with np.errstate(invalid="ignore"):
            height = np.where(finite, mount.height_m + z * rz, np.nan)
            lim = cfg.ground_margin_m + self._radial_m + cfg.margin_sigmas * cfg.sigma_m(
                np.where(finite, z, 0.0)) * np.abs(rz)
            below = finite & self._descends & (height < -lim)
        too_far = (z == np.inf) & self._floor_in_range
        evidence = below | too_far
        if cfg.missing_is_cliff:
            evidence |= np.isnan(z) & self._floor_in_range
        # drop evidence whose floor crossing lies beyond the range
        evidence &= self._floor_in_range
        # ---- block vote
        bs = cfg.block_size
        gh, gw = evidence.shape
        nbh, nbw = -(-gh // bs), -(-gw // bs)
        pad = np.zeros((nbh * bs, nbw * bs), dtype=np.int32)
        pad[:gh, :gw] = evidence
        counts = pad.reshape(nbh, bs, nbw, bs).sum(axis=(1, 3))
        voted = counts >= cfg.block_points_thresh
        keep = evidence & np.repeat(np.repeat(voted, bs, 0), bs, 1)[:gh, :gw]
        iv, iu = np.nonzero(keep)
        zf = self._z_floor[iv, iu]
        rays = self._rays[iv, iu]
        pts_floor = np.array([0.0, 0.0, mount.height_m]) + zf[:, None] * rays
        pts_floor[:, 2] = 0.0
        zm = np.where(np.isfinite(z[iv, iu]), z[iv, iu], np.nan)
        measured = np.array([0.0, 0.0, mount.height_m]) + zm[:, None] * rays
        pixels = np.stack([self._cols[iu], self._rows[iv]], axis=1).astype(np.int64)
        # ---- scan: nearest cliff edge per bearing
        ranges = np.full(self._n_bins, np.nan, dtype=np.float64)
        seen = (finite | (z == np.inf)) & self._floor_in_range
        sb0, sb1 = self._b0[seen], self._b1[seen]
        r = zf * self._k[iv, iu]
        cb0, cb1 = self._b0[iv, iu], self._b1[iv, iu]
        for k in range(self._span + 1):
            sel = sb0 + k <= sb1
            ranges[sb0[sel] + k] = np.inf
        for k in range(self._span + 1):
            sel = cb0 + k <= cb1
            bins = cb0[sel] + k
            ranges[bins] = np.where(np.isnan(ranges[bins]), np.inf, ranges[bins])
            np.minimum.at(ranges, bins, r[sel])
        ranges = np.where(ranges < cfg.range_min_m, -np.inf, ranges)
        scan = LaserScan(
            angle_min=self._angle_min,
            angle_max=self._angle_min + (self._n_bins - 1) * self._inc,
            angle_increment=self._inc, range_min=cfg.range_min_m, range_max=cfg.range_max_m,
            ranges=ranges.astype(np.float32), frame_id=cfg.output_frame_id, stamp=stamp_ns)
        full_mask = np.zeros(cam.shape, dtype=bool)
        full_mask[self._rows[iv], self._cols[iu]] = True
        ev_full = np.zeros(cam.shape, dtype=bool)
        ev_full[np.ix_(self._rows, self._cols)] = evidence
        return CliffResult(points_floor=pts_floor, measured_points=measured, pixels=pixels,
                           mask=full_mask, evidence=ev_full, scan=scan,
                           n_blocks=int(voted.sum()))
