"""A sensor_msgs/LaserScan look-alike.

Field names follow sensor_msgs/LaserScan.  Angles are in radians, counter-clockwise
positive about the scan frame's z axis (REP 103: x forward, y left, z up); bin ``i``
has bearing ``angle_min + i * angle_increment``.  Ranges follow REP 117: finite values
lie in ``[range_min, range_max]``, ``+inf`` means "nothing within range_max"
(the bin saw only floor / far readings), ``-inf`` means "too close to measure", and
NaN means "no valid data".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["LaserScan"]


@dataclass
class LaserScan:
    """One 2D scan; see the module docstring for the conventions.

    Attributes
    ----------
    angle_min, angle_max, angle_increment : float
        Bearing of the first and last bin and the step between bins, in rad.
    time_increment, scan_time : float
        Seconds between measurements and between scans.
    range_min, range_max : float
        Limits in metres actually applied to the finite ranges.
    ranges : ndarray, shape (N,), float32
        Ranges in metres, REP 117 special values as described above.
    intensities : ndarray, shape (0,) or (N,), float32
    frame_id : str
        ``header.frame_id``.
    stamp : int or None
        ``header.stamp`` in nanoseconds since the epoch, or None.
    """

    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    time_increment: float = 0.0
    scan_time: float = 0.0
    intensities: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    frame_id: str = ""
    stamp: int | None = None

    def __post_init__(self) -> None:
        self.ranges = np.asarray(self.ranges, dtype=np.float32)
        self.intensities = np.asarray(self.intensities, dtype=np.float32)
        if self.ranges.ndim != 1:
            raise ValueError(f"ranges must be 1-D, got shape {self.ranges.shape}")

    def __len__(self) -> int:
        return int(self.ranges.shape[0])

    def angles(self) -> np.ndarray:
        """Bearing of every bin in rad, shape (N,), float64."""
        return self.angle_min + self.angle_increment * np.arange(len(self), dtype=np.float64)

    def finite_mask(self) -> np.ndarray:
        """Boolean mask of bins that hold a measured (finite) range."""
        return np.isfinite(self.ranges)

    def to_points(self) -> np.ndarray:
        """Finite returns as (x, y) points in the scan frame, metres, shape (M, 2)."""
        m = self.finite_mask()
        a = self.angles()[m]
        r = self.ranges[m].astype(np.float64)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)

    def to_dict(self) -> dict:
        """A JSON-friendly dict with sensor_msgs field names (REP 117 values as strings)."""

        def enc(v: float) -> float | str | None:
            if np.isnan(v):
                return None
            if np.isinf(v):
                return "inf" if v > 0 else "-inf"
            return float(v)

        return {
            "header": {"frame_id": self.frame_id, "stamp_ns": self.stamp},
            "angle_min": self.angle_min,
            "angle_max": self.angle_max,
            "angle_increment": self.angle_increment,
            "time_increment": self.time_increment,
            "scan_time": self.scan_time,
            "range_min": self.range_min,
            "range_max": self.range_max,
            "ranges": [enc(float(v)) for v in self.ranges],
            "intensities": [float(v) for v in self.intensities],
        }

    @classmethod
    def from_dict(cls, d: dict) -> LaserScan:
        """Inverse of :meth:`to_dict`."""

        def dec(v: float | str | None) -> float:
            if v is None:
                return float("nan")
            return float(v)

        header = d.get("header", {})
        return cls(
            angle_min=float(d["angle_min"]),
            angle_max=float(d["angle_max"]),
            angle_increment=float(d["angle_increment"]),
            time_increment=float(d.get("time_increment", 0.0)),
            scan_time=float(d.get("scan_time", 0.0)),
            range_min=float(d["range_min"]),
            range_max=float(d["range_max"]),
            ranges=np.array([dec(v) for v in d["ranges"]], dtype=np.float32),
            intensities=np.array(d.get("intensities", []), dtype=np.float32),
            frame_id=str(header.get("frame_id", "")),
            stamp=header.get("stamp_ns"),
        )
