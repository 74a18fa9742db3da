"""Writing ROS 1 / ROS 2 bags atomically.

The output format follows the path:

===============  ===========================================================
``*.bag``        ROS 1 bag (rosbag 2.0)
``*.mcap``       one ROS 2 MCAP file (Foxglove, ``ros2 bag`` Iron+ open it as is)
``*.db3``        one ROS 2 sqlite3 file
no suffix        a ROS 2 bag folder (``metadata.yaml`` + sqlite3 file)
===============  ===========================================================

Everything is written into a hidden ``.NAME.*.part`` folder beside the target and renamed
onto it only when the bag is complete; on any error or Ctrl-C that folder is removed, so
no half-written output is ever left under the target name.  An existing output is only
replaced with ``force=True``.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile
from pathlib import Path
from typing import Any

from depthnav.core.errors import BagError, InputError
from depthnav.io import atomic
from depthnav.io.atomic import replace_path
from depthnav.io.ros._lib import require_rosbags
from depthnav.io.ros.mcap_crc import add_chunk_crcs
from depthnav.io.ros.messages import MessageFactory

__all__ = ["BagWriter", "OutputFormat", "output_format"]

log = logging.getLogger(__name__)


class OutputFormat:
    """What :func:`output_format` decided: ROS version, storage, single file or folder."""

    def __init__(self, ros_version: int, storage: str, single_file: bool) -> None:
        self.ros_version = ros_version
        self.storage = storage
        self.single_file = single_file

    def __repr__(self) -> str:
        kind = "file" if self.single_file else "folder"
        return f"OutputFormat(ROS {self.ros_version}, {self.storage}, {kind})"

    def describe(self) -> str:
        """One line for the user: "ROS 1 bag", "ROS 2 mcap" ..."""
        if self.ros_version == 1:
            return "ROS 1 bag"
        return f"ROS 2 {self.storage}" + ("" if self.single_file else " bag folder")


def output_format(path: str | Path) -> OutputFormat:
    """Format chosen by the output path's extension (see the module docstring)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".bag":
        return OutputFormat(1, "rosbag1", True)
    if suffix == ".mcap":
        return OutputFormat(2, "mcap", True)
    if suffix == ".db3":
        return OutputFormat(2, "sqlite3", True)
    if suffix == "" or p.is_dir():
        return OutputFormat(2, "sqlite3", False)
    raise InputError(
        f"cannot tell the bag format of {p}: use .bag (ROS 1), .mcap or .db3 (ROS 2) "
        "or a folder name without extension (ROS 2 sqlite3 bag folder)"
    )


