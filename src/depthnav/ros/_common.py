"""Shared, middleware-free helpers of the ROS 1 / ROS 2 adapters."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from depthnav.perception.cliff import CliffResult

__all__ = ["StampPairer", "cliff_polygon_points"]


class StampPairer:
    """Pairs images with the camera_info of the same stamp (image_transport's
    CameraSubscriber), keeping at most ``maxlen`` unpaired messages of each kind.

    Once a camera model is known and the node does not update it (``cam_model_update``
    false), :meth:`add_image` with ``need_info=False`` passes the image straight through,
    as laserscan_kinect does after its first camera_info.
    """

    def __init__(self, maxlen: int = 8) -> None:
        self.maxlen = maxlen
        self._images: OrderedDict[int, Any] = OrderedDict()
        self._infos: OrderedDict[int, Any] = OrderedDict()

    def _put(self, d: OrderedDict[int, Any], stamp: int, item: Any) -> None:
        d[stamp] = item
        while len(d) > self.maxlen:
            d.popitem(last=False)

    def add_image(self, stamp: int, image: Any, need_info: bool = True
                  ) -> tuple[Any, Any] | None:
        """``(image, info_or_None)`` ready to process, or None (waiting for its info)."""
        if not need_info:
            return image, self._infos.pop(stamp, None)
        if stamp in self._infos:
            return image, self._infos.pop(stamp)
        self._put(self._images, stamp, image)
        return None

    def add_info(self, stamp: int, info: Any) -> tuple[Any, Any] | None:
        if stamp in self._images:
            return self._images.pop(stamp), info
        self._put(self._infos, stamp, info)
        return None


def cliff_polygon_points(result: CliffResult, mount_height_m: float) -> np.ndarray:
    """Cliff points in the camera's optical-axis-aligned frame of the scan
    (x forward, y left, z up, origin at the optical centre), float64 (N, 3)."""
    pts = np.asarray(result.points_floor, dtype=np.float64).copy()
    if pts.size:
        pts[:, 2] -= mount_height_m
    return pts.reshape(-1, 3)
