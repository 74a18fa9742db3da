"""Read-only access to ROS 1 (.bag) and ROS 2 (folder / .db3 / .mcap) bags via rosbags.

The input is never modified: rosbags opens ROS 1 bags and MCAP files read-only and sqlite3
files with ``immutable=1``; file-compressed ROS 2 bags are decompressed into a temporary
folder.  Messages stream chunk by chunk, so memory stays bounded whatever the bag's size.
Every failure becomes a :class:`BagError` naming the bag, and once messages flow, the topic
and the per-topic message index reached.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from depthnav.core.errors import BagError, InputError
from depthnav.io.ros._lib import require_rosbags, typestore_for
from depthnav.io.textfile import check_regular_file

__all__ = ["BagReader", "TopicInfo", "bag_kind", "is_bag_path"]

log = logging.getLogger(__name__)

ROS2_SUFFIXES = (".db3", ".mcap")


def is_bag_path(path: str | Path) -> bool:
    """True for a ``.bag`` / ``.db3`` / ``.mcap`` file or a folder holding ``metadata.yaml``."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in (".bag", *ROS2_SUFFIXES)


def bag_kind(path: str | Path) -> int:
    """ROS version (1 or 2) of the bag at ``path``; InputError when it is not a bag."""
    p = Path(path)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return 2
        raise InputError(f"{p} is a folder without metadata.yaml, not a ROS 2 bag")
    suffix = p.suffix.lower()
    if suffix == ".bag":
        return 1
    if suffix in ROS2_SUFFIXES:
        return 2
    raise InputError(f"{p} is not a ROS bag (.bag, .db3, .mcap or a ROS 2 bag folder)")


@dataclass
class TopicInfo:
    """One topic of a bag: its type, message count and connections."""

    topic: str
    msgtype: str
    count: int
    connections: list[Any] = field(default_factory=list, repr=False)
    known: bool = True  #: the type is in rosbags' standard store
    decodable: bool = True  #: a definition is available (standard store or the bag)


