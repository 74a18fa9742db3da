"""CliffLayer: marks cliff points (drop-offs found by the depth camera) as LETHAL.

The calibration issue's cliff detector yields points on the floor where the floor falls
away, as an (N, 2) array of world-frame metres.  The layer keeps them in a buffer and
marks their cells every update.  Clearing policy (``clearing``):

* ``"latest"``: only the most recent set is marked (a cliff no longer reported is gone);
* ``"decay"``: points are kept for ``cliff_persistence_s`` seconds after they were seen;
* ``"persistent"``: points stay until :meth:`CliffLayer.reset` (clear-costmap recovery).

Cliff cells are never cleared by the obstacle layer's ray tracing (a scan cannot see a
hole), which is why the cliff layer keeps its own buffer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError, InputError
from depthnav.core.validate import require_int_range, require_positive
from depthnav.nav.costmap import _kernels
from depthnav.nav.costmap.costmap2d import (
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Bounds,
    Costmap2D,
    update_with_max,
)
from depthnav.nav.costmap.layer import CellWindow, Pose2D

__all__ = ["CLIFF_CLEARING", "CliffLayer", "CliffLayerConfig"]

CLIFF_CLEARING = ("latest", "decay", "persistent")


@renamed_fields({"cliff_persistence": "cliff_persistence_s"})
@dataclass(frozen=True)
class CliffLayerConfig:
    """clearing : {"latest", "decay", "persistent"}; cliff_persistence_s : s (decay);
    max_points : int, the buffer keeps the newest points up to this number."""

    clearing: str = "decay"
    cliff_persistence_s: float = 5.0
    max_points: int = 100_000
    enabled: bool = True

    def __post_init__(self) -> None:
        if self.clearing not in CLIFF_CLEARING:
            raise ConfigError(
                f"clearing must be one of {', '.join(CLIFF_CLEARING)}, got {self.clearing!r}"
            )
        object.__setattr__(self, "cliff_persistence_s",
                           require_positive("cliff_persistence_s", self.cliff_persistence_s,
                                            allow_zero=True))
        require_int_range("max_points", self.max_points, 1)


class CliffLayer:
    """Cliff points -> LETHAL cells; see the module docstring."""

    def __init__(self, config: CliffLayerConfig | None = None, name: str = "cliff_layer") -> None:
        self.config = config or CliffLayerConfig()
        self.name = name
        self.enabled = self.config.enabled
        self._xy = np.zeros((0, 2), np.float64)
        self._t = np.zeros(0, np.float64)
        self._now = 0.0
        self._grid: np.ndarray | None = None
        self._marked = Bounds.empty()  # window of the cells marked by the last update

    @property
    def points(self) -> np.ndarray:
        """The buffered cliff points, (N, 2) world metres."""
        return self._xy

    def add_points(self, points_xy: np.ndarray, time_s: float = 0.0) -> None:
        """Add cliff points (N, 2) in the costmap's world frame, seen at ``time_s``.

        Parameters
        ----------
        points_xy : ndarray, shape (N, 2)
            Cliff points, metres.
        time_s : float
            When they were seen, s.
        """
        p = np.asarray(points_xy, dtype=np.float64)
        if p.size == 0:
            p = p.reshape(0, 2)
        if p.ndim != 2 or p.shape[1] != 2:
            raise InputError(f"cliff points must have shape (N, 2), got {p.shape}")
        p = p[np.isfinite(p).all(axis=1)]
        self._now = max(self._now, float(time_s))
        if self.config.clearing == "latest":
            self._xy, self._t = p, np.full(len(p), float(time_s))
        else:
            self._xy = np.concatenate([self._xy, p])
            self._t = np.concatenate([self._t, np.full(len(p), float(time_s))])
            if len(self._xy) > self.config.max_points:
                self._xy = self._xy[-self.config.max_points:]
                self._t = self._t[-self.config.max_points:]

    def advance_time(self, time_s: float) -> None:
        """Tell the layer the current time (for ``decay``) without new points."""
        self._now = max(self._now, float(time_s))

    def match_size(self, master: Costmap2D) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.match_size`."""
        self._grid = None

    def update_bounds(self, robot_pose: Pose2D, bounds: Bounds) -> Bounds:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_bounds`."""
        if not self.enabled:
            return bounds
        if self.config.clearing == "decay" and len(self._t):
            keep = self._t >= self._now - self.config.cliff_persistence_s
            self._xy, self._t = self._xy[keep], self._t[keep]
        # cells marked last time must be rebuilt too (points may have gone)
        old = self._marked
        if not old.is_empty:
            bounds = bounds.expand(old.min_x_m, old.min_y_m, old.max_x_m, old.max_y_m)
        self._marked = Bounds.empty().expand_points(self._xy[:, 0], self._xy[:, 1])
        return bounds.expand_points(self._xy[:, 0], self._xy[:, 1]) if len(self._xy) else bounds

    def update_costs(self, master: Costmap2D, window: CellWindow) -> None:
        """See :meth:`depthnav.nav.costmap.layer.CostmapLayer.update_costs`."""
        if not self.enabled or len(self._xy) == 0:
            return
        if self._grid is None or self._grid.shape != master.data.shape:
            self._grid = np.empty(master.data.shape, np.uint8)
        self._grid.fill(NO_INFORMATION)
        gx, gy = master.world_to_grid(self._xy[:, 0], self._xy[:, 1])
        _kernels.mark_points(self._grid, gx, gy, np.uint8(LETHAL_OBSTACLE))
        update_with_max(master, self._grid, window)

    def reset(self) -> None:
        """Forget every cliff point (clear-costmap recovery)."""
        self._xy = np.zeros((0, 2), np.float64)
        self._t = np.zeros(0, np.float64)
