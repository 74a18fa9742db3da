"""The pose-source interface every localizer implements (ground truth, odometry, AMCL, EKF)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["POSE_SOURCES", "Localizer"]


@runtime_checkable
class Localizer(Protocol):
    """A pose source: ``pose(t_s) -> (x, y, yaw)`` in the map frame (m, rad)."""

    def pose(self, t_s: float) -> np.ndarray:
        """The pose ``(x_m, y_m, yaw_rad)`` of base_link in the map frame at ``t_s`` (s)."""
        ...


#: the navigator's pose sources in the simulator (``NavRunConfig.pose_source``,
#: ``depthnav navigate --localizer``): the truth, the simulated odometry, or an estimator
#: (``ukf_dn``: depthnav's planar UKF with gyro-bias and odometry-scale states)
POSE_SOURCES = ("ground_truth", "odometry", "ekf", "ukf", "ukf_dn", "amcl", "amcl2")
