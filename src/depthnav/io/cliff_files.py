"""Cliff detections as files: JSON (points, pixels, scan) or CSV (x, y, z, u, v)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from depthnav.core.errors import InputError
from depthnav.io.atomic import atomic_write_text

__all__ = ["write_cliff_points"]


def write_cliff_points(path: str | Path, result: Any) -> None:
    """Write the points of the CliffResult ``result`` to ``path``: .json (points, pixels,
    scan) or .csv (x, y, z, u, v)."""

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        atomic_write_text(p, json.dumps(result.to_dict(), indent=1) + "\n")
    elif suffix == ".csv":
        lines = ["# depthnav cliff points, floor frame (x forward, y left, z up), metres; "
                 "u, v pixel", "x,y,z,u,v"]
        for (x, y, z), (u, v) in zip(result.points_floor, result.pixels, strict=True):
            lines.append(f"{x:.4f},{y:.4f},{z:.4f},{u},{v}")
        atomic_write_text(p, "\n".join(lines) + "\n")
    else:
        raise InputError(f"unsupported cliff output type {suffix!r} ({p}); use .json or .csv")
