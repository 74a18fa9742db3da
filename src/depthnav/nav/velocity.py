"""Velocity path in front of the base: command multiplexer and velocity filter.

The thesis' chain (digest 5): teleop (keyboard, game pad) and navigation -> **multiplexer**
(selects the source: the highest priority whose last command is younger than its timeout,
yocs_cmd_vel_mux semantics) -> **filter** (speed and acceleration limits,
yocs_velocity_smoother semantics: the increment is scaled as a whole so the limited command
keeps the direction of change) -> base driver.

Velocities are in the base frame: ``vx`` m/s forward, ``wz`` rad/s counter-clockwise
(a lateral ``vy`` passes through the mux and is limited by the linear limits).  Times are
seconds of simulated (or wall) time supplied by the caller; nothing here reads a clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_positive
from depthnav.nav.controllers.base import Twist2D

__all__ = [
    "CommandSource",
    "VelocityFilter",
    "VelocityFilterConfig",
    "VelocityMux",
]


@dataclass(frozen=True)
class CommandSource:
    """One mux input: ``priority`` (higher wins) and ``timeout_s`` (older commands expire)."""

    name: str
    priority: int
    timeout_s: float = 0.5

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("a command source needs a non-empty name")
        if isinstance(self.priority, bool) or not isinstance(self.priority, int):
            raise ConfigError(f"priority of source {self.name!r} must be an integer, "
                              f"got {self.priority!r}")
        require_positive(f"timeout of source {self.name!r}", self.timeout_s)


class VelocityMux:
    """Select one velocity command among prioritised sources (yocs_cmd_vel_mux).

    Examples
    --------
    >>> mux = VelocityMux([CommandSource("navigation", 1, 0.5), CommandSource("teleop", 10, 0.5)])
    >>> mux.push("navigation", Twist2D(0.2, 0.0, 0.0), t_s=0.0)
    >>> mux.push("teleop", Twist2D(0.0, 0.0, 0.3), t_s=0.1)
    >>> mux.select(0.2)
    ('teleop', Twist2D(vx_mps=0.0, vy_mps=0.0, wz_radps=0.3))
    >>> mux.select(0.7)          # teleop timed out at 0.6 s, navigation's command too
    (None, Twist2D(vx_mps=0.0, vy_mps=0.0, wz_radps=0.0))
    """

    def __init__(self, sources: list[CommandSource]) -> None:
        names = [s.name for s in sources]
        if len(set(names)) != len(names):
            raise ConfigError(f"command source names must be unique, got {names}")
        prios = [s.priority for s in sources]
        if len(set(prios)) != len(prios):
            raise ConfigError(f"command source priorities must be unique, got {prios}")
        self.sources = {s.name: s for s in sources}
        self._last: dict[str, tuple[float, Twist2D]] = {}

    def push(self, name: str, command: Twist2D, t_s: float) -> None:
        """Record ``command`` from source ``name`` at time ``t_s``."""
        if name not in self.sources:
            raise ConfigError(f"unknown command source {name!r}; known: {sorted(self.sources)}")
        self._last[name] = (float(t_s), Twist2D(*command))

    def active(self, t_s: float) -> str | None:
        """Name of the selected source at ``t_s`` (None when every source is silent)."""
        best: CommandSource | None = None
        for name, (t0, _) in self._last.items():
            src = self.sources[name]
            if t_s - t0 <= src.timeout_s and (best is None or src.priority > best.priority):
                best = src
        return None if best is None else best.name

    def select(self, t_s: float) -> tuple[str | None, Twist2D]:
        """(source name, command) at ``t_s``; (None, zero) when every source timed out."""
        name = self.active(t_s)
        if name is None:
            return None, Twist2D()
        return name, self._last[name][1]


@dataclass(frozen=True)
class VelocityFilterConfig:
    """yocs_velocity_smoother limits: speed_lim_v/w, accel_lim_v/w, decel_factor.

    Deceleration limits are ``decel_factor`` times the acceleration limits.
    """

    speed_lim_v_mps: float = 0.25
    speed_lim_w_radps: float = 0.5
    accel_lim_v_mps2: float = 0.1
    accel_lim_w_radps2: float = 0.4
    decel_factor: float = 1.0

    def __post_init__(self) -> None:
        require_positive("speed_lim_v", self.speed_lim_v_mps)
        require_positive("speed_lim_w", self.speed_lim_w_radps)
        require_positive("accel_lim_v", self.accel_lim_v_mps2)
        require_positive("accel_lim_w", self.accel_lim_w_radps2)
        require_positive("decel_factor", self.decel_factor)


class VelocityFilter:
    """Limit speed and acceleration of a command stream (yocs_velocity_smoother).

    Each call to :meth:`apply` gives the command to send after ``dt_s`` seconds since the
    previous call.  Speeds are clipped to the limits; then the change from the last output
    is scaled by one factor so that neither the linear nor the angular increment exceeds
    its limit (accelerating: ``accel_lim * dt``; slowing down or reversing:
    ``decel_factor * accel_lim * dt``).
    """

    def __init__(self, config: VelocityFilterConfig | None = None) -> None:
        self.config = config or VelocityFilterConfig()
        self.last = Twist2D()

    def reset(self, current: Twist2D | None = None) -> None:
        """Restart from ``current`` (e.g. the odometry velocity), zero by default."""
        self.last = Twist2D(*(current or Twist2D()))

    def apply(self, command: Twist2D, dt_s: float) -> Twist2D:
        """Limit ``command`` to the speed and acceleration limits over ``dt_s`` seconds since
        the last command; returns (and remembers) the limited twist.
        """
        cfg = self.config
        if not (dt_s > 0 and math.isfinite(dt_s)):
            raise ConfigError(f"dt_s must be > 0, got {dt_s!r}")
        vmax, wmax = cfg.speed_lim_v_mps, cfg.speed_lim_w_radps
        vx = min(max(command.vx_mps, -vmax), vmax)
        vy = min(max(command.vy_mps, -vmax), vmax)
        wz = min(max(command.wz_radps, -wmax), wmax)
        last = self.last
        dvx, dvy, dw = vx - last.vx_mps, vy - last.vy_mps, wz - last.wz_radps

        def lim(delta: float, prev: float, acc: float) -> float:
            a = acc if (prev == 0.0 or delta * prev > 0) else acc * cfg.decel_factor
            return a * dt_s

        scale = 1.0
        for d, prev, acc in ((dvx, last.vx_mps, cfg.accel_lim_v_mps2),
                             (dvy, last.vy_mps, cfg.accel_lim_v_mps2),
                             (dw, last.wz_radps, cfg.accel_lim_w_radps2)):
            if d != 0.0:
                scale = min(scale, lim(d, prev, acc) / abs(d))
        out = Twist2D(last.vx_mps + scale * dvx, last.vy_mps + scale * dvy,
                      last.wz_radps + scale * dw)
        self.last = out
        return out
