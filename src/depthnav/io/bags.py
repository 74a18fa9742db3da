"""ROS bags without ROS: open, summarise, find the depth stream, write.

Reading and writing are in :mod:`depthnav.io.ros` (rosbags underneath, an optional extra:
``pip install 'depthnav[ros]'``); this module adds what depthnav needs on top:

* :func:`find_depth_streams` - the depth topics of a bag (``sensor_msgs/Image`` 16UC1 /
  mono16 / 32FC1, ``sensor_msgs/CompressedImage`` compressedDepth or 16-bit PNG), each
  paired with the ``sensor_msgs/CameraInfo`` topic of its namespace (``/cam/depth/image_raw``
  -> ``/cam/depth/camera_info``; a transport suffix ``/compressedDepth`` is dropped first;
  failing that, the nearest enclosing namespace);
* :func:`select_depth_stream` - the stream a conversion uses (``--topic`` or the only /
  best candidate);
* :func:`summarize_bag` - what ``depthnav info`` prints.
"""

from __future__ import annotations

import posixpath
from dataclasses import dataclass, field
from pathlib import Path

from depthnav.core.errors import BagError, InputError
from depthnav.io.ros._lib import require_rosbags
from depthnav.io.ros.messages import (
    CAMERA_INFO,
    COMPRESSED_IMAGE,
    DEPTH_ENCODINGS,
    IMAGE,
    MessageFactory,
)
from depthnav.io.ros.reader import BagReader, TopicInfo, bag_kind, is_bag_path
from depthnav.io.ros.writer import BagWriter, OutputFormat, output_format

__all__ = [
    "BagReader",
    "BagSummary",
    "BagWriter",
    "DepthStream",
    "MessageFactory",
    "OutputFormat",
    "TopicInfo",
    "bag_kind",
    "find_depth_streams",
    "is_bag_path",
    "output_format",
    "select_depth_stream",
    "summarize_bag",
]

_TRANSPORT_SUFFIXES = ("/compressedDepth", "/compressed")


@dataclass
class DepthStream:
    """A depth topic of a bag and the camera info topic it pairs with."""

    topic: str
    msgtype: str
    encoding: str  #: of the first message ("16UC1", "32FC1", or the compressed format)
    count: int
    camera_info_topic: str | None
    compressed: bool = False

    def describe(self) -> str:
        """One line for the user: topic, type, encoding, count and camera info."""
        info = self.camera_info_topic or "NO camera info (give --camera-info)"
        kind = "CompressedImage" if self.compressed else "Image"
        return f"{self.topic} ({kind} {self.encoding}, {self.count} msgs) + {info}"


def _base_topic(topic: str) -> str:
    for s in _TRANSPORT_SUFFIXES:
        if topic.endswith(s):
            return topic[: -len(s)]
    return topic


def pair_camera_info(topic: str, info_topics: list[str]) -> str | None:
    """The CameraInfo topic of ``topic``'s namespace, or of its nearest enclosing one."""
    ns = posixpath.dirname(_base_topic(topic)) or "/"
    while True:
        same = sorted(t for t in info_topics if (posixpath.dirname(t) or "/") == ns)
        if same:
            exact = [t for t in same if t.endswith("/camera_info")]
            return (exact or same)[0]
        if ns in ("/", ""):
            return None
        ns = posixpath.dirname(ns) or "/"


def _first_message(reader: BagReader, topic: str):
    for conn, _, raw, i in reader.messages([topic]):
        return reader.deserialize(raw, conn.msgtype, topic, i)
    return None


def find_depth_streams(reader: BagReader) -> tuple[list[DepthStream], list[str]]:
    """Depth streams of an open bag, and notes on image topics that are not depth."""
    info_topics = [t for t, i in reader.topics.items() if i.msgtype == CAMERA_INFO]
    streams: list[DepthStream] = []
    notes: list[str] = []
    for topic, info in sorted(reader.topics.items()):
        if info.msgtype not in (IMAGE, COMPRESSED_IMAGE) or info.count == 0:
            continue
        try:
            msg = _first_message(reader, topic)
        except BagError as err:
            notes.append(f"{topic}: first message unreadable ({err})")
            continue
        if msg is None:
            continue
        if info.msgtype == IMAGE:
            enc = str(msg.encoding)
            if enc not in DEPTH_ENCODINGS:
                notes.append(f"{topic}: Image {enc} is not a depth encoding")
                continue
            compressed = False
        else:
            enc = str(msg.format)
            low = enc.lower()
            is_depth = "compresseddepth" in low or (
                "png" in low and enc.split(";")[0].strip() in ("16UC1", "mono16")
            )
            if not is_depth:
                notes.append(f"{topic}: CompressedImage {enc!r} is not PNG depth")
                continue
            compressed = True
        streams.append(DepthStream(topic, info.msgtype, enc if compressed else
                                   ("16UC1" if enc == "mono16" else enc), info.count,
                                   pair_camera_info(topic, info_topics), compressed))
    return streams, notes


