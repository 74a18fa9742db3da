"""Pose sources read from a simulated robot: ground truth and drifting wheel odometry.

Both implement :class:`depthnav.localization.protocol.Localizer`; ``sim`` is any object with
the :class:`depthnav.sim.RobotSim` attributes used (``pose``, ``v``, ``w``, ``odom_pose``), so
this module imports nothing from the simulator.  Poses are ``(x_m, y_m, yaw_rad)`` in the map
frame (REP 105); velocities ``(vx_mps, vy_mps, wz_radps)`` in the base frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["GroundTruthLocalizer", "OdometryLocalizer"]


class GroundTruthLocalizer:
    """The simulator's true pose (the thesis' motion-capture reference)."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim

    def pose(self, t_s: float) -> np.ndarray:
        """The true pose ``(x_m, y_m, yaw_rad)`` in the map frame (``t_s`` unused)."""
        return np.array(self.sim.pose, dtype=float)

    def velocity(self, t_s: float) -> np.ndarray:
        """The true body velocity ``(vx_mps, 0, wz_radps)`` (``t_s`` unused)."""
        return np.array([self.sim.v, 0.0, self.sim.w], dtype=float)


class OdometryLocalizer:
    """Wheel odometry composed onto the start pose (no correction: it drifts)."""

    def __init__(self, sim: Any, start: Sequence[float]) -> None:
        self.sim = sim
        self.start = tuple(float(v) for v in start)
        self._prev: tuple[float, np.ndarray] | None = None
        self._vel = np.zeros(3)

    def pose(self, t_s: float) -> np.ndarray:
        """The odometry pose composed onto ``start``: ``(x_m, y_m, yaw_rad)`` in the map
        frame (``t_s`` unused)."""
        ox, oy, oth = self.sim.odom_pose
        x0, y0, th0 = self.start
        c, s = math.cos(th0), math.sin(th0)
        return np.array([x0 + c * ox - s * oy, y0 + s * ox + c * oy, th0 + oth])

    def velocity(self, t_s: float) -> np.ndarray:
        """Body velocity from the odometry over the time since the previous call."""
        p = self.pose(t_s)
        if self._prev is not None and t_s > self._prev[0]:
            dt = t_s - self._prev[0]
            d = p - self._prev[1]
            c, s = math.cos(self._prev[1][2]), math.sin(self._prev[1][2])
            self._vel = np.array([(c * d[0] + s * d[1]) / dt, 0.0, d[2] / dt])
        self._prev = (t_s, p)
        return self._vel.copy()
