"""Continuous floor calibration: a stateful tracker fed frame after frame.

Each frame goes through :class:`~depthnav.perception.floor_calibration.FloorCalibrator`.
Good frames (status ``"ok"``) enter a window of the last ``window`` estimates (the thesis
smoothed with a 100-sample moving average); the tracker's estimate is the window's mean
(``method="mean"``) or per-component median (``method="median"``, robust to the odd bad
frame).  A frame that cannot be used (too few floor points, ambiguous, ill-conditioned)
leaves the estimate as it was: the last good estimate, or the prior's nominal mount before the
first good frame.

Jump detection: a good frame whose height or tilt/roll differs from the current estimate by
more than ``jump_height_m`` / ``jump_angle_rad`` (and by more than ``jump_sigmas`` of the
frame's standard error) is an outlier; it does not enter the window.  ``jump_frames``
outliers in a row that agree with each other mean the mount really moved (robot on a ramp,
a bumped camera): the estimate is flagged with ``jump=True`` and the window restarts from
those frames.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_int_range, require_positive
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.perception.floor_calibration import (
    FloorCalibration,
    FloorCalibrationConfig,
    FloorCalibrator,
    FloorPrior,
)

__all__ = ["TRACKER_METHODS", "FloorEstimate", "FloorTracker", "TrackerConfig"]

log = logging.getLogger(__name__)

TRACKER_METHODS = ("mean", "median")


@dataclass(frozen=True)
class TrackerConfig:
    """Smoothing and jump detection of :class:`FloorTracker`.

    Parameters
    ----------
    window : int
        Number of good frames averaged (thesis: 100).
    method : {"mean", "median"}
        Moving average, or per-component moving median (robust).
    jump_height_m, jump_angle_rad : float
        A good frame this far from the estimate is an outlier.
    jump_sigmas : float
        ... and also this many of its own standard errors away.
    jump_frames : int
        Consecutive, mutually consistent outliers that make a jump (>= 1).
    """

    window: int = 100
    method: str = "mean"
    jump_height_m: float = 0.03
    jump_angle_rad: float = math.radians(2.0)
    jump_sigmas: float = 4.0
    jump_frames: int = 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "window", require_int_range("window", self.window, 1))
        object.__setattr__(self, "jump_frames",
                           require_int_range("jump_frames", self.jump_frames, 1))
        if self.method not in TRACKER_METHODS:
            raise ConfigError(f"method must be one of {TRACKER_METHODS}, got {self.method!r}")
        for name in ("jump_height_m", "jump_angle_rad"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        object.__setattr__(self, "jump_sigmas",
                           require_positive("jump_sigmas", self.jump_sigmas, allow_zero=True))


@dataclass(frozen=True)
class FloorEstimate:
    """The tracker's answer after one frame.

    Attributes
    ----------
    mount : SensorMount or None
        Current estimate (None before any good frame when the prior has no nominal mount).
    source : str
        ``"tracked"`` (window of good frames), ``"prior"`` (nominal mount of the prior), or
        ``"none"``.
    frame_used : bool
        This frame entered the window.
    frame : FloorCalibration
        This frame's single-frame result (its ``status`` says why it was not used).  It holds
        the frame's pixel masks (~0.6 MB for 640 x 480): keeping a long history, drop them
        with ``dataclasses.replace(frame, candidate_mask=None, inlier_mask=None)``.
    jump : bool
        A jump was detected on this frame (the window restarted).
    outlier : bool
        This frame's estimate disagreed with the window (not used, maybe the start of a jump).
    window_count : int
        Good frames in the window.
    height_std_m, tilt_std_rad, roll_std_rad : float
        Standard error of the smoothed estimate (window spread / sqrt(n), or the frame's
        own standard error when the window holds one frame); NaN without an estimate.
    index : int
        Frames seen so far, this one included, minus one.
    stamp_ns : int or None
    """

    mount: SensorMount | None
    source: str
    frame_used: bool
    frame: FloorCalibration
    jump: bool
    outlier: bool
    window_count: int
    height_std_m: float
    tilt_std_rad: float
    roll_std_rad: float
    index: int
    stamp_ns: int | None = None

    @property
    def status(self) -> str:
        """This frame's calibration status (``"ok"``, ``"too_few_floor_points"``, ...)."""
        return self.frame.status


