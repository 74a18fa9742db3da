"""Atomic output, files and folders: write into a temporary sibling, then swap it in.

One helper for every output depthnav writes (scans, maps, mounts, pictures, run folders, bags):

* the new output is built in a temporary path beside the target (same file system), so an
  error or Ctrl-C leaves the target exactly as it was and no half-written output behind;
* the swap never leaves a moment with no output: a file replaces a file with one
  ``os.replace``; a folder replaces an existing output with one ``renameat2(RENAME_EXCHANGE)``
  where Linux offers it (else: the old output is renamed aside, the new one renamed in, the
  old one deleted - never deleted first);
* outputs get the permissions of a normally created file or folder under the user's umask
  (``0o666 & ~umask`` / ``0o777 & ~umask``), not the ``0600`` / ``0700`` of ``mkstemp``.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from depthnav.core.errors import InputError

__all__ = [
    "atomic_dir",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_outputs",
    "check_writable",
    "current_umask",
    "replace_path",
]


def check_writable(path: str | Path, force: bool = True) -> Path:
    """Raise InputError when ``path`` exists (and not ``force``) or its folder is missing."""
    p = Path(path)
    if p.exists() and not force:
        raise InputError(f"output {p} exists; use --force to overwrite it")
    if not p.parent.exists():
        raise InputError(f"output folder {p.parent} does not exist")
    return p


def current_umask() -> int:
    """The process umask, read without changing it where /proc tells it (Linux >= 4.7)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)  # no /proc: the only portable way is set-and-restore
    os.umask(mask)
    return mask


def _chmod_like_new(path: Path, is_dir: bool) -> None:
    with contextlib.suppress(OSError):
        os.chmod(path, (0o777 if is_dir else 0o666) & ~current_umask())


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one step (Linux renameat2); False where it is not offered."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    return rc == 0


def replace_path(src: str | Path, dst: str | Path) -> None:
    """Move ``src`` (file or folder) onto ``dst``, replacing what is there, never leaving
    ``dst`` absent while it is replaced: the old output is swapped out (or renamed aside),
    never deleted before the new one is in place.  Both must be on one file system."""
    src, dst = Path(src), Path(dst)
    if not (dst.exists() or dst.is_symlink()):
        os.replace(src, dst)
        return
    if not src.is_dir() and not dst.is_dir():
        os.replace(src, dst)  # file onto file: one atomic rename
        return
    if _exchange(src, dst):
        _remove(src)  # src now holds the old output
        return
    trash = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".old", dir=dst.parent))
    try:
        os.replace(dst, trash / dst.name)
        os.replace(src, dst)
    except BaseException:
        if (trash / dst.name).exists() and not dst.exists():
            os.replace(trash / dst.name, dst)  # put the old output back
        raise
    finally:
        shutil.rmtree(trash, ignore_errors=True)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    On any exception (KeyboardInterrupt included) the temporary file is removed and
    ``path`` is left as it was.  The writer may also make a folder at the yielded path.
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
        _chmod_like_new(tmp_path, tmp_path.is_dir())
        replace_path(tmp_path, p)
    except BaseException:
        _remove(tmp_path)
        raise


@contextlib.contextmanager
def atomic_dir(path: str | Path, *, force: bool = False, make_parents: bool = True
               ) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``path``; on success it replaces ``path``.

    Raises InputError when ``path`` exists and is not an empty folder, unless ``force``.
    On any exception the temporary folder is removed and ``path`` is left as it was.
    """
    out = Path(path)
    if out.exists() and not force and not (out.is_dir() and not any(out.iterdir())):
        raise InputError(f"output {out} exists and is not empty; use --force to overwrite it")
    if make_parents:
        out.parent.mkdir(parents=True, exist_ok=True)
    elif not out.parent.is_dir():
        raise InputError(f"output folder {out.parent} does not exist")
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent))
    try:
        yield tmp
        _chmod_like_new(tmp, True)
        replace_path(tmp, out)
    except BaseException:
        _remove(tmp)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode())


def check_outputs(outputs: Sequence[str | Path], inputs: Sequence[str | Path | None],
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
