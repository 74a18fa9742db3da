"""Depth images: encodings (sensor_msgs/Image names), PNG / NPY files.

16UC1 (and mono16): unsigned integers, ``depth_scale`` units per metre (1000 = millimetres,
TUM: 5000), 0 = no reading.  32FC1: float metres, NaN / +-Inf / 0 = no reading (REP 117:
+Inf "too far", -Inf "too close").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from depthnav.core.errors import InputError

# depthnav.io.atomic and depthnav.io.textfile (yaml, ctypes) are imported where a file is
# read or written: converting arrays (depthnav.perception.scan) needs neither

__all__ = [
    "MAX_DEPTH_PIXELS",
    "SUPPORTED_ENCODINGS",
    "depth_to_metres",
    "infer_encoding",
    "read_depth_file",
    "write_depth_png",
]

SUPPORTED_ENCODINGS = ("16UC1", "mono16", "32FC1")


def infer_encoding(depth: np.ndarray, encoding: str | None = None) -> str:
    """Return the canonical encoding ("16UC1" or "32FC1") of ``depth`` (``encoding``: the
    message's, checked; None: from the dtype).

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
    """``depth`` in metres as float32; no reading -> NaN (±Inf of 32FC1 kept).

    ``encoding`` as :func:`infer_encoding` takes it; ``depth_scale`` is the raw units per
    metre of 16UC1 (default 1000).
    """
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


#: the largest depth frame read (pixels): 8192 x 8192, 128 MB as uint16
MAX_DEPTH_PIXELS = 8192 * 8192


def _check_shape(p: Path, shape: tuple[int, ...], expected_shape: tuple[int, int] | None,
                 max_pixels: int) -> None:
    if len(shape) != 2:
        raise InputError(f"{p}: depth frame must be 2-D, got shape {shape}")
    if expected_shape is not None and tuple(shape) != tuple(expected_shape):
        raise InputError(f"{p}: depth frame is {shape[0]} x {shape[1]} (rows x cols) but the "
                         f"camera is {expected_shape[0]} x {expected_shape[1]}; the image size "
                         "must equal the camera info's")
    if shape[0] * shape[1] > max_pixels:
        raise InputError(f"{p}: depth frame of {shape[1]} x {shape[0]} pixels is larger than "
                         f"the {max_pixels} pixels depthnav reads")


def _read_npy(p: Path, expected_shape: tuple[int, int] | None, max_pixels: int) -> np.ndarray:
    try:
        with open(p, "rb") as f:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(f)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(f)
            _check_shape(p, tuple(shape), expected_shape, max_pixels)
            if dtype not in (np.uint16, np.float32):
                raise InputError(f"{p}: depth dtype {dtype} is neither uint16 nor float32")
        return np.load(p, allow_pickle=False)
    except InputError:
        raise
    except (OSError, ValueError, EOFError) as err:
        raise InputError(f"cannot read {p} as .npy: {err or 'empty or truncated file'}") from None


def read_depth_file(path: str | Path, expected_shape: tuple[int, int] | None = None,
                    max_pixels: int = MAX_DEPTH_PIXELS) -> np.ndarray:
    """Read a 16-bit PNG / PGM / TIFF (uint16) or a ``.npy`` (uint16 or float32) depth frame.

    Only regular files are read. The image size is checked from the file's header, before
    any pixel is decoded: at most ``max_pixels``, and ``expected_shape`` (rows, cols) when
    given (the camera's). Every failure is an InputError naming the file.

    Parameters
    ----------
    path : str or Path
        The depth image file.
    expected_shape : (int, int), optional
        ``(rows, cols)`` the image must have.
    max_pixels : int
        Largest image accepted.
    """
    from depthnav.io.textfile import check_regular_file  # yaml: not for array work

    p = Path(path)
    check_regular_file(p, "depth frame")
    suffix = p.suffix.lower()
    if suffix == ".npy":
        arr = _read_npy(p, expected_shape, max_pixels)
    elif suffix in (".png", ".pgm", ".tif", ".tiff"):
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(p) as im:
                mode = im.mode
                _check_shape(p, (im.size[1], im.size[0]), expected_shape, max_pixels)
                arr = np.array(im)
        except InputError:
            raise
        except Image.DecompressionBombError:
            raise InputError(f"{p}: the image header claims more pixels than depthnav "
                             "reads (a decompression bomb?)") from None
        except (OSError, UnidentifiedImageError, ValueError, SyntaxError, EOFError) as err:
            raise InputError(f"cannot read image {p}: {err}") from None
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
    """Write the uint16 frame ``depth`` as a 16-bit greyscale PNG at ``path``, atomically."""
    from PIL import Image

    from depthnav.io.atomic import atomic_path  # ctypes: not for array work

    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise InputError(
            f"write_depth_png needs a 2-D uint16 array, got {depth.dtype} {depth.shape}"
        )
    with atomic_path(path) as tmp:
        Image.fromarray(depth).save(tmp, format="PNG")