class BagWriter:
    """Writes one bag; use as a context manager.

    Parameters
    ----------
    path : str or Path
        Output; its extension picks the format (:func:`output_format`).
    force : bool
        Replace an existing output (only once the new one is complete).
    compress : bool or {"lz4", "bz2"}
        Compress the chunks: lz4 (or ``"bz2"``) for ROS 1, zstd for MCAP (sqlite3: ignored).
        ROS 1 LZ4 chunks use the frame layout of ROS's own roslz4 (independent blocks,
        content checksum, no content size), so ``rosbag`` reads them.

    Attributes
    ----------
    factory : MessageFactory
        Builds and serialises messages in the output's ROS version.
    counts : dict
        Messages written per topic.
    """

    def __init__(self, path: str | Path, *, force: bool = False,
                 compress: bool | str = False) -> None:
        if compress not in (False, True, "lz4", "bz2"):
            raise InputError(f"compress must be false, true, 'lz4' or 'bz2', got {compress!r}")
        self.path = Path(path)
        self.format = output_format(self.path)
        self.force = force
        self.compress = compress
        self.factory = MessageFactory(self.format.ros_version)
        self.counts: dict[str, int] = {}
        self._conns: dict[tuple[str, str], Any] = {}
        self._writer: Any = None
        self._tmpdir: Path | None = None
        self._inner: Path | None = None
        self.stale_parts: list[str] = []
        self._claim: atomic.OutputClaim | None = None
        self._held = False

    @property
    def ros_version(self) -> int:
        return self.format.ros_version

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def open(self) -> None:
        """Check the output (InputError when it exists without ``force``) and start the bag
        in a temporary file beside it."""
        p = self.path
        if p.exists() and not self.force:
            raise InputError(f"output {p} exists; use --force to overwrite it")
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise InputError(f"output folder {parent} does not exist")
        # claim the output first: a live run on it holds the claim (and we stop here), so a
        # ``.NAME.*.part`` seen once claimed belongs to no running depthnav
        self._held = atomic.claimed(p) is not None
        self._claim = atomic.claim_output(p, self.force)
        try:
            self.stale_parts = sorted(str(x) for x in parent.glob(f".{p.name}.*.part"))
            for x in self.stale_parts:
                log.warning("%s looks like the leftover of an interrupted run (killed?); "
                            "it is not used and can be deleted", x)
            self._tmpdir = Path(tempfile.mkdtemp(prefix=f".{p.name}.", suffix=".part",
                                                 dir=parent))
            atomic.register_pending(self._tmpdir)
        except BaseException:
            self._unclaim()
            raise
        try:
            if self.format.ros_version == 1:
                rb1 = require_rosbags("rosbags.rosbag1")
                self._inner = self._tmpdir / p.name
                self._writer = rb1.Writer(self._inner)
                self._writer.chunk_threshold = 4 << 20
                if self.compress == "bz2":
                    self._writer.set_compression(rb1.Writer.CompressionFormat.BZ2)
                elif self.compress:
                    self._writer.set_compression(rb1.Writer.CompressionFormat.LZ4)
                    self._writer.compressor = _roslz4_compress
            else:
                rb2 = require_rosbags("rosbags.rosbag2")
                stem = p.stem if self.format.single_file else p.name
                self._inner = self._tmpdir / (stem or "bag")
                plugin = (rb2.StoragePlugin.MCAP if self.format.storage == "mcap"
                          else rb2.StoragePlugin.SQLITE3)
                self._writer = rb2.Writer(self._inner, version=8, storage_plugin=plugin)
                if self.compress and self.format.storage == "mcap":
                    self._writer.set_compression(rb2.CompressionMode.STORAGE,
                                                 rb2.CompressionFormat.ZSTD)
            self._writer.open()
        except BaseException as err:
            self._cleanup()
            if isinstance(err, InputError | KeyboardInterrupt):
                raise
            raise BagError(f"cannot create {p}: {err}") from err

    def add_topic(self, topic: str, msgtype: str, *, msgdef: str | None = None,
                  digest: str | None = None, latched: bool = False) -> Any:
        """Register (once) and return the connection of ``topic`` with type ``msgtype``.

        Without ``msgdef``/``digest`` the definition comes from the output's typestore;
        ``latched`` marks the topic latched (transient local in ROS 2).
        """
        key = (topic, msgtype)
        if key in self._conns:
            return self._conns[key]
        if self._writer is None:
            raise BagError(f"{self.path} is not open for writing")
        kwargs: dict[str, Any] = {}
        if msgdef is not None and digest:
            if self.ros_version == 1:
                kwargs.update(msgdef=msgdef, md5sum=digest)
            else:
                kwargs.update(msgdef=msgdef, rihs01=digest)
        else:
            kwargs["typestore"] = self.factory.typestore
        if latched:
            if self.ros_version == 1:
                kwargs["latching"] = 1
            else:
                kwargs["offered_qos_profiles"] = [_latched_qos()]
        try:
            conn = self._writer.add_connection(topic, msgtype, **kwargs)
        except Exception as err:
            raise BagError(f"cannot add topic {topic} ({msgtype}) to {self.path}: {err}") from err
        self._conns[key] = conn
        self.counts.setdefault(topic, 0)
        return conn

    def write(self, conn: Any, log_time_ns: int, data: bytes | memoryview) -> None:
        """Write serialised ``data`` on ``conn`` at bag time ``log_time_ns``."""
        self._writer.write(conn, int(log_time_ns), data)
        self.counts[conn.topic] = self.counts.get(conn.topic, 0) + 1

    def write_msg(self, topic: str, msgtype: str, msg: Any, log_time_ns: int,
                  latched: bool = False) -> None:
        """Serialise ``msg`` of type ``msgtype`` (built with :attr:`factory`) and write it on
        ``topic`` at ``log_time_ns`` (``latched``: see :meth:`add_topic`)."""
        conn = self.add_topic(topic, msgtype, latched=latched)
        self.write(conn, log_time_ns, self.factory.serialize(msg, msgtype))

    def close(self) -> None:
        """Finish the bag and rename it onto the target path."""
        if self._writer is None:
            return
        try:
            self._writer.close()
            self._writer = None
            src = self._inner
            assert src is not None
            if self.format.storage == "mcap":
                for part in sorted(src.glob("*.mcap")):
                    add_chunk_crcs(part)  # rosbags writes none; readers verify them
            if self.format.ros_version == 2 and self.format.single_file:
                ext = ".mcap" if self.format.storage == "mcap" else ".db3"
                src = src / f"{src.name}{ext}"
            if self._claim is not None and self._claim.force:
                replace_path(src, self.path)
            else:
                atomic.move_new(src, self.path)  # never over an output that appeared meanwhile
        except BaseException as err:
            self._writer = None
            self._cleanup()
            if isinstance(err, KeyboardInterrupt | BagError | InputError):
                raise
            raise BagError(f"cannot finish {self.path}: {err}") from err
        self._cleanup()

    def abort(self) -> None:
        """Drop everything written so far; the target path is left untouched."""
        if self._writer is not None:
            with contextlib.suppress(Exception):
                self._writer.abort()
            self._writer = None
        self._cleanup()

    def _cleanup(self) -> None:
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            if not self._tmpdir.exists():
                atomic.unregister_pending(self._tmpdir)
            self._tmpdir = None
        self._unclaim()

    def _unclaim(self) -> None:
        claim, self._claim = self._claim, None
        if claim is not None and not self._held:
            atomic.release_outputs_of(claim.path)


def _roslz4_compress(data: bytes) -> bytes:
    """One LZ4 frame as ROS's roslz4 writes and accepts it.

    roslz4 rejects frames with linked blocks, a stored content size or without the content
    checksum ("malformed data to decompress"), which are lz4.frame's defaults (and so what
    rosbags writes); it accepts 64 KB - 4 MB blocks (it writes 1 MB ones).
    """
    import lz4.frame  # optional, a dependency of rosbags

    return lz4.frame.compress(
        data, block_size=lz4.frame.BLOCKSIZE_MAX1MB, block_linked=False,
        content_checksum=True, store_size=False,
    )


def _latched_qos() -> Any:
    i = require_rosbags("rosbags.interfaces")
    t = i.QosTime(sec=0, nsec=0)
    return i.Qos(
        history=i.QosHistory.KEEP_LAST, depth=1, reliability=i.QosReliability.RELIABLE,
        durability=i.QosDurability.TRANSIENT_LOCAL, deadline=t, lifespan=t,
        liveliness=i.QosLiveliness.SYSTEM_DEFAULT, liveliness_lease_duration=t,
        avoid_ros_namespace_conventions=False,
    )
