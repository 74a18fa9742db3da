"""Depth frame sources: image files, image folders, TUM folders and ROS bags, one interface.

:func:`open_depth_source` turns what a user points at into a :class:`DepthSource`: a
context manager whose iteration yields :class:`DepthFrame` objects one at a time (memory
stays bounded whatever the input's length).

Accepted inputs
---------------
* one depth image (16-bit PNG, ``.npy`` uint16 / float32) or a list of them;
* a folder of such images (names sorted naturally; when some names contain "depth", only
  those, so a folder with colour images beside the depth ones works);
* a TUM RGB-D folder: ``depth.txt`` (``timestamp filename`` lines) and ``depth/`` PNGs,
  5000 units per metre unless ``depth_scale`` says otherwise;
* a simulator run folder (docs/sim.md): ``depth.csv`` stamps, ``camera_info.yaml``;
* a ROS 1 ``.bag``, a ROS 2 bag folder, a ``.db3`` or an ``.mcap`` file: the depth stream
  (``sensor_msgs/Image`` 16UC1 / 32FC1 or ``CompressedImage`` compressedDepth / PNG) is
  found (or named with ``topic``) and each frame paired with the ``sensor_msgs/CameraInfo``
  of its namespace nearest in header stamp.

Errors name the file, or the topic and message index (:class:`BagError` /
:class:`InputError`); with ``skip_bad=True`` a bad frame is skipped and counted in
:attr:`DepthSource.skipped` (its message kept in :attr:`DepthSource.problems`).
"""

from __future__ import annotations

import collections
import logging
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import BagError, DepthnavError, InputError
from depthnav.geometry.camera import CameraModel
from depthnav.io.bags import BagReader, find_depth_streams, select_depth_stream
from depthnav.io.camera_info import load_camera_info_yaml
from depthnav.io.depth_image import infer_encoding, read_depth_file
from depthnav.io.run_folder import is_run_folder

__all__ = [
    "BagSource",
    "DepthFrame",
    "DepthSource",
    "FileSource",
    "ROS_DEPTH_SCALE",
    "TUM_DEPTH_SCALE",
    "open_depth_source",
]

log = logging.getLogger(__name__)

ROS_DEPTH_SCALE = 1000.0  #: 16UC1 units per metre in ROS (millimetres)
TUM_DEPTH_SCALE = 5000.0  #: TUM RGB-D PNG units per metre
IMAGE_SUFFIXES = (".png", ".npy", ".pgm", ".tif", ".tiff")
MAX_PROBLEMS = 50  #: problem messages kept (the count goes on)
_PENDING_MAX = 8  #: frames held back waiting for the next camera info
_WAIT_FIRST_INFO = 64  #: frames waited for a first camera info before giving up


@dataclass
class DepthFrame:
    """One depth frame and what is known about it.

    Attributes
    ----------
    index : int
        Position in the source (for bags: the message index within the depth topic).
    stamp_ns : int or None
        ``header.stamp`` (bags) or the TUM timestamp, ns since the epoch.
    depth : ndarray, shape (H, W), uint16 or float32
        As stored (may be a read-only view of the message buffer).
    encoding : {"16UC1", "32FC1"}
    depth_scale : float
        Units per metre of 16UC1 depth (1000 for ROS, 5000 for TUM).
    camera : CameraModel or None
        From the paired CameraInfo or the one given to the source.
    frame_id : str
        ``header.frame_id`` of the image ("" for files).
    topic : str or None
        Bag topic, None for files.
    log_time_ns : int or None
        Bag record time of the message (None for files).
    source_name : str
        File name or ``topic#index`` (for messages).
    """

    index: int
    stamp_ns: int | None
    depth: np.ndarray
    encoding: str
    depth_scale: float
    camera: CameraModel | None
    frame_id: str
    topic: str | None
    log_time_ns: int | None = None
    source_name: str = ""


