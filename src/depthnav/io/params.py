"""ROS parameter files -> depthnav configs.

Accepts the layouts ROS users have: ROS 1 flat (``range_min: 0.45``), ROS 1 namespaced
(``laserscan_kinect: {range_min: ...}``) and ROS 2 (``node: {ros__parameters: {...}}``,
nested parameter groups joined with dots).  Keys are those of the thesis' ROS package
laserscan_kinect and of depthimage_to_laserscan; angles are in degrees there
(``sensor_tilt_angle``, positive when the camera looks down) and converted here, once.

In a ROS file an unknown key is not an error (such files configure other nodes too): it
is returned in the warnings list, naming it.  A known key with a wrong type is a
ConfigError naming the key and the file.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from depthnav.core.errors import ConfigError, InputError
from depthnav.geometry.mount import SensorMount
from depthnav.io.atomic import atomic_write_text
from depthnav.io.textfile import load_yaml_file

log = logging.getLogger(__name__)

__all__ = [
    "MOUNT_KEYS",
    "ParamKey",
    "ParamRead",
    "SCAN_KEYS",
    "dataclass_keys",
    "key_table",
    "read_ros_params",
    "NO_EFFECT_KEYS",
    "SCAN_PARAM_MAP",
    "ScanParams",
    "flatten_ros_params",
    "node_name",
    "load_mount_yaml",
    "load_scan_params",
    "read_yaml_mapping",
    "save_mount_yaml",
    "typed_param",
    "scan_params_from_mapping",
]

#: ROS key -> (ScanConfig field, python type).  ``float`` accepts ints too.
SCAN_PARAM_MAP: dict[str, tuple[str, type]] = {
    # laserscan_kinect (thesis package)
    "range_min": ("range_min_m", float),
    "range_max": ("range_max_m", float),
    "scan_height": ("scan_height", int),
    "depth_img_row_step": ("row_step", int),
    "ground_remove_en": ("ground_remove", bool),
    "ground_margin": ("ground_margin_m", float),
    "tilt_compensation_en": ("tilt_compensation", bool),
    "output_frame_id": ("output_frame_id", str),
    # depthimage_to_laserscan
    "output_frame": ("output_frame_id", str),
    "scan_time": ("scan_time_s", float),
    # depthnav's own names (a depthnav params file may use the field names directly)
    "row_step": ("row_step", int),
    "ground_remove": ("ground_remove", bool),
    "tilt_compensation": ("tilt_compensation", bool),
    "obstacle_height_max": ("obstacle_height_max_m", float),
    "projection": ("projection", str),
    "angle_increment": ("angle_increment_rad", float),
    "floor_only": ("floor_only", str),
    # the unit-suffixed field names themselves
    "range_min_m": ("range_min_m", float),
    "range_max_m": ("range_max_m", float),
    "ground_margin_m": ("ground_margin_m", float),
    "obstacle_height_max_m": ("obstacle_height_max_m", float),
    "angle_increment_rad": ("angle_increment_rad", float),
    "scan_time_s": ("scan_time_s", float),
}

#: mount keys (laserscan_kinect / depth_sensor_pose names; angles in degrees)
MOUNT_PARAM_MAP: dict[str, str] = {
    "sensor_mount_height": "height_m",
    "sensor_tilt_angle": "tilt_deg",
    "sensor_roll_angle": "roll_deg",
}

#: keys of the thesis' nodes (laserscan_kinect, depth_sensor_pose, cliff_detector) and of
#: ROS itself that have no meaning offline (accepted with a note)
NO_EFFECT_KEYS = frozenset({
    "cam_model_update",
    "publish_dbg_info",
    "publish_depth",
    "qos_overrides",
    "rate",
    "scan_offset",
    "threads_num",
    "use_sim_time",
})


@dataclass
class ScanParams:
    """What a parameter file says: ScanConfig fields, mount fields (degrees), warnings."""

    scan: dict[str, Any] = field(default_factory=dict)
    mount: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    source: str = ""


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping; InputError naming the file otherwise."""
    p = Path(path)
    # regular files only (a FIFO would block), bounded, UTF-8, alias-safe YAML
    data = load_yaml_file(p, "parameter file")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"{p} must hold a YAML mapping of parameters")
    return data


