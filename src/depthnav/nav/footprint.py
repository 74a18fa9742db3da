"""Robot footprints (costmap_2d ``footprint`` / ``robot_radius`` semantics).

The footprint is a polygon in the robot base frame (REP 103: x forward, y left), metres.
When no polygon is given, ``robot_radius`` makes a 16-gon of that radius (Nav2's
``makeFootprintFromRadius``).  ``footprint_padding`` moves every vertex outward by the
padding along each axis (costmap_2d ``padFootprint``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import ConfigError
from depthnav.core.validate import require_finite, require_positive

__all__ = ["Footprint", "parse_footprint", "polygon_inscribed_circumscribed"]


def parse_footprint(
    value: str | Sequence[Sequence[float]] | None,
) -> tuple[tuple[float, float], ...] | None:
    """Parse a ROS footprint: ``"[[x, y], [x, y], ...]"`` string or a nested sequence.

    Returns None for None / empty (``"[]"``), i.e. "use robot_radius".
    Raises ConfigError when it is malformed or has fewer than 3 points.
    """
    if value is None:
        return None
    if isinstance(value, str):
        import yaml

        s = value.strip()
        if s in ("", "[]"):
            return None
        try:
            value = yaml.safe_load(s)
        except yaml.YAMLError as err:
            raise ConfigError(f"footprint must be [[x, y], ...], got {s!r}") from err
    try:
        pts = tuple((float(p[0]), float(p[1])) for p in value)
        bad = any(len(p) != 2 for p in value)
    except (TypeError, ValueError, IndexError, KeyError):
        raise ConfigError(f"footprint must be [[x, y], ...] in metres, got {value!r}") from None
    if bad:
        raise ConfigError(f"footprint points must be [x, y] pairs, got {value!r}")
    if len(pts) == 0:
        return None
    if len(pts) < 3:
        raise ConfigError(f"footprint must have at least 3 points, got {len(pts)}: {value!r}")
    for i, (x, y) in enumerate(pts):
        require_finite(f"footprint[{i}].x", x)
        require_finite(f"footprint[{i}].y", y)
    return pts


def polygon_inscribed_circumscribed(polygon: np.ndarray) -> tuple[float, float]:
    """costmap_2d calculateMinAndMaxDistances: min distance from the origin to the edges,
    max distance to the vertices (metres)."""
    p = np.asarray(polygon, dtype=np.float64)
    a = p
    b = np.roll(p, -1, axis=0)
    ab = b - a
    denom = np.einsum("ij,ij->i", ab, ab)
    t = np.where(denom > 0, np.clip(np.einsum("ij,ij->i", -a, ab) / np.where(denom > 0, denom, 1),
                                    0.0, 1.0), 0.0)
    closest = a + t[:, None] * ab
    rmin = float(np.min(np.hypot(closest[:, 0], closest[:, 1])))
    rmax = float(np.max(np.hypot(p[:, 0], p[:, 1])))
    return rmin, rmax


@renamed_fields({"robot_radius": "robot_radius_m", "footprint_padding": "footprint_padding_m"})
@dataclass(frozen=True)
class Footprint:
    """A robot footprint: a polygon (``footprint``) or a circle (``robot_radius``).

    Parameters
    ----------
    footprint : sequence of (x, y) or str or None
        Polygon vertices in the base frame, metres (>= 3 points), or a ROS string
        ``"[[x, y], ...]"``.  None: use ``robot_radius``.
    robot_radius_m : float
        Circle radius in metres (> 0), used when ``footprint`` is None.
    footprint_padding_m : float
        Metres added to every vertex coordinate away from the origin (>= 0).
    """

    footprint: tuple[tuple[float, float], ...] | None = None
    robot_radius_m: float = 0.46
    footprint_padding_m: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "footprint", parse_footprint(self.footprint))
        if self.footprint is None:
            object.__setattr__(self, "robot_radius_m",
                               require_positive("robot_radius_m", self.robot_radius_m))
        else:
            object.__setattr__(self, "robot_radius_m",
                               require_positive("robot_radius_m", self.robot_radius_m,
                                                allow_zero=True))
        object.__setattr__(self, "footprint_padding_m",
                           require_positive("footprint_padding_m", self.footprint_padding_m,
                                            allow_zero=True))

    @property
    def is_circular(self) -> bool:
        return self.footprint is None

    @property
    def polygon(self) -> np.ndarray:
        """Padded polygon vertices, shape (M, 2), float64, base frame metres."""
        if self.footprint is None:
            r = self.robot_radius_m + self.footprint_padding_m
            a = np.arange(16) * (2 * math.pi / 16)
            return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        p = np.asarray(self.footprint, dtype=np.float64)
        pad = self.footprint_padding_m
        return p + np.sign(p) * pad

    @property
    def inscribed_radius_m(self) -> float:
        """Radius of the largest origin-centred circle inside the footprint."""
        if self.footprint is None:
            return self.robot_radius_m + self.footprint_padding_m
        return polygon_inscribed_circumscribed(self.polygon)[0]

    @property
    def circumscribed_radius_m(self) -> float:
        """Radius of the smallest origin-centred circle containing the footprint."""
        if self.footprint is None:
            return self.robot_radius_m + self.footprint_padding_m
        return polygon_inscribed_circumscribed(self.polygon)[1]

    def transformed(self, x_m: float, y_m: float, yaw_rad: float) -> np.ndarray:
        """Polygon placed at the world pose ``(x_m, y_m, yaw_rad)``, shape (M, 2)."""
        p = self.polygon
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        return np.stack([x_m + c * p[:, 0] - s * p[:, 1], y_m + s * p[:, 0] + c * p[:, 1]], axis=1)

    def outline_points(self, spacing_m: float) -> np.ndarray:
        """Points along the closed outline every ``spacing_m`` (vertices included), (K, 2)."""
        spacing_m = require_positive("spacing_m", spacing_m)
        p = self.polygon
        out = []
        for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
            n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / spacing_m)))
            t = np.arange(n) / n
            out.append(a[None, :] + t[:, None] * (b - a)[None, :])
        return np.concatenate(out, axis=0)


def footprint_polygons(footprint: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Footprint polygon (N, 2) placed at poses (T, 3) -> (T, N, 2) world."""
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0:1] + c * footprint[None, :, 0] - s * footprint[None, :, 1]
    y = poses[:, 1:2] + s * footprint[None, :, 0] + c * footprint[None, :, 1]
    return np.stack([x, y], axis=-1)