class BagReader:
    """A ROS 1 or ROS 2 bag opened read-only.

    Parameters
    ----------
    path : str or Path
        ``.bag`` (ROS 1), a ROS 2 bag folder (``metadata.yaml`` + storage files), or a bare
        ``.db3`` / ``.mcap`` storage file.

    Use as a context manager; :meth:`messages` yields ``(connection, log_time_ns, raw,
    index)`` with ``index`` the message's position within its topic.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise InputError(f"bag not found: {self.path}")
        if not self.path.is_dir():
            check_regular_file(self.path, "bag")  # a FIFO named x.bag would block the reader
        self.ros_version = bag_kind(self.path)
        self._reader: Any = None
        self.typestore: Any = None
        self.connections: list[Any] = []
        self.topics: dict[str, TopicInfo] = {}
        self.type_notes: dict[str, str] = {}
        self._dst_stores: dict[int, Any] = {}
        self._migrate_cache: dict[str, Any] = {}

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> BagReader:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Open the bag (once; :meth:`close` or ``with`` closes it)."""
        if self._reader is not None:
            return
        if self.ros_version == 1:
            mod = require_rosbags("rosbags.rosbag1")
        else:
            mod = require_rosbags("rosbags.rosbag2")
        try:
            reader = mod.Reader(self.path)
            reader.open()
        except PermissionError as err:
            raise BagError(f"cannot open bag {self.path}: permission denied") from err
        except Exception as err:  # rosbags ReaderError & co. (no common base)
            raise BagError(f"cannot open bag {self.path} (truncated, corrupt or not a bag): "
                           f"{_msg(err)}") from err
        self._reader = reader
        self.connections = list(reader.connections)
        self._build_typestore()
        topics: dict[str, TopicInfo] = {}
        for c in self.connections:
            info = topics.get(c.topic)
            if info is None:
                info = topics[c.topic] = TopicInfo(c.topic, c.msgtype, 0)
            info.count += int(c.msgcount)
            info.connections.append(c)
        for info in topics.values():
            info.known = info.msgtype in typestore_for(self.ros_version).types
            info.decodable = info.msgtype in self.typestore.types
        self.topics = topics

    def close(self) -> None:
        """Close the bag (idempotent)."""
        if self._reader is not None:
            try:
                self._reader.close()
            finally:
                self._reader = None

    def _build_typestore(self) -> None:
        typesys = require_rosbags("rosbags.typesys")
        default = typestore_for(self.ros_version)
        typs: dict[str, Any] = dict(default.fielddefs)
        fmt_enum = require_rosbags("rosbags.interfaces").MessageDefinitionFormat
        for c in self.connections:
            if c.msgtype in self.type_notes:
                continue
            try:
                if c.msgdef.format == fmt_enum.MSG and c.msgdef.data:
                    typs.update(typesys.get_types_from_msg(c.msgdef.data, c.msgtype))
                elif c.msgdef.format == fmt_enum.IDL and c.msgdef.data:
                    sep = "=" * 80 + "\n"
                    data = c.msgdef.data
                    parts = data.split(sep)[1:] if data.startswith(f"{sep}IDL: ") else [data]
                    for part in parts:
                        idl = part.split("\n", 1)[1] if part.startswith("IDL: ") else part
                        typs.update(typesys.get_types_from_idl(idl))
            except Exception as err:  # a definition rosbags cannot parse
                self.type_notes[c.msgtype] = f"definition not parseable: {_msg(err)}"
        store = typesys.get_typestore(typesys.Stores.EMPTY)
        try:
            store.register(typs)
        except Exception:  # pragma: no cover - inconsistent definitions; fall back
            store = typesys.get_typestore(typesys.Stores.EMPTY)
            store.register(dict(default.fielddefs))
        self.typestore = store

    # ------------------------------------------------------------------ metadata
    def _check(self) -> Any:
        if self._reader is None:
            raise BagError(f"bag {self.path} is not open")
        return self._reader

    @property
    def start_ns(self) -> int:
        r = self._check()
        return int(r.start_time) if r.message_count else 0

    @property
    def end_ns(self) -> int:
        """Log time of the last message (rosbags' ``end_time`` is one past it)."""
        r = self._check()
        return int(r.end_time) - 1 if r.message_count else 0

    @property
    def duration_ns(self) -> int:
        return max(self.end_ns - self.start_ns, 0)

    @property
    def message_count(self) -> int:
        return int(self._check().message_count)

    def connections_of(self, topics: Iterable[str]) -> list[Any]:
        """The connections of ``topics``; InputError naming those not in the bag."""
        want = set(topics)
        missing = want - set(self.topics)
        if missing:
            raise InputError(
                f"topic(s) {', '.join(sorted(missing))} not in {self.path}; "
                f"it has: {', '.join(sorted(self.topics)) or 'no topics'}"
            )
        return [c for c in self.connections if c.topic in want]

    # ------------------------------------------------------------------ messages
    def messages(
        self, topics: Iterable[str] | None = None
    ) -> Iterator[tuple[Any, int, bytes, int]]:
        """Yield ``(connection, log_time_ns, raw_bytes, index_in_topic)`` in log-time order.

        Raises BagError naming the topic and index reached when the bag is truncated or
        corrupt.
        """
        reader = self._check()
        conns = self.connections if topics is None else self.connections_of(topics)
        if not conns:
            return
        counts: dict[str, int] = {}
        last = "before the first message"
        it = iter(reader.messages(connections=conns))
        while True:
            try:
                conn, t, raw = next(it)
            except StopIteration:
                return
            except Exception as err:
                raise BagError(
                    f"bag {self.path} is truncated or corrupt {last}: {_msg(err)}"
                ) from err
            i = counts.get(conn.topic, 0)
            counts[conn.topic] = i + 1
            last = f"after {conn.topic} message {i}"
            yield conn, int(t), raw, i

    def deserialize(self, raw: bytes, msgtype: str, topic: str = "?", index: int | None = None):
        """Decode ``raw`` (ROS 1 or CDR) of type ``msgtype`` into a rosbags message object;
        BagError naming ``topic`` and message ``index`` on failure."""
        try:
            if self.ros_version == 1:
                return self.typestore.deserialize_ros1(raw, msgtype)
            return self.typestore.deserialize_cdr(raw, msgtype)
        except Exception as err:
            where = f"{topic} message {index}" if index is not None else topic
            raise BagError(f"{where} ({msgtype}) cannot be decoded: {_msg(err)}") from err

    def _dst_store(self, ros_version: int) -> Any:
        """Typestore of the other ROS version, with this bag's custom types added."""
        store = self._dst_stores.get(ros_version)
        if store is None:
            typesys = require_rosbags("rosbags.typesys")
            default = typestore_for(ros_version)
            typs = dict(default.fielddefs)
            for name, fdef in self.typestore.fielddefs.items():
                typs.setdefault(name, fdef)
            store = typesys.get_typestore(typesys.Stores.EMPTY)
            store.register(typs)
            self._dst_stores[ros_version] = store
        return store

    def convert_raw(self, raw: bytes, msgtype: str, ros_version: int) -> bytes:
        """``raw`` of type ``msgtype`` re-encoded for ROS ``ros_version`` (unchanged when it
        matches the bag's).

        Between ROS 1 and ROS 2 the message is migrated field by field (rosbags' converter:
        ``header.seq`` dropped or zeroed, ``K`` <-> ``k`` ...).
        """
        if ros_version == self.ros_version:
            return raw
        conv = require_rosbags("rosbags.convert.converter")
        dst = self._dst_store(ros_version)
        return bytes(conv.migrate_bytes(self.typestore, dst, msgtype, msgtype,
                                        self._migrate_cache, raw,
                                        src_is2=self.ros_version == 2,
                                        dst_is2=ros_version == 2))

    def message_definition(self, conn: Any, ros_version: int) -> tuple[str, str]:
        """``(msgdef text, digest)`` of ``conn``'s type for a writer of ``ros_version``."""
        if ros_version == self.ros_version:
            if conn.msgdef.data and conn.digest:
                return conn.msgdef.data, conn.digest
            store = self.typestore
        else:
            store = self._dst_store(ros_version)
        msgdef, digest = store.generate_msgdef(conn.msgtype, ros_version=ros_version)
        if ros_version == 2:
            digest = store.hash_rihs01(conn.msgtype)
        return msgdef, digest


def _msg(err: BaseException) -> str:
    text = " ".join(str(a) for a in err.args) if err.args else ""
    return text or type(err).__name__
