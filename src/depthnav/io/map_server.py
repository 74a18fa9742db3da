"""Read and write map_server maps (YAML + PGM/PNG image).

Loading follows Nav2's ``nav2_map_server/src/map_io.cpp`` (which keeps ROS 1
map_server's behaviour for trinary maps):

* ``image`` is relative to the YAML file's folder (or absolute); 8-bit images only
  (grey, grey+alpha, RGB, RGBA, palette; bilevel is read as grey).
* The pixel "shade" is the mean of R, G, B in ``[0, 1]`` (grey: the grey value).  In
  ``trinary`` mode an alpha channel is averaged in with the colours (map_server's
  "existing behaviour"); in ``scale`` mode a pixel that is not fully opaque is unknown.
* ``occ = shade if negate else 1 - shade``.
* ``trinary``: ``occ > occupied_thresh`` -> 100, ``occ < free_thresh`` -> 0, else -1.
* ``scale``: same two thresholds, in between ``round(100 (occ - free) / (occupied - free))``.
* ``raw``: ``round(255 * shade)`` kept when in [0, 100], else -1 (negate ignored, as Nav2).
* Image row 0 is the top of the map: the grid's row 0 is the image's **last** row.

Saving follows map_saver: trinary pixels 254 free / 0 occupied / 205 unknown, with
``free_thresh`` / ``occupied_thresh`` classifying the cell values (defaults 0.25 / 0.65 as
Nav2's map_saver); the YAML records ``free_thresh: 0.196`` (ROS 1 map_saver) so that
loading the written map reproduces the three classes exactly (205 -> occ 0.196078).
Both files are written atomically.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import InputError
from depthnav.core.grid import OccupancyGrid
from depthnav.io.atomic import atomic_path, atomic_write_text
from depthnav.io.textfile import load_yaml_file

__all__ = ["MAP_MODES", "MapMetadata", "load_map", "load_map_image", "parse_map_yaml", "save_map"]

log = logging.getLogger(__name__)

MAP_MODES = ("trinary", "scale", "raw")
_KNOWN_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}


class MapMetadata(dict):
    """The parsed YAML (a dict) with the resolved image path under ``image_path``."""


def _read_yaml(yaml_path: Path) -> dict[str, Any]:
    doc = load_yaml_file(yaml_path, "map YAML")  # regular file, UTF-8, alias-safe
    if not isinstance(doc, dict):
        raise InputError(f"map YAML {yaml_path} must be a mapping, got {type(doc).__name__}")
    return doc


def _number(doc: dict, key: str, yaml_path: Path, default: float | None = None) -> float:
    if key not in doc:
        if default is None:
            raise InputError(f"map YAML {yaml_path} lacks the required key {key!r}")
        return default
    try:
        v = float(doc[key])
    except (TypeError, ValueError):
        raise InputError(
            f"map YAML {yaml_path}: {key} must be a number, got {doc[key]!r}"
        ) from None
    if not math.isfinite(v):
        raise InputError(f"map YAML {yaml_path}: {key} must be finite, got {doc[key]!r}")
    return v


def parse_map_yaml(yaml_path: str | Path) -> MapMetadata:
    """Parse and validate a map_server YAML; returns its values with defaults filled in.

    Raises
    ------
    InputError
        Missing / bad keys, thresholds not ``0 <= free_thresh < occupied_thresh <= 1``,
        unknown mode, missing image file.
    """
    p = Path(yaml_path)
    doc = _read_yaml(p)
    for k in doc:
        if k not in _KNOWN_KEYS:
            log.warning("map YAML %s: ignoring unknown key %r", p, k)
    if "image" not in doc or not isinstance(doc["image"], str) or not doc["image"]:
        raise InputError(f"map YAML {p} lacks the required key 'image' (the image file name)")
    image_path = Path(doc["image"])
    if not image_path.is_absolute():
        image_path = p.parent / image_path
    if not image_path.is_file():
        raise InputError(f"map image {image_path} (named by {p}) not found")
    res = _number(doc, "resolution", p)
    if res <= 0:
        raise InputError(f"map YAML {p}: resolution must be > 0, got {res!r}")
    origin = doc.get("origin")
    if origin is None:
        raise InputError(f"map YAML {p} lacks the required key 'origin' ([x, y, yaw])")
    if not isinstance(origin, list | tuple) or len(origin) not in (2, 3):
        raise InputError(f"map YAML {p}: origin must be [x, y, yaw], got {origin!r}")
    try:
        org = [float(v) for v in origin] + ([0.0] if len(origin) == 2 else [])
    except (TypeError, ValueError):
        raise InputError(f"map YAML {p}: origin must hold numbers, got {origin!r}") from None
    if not all(math.isfinite(v) for v in org):
        raise InputError(f"map YAML {p}: origin must be finite, got {origin!r}")
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise InputError(f"map YAML {p}: negate must be 0 or 1, got {negate!r}")
    occ_th = _number(doc, "occupied_thresh", p, 0.65)
    free_th = _number(doc, "free_thresh", p, 0.196)
    if not (0.0 <= free_th < occ_th <= 1.0):
        raise InputError(
            f"map YAML {p}: thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, "
            f"got free_thresh={free_th!r}, occupied_thresh={occ_th!r}"
        )
    mode = str(doc.get("mode", "trinary")).lower()
    if mode not in MAP_MODES:
        raise InputError(f"map YAML {p}: mode must be one of {', '.join(MAP_MODES)}, got {mode!r}")
    return MapMetadata(
        image=doc["image"],
        image_path=image_path,
        resolution=res,
        origin=tuple(org),
        negate=int(bool(negate)),
        occupied_thresh=occ_th,
        free_thresh=free_th,
        mode=mode,
    )


def _read_image_channels(image_path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Return (rgb_or_grey float64 shape (H, W, C), alpha uint8 (H, W) or None)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(image_path) as opened:
            opened.load()
            im: Image.Image = opened
            mode = im.mode
            if mode == "1":
                im = im.convert("L")
                mode = "L"
            elif mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
                mode = im.mode
            if mode not in ("L", "LA", "RGB", "RGBA"):
                raise InputError(
                    f"map image {image_path} has pixel mode {mode!r}; map_server needs an "
                    "8-bit grey, grey+alpha, RGB or RGBA image"
                )
            a = np.asarray(im)
    except (UnidentifiedImageError, OSError) as err:
        raise InputError(f"cannot read map image {image_path}: {err}") from err
    if a.ndim == 2:
        return a[:, :, None].astype(np.float64), None
    if mode == "LA":
        return a[:, :, :1].astype(np.float64), a[:, :, 1]
    if mode == "RGBA":
        return a[:, :, :3].astype(np.float64), a[:, :, 3]
    return a.astype(np.float64), None


def load_map_image(
    image_path: str | Path,
    *,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    mode: str = "trinary",
) -> np.ndarray:
    """Convert a map image to occupancy values, shape (H, W) int8, row 0 = image bottom.

    Parameters
    ----------
    image_path : str or Path
        The map image (PGM, PNG ...).
    negate, occupied_thresh, free_thresh, mode
        As map_server's YAML keys (``mode``: trinary, scale or raw).
    """
    chans, alpha = _read_image_channels(Path(image_path))
    ncol = chans.shape[2]
    colour_sum = chans.sum(axis=2) if ncol > 1 else chans[:, :, 0] * 3.0
    if mode == "trinary" and alpha is not None:
        shade = (colour_sum + alpha) / (4.0 * 255.0)
    else:
        shade = colour_sum / (3.0 * 255.0)
    occ = shade if negate else 1.0 - shade
    if mode == "raw":
        v = np.rint(shade * 255.0)
        out = np.where((v >= 0) & (v <= 100), v, -1).astype(np.int8)
    else:
        out = np.full(shade.shape, -1, dtype=np.int8)
        if mode == "scale":
            mid = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
            out = np.clip(mid, 0, 100).astype(np.int8)
        out[occ > occupied_thresh] = 100
        out[occ < free_thresh] = 0
        if mode == "scale" and alpha is not None:
            out[alpha != 255] = -1
    return np.ascontiguousarray(out[::-1])


def load_map(yaml_path: str | Path) -> OccupancyGrid:
    """Load a map_server map (YAML + image) into an :class:`OccupancyGrid`.

    Parameters
    ----------
    yaml_path : path
        The map's YAML (keys image, resolution, origin [x, y, yaw], negate,
        occupied_thresh, free_thresh, mode).

    Returns
    -------
    OccupancyGrid
        ``data[iy, ix]`` with row 0 at the origin (the image's bottom row).

    Raises
    ------
    InputError
        Missing YAML / image, bad keys or thresholds, unknown mode, unsupported image.
    """
    meta = parse_map_yaml(yaml_path)
    data = load_map_image(
        meta["image_path"],
        negate=bool(meta["negate"]),
        occupied_thresh=meta["occupied_thresh"],
        free_thresh=meta["free_thresh"],
        mode=meta["mode"],
    )
    return OccupancyGrid(data, meta["resolution"], meta["origin"])


def _grid_to_pixels(data: np.ndarray, mode: str, free_thresh: float,
                    occ_thresh: float) -> np.ndarray:
    d = data.astype(np.int16)
    unknown = (d < 0) | (d > 100)
    if mode == "trinary":
        px = np.full(d.shape, 205, dtype=np.uint8)
        px[(d >= 0) & (d <= free_thresh * 100.0)] = 254
        px[(d >= occ_thresh * 100.0) & ~unknown] = 0
    elif mode == "scale":
        px = np.rint((100.0 - d) / 100.0 * 255.0).clip(0, 255).astype(np.uint8)
        px[unknown] = 205
    else:  # raw
        px = np.where(unknown, 255, d).astype(np.uint8)
    return px[::-1]


def save_map(
    grid: OccupancyGrid,
    yaml_path: str | Path,
    *,
    image_format: str = "pgm",
    mode: str = "trinary",
    free_thresh: float = 0.25,
    occupied_thresh: float = 0.65,
    force: bool = True,
) -> Path:
    """Write ``grid`` as map_saver does: ``<stem>.pgm|png`` beside ``yaml_path`` + the YAML.

    Parameters
    ----------
    grid : OccupancyGrid
    yaml_path : path
        Output YAML; the image is written beside it with the same stem.
    image_format : {"pgm", "png"}
    mode : {"trinary", "scale", "raw"}
        trinary: 254 free (value <= 100 free_thresh), 0 occupied (>= 100 occupied_thresh),
        205 otherwise / unknown.  scale: grey = 255 (100 - value) / 100, unknown 205.
        raw: grey = value, unknown 255.
    free_thresh, occupied_thresh : float
        Cell-value thresholds (fractions) used to classify cells in trinary mode.
    force : bool
        Overwrite existing files (else InputError).

    Returns
    -------
    Path of the image written.
    """
    from PIL import Image

    if mode not in MAP_MODES:
        raise InputError(f"mode must be one of {', '.join(MAP_MODES)}, got {mode!r}")
    fmt = image_format.lower().lstrip(".")
    if fmt not in ("pgm", "png"):
        raise InputError(f"image_format must be 'pgm' or 'png', got {image_format!r}")
    if not (0.0 <= free_thresh < occupied_thresh <= 1.0):
        raise InputError(
            "thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, "
            f"got free_thresh={free_thresh!r}, occupied_thresh={occupied_thresh!r}"
        )
    yp = Path(yaml_path)
    img_path = yp.with_suffix("." + fmt)
    for out in (yp, img_path):
        if out.exists() and not force:
            raise InputError(f"output {out} exists; use --force to overwrite it")
    px = _grid_to_pixels(grid.data, mode, free_thresh, occupied_thresh)
    if mode == "scale" and fmt == "png":
        # map_server reads a transparent pixel as unknown in scale mode: keep unknowns
        alpha = np.where(grid.data[::-1] < 0, 0, 255).astype(np.uint8)
        img = Image.fromarray(np.stack([px, alpha], axis=-1), mode="LA")
    else:
        img = Image.fromarray(px, mode="L")
    with atomic_path(img_path) as tmp:
        img.save(tmp, format="PPM" if fmt == "pgm" else "PNG")
    ox, oy, oyaw = grid.origin
    # thresholds recorded so that load_map(save_map(g)) reproduces the cells:
    # trinary 205 -> occ 0.196078 > 0.196 (unknown); scale with [0, 1] inverts the grey ramp.
    yaml_free, yaml_occ = {"trinary": (0.196, 0.65), "scale": (0.0, 1.0),
                           "raw": (0.196, 0.65)}[mode]
    text = (
        f"image: {img_path.name}\n"
        f"mode: {mode}\n"
        f"resolution: {grid.resolution_m!r}\n"
        f"origin: [{ox!r}, {oy!r}, {oyaw!r}]\n"
        "negate: 0\n"
        f"occupied_thresh: {yaml_occ!r}\n"
        f"free_thresh: {yaml_free!r}\n"
    )
    atomic_write_text(yp, text)
    return img_path
