"""Batch inputs: bags, folders and glob patterns -> one recording per item, with its output name.

A path that is a recording (a ``.bag`` / ``.mcap`` / ``.db3`` file, a ROS 2 bag folder, an
image / TUM / simulator-run folder, a depth image file) is one item.  A folder that is none of
these is searched recursively for bags and ROS 2 bag folders.  Glob patterns (``*``, ``?``,
``[``, ``**``) are expanded.  Each item gets an output stem: the file's stem, or, when two
items share one, its path below their common folder joined with ``__``.
"""

from __future__ import annotations

import glob
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from depthnav.batch.errors import BatchError

__all__ = ["BatchItem", "expand_inputs", "input_fingerprint", "name_items"]

BAG_SUFFIXES = (".bag", ".mcap", ".db3")
IMAGE_SUFFIXES = (".png", ".npy", ".pgm", ".tif", ".tiff")


@dataclass(frozen=True)
class BatchItem:
    """One input recording and the stem of its outputs under the output folder."""

    path: Path
    name: str


def _is_recording(p: Path) -> bool:
    if p.is_file():
        return p.suffix.lower() in BAG_SUFFIXES + IMAGE_SUFFIXES
    if p.is_dir():
        if (p / "metadata.yaml").is_file() or (p / "depth.txt").is_file():
            return True
        if (p / "depth").is_dir() or (p / "meta.yaml").is_file():
            return True  # simulator run folder / folder with depth/
        return any(q.suffix.lower() in IMAGE_SUFFIXES for q in p.iterdir() if q.is_file())
    return False


def _search(folder: Path) -> list[Path]:
    found: list[Path] = []
    for root, dirs, files in os.walk(folder):
        r = Path(root)
        if r != folder and (r / "metadata.yaml").is_file():
            found.append(r)
            dirs[:] = []
            continue
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for f in sorted(files):
            if Path(f).suffix.lower() in BAG_SUFFIXES and not f.startswith("."):
                found.append(r / f)
    return found


def expand_inputs(specs: list[str]) -> list[Path]:
    """Paths of the recordings named by ``specs`` (paths, folders, glob patterns), in order,
    without duplicates.

    Raises
    ------
    BatchError
        A path that does not exist, a pattern or folder that matches no recording.
    """
    out: list[Path] = []
    for spec in specs:
        if any(c in spec for c in "*?["):
            matches = sorted(glob.glob(spec, recursive=True))
            if not matches:
                raise BatchError(f"no input matches {spec!r}")
            paths = [Path(m) for m in matches]
        else:
            p = Path(spec)
            if not p.exists():
                raise BatchError(f"input not found: {spec}")
            paths = [p]
        for p in paths:
            if p.is_dir() and not _is_recording(p):
                found = _search(p)
                if not found:
                    raise BatchError(f"no bag found in folder {p}")
                out.extend(found)
            elif p.is_file() or p.is_dir():
                out.append(p)
    seen: set[Path] = set()
    unique = []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            unique.append(p)
    return unique


def name_items(paths: list[Path]) -> list[BatchItem]:
    """:class:`BatchItem` per path with a unique output stem."""
    stems = [p.stem if p.is_file() else p.name for p in paths]
    if len(set(stems)) == len(stems):
        return [BatchItem(p, s) for p, s in zip(paths, stems, strict=True)]
    resolved = [p.resolve() for p in paths]
    common = Path(os.path.commonpath([str(r.parent) for r in resolved]))
    names = []
    for r in resolved:
        rel = r.relative_to(common)
        parts = [*rel.parts[:-1], rel.stem if r.is_file() else rel.name]
        names.append("__".join(parts))
    if len(set(names)) != len(names):  # pragma: no cover - same stem, different suffix
        names = [f"{n}__{(p.suffix or 'dir').lstrip('.')}" for n, p in zip(names, paths,
                                                                           strict=True)]
    return [BatchItem(p, n) for p, n in zip(paths, names, strict=True)]


def input_fingerprint(path: Path) -> str:
    """Size and modification time of a file, or of every file under a folder (hex digest).

    Cheap (no content read): a recording rewritten in place changes its size or mtime.
    """
    h = hashlib.sha256()
    files = [path] if path.is_file() else sorted(q for q in path.rglob("*") if q.is_file())
    for q in files:
        st = q.stat()
        h.update(f"{q.relative_to(path) if q != path else q.name}\0{st.st_size}\0"
                 f"{st.st_mtime_ns}\n".encode())
    return h.hexdigest()[:32]
