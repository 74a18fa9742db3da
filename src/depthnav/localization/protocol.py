"""The pose-source interface every localizer implements (ground truth, odometry, AMCL, EKF)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Localizer"]


@runtime_checkable
class Localizer(Protocol):
    """A pose source: ``pose(t_s) -> (x, y, yaw)`` in the map frame (m, rad)."""

    def pose(self, t_s: float) -> np.ndarray: ...
