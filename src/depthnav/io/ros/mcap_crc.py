"""Chunk checksums for the MCAP files depthnav writes.

rosbags' MCAP writer leaves every Chunk record's ``uncompressed_crc`` at 0 ("no checksum"), so
bytes flipped in a bag on a robot's disk are read back as valid but corrupted messages
(issue 10, F: 21 scans converted from corrupted pixels). :func:`add_chunk_crcs` fills in the
CRC-32 of each chunk's uncompressed records after the file is written (a patch of 4 bytes per
chunk, in place, streaming chunk by chunk); rosbags' reader verifies a non-zero CRC and
rejects a mismatch, which depthnav reports as a :class:`~depthnav.core.errors.BagError`.

MCAP layout (mcap.dev specification): magic ``\\x89MCAP0\\r\\n``, then records of
``opcode u8, length u64, content``; a Chunk (opcode 0x06) holds ``message_start_time u64,
message_end_time u64, uncompressed_size u64, uncompressed_crc u32, compression (u32 length +
bytes), records (u64 length + bytes)``. Integers little-endian.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

from depthnav.core.errors import BagError

__all__ = ["add_chunk_crcs", "chunk_crcs"]

MAGIC = b"\x89MCAP0\r\n"
OP_CHUNK, OP_FOOTER, OP_DATA_END = 0x06, 0x02, 0x0F


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "lz4":
        import lz4.frame  # rosbags' own dependency

        return lz4.frame.decompress(data)
    if compression == "zstd":
        try:
            from compression import zstd  # Python 3.14
        except ImportError:
            from backports import zstd  # rosbags' dependency before 3.14
        return zstd.decompress(data)
    raise BagError(f"unknown MCAP chunk compression {compression!r}")


def _chunks(f) -> list[tuple[int, int, int, int, str]]:
    """(crc offset, records offset, records length, uncompressed size, compression) per chunk."""
    if f.read(8) != MAGIC:
        raise BagError("not an MCAP file (bad magic)")
    out = []
    while True:
        head = f.read(9)
        if len(head) < 9:
            break
        op, length = head[0], struct.unpack("<Q", head[1:])[0]
        start = f.tell()
        if op == OP_CHUNK:
            _, _, size, _ = struct.unpack("<QQQI", f.read(28))
            (clen,) = struct.unpack("<I", f.read(4))
            compression = f.read(clen).decode()
            (rlen,) = struct.unpack("<Q", f.read(8))
            out.append((start + 24, f.tell(), rlen, size, compression))
        elif op in (OP_DATA_END, OP_FOOTER):
            break
        f.seek(start + length)
    return out


def chunk_crcs(path: str | Path) -> list[tuple[int, int]]:
    """``(stored, computed)`` CRC-32 of every chunk of an MCAP file (0 stored = none)."""
    res = []
    with open(path, "rb") as f:
        for crc_at, rec_at, rlen, size, compression in _chunks(f):
            f.seek(crc_at)
            (stored,) = struct.unpack("<I", f.read(4))
            f.seek(rec_at)
            raw = _decompress(f.read(rlen), compression, size)
            res.append((stored, zlib.crc32(raw) & 0xFFFFFFFF))
    return res


def add_chunk_crcs(path: str | Path) -> int:
    """Write each chunk's CRC-32 into the MCAP file at ``path`` (in place); returns the
    number of chunks. Only for files depthnav has just written (before they are renamed
    into place)."""
    with open(path, "r+b") as f:
        chunks = _chunks(f)
        for crc_at, rec_at, rlen, size, compression in chunks:
            f.seek(rec_at)
            raw = _decompress(f.read(rlen), compression, size)
            if len(raw) != size:
                raise BagError(f"{path}: chunk at {rec_at} decompresses to {len(raw)} bytes, "
                               f"not {size}")
            f.seek(crc_at)
            f.write(struct.pack("<I", zlib.crc32(raw) & 0xFFFFFFFF))
    return len(chunks)
