"""Atomic output, files and folders: write into a temporary sibling, then swap it in.

One helper for every output depthnav writes (scans, maps, mounts, pictures, run folders, bags):

* the new output is built in a temporary path beside the target (same file system), so an
  error or Ctrl-C leaves the target exactly as it was and no half-written output behind;
* the swap never leaves a moment with no output: a file replaces a file with one
  ``os.replace``; a folder replaces an existing output with one ``renameat2(RENAME_EXCHANGE)``
  where Linux offers it (else: the old output is renamed aside, the new one renamed in, the
  old one deleted - never deleted first);
* outputs get the permissions of a normally created file or folder under the user's umask
  (``0o666 & ~umask`` / ``0o777 & ~umask``), not the ``0600`` / ``0700`` of ``mkstemp``;
* an output is *claimed* for the whole run (:func:`claim_output`, done by
  :func:`check_outputs`, :func:`atomic_dir` and the bag writer): an exclusive ``flock`` on
  ``.NAME.lock`` beside it, so a second run on the same output fails at once, and a crashed
  run's lock is free again (the kernel drops it with the process);
* without ``--force`` the final rename never replaces an output that appeared during the run
  (``renameat2(RENAME_NOREPLACE)``, else ``link``), checked in the same step as the rename;
* every temporary path is registered until it is renamed in or removed, so an interrupted
  command can remove what is left and name what it could not (:func:`cleanup_pending`).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import ctypes.util
import errno
import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from depthnav.core.errors import InputError

__all__ = [
    "OutputClaim",
    "atomic_dir",
    "atomic_group",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_outputs",
    "check_writable",
    "claim_output",
    "claimed",
    "cleanup_pending",
    "current_umask",
    "lock_path",
    "move_new",
    "register_pending",
    "release_outputs",
    "release_outputs_of",
    "replace_path",
    "unregister_pending",
]


@dataclass
class OutputClaim:
    """This process's exclusive claim on one output (an flock held on ``lock``)."""

    path: Path
    lock: Path
    fd: int
    force: bool


# Process state by nature: the locks this process holds and the temporary paths it is
# building.  A lock belongs to the process (flock), so the registry cannot be per call.
_CLAIMS: dict[str, OutputClaim] = {}
_PENDING: dict[str, Path] = {}


def _key(path: Path) -> str:
    return os.path.abspath(path)


def lock_path(path: str | Path) -> Path:
    """The lock file claiming ``path``: ``.NAME.lock`` in the same folder."""
    p = Path(path)
    return p.parent / f".{p.name}.lock"