class DepthSource:
    """Base class: a context manager yielding :class:`DepthFrame` in order."""

    kind = "source"

    def __init__(self, skip_bad: bool = False) -> None:
        self.skip_bad = skip_bad
        self.skipped = 0
        self.problems: list[str] = []
        self.warnings: list[str] = []

    # ------------------------------------------------------------------ protocol
    def __enter__(self) -> DepthSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the input (files are opened per frame; bags close here)."""

    def __iter__(self) -> Iterator[DepthFrame]:
        raise NotImplementedError

    @property
    def count(self) -> int | None:
        """Number of frames when known up front (before skipping), else None."""
        return None

    def __len__(self) -> int:
        n = self.count
        if n is None:
            raise TypeError(f"the number of frames of {self.describe()} is not known")
        return n

    def describe(self) -> str:
        """One line naming the source for the user."""
        return self.kind

    @property
    def input_paths(self) -> list[Path]:
        """The files / folders this source reads (never written to)."""
        return []

    def _problem(self, err: DepthnavError) -> None:
        """Record a bad frame (skip_bad) or raise it."""
        if not self.skip_bad:
            raise err
        self.skipped += 1
        if len(self.problems) < MAX_PROBLEMS:
            self.problems.append(str(err))
        log.warning("skipped: %s", err)


# ---------------------------------------------------------------------- files
def _natural_key(p: Path) -> list[Any]:
    return [int(s) if s.isdigit() else s.lower() for s in re.split(r"(\d+)", p.name)]


class FileSource(DepthSource):
    """Depth image files read one at a time (a list, a folder, or a TUM folder)."""

    kind = "files"

    def __init__(self, paths: Sequence[Path], *, depth_scale: float | None = None,
                 camera: CameraModel | None = None, stamps: Sequence[int] | None = None,
                 skip_bad: bool = False, label: str | None = None,
                 default_scale: float = ROS_DEPTH_SCALE) -> None:
        super().__init__(skip_bad)
        if not paths:
            raise InputError(f"no depth images found in {label or 'the input'}")
        self.paths = list(paths)
        self.stamps = list(stamps) if stamps is not None else None
        self.depth_scale = float(depth_scale) if depth_scale is not None else default_scale
        if not self.depth_scale > 0:
            raise InputError(f"depth_scale must be > 0 units per metre, got {depth_scale}")
        self.camera = camera
        self.label = label or (str(self.paths[0]) if len(self.paths) == 1
                               else f"{len(self.paths)} files")

    @property
    def count(self) -> int:
        return len(self.paths)

    @property
    def input_paths(self) -> list[Path]:
        return list(self.paths)

    def describe(self) -> str:
        """One line for the user: the files and the depth scale."""
        return (f"{self.label}: {len(self.paths)} depth image(s), "
                f"{self.depth_scale:g} units per metre for 16-bit")

    def __iter__(self) -> Iterator[DepthFrame]:
        for i, p in enumerate(self.paths):
            try:
                depth = read_depth_file(p, expected_shape=None if self.camera is None
                                        else self.camera.shape)
                enc = infer_encoding(depth)
                if self.camera is not None and depth.shape != self.camera.shape:
                    raise InputError(
                        f"{p}: size mismatch: image {depth.shape[1]} x {depth.shape[0]}, "
                        f"camera info {self.camera.width} x {self.camera.height}"
                    )
            except InputError as err:
                self._problem(err)
                continue
            yield DepthFrame(
                index=i, stamp_ns=self.stamps[i] if self.stamps else None, depth=depth,
                encoding=enc, depth_scale=self.depth_scale, camera=self.camera, frame_id="",
                topic=None, source_name=p.name,
            )


def _parse_stamp_ns(text: str) -> int:
    """'1305031102.160407' -> ns, exactly (no float rounding)."""
    sec, _, frac = text.strip().partition(".")
    if not sec.lstrip("-").isdigit() or (frac and not frac.isdigit()):
        raise ValueError(text)
    return int(sec) * 1_000_000_000 + int((frac + "000000000")[:9])


def _tum_source(folder: Path, depth_scale: float | None, camera: CameraModel | None,
                skip_bad: bool) -> FileSource:
    listing = folder / "depth.txt"
    paths: list[Path] = []
    stamps: list[int] = []
    for n, line in enumerate(listing.read_text().splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) < 2:
            raise InputError(f"{listing} line {n}: expected 'timestamp filename', got {line!r}")
        try:
            stamps.append(_parse_stamp_ns(parts[0]))
        except ValueError:
            raise InputError(f"{listing} line {n}: bad timestamp {parts[0]!r}") from None
        paths.append(folder / parts[1])
    return FileSource(paths, depth_scale=depth_scale, camera=camera, stamps=stamps,
                      skip_bad=skip_bad, label=f"TUM folder {folder}",
                      default_scale=TUM_DEPTH_SCALE)


def _sim_run_source(folder: Path, depth_scale: float | None, camera: CameraModel | None,
                    skip_bad: bool) -> FileSource:
    """A simulator run folder (docs/sim.md): ``depth.csv`` stamps, ``camera_info.yaml``."""
    import csv


    with (folder / "depth.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    try:
        paths = [folder / r["file"] for r in rows]
        stamps = [int(r["stamp_ns"]) for r in rows]
    except (KeyError, ValueError, TypeError) as err:
        raise InputError(f"{folder / 'depth.csv'}: malformed ({err!r})") from err
    if camera is None and (folder / "camera_info.yaml").is_file():
        camera = load_camera_info_yaml(folder / "camera_info.yaml")
    return FileSource(paths, depth_scale=depth_scale, camera=camera, stamps=stamps,
                      skip_bad=skip_bad, label=f"simulator run {folder}")


def _is_sim_run(folder: Path) -> bool:
    """A run folder (format + version in meta.yaml) with a depth listing."""
    return (folder / "depth.csv").is_file() and is_run_folder(folder)


def _folder_images(folder: Path) -> list[Path]:
    files = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
    depth_named = [p for p in files if "depth" in p.name.lower()]
    return sorted(depth_named or files, key=_natural_key)


# ---------------------------------------------------------------------- bags
class BagSource(DepthSource):
    """The depth stream of a ROS bag, each frame paired with its camera info.

    Parameters
    ----------
    path : str or Path
    topic : str, optional
        Depth topic; default: the only (or best) depth stream, see
        :func:`depthnav.io.bags.select_depth_stream`.
    depth_scale : float, optional
        16UC1 units per metre (default 1000, the ROS convention).
    camera : CameraModel, optional
        Use these intrinsics instead of the bag's CameraInfo.
    skip_bad : bool
    """

    kind = "bag"

    def __init__(self, path: str | Path, *, topic: str | None = None,
                 depth_scale: float | None = None, camera: CameraModel | None = None,
                 skip_bad: bool = False) -> None:
        super().__init__(skip_bad)

        self.path = Path(path)
        self.reader = BagReader(self.path)
        self.reader.open()
        try:
            streams, notes = find_depth_streams(self.reader)
            self.stream = select_depth_stream(streams, topic, str(self.path))
            if camera is None and self.stream.camera_info_topic is None:
                raise InputError(
                    f"missing camera info for {self.stream.topic} in {self.path}: no "
                    "sensor_msgs/CameraInfo in its namespace; give --camera-info"
                )
        except BaseException:
            self.reader.close()
            raise
        self.depth_scale = float(depth_scale) if depth_scale is not None else ROS_DEPTH_SCALE
        self.camera = camera
        self.info_topic = None if camera is not None else self.stream.camera_info_topic
        self.frames_with_camera_info = 0

    @property
    def ros_version(self) -> int:
        return self.reader.ros_version

    @property
    def count(self) -> int:
        return self.stream.count

    @property
    def input_paths(self) -> list[Path]:
        return [self.path]

    def close(self) -> None:
        self.reader.close()

    def describe(self) -> str:
        """One line for the user: the bag, its depth stream and camera info."""
        cam = self.info_topic or ("camera info given" if self.camera else "no camera info")
        return f"{self.path} (ROS {self.ros_version}): {self.stream.describe().split(' + ')[0]}" \
               f" + {cam}"

    def __iter__(self) -> Iterator[DepthFrame]:
        for frame, *_ in self.iter_messages(copy_others=False):
            if frame is not None:
                yield frame

    # ------------------------------------------------------------------ internals
    def _decode_depth(self, conn: Any, raw: bytes, index: int, log_t: int) -> DepthFrame:
        from depthnav.io.ros.messages import (
            COMPRESSED_IMAGE,
            decode_compressed_depth,
            decode_image,
            stamp_ns,
        )

        topic = conn.topic
        msg = self.reader.deserialize(raw, conn.msgtype, topic, index)
        if conn.msgtype == COMPRESSED_IMAGE:
            depth, enc = decode_compressed_depth(msg, topic, index)
        else:
            depth, enc = decode_image(msg, topic, index)
        st = stamp_ns(msg.header)
        return DepthFrame(
            index=index, stamp_ns=st if st else log_t, depth=depth, encoding=enc,
            depth_scale=self.depth_scale, camera=self.camera, frame_id=str(msg.header.frame_id),
            topic=topic, log_time_ns=log_t, source_name=f"{topic}#{index}",
        )

    def _check_size(self, frame: DepthFrame, camera: CameraModel, where: str) -> None:
        if frame.depth.shape != camera.shape:
            h, w = frame.depth.shape
            raise BagError(
                f"{frame.topic} message {frame.index}: size mismatch: image {w} x {h}, "
                f"{where} {camera.width} x {camera.height}"
            )

    def iter_messages(self, copy_others: bool = False):
        """Yield ``(frame, conn, log_time_ns, raw)`` for the whole bag in (near) log order.

        ``frame`` is a :class:`DepthFrame` for messages of the depth topic and None for
        any other message (yielded only with ``copy_others``; the camera info messages
        are always consumed for pairing and yielded too with ``copy_others``).  Frames are
        held back by at most a few messages so each can take the camera info nearest in
        stamp.
        """
        from depthnav.io.ros.messages import camera_from_info, stamp_ns

        depth_topic = self.stream.topic
        info_topic = self.info_topic
        topics = None if copy_others else [t for t in (depth_topic, info_topic) if t]
        cache: dict[tuple, CameraModel] = {}
        prev: tuple[int, CameraModel] | None = None  # (stamp, camera) of the last info
        pending: collections.deque = collections.deque()
        frames_seen = 0

        def resolve(item, nxt: tuple[int, CameraModel] | None):
            frame, conn, t, raw = item
            cands = [c for c in (prev, nxt) if c is not None]
            st = frame.stamp_ns or 0
            _, cam = min(cands, key=lambda c: abs(c[0] - st))
            try:
                self._check_size(frame, cam, f"camera info ({info_topic})")
            except BagError as err:
                self._problem(err)
                return None
            frame.camera = cam
            self.frames_with_camera_info += 1
            return (frame, conn, t, raw)

        for conn, t, raw, i in self.reader.messages(topics):
            topic = conn.topic
            if topic == depth_topic:
                frames_seen += 1
                try:
                    frame = self._decode_depth(conn, raw, i, t)
                    if self.camera is not None:
                        self._check_size(frame, self.camera, "the given camera info")
                except BagError as err:
                    self._problem(err)
                    if copy_others:
                        yield (None, conn, t, raw)
                    continue
                if info_topic is None:
                    yield (frame, conn, t, raw)
                    continue
                pending.append((frame, conn, t, raw))
                if prev is not None and len(pending) > _PENDING_MAX:
                    out = resolve(pending.popleft(), None)
                    if out is not None:
                        yield out
                elif prev is None and len(pending) > _WAIT_FIRST_INFO:
                    raise BagError(
                        f"no camera info on {info_topic} before {depth_topic} message "
                        f"{pending[0][0].index} (waited {_WAIT_FIRST_INFO} frames); "
                        "give --camera-info"
                    )
                continue
            if topic == info_topic:
                try:
                    msg = self.reader.deserialize(raw, conn.msgtype, topic, i)
                    st = stamp_ns(msg.header)
                    key = _info_key(msg)
                    cam = cache.get(key)
                    if cam is None:
                        cam = camera_from_info(msg, topic, i)
                        cache[key] = cam
                except BagError as err:
                    self._problem(err)
                    if copy_others:
                        yield (None, conn, t, raw)
                    continue
                nxt = (st or t, cam)
                while pending:
                    out = resolve(pending.popleft(), nxt)
                    if out is not None:
                        yield out
                prev = nxt
                if copy_others:
                    yield (None, conn, t, raw)
                continue
            yield (None, conn, t, raw)
        if pending and prev is None:
            raise BagError(
                f"missing camera info: no message on {info_topic} for {depth_topic} "
                f"(first frame: message {pending[0][0].index}); give --camera-info"
            )
        while pending:
            out = resolve(pending.popleft(), None)
            if out is not None:
                yield out
        if frames_seen == 0:
            self.warnings.append(f"{depth_topic} has no messages")


def _info_key(msg: Any) -> tuple:
    """What makes a CameraModel out of a CameraInfo (one model object per distinct key)."""
    k = getattr(msg, "k", None)
    d = getattr(msg, "d", None)
    k = msg.K if k is None else k
    d = msg.D if d is None else d
    return (int(msg.width), int(msg.height), str(msg.distortion_model),
            np.asarray(k, np.float64).tobytes(), np.asarray(d, np.float64).tobytes())


# ---------------------------------------------------------------------- entry point
def open_depth_source(
    path_or_paths: str | Path | Sequence[str | Path],
    *,
    topic: str | None = None,
    depth_scale: float | None = None,
    camera: CameraModel | None = None,
    skip_bad: bool = False,
) -> DepthSource:
    """Open image file(s), an image / TUM folder or a ROS bag as a :class:`DepthSource`.

    Parameters
    ----------
    path_or_paths : path or sequence of paths
        See the module docstring for what is accepted.  Several paths must all be image
        files (or a single bag / folder).
    topic : str, optional
        Bag depth topic.
    depth_scale : float, optional
        16-bit units per metre (defaults: 1000 for ROS and plain images, 5000 for TUM).
    camera : CameraModel, optional
        Intrinsics (required downstream for image files; overrides a bag's CameraInfo).
    skip_bad : bool
        Skip and count bad frames instead of raising.

    Raises
    ------
    InputError, BagError
    """
    from depthnav.io.ros.reader import is_bag_path

    if isinstance(path_or_paths, str | Path):
        paths = [Path(path_or_paths)]
    else:
        paths = [Path(p) for p in path_or_paths]
    if not paths:
        raise InputError("no input given")
    for p in paths:
        if not p.exists():
            raise InputError(f"input not found: {p}")
    if depth_scale is not None and not float(depth_scale) > 0:
        raise InputError(f"depth_scale must be > 0 units per metre, got {depth_scale}")
    if len(paths) == 1:
        p = paths[0]
        if is_bag_path(p):
            return BagSource(p, topic=topic, depth_scale=depth_scale, camera=camera,
                             skip_bad=skip_bad)
        if p.is_dir():
            if (p / "depth.txt").is_file():
                return _tum_source(p, depth_scale, camera, skip_bad)
            if _is_sim_run(p):
                return _sim_run_source(p, depth_scale, camera, skip_bad)
            sub = p / "depth"
            images = _folder_images(p) or (_folder_images(sub) if sub.is_dir() else [])
            if depth_scale is None:
                log.info("%s: no depth_scale given; assuming 1000 units per metre (mm)", p)
            return FileSource(images, depth_scale=depth_scale, camera=camera,
                              skip_bad=skip_bad, label=f"folder {p}")
    bags = [p for p in paths if is_bag_path(p) or p.is_dir()]
    if bags and len(paths) > 1:
        raise InputError(
            f"several inputs given but {bags[0]} is a bag or folder; give one bag / folder, "
            "or a list of image files"
        )
    if topic is not None:
        raise InputError("--topic only applies to bags")
    return FileSource(paths, depth_scale=depth_scale, camera=camera, skip_bad=skip_bad)
