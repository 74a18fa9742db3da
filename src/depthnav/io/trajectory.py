"""Trajectory files: TUM (``t x y z qx qy qz qw``) and Freiburg relation files.

TUM is the format of the TUM RGB-D benchmark, evo and most SLAM tools: one pose per line,
``stamp_s x_m y_m z_m qx qy qz qw`` (the child frame's pose in the fixed frame, quaternion in
ROS order, scalar last), ``#`` comments. A Freiburg relation file (Kümmerle et al. 2009) holds
one relation per line, ``t1_s t2_s x_m y_m z_m roll_rad pitch_rad yaw_rad``: the pose at
``t2`` seen from the pose at ``t1``.

Writing is atomic (a temporary file renamed into place); reading accepts regular files only
and names the file and line of anything it cannot parse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from depthnav.core.errors import InputError
from depthnav.geometry.se2 import quaternion_from_yaw, yaw_from_quaternion
from depthnav.io.atomic import atomic_write_text
from depthnav.io.textfile import read_text_file

__all__ = [
    "Relations",
    "Trajectory",
    "format_tum",
    "read_relations",
    "read_tum",
    "write_tum",
]

#: the largest trajectory / relation file read (bytes); a day at 100 Hz is ~700 MB of text
MAX_FILE_BYTES = 2 * 1024**3


@dataclass(frozen=True)
class Trajectory:
    """Stamped poses: ``stamps_s`` (N,), ``positions_m`` (N, 3), ``quaternions_xyzw`` (N, 4)."""

    stamps_s: NDArray[np.float64]
    positions_m: NDArray[np.float64]
    quaternions_xyzw: NDArray[np.float64]

    def __post_init__(self) -> None:
        n = self.stamps_s.shape[0]
        if self.stamps_s.shape != (n,) or self.positions_m.shape != (n, 3) \
                or self.quaternions_xyzw.shape != (n, 4):
            raise InputError(
                "a trajectory needs stamps (N,), positions (N, 3) and quaternions (N, 4); got "
                f"{self.stamps_s.shape}, {self.positions_m.shape}, {self.quaternions_xyzw.shape}")
        for name in ("stamps_s", "positions_m", "quaternions_xyzw"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InputError(f"trajectory {name} holds NaN or infinite values")

    def __len__(self) -> int:
        return int(self.stamps_s.shape[0])

    @classmethod
    def from_poses_2d(cls, stamps_s: ArrayLike, poses: ArrayLike,
                      z_m: float = 0.0) -> Trajectory:
        """Planar ``poses (N, 3)`` of ``(x_m, y_m, yaw_rad)`` at ``stamps_s`` (N,), at height
        ``z_m``."""
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        t = np.asarray(stamps_s, dtype=np.float64).reshape(-1)
        pos = np.column_stack([p[:, 0], p[:, 1], np.full(len(p), float(z_m))])
        return cls(t, pos, quaternion_from_yaw(p[:, 2]))

    def poses_2d(self) -> NDArray[np.float64]:
        """``(N, 3)`` planar poses ``(x_m, y_m, yaw_rad)`` (yaw about z of each quaternion)."""
        return np.column_stack([self.positions_m[:, 0], self.positions_m[:, 1],
                                yaw_from_quaternion(self.quaternions_xyzw)])


@dataclass(frozen=True)
class Relations:
    """Freiburg relations: ``stamp1_s``, ``stamp2_s`` (N,) and ``xyz_rpy`` (N, 6) m / rad."""

    stamp1_s: NDArray[np.float64]
    stamp2_s: NDArray[np.float64]
    xyz_rpy: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.stamp1_s.shape[0])

    def poses_2d(self) -> NDArray[np.float64]:
        """``(N, 3)`` relative planar poses ``(x_m, y_m, yaw_rad)``."""
        return self.xyz_rpy[:, [0, 1, 5]]


def _read_lines(path: str | Path, what: str) -> tuple[Path, list[str]]:
    p = Path(path)
    return p, read_text_file(p, what, MAX_FILE_BYTES).splitlines()


def _parse_rows(path: Path, lines: list[str], columns: int, what: str) -> NDArray[np.float64]:
    rows: list[list[float]] = []
    for number, line in enumerate(lines, start=1):
        body = line.split("#", 1)[0].replace(",", " ").split()
        if not body:
            continue
        if len(body) != columns:
            raise InputError(f"{path}:{number}: a {what} line has {columns} numbers, "
                             f"found {len(body)}")
        try:
            values = [float(v) for v in body]
        except ValueError:
            raise InputError(f"{path}:{number}: not a number in {line.strip()!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"{path}:{number}: NaN or infinite value")
        rows.append(values)
    if not rows:
        raise InputError(f"{path} holds no {what} lines")
    return np.asarray(rows, dtype=np.float64)


def read_tum(path: str | Path) -> Trajectory:
    """Read a TUM trajectory file; quaternions are normalised, order kept as in the file."""
    p, lines = _read_lines(path, "trajectory")
    data = _parse_rows(p, lines, 8, "TUM trajectory")
    q = data[:, 4:8]
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(norm < 1e-6)
    if bad.size:
        raise InputError(f"{p}: pose {int(bad[0]) + 1} has a zero quaternion")
    return Trajectory(data[:, 0].copy(), data[:, 1:4].copy(), q / norm[:, None])


def format_tum(trajectory: Trajectory) -> str:
    """The TUM text of ``trajectory`` (stamps to the nanosecond, positions to the micrometre)."""
    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for t, p, q in zip(trajectory.stamps_s, trajectory.positions_m,
                       trajectory.quaternions_xyzw, strict=True):
        lines.append(f"{t:.9f} {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} "
                     f"{q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}")
    return "\n".join(lines) + "\n"


def write_tum(path: str | Path, trajectory: Trajectory) -> None:
    """Write ``trajectory`` as the TUM file ``path``, atomically."""
    atomic_write_text(path, format_tum(trajectory))


def read_relations(path: str | Path) -> Relations:
    """Read a Freiburg relation file (``t1 t2 x y z roll pitch yaw`` per line)."""
    p, lines = _read_lines(path, "relation file")
    data = _parse_rows(p, lines, 8, "relation")
    return Relations(data[:, 0].copy(), data[:, 1].copy(), data[:, 2:8].copy())
