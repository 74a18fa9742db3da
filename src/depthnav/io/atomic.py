"""Atomic output: write to a temporary file in the target folder, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from depthnav.core.errors import InputError

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_outputs",
    "check_writable",
]


def check_writable(path: str | Path, force: bool = True) -> Path:
    """Raise InputError when ``path`` exists (and not ``force``) or its folder is missing."""
    p = Path(path)
    if p.exists() and not force:
        raise InputError(f"output {p} exists; use --force to overwrite it")
    if not p.parent.exists():
        raise InputError(f"output folder {p.parent} does not exist")
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    On any exception (KeyboardInterrupt included) the temporary file is removed and
    ``path`` is left as it was.
    """
    p = Path(path)
    if not p.parent.exists():
        raise InputError(f"output folder {p.parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part" + p.suffix,
                                   dir=p.parent)
    except OSError as err:
        raise InputError(f"cannot write {p}: {err.strerror} (folder {p.parent})") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            if tmp_path.is_dir():
                import shutil

                shutil.rmtree(tmp_path)
            else:
                tmp_path.unlink()
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode())


def check_outputs(outputs: list[str | Path], inputs: list[str | Path | None],
                  force: bool = False) -> list[Path]:
    """Check every output path of one command before any work starts.

    Raises InputError when an output is one of the inputs (even with ``force``: an input is
    never replaced), when two outputs are the same file, when an output exists and ``force``
    is not given, when an existing output is not a regular file or folder (a device, a
    FIFO), or when its folder is missing.
    """
    import stat

    def same(a: Path, b: Path) -> bool:
        try:
            return a.resolve() == b.resolve() or (a.exists() and b.exists()
                                                  and os.path.samefile(a, b))
        except OSError:
            return False

    outs = [Path(p) for p in outputs]
    ins = [Path(p) for p in inputs if p is not None]
    for i, o in enumerate(outs):
        for src in ins:
            if same(o, src):
                raise InputError(f"output {o} is also an input; choose another output name "
                                 "(inputs are never overwritten)")
        for other in outs[:i]:
            if same(o, other):
                raise InputError(f"output {o} is given twice")
        if o.exists() or o.is_symlink():
            mode = os.lstat(o).st_mode
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                raise InputError(f"output {o} exists and is not a regular file or folder")
            if not force:
                raise InputError(f"output {o} exists; use --force to overwrite it")
        if not o.parent.exists():
            raise InputError(f"output folder {o.parent} does not exist")
    return outs