class FloorTracker:
    """Stateful floor calibration over a stream of depth frames.

    Parameters
    ----------
    camera : CameraModel
    prior : FloorPrior, optional
        Passed to every single-frame calibration; its ``nominal`` mount is the fallback
        before the first good frame.  Default :meth:`FloorPrior.none`.
    config : FloorCalibrationConfig, optional
    tracker : TrackerConfig, optional
    seed : int
        Seed of the RANSAC generator (one generator for the whole stream).

    Examples
    --------
    >>> import numpy as np
    >>> from depthnav import CameraModel, SensorMount
    >>> from depthnav.geometry.rays import floor_rays
    >>> cam = CameraModel(160, 120, 142.6, 142.6, 79.5, 59.5)
    >>> rz = floor_rays(cam, SensorMount.from_degrees(0.6, 20.0))[..., 2]
    >>> frame = np.where(rz < 0, 0.6 / -rz, np.nan).astype(np.float32)
    >>> tr = FloorTracker(cam)
    >>> est = tr.update(frame)
    >>> est.source, round(tr.mount.height_m, 3), round(tr.mount.tilt_deg, 2)
    ('tracked', 0.6, 20.0)
    """

    def __init__(self, camera: CameraModel, prior: FloorPrior | None = None,
                 config: FloorCalibrationConfig | None = None,
                 tracker: TrackerConfig | None = None, *, seed: int = 0) -> None:
        self.camera = camera
        self.prior = prior if prior is not None else FloorPrior.none()
        self.config = config if config is not None else FloorCalibrationConfig()
        self.tracker = tracker if tracker is not None else TrackerConfig()
        self.calibrator = FloorCalibrator(camera, self.prior, self.config)
        self._rng = np.random.default_rng(seed)
        self._window: deque[np.ndarray] = deque(maxlen=self.tracker.window)
        self._last_frame_std = np.full(3, np.nan)
        self._pending: list[np.ndarray] = []
        self._index = -1

    # ------------------------------------------------------------------ state
    @property
    def mount(self) -> SensorMount | None:
        """Current estimate: smoothed good frames, else the prior's nominal mount, else None."""
        v = self._value()
        if v is not None:
            return SensorMount(float(v[0]), float(v[1]), float(v[2]))
        return self.prior.nominal

    @property
    def window_count(self) -> int:
        return len(self._window)

    def reset(self) -> None:
        """Forget every frame (the estimate falls back to the prior)."""
        self._window.clear()
        self._pending.clear()
        self._last_frame_std = np.full(3, np.nan)

    def _value(self) -> np.ndarray | None:
        if not self._window:
            return None
        arr = np.array(self._window)
        if self.tracker.method == "median":
            return np.median(arr, axis=0)
        return arr.mean(axis=0)

    def _std(self) -> np.ndarray:
        n = len(self._window)
        if n == 0:
            return np.full(3, np.nan)
        if n == 1:
            return self._last_frame_std.copy()
        arr = np.array(self._window)
        sd = arr.std(axis=0, ddof=1) / math.sqrt(n)
        if self.tracker.method == "median":
            sd *= math.sqrt(math.pi / 2)
        return np.maximum(sd, self._last_frame_std / math.sqrt(n))

    # ------------------------------------------------------------------ per frame
    def update(self, depth: np.ndarray, depth_scale: float | None = None,
               stamp_ns: int | None = None, *, encoding: str | None = None) -> FloorEstimate:
        """Feed one depth frame (16UC1 or 32FC1, see :func:`calibrate_floor`).

        Returns the estimate after this frame.  Never raises for a frame without usable
        floor; raises InputError for a frame of the wrong size or dtype.

        Parameters
        ----------
        depth : ndarray, shape (H, W)
            The depth image (uint16 raw units or float32 metres).
        depth_scale : float
            Raw units per metre of a 16UC1 image.
        stamp_ns : int
            The frame's stamp.
        encoding : str, optional
            ``16UC1`` / ``32FC1`` (inferred from the dtype when None).
        """
        self._index += 1
        res = self.calibrator.calibrate(depth, depth_scale, encoding=encoding, rng=self._rng)
        used = jump = outlier = False
        if res.ok:
            x = np.array([res.height_m, res.tilt_rad, res.roll_rad])
            fstd = np.array([res.height_std_m, res.tilt_std_rad, res.roll_std_rad])
            cur = self._value()
            if cur is None or not self._is_outlier(x, fstd, cur):
                self._window.append(x)
                self._last_frame_std = fstd
                self._pending.clear()
                used = True
            else:
                outlier = True
                if self._pending and self._is_outlier(x, fstd, np.mean(self._pending, axis=0)):
                    self._pending.clear()  # not consistent with the previous outliers
                self._pending.append(x)
                if len(self._pending) >= self.tracker.jump_frames:
                    jump = True
                    log.info("floor tracker: jump detected at frame %d (height %.3f -> %.3f m)",
                             self._index, cur[0], x[0])
                    self._window.clear()
                    self._window.extend(self._pending)
                    self._last_frame_std = fstd
                    self._pending.clear()
                    used = True
        v = self._value()
        if v is not None:
            mount: SensorMount | None = SensorMount(float(v[0]), float(v[1]), float(v[2]))
            source = "tracked"
        else:
            mount = self.prior.nominal
            source = "prior" if mount is not None else "none"
        sd = self._std()
        return FloorEstimate(
            mount=mount, source=source, frame_used=used, frame=res, jump=jump,
            outlier=outlier, window_count=len(self._window), height_std_m=float(sd[0]),
            tilt_std_rad=float(sd[1]), roll_std_rad=float(sd[2]), index=self._index,
            stamp_ns=stamp_ns)

    def _is_outlier(self, x: np.ndarray, fstd: np.ndarray, ref: np.ndarray) -> bool:
        t = self.tracker
        dev = np.abs(x - ref)
        lim = np.array([t.jump_height_m, t.jump_angle_rad, t.jump_angle_rad])
        return bool(np.any((dev > lim) & (dev > t.jump_sigmas * fstd)))
