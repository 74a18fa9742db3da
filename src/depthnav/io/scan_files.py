"""LaserScan files: JSON (sensor_msgs field names), CSV (one row per bin) and NPZ.

REP 117 special values: JSON writes ``"inf"`` / ``"-inf"`` and ``null`` for NaN; CSV and
NPZ keep IEEE ``inf`` / ``-inf`` / ``nan``.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import InputError
from depthnav.core.laserscan import LaserScan
from depthnav.io.atomic import atomic_path, atomic_write_text

__all__ = ["SCAN_FORMATS", "read_scan", "write_scan"]

SCAN_FORMATS = (".json", ".csv", ".npz")

_META = ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time",
         "range_min", "range_max")


def write_scan(path: str | Path, scan: LaserScan) -> None:
    """Write ``scan`` to ``path`` in the format its extension chooses (.json, .csv, .npz),
    atomically."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        atomic_write_text(p, json.dumps(scan.to_dict(), indent=1) + "\n")
    elif suffix == ".csv":
        buf = io.StringIO()
        buf.write("# depthnav LaserScan; angles rad (CCW, x forward), ranges m (REP 117)\n")
        for k in _META:
            buf.write(f"# {k}: {getattr(scan, k)!r}\n")
        buf.write(f"# frame_id: {scan.frame_id}\n# stamp_ns: {scan.stamp}\n")
        buf.write("index,angle_rad,range_m\n")
        for i, (a, r) in enumerate(zip(scan.angles(), scan.ranges, strict=True)):
            buf.write(f"{i},{a:.9f},{float(r):.6f}\n")
        atomic_write_text(p, buf.getvalue())
    elif suffix == ".npz":
        meta: dict[str, Any] = {k: np.float64(getattr(scan, k)) for k in _META}
        with atomic_path(p) as tmp, open(tmp, "wb") as fh:
            np.savez(
                fh, ranges=scan.ranges, intensities=scan.intensities,
                frame_id=np.array(scan.frame_id),
                stamp_ns=np.array(-1 if scan.stamp is None else scan.stamp, np.int64), **meta,
            )
    else:
        raise InputError(
            f"unsupported scan output {suffix!r}; use one of {', '.join(SCAN_FORMATS)}"
        )


def read_scan(path: str | Path) -> LaserScan:
    """Read a scan written by :func:`write_scan`."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        return LaserScan.from_dict(json.loads(p.read_text()))
    if suffix == ".npz":
        with np.load(p) as z:
            stamp_npz = int(z["stamp_ns"])
            return LaserScan(
                ranges=z["ranges"], intensities=z["intensities"], frame_id=str(z["frame_id"]),
                stamp=None if stamp_npz < 0 else stamp_npz, **{k: float(z[k]) for k in _META},
            )
    if suffix == ".csv":
        meta: dict[str, str] = {}
        ranges = []
        for line in p.read_text().splitlines():
            if line.startswith("# ") and ": " in line:
                k, v = line[2:].split(": ", 1)
                meta[k] = v
            elif line and line[0].isdigit():
                ranges.append(float(line.split(",")[2]))
        stamp = (None if meta.get("stamp_ns", "None") == "None"
                             else int(meta["stamp_ns"]))
        return LaserScan(ranges=np.array(ranges, np.float32), frame_id=meta.get("frame_id", ""),
                         stamp=stamp, **{k: float(meta[k]) for k in _META})  # type: ignore[arg-type]
    raise InputError(f"unsupported scan file {suffix!r}")
