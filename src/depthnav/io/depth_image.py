"""Depth images: encodings (sensor_msgs/Image names), PNG / NPY files.

16UC1 (and mono16): unsigned integers, ``depth_scale`` units per metre (1000 = millimetres,
TUM: 5000), 0 = no reading.  32FC1: float metres, NaN / +-Inf / 0 = no reading (REP 117:
+Inf "too far", -Inf "too close").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from depthnav.core.errors import InputError
from depthnav.io.atomic import atomic_path

__all__ = [
    "SUPPORTED_ENCODINGS",
    "depth_to_metres",
    "infer_encoding",
    "read_depth_file",
    "write_depth_png",
]

SUPPORTED_ENCODINGS = ("16UC1", "mono16", "32FC1")


def infer_encoding(depth: np.ndarray, encoding: str | None = None) -> str:
    """Return the canonical encoding ("16UC1" or "32FC1") of ``depth``.

    Raises InputError naming the encoding when it is unsupported or does not match
    the array's dtype.
    """
    if encoding is None:
        if depth.dtype == np.uint16:
            return "16UC1"
        if depth.dtype == np.float32:
            return "32FC1"
        raise InputError(
            f"cannot infer a depth encoding from dtype {depth.dtype}; "
            "use uint16 (16UC1, e.g. millimetres) or float32 (32FC1, metres)"
        )
    enc = str(encoding)
    if enc not in SUPPORTED_ENCODINGS:
        raise InputError(
            f"unsupported depth encoding {enc!r}; supported: {', '.join(SUPPORTED_ENCODINGS)}"
        )
    enc = "16UC1" if enc == "mono16" else enc
    want = np.uint16 if enc == "16UC1" else np.float32
    if depth.dtype != want:
        raise InputError(f"encoding {enc} needs dtype {np.dtype(want)}, got {depth.dtype}")
    return enc


def depth_to_metres(
    depth: np.ndarray, encoding: str | None = None, depth_scale: float | None = None
) -> np.ndarray:
    """Depth in metres as float32; no reading -> NaN (±Inf of 32FC1 kept)."""
    enc = infer_encoding(depth, encoding)
    if enc == "16UC1":
        scale = 1000.0 if depth_scale is None else float(depth_scale)
        if not scale > 0:
            raise InputError(f"depth_scale must be > 0 units per metre, got {depth_scale}")
        out = depth.astype(np.float32) * np.float32(1.0 / scale)
        out[depth == 0] = np.nan
        return out
    out = depth.astype(np.float32, copy=True)
    out[out == 0] = np.nan
    return out


def read_depth_file(path: str | Path) -> np.ndarray:
    """Read a 16-bit PNG (uint16) or a ``.npy`` (uint16 or float32) depth frame."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"depth frame not found: {p}")
    suffix = p.suffix.lower()
    if suffix == ".npy":
        try:
            arr = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as err:
            raise InputError(f"cannot read {p} as .npy: {err}") from err
    elif suffix in (".png", ".pgm", ".tif", ".tiff"):
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(p) as im:
                mode = im.mode
                arr = np.array(im)
        except (OSError, UnidentifiedImageError) as err:
            raise InputError(f"cannot read image {p}: {err}") from err
        if mode in ("I;16", "I;16B", "I;16L"):
            arr = arr.astype(np.uint16)
        elif mode == "I":
            if arr.min() < 0 or arr.max() > 65535:
                raise InputError(f"{p}: 32-bit integer image out of 16-bit range")
            arr = arr.astype(np.uint16)
        elif mode == "F":
            arr = arr.astype(np.float32)
        else:
            raise InputError(
                f"{p} is an {mode} image, not a 16-bit depth image (16UC1) or float (32FC1)"
            )
    else:
        raise InputError(f"unsupported depth file type {suffix!r} ({p}); use .png or .npy")
    if arr.ndim != 2:
        raise InputError(f"{p}: depth frame must be 2-D, got shape {arr.shape}")
    if arr.dtype not in (np.uint16, np.float32):
        raise InputError(f"{p}: depth dtype {arr.dtype} is neither uint16 nor float32")
    return arr


def write_depth_png(path: str | Path, depth: np.ndarray) -> None:
    """Write a uint16 depth frame as a 16-bit greyscale PNG, atomically."""
    from PIL import Image


    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise InputError(
            f"write_depth_png needs a 2-D uint16 array, got {depth.dtype} {depth.shape}"
        )
    with atomic_path(path) as tmp:
        Image.fromarray(depth).save(tmp, format="PNG")
