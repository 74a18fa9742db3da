"""Exception hierarchy of depthnav.

Every error a user can cause derives from :class:`DepthnavError`; the CLI turns
any of them into one line on stderr and exit code 2.  ``ConfigError`` and
``InputError`` also derive from :class:`ValueError`, so plain ``except ValueError``
callers keep working.
"""

from __future__ import annotations

__all__ = [
    "BagError",
    "CalibrationError",
    "ConfigError",
    "DepthnavError",
    "InputError",
    "NoPathFound",
    "OutOfBounds",
    "SceneError",
    "StartOccupied",
]


class DepthnavError(Exception):
    """Base class of all errors raised by depthnav on bad input or configuration."""


class ConfigError(DepthnavError, ValueError):
    """A configuration field has a wrong value; the message names field, value and allowed range."""


class InputError(DepthnavError, ValueError):
    """Input data is unusable (wrong encoding, wrong size, unreadable file...)."""


class CalibrationError(DepthnavError):
    """Floor calibration could not run at all (not raised for a merely bad frame)."""


class BagError(DepthnavError):
    """A ROS bag could not be read or written; the message names the topic / index."""


class SceneError(DepthnavError, ValueError):
    """A simulator scene file is invalid."""


class StartOccupied(DepthnavError):
    """The planner's start pose lies in a lethal cell."""


class NoPathFound(DepthnavError):
    """No path connects start and goal on the costmap."""


class OutOfBounds(DepthnavError):
    """A world position falls outside the map or costmap."""
