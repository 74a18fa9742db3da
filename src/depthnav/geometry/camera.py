"""Pinhole depth-camera model (sensor_msgs/CameraInfo semantics).

Image conventions: column ``u`` grows to the right, row ``v`` grows downward, pixel
centres at integer coordinates (``(0, 0)`` is the centre of the top-left pixel, as in
CameraInfo's K).  The optical frame is REP 103's ``*_optical_frame``: x right, y down,
z forward along the optical axis.  Depth ``z`` is measured along that axis.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import ConfigError, InputError
from depthnav.core.validate import require_int_range, require_positive

__all__ = ["CameraModel", "DISTORTION_MODELS", "UNDISTORT_TOLERANCE_PX"]

DISTORTION_MODELS = ("plumb_bob", "rational_polynomial")
#: sensor_msgs' other distortion models: accepted with all-zero D only (an ideal pinhole)
OTHER_ROS_DISTORTION_MODELS = ("equidistant",)

#: a pixel's undistorted ray is kept when the lens model maps it back within this (px)
UNDISTORT_TOLERANCE_PX = 0.01


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of a depth camera.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels (> 0).
    cx, cy : float
        Principal point in pixels; must lie inside the image.
    distortion : sequence of float, optional
        ``D`` of CameraInfo: plumb_bob ``(k1, k2, p1, p2, k3)`` or rational_polynomial
        ``(k1, k2, p1, p2, k3, k4, k5, k6)``.  None or all zeros means an ideal pinhole.
    distortion_model : str
        ``"plumb_bob"`` (default) or ``"rational_polynomial"``.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] | None = None
    distortion_model: str = "plumb_bob"

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", require_int_range("width", self.width, 1))
        object.__setattr__(self, "height", require_int_range("height", self.height, 1))
        for name in ("fx", "fy"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        cx, cy = float(self.cx), float(self.cy)
        if not (math.isfinite(cx) and -0.5 <= cx <= self.width - 0.5):
            raise ConfigError(f"cx must lie inside the image [-0.5, {self.width - 0.5}], got {cx}")
        if not (math.isfinite(cy) and -0.5 <= cy <= self.height - 0.5):
            raise ConfigError(
                f"cy must lie inside the image [-0.5, {self.height - 0.5}], got {cy}"
            )
        object.__setattr__(self, "cx", cx)
        object.__setattr__(self, "cy", cy)
        if self.distortion_model not in DISTORTION_MODELS:
            raise ConfigError(
                f"distortion_model must be one of {DISTORTION_MODELS}, "
                f"got {self.distortion_model!r}"
            )
        if self.distortion is not None:
            d = tuple(float(x) for x in self.distortion)
            if not all(math.isfinite(x) for x in d):
                raise ConfigError(f"distortion coefficients must be finite, got {d}")
            if len(d) == 0 or not any(d):
                d_final: tuple[float, ...] | None = None
            else:
                n_max = 5 if self.distortion_model == "plumb_bob" else 8
                if len(d) > n_max:
                    raise ConfigError(
                        f"{self.distortion_model} takes at most {n_max} coefficients, got {len(d)}"
                    )
                d_final = d + (0.0,) * (n_max - len(d))
            object.__setattr__(self, "distortion", d_final)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def kinect_v1(cls) -> CameraModel:
        """Microsoft Kinect v1 depth camera: 640 x 480, fx = fy = 570.3, centre (319.5, 239.5)."""
        return cls(640, 480, 570.3, 570.3, 319.5, 239.5)

    @classmethod
    def from_camera_info(cls, info: Mapping[str, Any] | str | Path) -> CameraModel:
        """Build from a CameraInfo-like mapping or a camera_calibration YAML file.

        Accepted keys: ``width``/``height`` (or ``image_width``/``image_height``), ``k``/``K``
        (9 values, row-major) or ``camera_matrix: {data: [...]}``, ``d``/``D`` or
        ``distortion_coefficients: {data: [...]}``, ``distortion_model``.
        """
        if isinstance(info, str | Path):
            return cls.from_camera_info(_read_yaml_file(info))
        if not isinstance(info, Mapping):
            raise InputError(f"camera info must be a mapping or a YAML path, got {type(info)}")
        try:
            width = info["width"] if "width" in info else info["image_width"]
            height = info["height"] if "height" in info else info["image_height"]
        except KeyError:
            raise InputError(
                "camera info has no width/height (or image_width/image_height)"
            ) from None
        k = _first(info, ("k", "K"))
        if k is None and isinstance(info.get("camera_matrix"), Mapping):
            k = info["camera_matrix"].get("data")
        if k is None:
            raise InputError("camera info has no intrinsic matrix (k, K or camera_matrix.data)")
        try:
            k = np.asarray(k, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise InputError("camera matrix K must be 9 numbers") from None
        if k.size != 9:
            raise InputError(f"camera matrix K must have 9 values, got {k.size}")
        if not np.all(np.isfinite(k)):
            raise InputError(f"camera matrix K holds NaN or infinite values: {k.tolist()}")
        if k[3] != 0.0 or k[6] != 0.0 or k[7] != 0.0 or abs(k[8] - 1.0) > 1e-9:
            raise InputError("camera matrix K must be [fx, 0, cx, 0, fy, cy, 0, 0, 1]; got "
                             f"{k.tolist()}")
        d = _first(info, ("d", "D"))
        if d is None and isinstance(info.get("distortion_coefficients"), Mapping):
            d = info["distortion_coefficients"].get("data")
        model = str(info.get("distortion_model") or "plumb_bob")
        if model in ("", "none"):
            model = "plumb_bob"
        try:
            d_tuple = None if d is None else tuple(float(x) for x in np.asarray(d).ravel())
        except (TypeError, ValueError):
            raise InputError("distortion coefficients D must be numbers") from None
        if model not in DISTORTION_MODELS:
            if model not in OTHER_ROS_DISTORTION_MODELS:
                import difflib

                close = difflib.get_close_matches(
                    model, DISTORTION_MODELS + OTHER_ROS_DISTORTION_MODELS, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise InputError(f"unknown distortion_model {model!r}{hint}; depthnav reads "
                                 f"{', '.join(DISTORTION_MODELS)}")
            if d_tuple is None or not any(d_tuple):
                model, d_tuple = "plumb_bob", None
            else:
                raise InputError(f"unsupported distortion_model {model!r} with non-zero D")
        if k[1] != 0.0:
            raise InputError(f"camera matrix has a skew K[0][1] = {k[1]}; not supported")
        return cls(
            width=_whole_number("width", width),
            height=_whole_number("height", height),
            fx=float(k[0]),
            fy=float(k[4]),
            cx=float(k[2]),
            cy=float(k[5]),
            distortion=d_tuple,
            distortion_model=model,
        )

    def to_camera_info(self) -> dict[str, Any]:
        """A sensor_msgs/CameraInfo-like dict (ROS 2 lower-case field names)."""
        d = list(self.distortion) if self.distortion is not None else [0.0] * 5
        return {
            "width": self.width,
            "height": self.height,
            "distortion_model": self.distortion_model,
            "d": d,
            "k": [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0],
            "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            "p": [self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        }

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        """Image shape as numpy sees it: (height, width)."""
        return (self.height, self.width)

    @property
    def fov_h_rad(self) -> float:
        """Horizontal field of view between the outer pixel edges, rad (pinhole)."""
        return math.atan((self.cx + 0.5) / self.fx) + math.atan(
            (self.width - 0.5 - self.cx) / self.fx
        )

    @property
    def fov_v_rad(self) -> float:
        """Vertical field of view between the outer pixel edges, rad (pinhole)."""
        return math.atan((self.cy + 0.5) / self.fy) + math.atan(
            (self.height - 0.5 - self.cy) / self.fy
        )

    def check_frame(self, shape: Sequence[int]) -> None:
        """Raise InputError unless a depth frame of ``shape`` matches this camera."""
        if tuple(shape[:2]) != self.shape or len(shape) != 2:
            raise InputError(
                f"depth frame is {tuple(shape)} (rows, cols) but the camera is "
                f"{self.height} x {self.width}; the image size must equal the camera info's"
            )

    def normalized_coords(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Undistorted normalised image coordinates ``(x/z, y/z)`` of pixel positions.

        ``u``, ``v`` are pixel coordinates (any shape, float).  With distortion the inverse
        of the lens model is found by fixed-point iteration (as OpenCV's undistortPoints),
        refined by Newton steps; a result is kept only where the lens model maps it back to
        the pixel within :data:`UNDISTORT_TOLERANCE_PX` and is locally invertible there.
        Elsewhere (strongly distorted corners whose inverse does not exist or does not
        converge) both coordinates are NaN: such a pixel has no ray and is never used.
        """
        xd = (np.asarray(u, dtype=np.float64) - self.cx) / self.fx
        yd = (np.asarray(v, dtype=np.float64) - self.cy) / self.fy
        if self.distortion is None:
            return xd, yd
        with np.errstate(all="ignore"):
            x, y = xd.copy(), yd.copy()
            for _ in range(20):
                radial, dx, dy = self._distortion_terms(x, y)
                x = (xd - dx) / radial
                y = (yd - dy) / radial
            lost = ~(np.isfinite(x) & np.isfinite(y))
            x = np.where(lost, xd, x)
            y = np.where(lost, yd, y)
            for _ in range(8):  # Newton on f(x, y) = distort(x, y) - (xd, yd)
                fx_, fy_, j11, j12, j21, j22 = self._distortion_jacobian(x, y)
                ex, ey = fx_ - xd, fy_ - yd
                det = j11 * j22 - j12 * j21
                x = x - (j22 * ex - j12 * ey) / det
                y = y - (-j21 * ex + j11 * ey) / det
            fx_, fy_, j11, j12, j21, j22 = self._distortion_jacobian(x, y)
            err_px = np.hypot((fx_ - xd) * self.fx, (fy_ - yd) * self.fy)
            ok = np.isfinite(err_px) & (err_px <= UNDISTORT_TOLERANCE_PX) \
                & (j11 * j22 - j12 * j21 > 0.0)
        return np.where(ok, x, np.nan), np.where(ok, y, np.nan)

    def _distortion_jacobian(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Forward lens model (normalised) and its Jacobian, by central differences."""
        h = 1e-7
        radial, dx, dy = self._distortion_terms(x, y)
        fx_, fy_ = x * radial + dx, y * radial + dy
        rp, dxp, dyp = self._distortion_terms(x + h, y)
        rm, dxm, dym = self._distortion_terms(x - h, y)
        j11 = ((x + h) * rp + dxp - (x - h) * rm - dxm) / (2 * h)
        j21 = (y * rp + dyp - y * rm - dym) / (2 * h)
        rp, dxp, dyp = self._distortion_terms(x, y + h)
        rm, dxm, dym = self._distortion_terms(x, y - h)
        j12 = (x * rp + dxp - x * rm - dxm) / (2 * h)
        j22 = ((y + h) * rp + dyp - (y - h) * rm - dym) / (2 * h)
        return fx_, fy_, j11, j12, j21, j22

    @cached_property
    def ray_valid(self) -> np.ndarray:
        """(H, W) bool: pixels whose ray exists (always all True without distortion)."""
        valid = np.isfinite(self.pixel_rays[..., 0])
        valid.setflags(write=False)
        return valid

    def distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates of the undistorted normalised coordinates ``(x, y)`` (forward lens
        model)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if self.distortion is not None:
            radial, dx, dy = self._distortion_terms(x, y)
            x, y = x * radial + dx, y * radial + dy
        return x * self.fx + self.cx, y * self.fy + self.cy

    def _distortion_terms(
        self, x: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        assert self.distortion is not None
        d = self.distortion
        k1, k2, p1, p2, k3 = d[:5]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        if self.distortion_model == "rational_polynomial":
            k4, k5, k6 = d[5:8]
            radial = radial / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return radial, dx, dy

    @cached_property
    def pixel_rays(self) -> np.ndarray:
        """Per-pixel ray ``(x/z, y/z, 1)`` in the optical frame, shape (H, W, 3), float64.

        Multiplying by a pixel's depth z (metres) gives its 3D point.  Computed once.
        """
        vv, uu = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64)
        xn, yn = self.normalized_coords(uu, vv)
        rays = np.stack([xn, yn, np.ones_like(xn)], axis=-1)
        rays.setflags(write=False)
        return rays

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates ``(u, v)`` of optical-frame points, shape (..., 3) -> (...), (...)."""
        p = np.asarray(points_cam, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = p[..., 0] / p[..., 2]
            y = p[..., 1] / p[..., 2]
        return self.distort(x, y)


def _whole_number(name: str, value: Any) -> int:
    """An image size given as an int (or a float holding one); InputError otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"camera info {name} must be a whole number of pixels, got {value!r}")
    if not float(value).is_integer():
        raise InputError(f"camera info {name} must be a whole number of pixels, got {value!r}")
    return int(value)


def _first(m: Mapping[str, Any], keys: tuple[str, ...]) -> Any:
    for k in keys:
        if k in m and m[k] is not None:
            return m[k]
    return None


def _read_yaml_file(path: str | Path) -> Mapping[str, Any]:
    """The YAML mapping in ``path`` (deprecated path form of :meth:`CameraModel.from_camera_info`;
    file reading belongs to :func:`depthnav.io.camera_info.load_camera_info_yaml`, which geometry,
    a lower layer, cannot import)."""
    import warnings

    import yaml

    warnings.warn(
        "CameraModel.from_camera_info(path) is deprecated; use "
        "depthnav.io.camera_info.load_camera_info_yaml(path)",
        DeprecationWarning,
        stacklevel=3,
    )
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise InputError(f"camera info file not found: {p}") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise InputError(f"cannot read camera info {p}: {err}") from err
    if not isinstance(data, Mapping):
        raise InputError(f"camera info {p} must be a YAML mapping")
    return data