def flatten_ros_params(data: Mapping[str, Any]) -> dict[str, Any]:
    """Flatten a ROS 1 or ROS 2 parameter mapping into ``{name: value}``.

    ROS 2: every ``ros__parameters`` block found (at any depth) is merged, nested groups
    joined with dots.  ROS 1: top-level scalars, and one level of namespaces.
    """
    found: list[Mapping[str, Any]] = []

    def find(node: Any) -> None:
        if isinstance(node, Mapping):
            for k, v in node.items():
                if k == "ros__parameters" and isinstance(v, Mapping):
                    found.append(v)
                else:
                    find(v)

    find(data)
    out: dict[str, Any] = {}

    def put(prefix: str, node: Mapping[str, Any]) -> None:
        for k, v in node.items():
            name = f"{prefix}{k}"
            if isinstance(v, Mapping):
                put(name + ".", v)
            else:
                out[name] = v

    if found:
        for block in found:
            put("", block)
        return out
    for k, v in data.items():
        if isinstance(v, Mapping):
            for k2, v2 in v.items():
                if isinstance(v2, Mapping):
                    put(f"{k2}.", v2)
                else:
                    out[str(k2)] = v2
        else:
            out[str(k)] = v
    return out


def typed_param(key: str, value: Any, typ: type, source: str = "") -> Any:
    """Check a parameter ``value`` against ``typ`` (bool, int, float accepting ints, str).

    Raises ConfigError naming the ``key`` (and the file, ``source``) on a wrong type.
    """
    where = f" in {source}" if source else ""
    if typ is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"parameter {key}{where} must be true or false, got {value!r}")
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"parameter {key}{where} must be an integer, got {value!r}")
        return value
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"parameter {key}{where} must be a number, got {value!r}")
        return float(value)
    if not isinstance(value, str):
        raise ConfigError(f"parameter {key}{where} must be a string, got {value!r}")
    return value


# ----------------------------------------------------------------------------- one reader
@dataclass(frozen=True)
class ParamKey:
    """One row of a node's key table: how a ROS parameter becomes a config field.

    name : the key in the file (its last component; ``ns.key`` and ``/ns/key`` match too)
    field : the target field
    type : bool, int, float (accepts ints) or str
    unit : unit of the value in the file (``m``, ``deg``, ``s`` ...; documentation)
    factor : file value * factor = field value (degrees -> radians: pi / 180)
    target : which group of fields the value belongs to (``config``, ``mount``, ``prior`` ...)
    nullable : ``null`` in the file is kept as None
    lo, hi : allowed range of the file value (inclusive; None: open), checked here so the
        error names the file and the key (NaN is outside every range)
    finite : the value must be finite (NaN and +-inf are errors)
    deprecated : an old ROS name of ``field``; when a file sets both, the current name wins
    """

    name: str
    field: str
    type: type = float
    unit: str = ""
    factor: float = 1.0
    target: str = "config"
    nullable: bool = False
    lo: float | None = None
    hi: float | None = None
    finite: bool = False
    deprecated: bool = False


def key_table(*groups: Any) -> dict[str, ParamKey]:
    """Merge :class:`ParamKey` rows (or iterables of them) into ``{name: key}``; a later
    row of the same name wins."""
    out: dict[str, ParamKey] = {}
    for g in groups:
        for k in ([g] if isinstance(g, ParamKey) else g):
            out[k.name] = k
    return out


def dataclass_keys(cls: type, target: str = "config", *, skip: tuple[str, ...] = ()
                   ) -> list[ParamKey]:
    """Key rows for a dataclass' own field names (a depthnav params file may use them),
    typed from the field annotations (never guessed from the defaults).

    Parameters
    ----------
    cls : type
        The dataclass.
    target : str
        The rows' target group.
    skip : tuple of str
        Fields without a row.
    """
    import dataclasses
    import types
    import typing

    hints = typing.get_type_hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        if f.name in skip or not f.init:
            continue
        t = hints.get(f.name, float)
        nullable = False
        args = typing.get_args(t)
        if typing.get_origin(t) in (typing.Union, types.UnionType):
            nullable = type(None) in args
            args = tuple(a for a in args if a is not type(None))
            t = args[0] if len(args) == 1 else (str if str in args else args[0])
        if t not in (bool, int, float, str):
            continue  # tuples, nested configs: not a scalar ROS parameter
        rows.append(ParamKey(f.name, f.name, t, target=target, nullable=nullable))
    return rows