def select_depth_stream(streams: list[DepthStream], topic: str | None, bag: str) -> DepthStream:
    """The stream to convert: ``topic`` if given, else the single best candidate.

    Preference: raw Image over CompressedImage, a topic whose name contains "depth", one
    with camera info.  Raises InputError when there is none or the choice is ambiguous.

    Parameters
    ----------
    streams : list of DepthStream
        The bag's depth streams (:func:`find_depth_streams`).
    topic : str or None
        The user's choice.
    bag : str
        The bag's name, for messages.
    """
    if topic is not None:
        for s in streams:
            if s.topic == topic:
                return s
        have = ", ".join(s.topic for s in streams) or "none"
        raise InputError(f"{topic} is not a depth stream of {bag} (depth streams: {have})")
    if not streams:
        raise InputError(
            f"{bag} has no depth stream (sensor_msgs/Image 16UC1/32FC1 or compressedDepth)"
        )

    def rank(s: DepthStream) -> tuple[int, int, int]:
        return (int(s.compressed), int("depth" not in s.topic.lower()),
                int(s.camera_info_topic is None))

    best = min(rank(s) for s in streams)
    top = [s for s in streams if rank(s) == best]
    if len(top) > 1:
        raise InputError(
            f"{bag} has several depth streams ({', '.join(s.topic for s in top)}); "
            "choose one with --topic"
        )
    return top[0]


@dataclass
class BagSummary:
    """What ``depthnav info`` shows about a bag."""

    path: str
    ros_version: int
    storage: str
    compression: str | None
    start_ns: int
    duration_ns: int
    message_count: int
    topics: list[TopicInfo]
    streams: list[DepthStream] = field(default_factory=list)
    selected: str | None = None
    selection_note: str = ""
    notes: list[str] = field(default_factory=list)
    type_notes: dict[str, str] = field(default_factory=dict)

    def rate_hz(self, t: TopicInfo) -> float | None:
        """Mean rate of topic ``t`` over the bag's duration (None for < 2 messages)."""
        if t.count < 2 or self.duration_ns <= 0:
            return None
        return (t.count - 1) / (self.duration_ns * 1e-9)

    def format(self) -> str:
        """A human-readable multi-line report."""
        dur = self.duration_ns * 1e-9
        lines = [
            f"bag:       {self.path}",
            f"format:    ROS {self.ros_version} {self.storage}"
            + (f", {self.compression} compressed" if self.compression else ""),
            f"duration:  {dur:.3f} s, {self.message_count} messages, {len(self.topics)} topics",
            "",
        ]
        w = max([len(t.topic) for t in self.topics] + [5])
        tw = max([len(t.msgtype) for t in self.topics] + [4])
        lines.append(f"{'topic':<{w}}  {'type':<{tw}}  {'count':>7}  {'rate Hz':>8}  note")
        for t in sorted(self.topics, key=lambda x: x.topic):
            r = self.rate_hz(t)
            rate = f"{r:8.2f}" if r is not None else f"{'-':>8}"
            note = ""
            if not t.decodable:
                note = "unknown type: no definition in the bag, cannot be decoded"
            elif not t.known:
                note = "custom type: not a standard message, decoded from the bag's definition"
            if t.msgtype in self.type_notes:
                note = f"unknown type: {self.type_notes[t.msgtype]}"
            row = f"{t.topic:<{w}}  {t.msgtype:<{tw}}  {t.count:>7}  {rate}  {note}"
            lines.append(row.rstrip())
        lines.append("(rate: mean over the bag, (count - 1) / duration)")
        lines.append("")
        if self.streams:
            lines.append("depth streams (depth -> camera info):")
            for s in self.streams:
                mark = "*" if s.topic == self.selected else " "
                lines.append(f" {mark} {s.describe()}")
        else:
            lines.append("depth streams: none")
        if self.selection_note:
            lines.append(f"  {self.selection_note}")
        elif self.selected:
            lines.append("  * = used by 'depthnav scan' without --topic")
        for n in self.notes:
            lines.append(f"note: {n}")
        return "\n".join(lines)


def summarize_bag(path: str | Path) -> BagSummary:
    """Open ``path`` read-only and summarise its topics and depth streams."""
    p = Path(path)
    with BagReader(p) as reader:
        raw = reader._reader
        if reader.ros_version == 1:
            storage = "bag"
            rb1 = require_rosbags("rosbags.rosbag1.reader")
            names = {id(fn): name for name, fn in rb1.decompressors.items()}
            chunks = getattr(raw, "chunks", None) or {}
            comps = {names.get(id(c.decompressor), "?") for c in chunks.values()}
            comps.discard("none")
            compression = ", ".join(sorted(comps)) or None
        else:
            storage = "mcap" if _is_mcap(p) else "sqlite3"
            compression = None
            mode = getattr(raw, "compression_mode", None)
            fmt = getattr(raw, "compression_format", None)
            if mode and fmt:
                compression = f"{fmt} ({mode})"
            else:
                storage_obj = getattr(raw, "storage", None)
                storages = getattr(storage_obj, "storages", None) or [storage_obj]
                chunk_comps = {str(getattr(c, "compression", "")) for st in storages
                               for c in (getattr(st, "chunks", None) or [])}
                chunk_comps.discard("")
                if chunk_comps:
                    compression = ", ".join(sorted(chunk_comps)) + " (chunks)"
        streams, notes = find_depth_streams(reader)
        selected, sel_note = None, ""
        try:
            selected = select_depth_stream(streams, None, str(p)).topic
        except InputError as err:
            sel_note = str(err)
        return BagSummary(
            path=str(p), ros_version=reader.ros_version, storage=storage,
            compression=compression, start_ns=reader.start_ns,
            duration_ns=reader.duration_ns, message_count=reader.message_count,
            topics=list(reader.topics.values()), streams=streams, selected=selected,
            selection_note=sel_note, notes=notes, type_notes=dict(reader.type_notes),
        )


def _is_mcap(p: Path) -> bool:
    if p.is_dir():
        return any(x.name.endswith((".mcap", ".mcap.zstd")) for x in p.iterdir())
    return p.suffix.lower() == ".mcap"
