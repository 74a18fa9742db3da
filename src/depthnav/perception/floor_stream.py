"""Floor calibration over a stream of depth frames (what ``depthnav calibrate`` runs on a bag).

:func:`track_floor` feeds every frame of a stream to a :class:`FloorTracker` (one per camera
model: a new camera starts a new tracker) and yields each frame with the tracker's estimate,
so callers stream (nothing is kept here).  Units as in :mod:`depthnav.perception.floor_tracker`:
metres and radians, tilt positive down, roll positive when the image's right side dips.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

from depthnav.core.errors import ConfigError
from depthnav.geometry.camera import CameraModel
from depthnav.perception.floor_calibration import FloorCalibrationConfig, FloorPrior
from depthnav.perception.floor_tracker import FloorEstimate, FloorTracker, TrackerConfig

__all__ = ["track_floor"]


def track_floor(frames: Iterable[Any], camera: CameraModel | None, prior: FloorPrior,
                config: FloorCalibrationConfig, tracker_config: TrackerConfig,
                seed: int = 0) -> Iterator[tuple[Any, FloorEstimate]]:
    """Yield ``(frame, estimate)`` for every frame of ``frames``.

    Parameters
    ----------
    frames : iterable of DepthFrame
        Anything with ``depth``, ``depth_scale``, ``stamp_ns``, ``encoding`` and ``camera``
        (:class:`depthnav.io.sources.DepthFrame`).
    camera : CameraModel or None
        Intrinsics for frames that carry none (image files).
    prior, config, tracker_config, seed
        As :class:`FloorTracker` takes them (one RANSAC generator per tracker).

    Raises
    ------
    ConfigError
        A frame without intrinsics and no ``camera``.
    """
    tracker: FloorTracker | None = None
    for f in frames:
        cam = f.camera or camera
        if cam is None:
            raise ConfigError("--camera-info is needed for image files (bags carry their own)")
        if tracker is None or tracker.camera != cam:
            tracker = FloorTracker(cam, prior, config, tracker_config, seed=seed)
        est = tracker.update(f.depth, depth_scale=f.depth_scale, stamp_ns=f.stamp_ns,
                             encoding=f.encoding)
        yield f, est