@dataclass
class ParamRead:
    """What :func:`read_ros_params` found: ``values[target][field]`` and the warnings."""

    values: dict[str, dict[str, Any]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def group(self, target: str) -> dict[str, Any]:
        """The values read for ``target`` (``{field: value}``; empty when none)."""
        return self.values.get(target, {})


def read_ros_params(data: Mapping[str, Any], table: Mapping[str, ParamKey], *,
                    source: str = "", no_effect: frozenset[str] | set[str] = NO_EFFECT_KEYS,
                    flat: bool = False) -> ParamRead:
    """Read a ROS 1 / ROS 2 parameter mapping through a key table (the one reader).

    Every key found is typed (:func:`typed_param`; a wrong type is a ConfigError naming the
    key and ``source``), scaled by its ``factor`` and stored under its target.  A key in
    ``no_effect`` or not in the table is a warning naming ``source`` and the key.
    ``flat``: ``data`` is already ``{name: value}`` (:func:`flatten_ros_params`); a name's
    last component (after the last ``.`` or ``/``) is looked up in ``table``, the whole name
    is what messages say.
    """
    items = data if flat else flatten_ros_params(data)
    out = ParamRead()
    where = f"{source}: " if source else ""
    at = f" in {source}" if source else ""
    by_current: set[tuple[str, str]] = set()  # fields set by their current name
    for key, value in items.items():
        base = re.split(r"[./]", str(key))[-1]
        k = table.get(base)
        if k is not None:
            if value is None and k.nullable:
                v = None
            else:
                v = typed_param(key, value, k.type, source)
                if k.type is float and k.finite and not math.isfinite(v):
                    raise ConfigError(f"parameter {key}{at} must be finite, got {value!r}")
                if k.type in (int, float) and (
                        (k.lo is not None and not v >= k.lo)
                        or (k.hi is not None and not v <= k.hi)):
                    lo = "-inf" if k.lo is None else f"{k.lo:g}"
                    hi = "inf" if k.hi is None else f"{k.hi:g}"
                    unit = f" {k.unit}" if k.unit else ""
                    raise ConfigError(f"parameter {key}{at} "
                                      f"must be in [{lo}, {hi}]{unit}, got {value!r}")
                if k.factor != 1.0 and k.type is float:
                    v = v * k.factor
            slot = (k.target, k.field)
            if k.deprecated and slot in by_current:
                continue  # the current name, also in the file, wins
            if not k.deprecated:
                by_current.add(slot)
            out.values.setdefault(k.target, {})[k.field] = v
        elif base in no_effect:
            out.warnings.append(f"{where}parameter {key} has no effect in depthnav; ignored")
        else:
            out.warnings.append(f"{where}unknown parameter {key} ignored")
    return out


#: laserscan_kinect / depthimage_to_laserscan keys -> ScanConfig fields (``scan``) and the
#: mount (``mount``, degrees as in the file).  depthnav's own field names are accepted too.
SCAN_KEYS: dict[str, ParamKey] = key_table(
    (ParamKey(name, fname, typ, target="scan",
              nullable=fname in ("scan_height", "obstacle_height_max_m"))
     for name, (fname, typ) in SCAN_PARAM_MAP.items()),
    (ParamKey(name, fname, float, "m" if fname == "height_m" else "deg", target="mount")
     for name, fname in MOUNT_PARAM_MAP.items()),
)


#: sections of a combined parameter file that configure the other nodes of the thesis'
#: packages (read by the calibration and cliff code, not by the scan conversion)
OTHER_NODE_SECTIONS = ("depth_sensor_pose", "cliff_detector")


def node_name(key: Any) -> str:
    """``/ns/node`` or ``node`` -> ``node`` (the last component of a section key)."""
    return str(key).strip("/").split("/")[-1]


def scan_params_from_mapping(data: Mapping[str, Any], source: str = "") -> ScanParams:
    """Map a (ROS) parameter mapping ``data`` onto ScanConfig fields and mount values
    (warnings name ``source``, the file).

    Sections of a combined file named ``depth_sensor_pose`` or ``cliff_detector`` are left
    to those tools (their ``range_min`` and the like are not the scan's).
    """
    own = {k: v for k, v in data.items()
           if not (isinstance(v, Mapping) and node_name(k) in OTHER_NODE_SECTIONS)}
    read = read_ros_params(own, SCAN_KEYS, source=source)
    out = ScanParams(scan=read.group("scan"), mount=read.group("mount"),
                     warnings=read.warnings, source=source)
    exact = out.scan.get("projection", "exact") == "exact"
    if exact and out.scan.get("tilt_compensation") is False:
        out.warnings.append(
            "tilt_compensation_en: false has no effect with the exact projection, which always "
            "uses the mount; set projection: column for the thesis' method"
        )
    return out


def load_scan_params(path: str | Path) -> ScanParams:
    """Read a laserscan_kinect / depthimage_to_laserscan / depthnav parameter YAML."""
    return scan_params_from_mapping(read_yaml_mapping(path), source=str(path))


#: the mount keys alone (mount files)
MOUNT_KEYS: dict[str, ParamKey] = {k: v for k, v in SCAN_KEYS.items() if v.target == "mount"}
#: keys save_mount_yaml / calibrate write beside the mount (read back without a warning)
MOUNT_FILE_EXTRA_KEYS = frozenset({
    "sensor_mount_height_std", "sensor_tilt_angle_std", "sensor_roll_angle_std",
})


def load_mount_yaml(path: str | Path) -> SensorMount:
    """Read a mount file: ``sensor_mount_height`` (m), ``sensor_tilt_angle`` (deg, positive
    down), optional ``sensor_roll_angle`` (deg); ROS 1 / ROS 2 layouts accepted."""
    read = read_ros_params(read_yaml_mapping(path), MOUNT_KEYS, source=str(path),
                           no_effect=NO_EFFECT_KEYS | MOUNT_FILE_EXTRA_KEYS)
    for w in read.warnings:  # a typo in an optional key must not pass unnoticed
        log.warning("%s", w)
    vals: dict[str, float] = read.group("mount")
    missing = [k for k, f in MOUNT_PARAM_MAP.items() if f in ("height_m", "tilt_deg")
               and f not in vals]
    if missing:
        raise ConfigError(f"mount file {path} lacks {', '.join(missing)}")
    try:
        return SensorMount.from_degrees(
            vals["height_m"], vals["tilt_deg"], vals.get("roll_deg", 0.0)
        )
    except ConfigError as err:
        raise ConfigError(f"mount file {path}: {err}") from err


def save_mount_yaml(
    path: str | Path,
    mount: SensorMount,
    std: Mapping[str, float] | None = None,
    extra: Mapping[str, Any] | None = None,
) -> None:
    """Write ``mount`` to ``path`` as a mount file readable by :func:`load_mount_yaml` (and by
    laserscan_kinect).

    ``std`` may hold ``height_m``, ``tilt_rad``, ``roll_rad`` standard errors; they are
    written as ``sensor_mount_height_std`` (m) and ``sensor_tilt_angle_std`` /
    ``sensor_roll_angle_std`` (deg).  ``extra`` keys are written after them as given.
    """
    doc: dict[str, Any] = {
        "sensor_mount_height": round(mount.height_m, 6),
        "sensor_tilt_angle": round(mount.tilt_deg, 6),
        "sensor_roll_angle": round(mount.roll_deg, 6),
    }
    if std:
        if "height_m" in std:
            doc["sensor_mount_height_std"] = round(float(std["height_m"]), 6)
        if "tilt_rad" in std:
            doc["sensor_tilt_angle_std"] = round(math.degrees(float(std["tilt_rad"])), 6)
        if "roll_rad" in std:
            doc["sensor_roll_angle_std"] = round(math.degrees(float(std["roll_rad"])), 6)
    if extra:
        doc.update(extra)
    text = "# depthnav mount: height in metres, angles in degrees (tilt positive down,\n"
    text += "# roll positive when the image's right side dips)\n"
    atomic_write_text(path, text + yaml.safe_dump(doc, sort_keys=False))
