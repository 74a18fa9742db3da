"""What is this file?  ``depthnav info`` on anything a user points it at.

:func:`identify_file` looks at a regular file's first bytes (and, for images and ``.npy``,
their headers; for text, the YAML keys) and says what it is and whether depthnav reads it:
a depth image it can convert, a colour image it cannot, a camera-info or map YAML, a bag, a
compressed archive to unpack first.  It never reads more than a header (FIFOs are refused).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from depthnav.core.errors import InputError
from depthnav.io.textfile import check_regular_file, load_yaml_text, read_text_file

__all__ = ["FileKind", "identify_file"]

_MAGIC: tuple[tuple[bytes, str, str], ...] = (
    (b"\x89MCAP", "mcap", "an MCAP file"),
    (b"#ROSBAG V2.0", "rosbag1", "a ROS 1 bag"),
    (b"SQLite format 3\x00", "sqlite", "an SQLite database"),
    (b"\x28\xb5\x2f\xfd", "zstd", "a zstd-compressed file"),
    (b"\x1f\x8b", "gzip", "a gzip-compressed file"),
    (b"BZh", "bzip2", "a bzip2-compressed file"),
    (b"\x04\x22\x4d\x18", "lz4", "an LZ4-compressed file"),
    (b"PK\x03\x04", "zip", "a zip archive"),
    (b"\xfd7zXZ\x00", "xz", "an xz-compressed file"),
)
_IMAGE_MAGIC = (b"\x89PNG\r\n\x1a\n", b"P5", b"P2", b"II*\x00", b"MM\x00*")


@dataclass(frozen=True)
class FileKind:
    """``kind`` (short code), a one-line ``description``, and whether depthnav reads it as
    a depth frame (``depth``), as another input (``other``: camera info, map, bag), or not."""

    kind: str
    description: str
    readable: bool
    role: str = ""


def identify_file(path: str | Path) -> FileKind:
    """Describe the regular file ``path`` (InputError for a FIFO, folder or missing file)."""
    p = Path(path)
    st = check_regular_file(p, "input")
    if st.st_size == 0:
        return FileKind("empty", f"{p}: an empty file (0 bytes)", False)
    try:
        with open(p, "rb") as f:
            head = f.read(64)
    except OSError as err:
        raise InputError(f"cannot read {p}: {err.strerror}") from None
    for magic, kind, what in _MAGIC:
        if head.startswith(magic):
            if kind in ("mcap", "rosbag1"):
                return FileKind(kind, f"{p}: {what}", True, "bag")
            if kind == "sqlite":
                return FileKind(kind, f"{p}: {what} (a ROS 2 .db3 bag needs its folder with "
                                      "metadata.yaml, or the .db3 name)", p.suffix == ".db3",
                                "bag")
            return FileKind(kind, f"{p}: {what}; depthnav does not read it: unpack it first",
                            False)
    if head.startswith(b"\x93NUMPY"):
        return _npy(p)
    if head.startswith(_IMAGE_MAGIC):
        return _image(p)
    if head[:3] == b"\xff\xd8\xff":
        return FileKind("jpeg", f"{p}: a JPEG image; depth must be lossless (16-bit PNG, "
                                ".npy): depthnav does not read JPEG depth", False)
    return _text(p)


def _npy(p: Path) -> FileKind:
    import numpy as np

    try:
        with open(p, "rb") as f:
            version = np.lib.format.read_magic(f)
            reader = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                      else np.lib.format.read_array_header_2_0)
            shape, _, dtype = reader(f)
    except (OSError, ValueError, EOFError) as err:
        return FileKind("npy", f"{p}: a damaged .npy file ({err})", False)
    if len(shape) == 2 and dtype in (np.uint16, np.float32):
        enc = "16UC1" if dtype == np.uint16 else "32FC1"
        return FileKind("npy", f"{p}: a depth frame (.npy, {shape[1]} x {shape[0]}, {dtype}, "
                               f"{enc})", True, "depth")
    return FileKind("npy", f"{p}: a .npy array of shape {tuple(shape)}, {dtype}; not a depth "
                           "frame (depthnav reads 2-D uint16 or float32)", False)


def _image(p: Path) -> FileKind:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(p) as im:
            mode, (w, h), fmt = im.mode, im.size, im.format
    except Image.DecompressionBombError:
        return FileKind("image", f"{p}: an image whose header claims more pixels than depthnav "
                                 "reads", False)
    except (OSError, UnidentifiedImageError, ValueError, SyntaxError) as err:
        return FileKind("image", f"{p}: a damaged image ({err})", False)
    if mode in ("I;16", "I;16B", "I;16L", "I"):
        return FileKind("image", f"{p}: a 16-bit depth image ({fmt}, {w} x {h}, 16UC1)", True,
                        "depth")
    if mode == "F":
        return FileKind("image", f"{p}: a float depth image ({fmt}, {w} x {h}, 32FC1)", True,
                        "depth")
    kind = {"RGB": "colour", "RGBA": "colour", "L": "8-bit grey", "P": "palette",
            "1": "1-bit", "LA": "grey + alpha", "CMYK": "CMYK"}.get(mode, mode)
    return FileKind("image", f"{p}: a {kind} image ({fmt}, {w} x {h}, mode {mode}); not a "
                             "depth image (depthnav reads 16-bit or float depth)", False)


def _text(p: Path) -> FileKind:
    try:
        text = read_text_file(p, "input")
    except InputError:
        return FileKind("binary", f"{p}: a binary file of unknown type; not something depthnav "
                                  "reads", False)
    try:
        doc = load_yaml_text(text, str(p), multi_document=True)
    except InputError:
        return FileKind("text", f"{p}: a text file (not YAML); not something depthnav reads",
                        False)
    if isinstance(doc, dict):
        keys = {str(k) for k in doc}
        if keys & {"camera_matrix", "k", "K"} and keys & {"image_width", "width"}:
            return FileKind("camera_info", f"{p}: camera info (give it to --camera-info)", True,
                            "camera_info")
        if {"image", "resolution", "origin"} <= keys:
            return FileKind("map", f"{p}: a map_server map YAML (image {doc.get('image')!r}, "
                                   f"{doc.get('resolution')} m per cell)", True, "map")
        if "rosbag2_bagfile_information" in keys:
            return FileKind("rosbag2_metadata", f"{p}: a ROS 2 bag's metadata.yaml (give its "
                                                "folder)", True, "bag")
        if keys & {"sensor_mount_height", "sensor_tilt_angle"}:
            return FileKind("mount", f"{p}: a mount / laserscan_kinect parameter file (give it "
                                     "to --mount or --params)", True, "params")
        if any(isinstance(v, dict) and "ros__parameters" in v for v in doc.values()):
            return FileKind("ros_params", f"{p}: a ROS 2 parameter file (nodes: "
                                          f"{', '.join(sorted(keys))})", True, "params")
        return FileKind("yaml", f"{p}: a YAML mapping with keys {', '.join(sorted(keys)[:8])}"
                                "; not a file depthnav recognises", False)
    return FileKind("text", f"{p}: a text file; not something depthnav reads", False)