def claim_output(path: str | Path, force: bool = False) -> OutputClaim:
    """Claim ``path`` as this process's output until :func:`release_outputs` (or exit).

    Raises InputError when another live process holds the claim (a second run on the same
    output) or when the lock cannot be made (read-only folder ...).  Claiming again in the
    same process returns the held claim (``force`` is or-ed in).
    """
    p = Path(path)
    held = _CLAIMS.get(_key(p))
    if held is not None:
        held.force = held.force or force
        return held
    lock = lock_path(p)
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as err:
            raise InputError(f"cannot write {p}: {err.strerror} (folder {p.parent})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            try:
                other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            except OSError:
                other = "?"
            os.close(fd)
            if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise InputError(f"output {p} is being written by another depthnav run "
                                 f"(pid {other}, lock {lock}); wait for it or choose "
                                 "another output") from None
            raise InputError(f"cannot lock {lock}: {err.strerror}") from None
        try:  # the previous holder may have removed the file between our open and lock
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    claim = OutputClaim(p, lock, fd, force)
    _CLAIMS[_key(p)] = claim
    return claim


def _release(claim: OutputClaim) -> None:
    _CLAIMS.pop(_key(claim.path), None)
    with contextlib.suppress(OSError):
        os.unlink(claim.lock)  # while still locked: a waiting run then locks a fresh file
    with contextlib.suppress(OSError):
        os.close(claim.fd)


def release_outputs() -> None:
    """Release every output this process claimed (the CLI does it when a command ends)."""
    for claim in list(_CLAIMS.values()):
        _release(claim)


def release_outputs_of(path: str | Path) -> None:
    """Release this process's claim on ``path`` (no-op when it holds none)."""
    claim = claimed(path)
    if claim is not None:
        _release(claim)


atexit.register(release_outputs)


def claimed(path: str | Path) -> OutputClaim | None:
    """This process's claim on ``path``, if any."""
    return _CLAIMS.get(_key(Path(path)))


def register_pending(path: str | Path) -> None:
    """Note a temporary path being built (removed by :func:`cleanup_pending` if left)."""
    _PENDING[_key(Path(path))] = Path(path)


def unregister_pending(path: str | Path) -> None:
    """Forget a temporary ``path`` registered for clean-up (it was renamed or removed)."""
    _PENDING.pop(_key(Path(path)), None)


def cleanup_pending() -> list[Path]:
    """Remove every temporary path still registered; return those that could not be
    removed (the CLI names them after an interrupt)."""
    left = []
    for key, p in list(_PENDING.items()):
        _remove(p)
        if p.exists() or p.is_symlink():
            left.append(p)
        else:
            _PENDING.pop(key, None)
    return left


def check_writable(path: str | Path, force: bool = True) -> Path:
    """Raise InputError when ``path`` exists (and not ``force``) or its folder is missing;
    then claim it (:func:`claim_output`)."""
    p = Path(path)
    if p.exists() and not force:
        raise InputError(f"output {p} exists; use --force to overwrite it")
    if not p.parent.exists():
        raise InputError(f"output folder {p.parent} does not exist")
    claim_output(p, force)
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


_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _renameat2(a: Path, b: Path, flags: int) -> int | None:
    """Linux renameat2: 0 on success, the errno on failure, None where it is not offered."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), flags)
    if rc == 0:
        return 0
    err = ctypes.get_errno()
    return None if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP) else err


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one step (Linux renameat2); False where it is not offered."""
    return _renameat2(a, b, _RENAME_EXCHANGE) == 0


def move_new(src: str | Path, dst: str | Path) -> None:
    """Rename ``src`` onto ``dst`` only if ``dst`` does not exist, checked in the same step
    (renameat2 NOREPLACE; else ``link`` for a file).  Raises InputError when it exists."""
    src, dst = Path(src), Path(dst)
    appeared = InputError(f"output {dst} appeared while this run was writing it (another "
                          "program?); it was not overwritten; use --force to overwrite it")
    rc = _renameat2(src, dst, _RENAME_NOREPLACE)
    if rc == 0:
        return
    if rc == errno.EEXIST:
        raise appeared
    if rc is not None:
        raise OSError(rc, os.strerror(rc), str(dst))
    if not src.is_dir():
        try:
            os.link(src, dst)
        except FileExistsError:
            raise appeared from None
        except OSError:
            pass  # no hard links here (some FUSE/network file systems): check, then rename
        else:
            os.unlink(src)
            return
    if dst.exists() or dst.is_symlink():
        raise appeared
    os.rename(src, dst)


def _finish(tmp: Path, out: Path, force: bool, allow_empty_dir: bool = False) -> None:
    """Move the finished temporary ``tmp`` onto ``out``: replace with ``force`` (or when
    ``out`` is an empty folder and ``allow_empty_dir``), else only if ``out`` is absent."""
    if force or (allow_empty_dir and out.is_dir() and not out.is_symlink()
                 and not any(out.iterdir())):
        replace_path(tmp, out)
    else:
        move_new(tmp, out)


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
        register_pending(src)
        _remove(src)  # src now holds the old output
        unregister_pending(src)
        return
    # not registered as pending: while it holds the old output, an interrupt's clean-up
    # must not delete it (the except below puts it back)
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
def atomic_path(path: str | Path, *, force: bool | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    On any exception (KeyboardInterrupt included) the temporary file is removed and
    ``path`` is left as it was.  The writer may also make a folder at the yielded path.
    ``force=False`` (or a claim made without ``force``, see :func:`check_outputs`) never
    replaces an existing ``path``, even one that appeared during the run; ``None`` (the
    default, unclaimed) replaces as before.
    """
    p = Path(path)
    claim = claimed(p)
    if force is None:
        force = True if claim is None else claim.force
    if not p.parent.exists():
        raise InputError(f"output folder {p.parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part" + p.suffix,
                                   dir=p.parent)
    except OSError as err:
        raise InputError(f"cannot write {p}: {err.strerror} (folder {p.parent})") from None
    os.close(fd)
    tmp_path = Path(tmp)
    register_pending(tmp_path)
    try:
        yield tmp_path
        _chmod_like_new(tmp_path, tmp_path.is_dir())
        _finish(tmp_path, p, force)
        if claim is not None:
            claim.force = True  # written by this run: this run may write it again
    except BaseException:
        _remove(tmp_path)
        raise
    finally:
        if not (tmp_path.exists() or tmp_path.is_symlink()):
            unregister_pending(tmp_path)


@contextlib.contextmanager
def atomic_group(paths: Sequence[str | Path]) -> Iterator[list[Path]]:
    """Temporary paths for several outputs of one command: all appear together or none.

    Yields one temporary path per output (beside it, with its suffix, see
    :func:`atomic_path`). On success they are moved onto their outputs; when a move fails
    (a full disk, a vanished folder), the outputs this group had already created are
    removed again. An exception in the body touches no output.
    """
    outs = [Path(p) for p in paths]
    existed = {p: p.exists() or p.is_symlink() for p in outs}
    moving = False
    try:
        with contextlib.ExitStack() as stack:
            tmps = [stack.enter_context(atomic_path(p)) for p in outs]
            yield tmps
            moving = True
    except BaseException:
        if moving:
            for p in outs:
                if not existed[p] and (p.exists() or p.is_symlink()):
                    _remove(p)
        raise


@contextlib.contextmanager
def atomic_dir(path: str | Path, *, force: bool = False, make_parents: bool = True
               ) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``path``; on success it replaces ``path``.

    Raises InputError when ``path`` exists and is not an empty folder, unless ``force``,
    or when another run has claimed it; ``path`` is claimed (:func:`claim_output`) and,
    without ``force``, never replaced by the final rename if it appeared meanwhile.
    On any exception the temporary folder is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : str or Path
        The output folder.
    force : bool
        Replace an existing output.
    make_parents : bool
        Create missing parent folders.
    """
    out = Path(path)
    if out.exists() and not force and not (out.is_dir() and not any(out.iterdir())):
        raise InputError(f"output {out} exists and is not empty; use --force to overwrite it")
    if make_parents:
        out.parent.mkdir(parents=True, exist_ok=True)
    elif not out.parent.is_dir():
        raise InputError(f"output folder {out.parent} does not exist")
    held = claimed(out) is not None
    claim = claim_output(out, force)
    force = claim.force
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent))
        register_pending(tmp)
        try:
            yield tmp
            _chmod_like_new(tmp, True)
            _finish(tmp, out, force, allow_empty_dir=True)
        except BaseException:
            _remove(tmp)
            raise
        finally:
            if not tmp.exists():
                unregister_pending(tmp)
    finally:
        if not held:
            _release(claim)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode())


def check_outputs(outputs: Sequence[str | Path], inputs: Sequence[str | Path | None],
                  force: bool = False, *, claim: bool = True) -> list[Path]:
    """Check every output path of one command before any work starts.

    Raises InputError when an output is one of the inputs (even with ``force``: an input is
    never replaced), when two outputs are the same file, when an output exists and ``force``
    is not given, when an existing output is not a regular file or folder (a device, a
    FIFO), when its folder is missing, or when another run has claimed it.  Every output is
    then claimed for the rest of the run (:func:`claim_output`) unless ``claim`` is false.

    Parameters
    ----------
    outputs : sequence of path
        The command's outputs.
    inputs : sequence of path or None
        Its inputs (None entries are skipped).
    force : bool
        Existing outputs may be replaced.
    claim : bool
        Claim the outputs for this run.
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
    for o in outs if claim else ():
        claim_output(o, force)
    return outs
