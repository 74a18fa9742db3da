"""Run folders (docs/sim.md): the one writer and reader shared by ``sim`` and ``navigate``.

A run folder holds ``meta.yaml`` (``format: depthnav-sim-run``, ``version``, the sensors with
one ``rate_hz`` each), CSV tables stamped in nanoseconds, scans as ``.npz`` (LaserScan fields,
``scan_time`` taken from the scans themselves, so it always matches the sensor's rate),
``depth/*.png`` (16UC1 mm) and ``camera_info.yaml``.  It is written into a temporary sibling
and swapped in whole (:func:`depthnav.io.atomic.atomic_dir`).

Readers recognise a run folder by its ``format`` and ``version`` fields
(:func:`read_run_meta`), never by searching the text.
"""

from __future__ import annotations

import contextlib
import csv
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from depthnav.core.errors import InputError
from depthnav.core.laserscan import LaserScan
from depthnav.io.atomic import atomic_dir

__all__ = [
    "DEFAULT_START_STAMP_NS",
    "RUN_FORMAT",
    "RUN_VERSION",
    "SUPPORTED_VERSIONS",
    "RunFolderWriter",
    "is_run_folder",
    "read_run_meta",
    "write_run_folder",
]

RUN_FORMAT = "depthnav-sim-run"
#: 2: ``scan_time`` of every scan follows its sensor's ``rate_hz`` (1 could disagree)
RUN_VERSION = 2
SUPPORTED_VERSIONS = (1, 2)
DEFAULT_START_STAMP_NS = 1_700_000_000_000_000_000
_META_MAX_BYTES = 1 << 20


def _fmt(v: Any) -> str:
    if isinstance(v, np.float32 | np.float16):
        return str(v) if math.isfinite(v) else str(float(v))  # shortest float32 text
    if isinstance(v, float | np.floating):
        return repr(float(v)) if math.isfinite(v) else str(float(v))
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v)


class RunFolderWriter:
    """Writes the files of one run folder into ``path`` (the temporary folder being built).

    Use through :func:`write_run_folder`, which swaps the folder in on success.  Stamps are
    ``start_stamp_ns + round(t_s * 1e9)``.
    """

    def __init__(self, path: Path, start_stamp_ns: int = DEFAULT_START_STAMP_NS) -> None:
        self.path = Path(path)
        self.start_stamp_ns = int(start_stamp_ns)

    def stamp_ns(self, t_s: float) -> int:
        """Nanosecond stamp of simulated time ``t_s`` (s)."""
        return self.start_stamp_ns + int(round(t_s * 1e9))

    def csv(self, name: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        """The CSV table ``name``: the ``header`` row, then ``rows`` (floats as ``repr``,
        non-finite as ``nan``/``inf``)."""
        with (self.path / name).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows([_fmt(v) for v in r] for r in rows)

    def scans(self, name: str, stamps_ns: Sequence[int], scans: Sequence[LaserScan]) -> None:
        """``scans`` of one sensor as ``name`` (.npz): ``stamps_ns``, ``ranges`` (T, N) float32
        and the LaserScan fields of the first scan (one sensor: one geometry, one rate)."""
        if len(stamps_ns) != len(scans):
            raise ValueError(f"{len(stamps_ns)} stamps for {len(scans)} scans")
        if not scans:
            return
        s0 = scans[0]
        np.savez_compressed(
            self.path / name, stamps_ns=np.asarray(stamps_ns, np.int64),
            ranges=np.stack([s.ranges for s in scans]).astype(np.float32),
            angle_min=np.float64(s0.angle_min), angle_max=np.float64(s0.angle_max),
            angle_increment=np.float64(s0.angle_increment),
            time_increment=np.float64(s0.time_increment), scan_time=np.float64(s0.scan_time),
            range_min=np.float64(s0.range_min), range_max=np.float64(s0.range_max),
            frame_id=np.array(s0.frame_id))

    def text(self, name: str, text: str) -> None:
        """The text file ``name`` holding ``text`` (``scene.yaml`` ...)."""
        (self.path / name).write_text(text)

    def yaml(self, name: str, data: dict[str, Any]) -> None:
        """The YAML file ``name`` of ``data``, in key order (``report.yaml`` ...)."""
        self.text(name, yaml.safe_dump(data, sort_keys=False))

    def meta(self, meta: dict[str, Any]) -> None:
        """``meta.yaml``: ``format`` and ``version`` first, then ``meta`` as given."""
        body = {k: v for k, v in meta.items() if k not in ("format", "version")}
        self.yaml("meta.yaml", {"format": RUN_FORMAT, "version": RUN_VERSION, **body})


@contextlib.contextmanager
def write_run_folder(out_dir: str | Path, *, force: bool = False,
                     start_stamp_ns: int = DEFAULT_START_STAMP_NS) -> Iterator[RunFolderWriter]:
    """Build a run folder atomically: yields a :class:`RunFolderWriter` on a temporary
    sibling of ``out_dir``, which replaces ``out_dir`` when the block ends without error.

    Raises InputError when ``out_dir`` exists and is not an empty folder, unless ``force``.
    ``start_stamp_ns`` is the ROS stamp of simulated time 0 (recorded in ``meta.yaml``).
    """
    with atomic_dir(out_dir, force=force) as tmp:
        yield RunFolderWriter(tmp, start_stamp_ns)


def read_run_meta(folder: str | Path) -> dict[str, Any]:
    """``meta.yaml`` of a run folder, checked: ``format`` is :data:`RUN_FORMAT` and
    ``version`` one of :data:`SUPPORTED_VERSIONS`.  Raises InputError naming the file."""
    p = Path(folder) / "meta.yaml"
    if not p.is_file():
        raise InputError(f"{folder} is not a simulator run folder (no meta.yaml)")
    try:
        with p.open("rb") as f:
            raw = f.read(_META_MAX_BYTES + 1)
        if len(raw) > _META_MAX_BYTES:
            raise InputError(f"{p} is larger than {_META_MAX_BYTES} bytes")
        meta = yaml.safe_load(raw.decode())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise InputError(f"{p} is not valid YAML: {err}") from err
    if not isinstance(meta, dict):
        raise InputError(f"{p} must be a YAML mapping")
    if meta.get("format") != RUN_FORMAT:
        raise InputError(f"{p}: format is {meta.get('format')!r}, expected {RUN_FORMAT!r}")
    version = meta.get("version")
    if isinstance(version, bool) or version not in SUPPORTED_VERSIONS:
        raise InputError(f"{p}: version {version!r} is not supported "
                         f"(this depthnav reads {', '.join(map(str, SUPPORTED_VERSIONS))})")
    return meta


def is_run_folder(folder: str | Path) -> bool:
    """True when ``folder`` holds a readable run folder ``meta.yaml`` (format + version)."""
    try:
        read_run_meta(folder)
    except InputError:
        return False
    return True
