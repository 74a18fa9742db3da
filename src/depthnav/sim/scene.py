"""Simulator scenes: solid primitives and floor holes in the world frame.

World frame (REP 103): x forward, y left, z up, metres; the floor is the plane z = 0
except inside *holes* (drops), whose bottom lies at ``-depth_m``.  Solid primitives are

* :class:`Box` - a cuboid with a yaw about z (``center`` x/y, ``z_min`` .. ``z_max``,
  sizes ``sx`` along its own x and ``sy`` along its own y);
* :class:`Cylinder` - a vertical cylinder (``center``, ``radius``, ``z_min`` .. ``z_max``);

and composite furniture (table, desk, chair, bed, wall, doorway, room, threshold, shelf,
stairs_down) expands into them when a scene file is loaded.  Each primitive carries a part
name ``"<object>/<part>"`` (e.g. ``"table/top"``, ``"chair/leg_fl"``) so a sensor's hits can
be attributed to objects and parts.

The YAML format is documented in ``docs/sim.md``; degrees appear only there (``yaw_deg``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from depthnav.core.deprecation import renamed_fields
from depthnav.core.errors import InputError, SceneError
from depthnav.io.textfile import load_yaml_text, read_text_file

__all__ = [
    "Box",
    "Cylinder",
    "Hole",
    "OBJECT_KINDS",
    "Scene",
    "SceneObject",
    "list_scenes",
    "load_scene",
    "parse_scene",
    "scene_path",
]

#: columns of :attr:`Scene.prim_array`
P_TYPE, P_CX, P_CY, P_ZMIN, P_ZMAX, P_HX, P_HY, P_YAW, P_R = range(9)
TYPE_BOX, TYPE_CYL = 0.0, 1.0


_SHAPE_RENAMES = {"cx": "cx_m", "cy": "cy_m", "z_min": "z_min_m", "z_max": "z_max_m",
                  "sx": "sx_m", "sy": "sy_m", "radius": "radius_m"}


@renamed_fields({k: v for k, v in _SHAPE_RENAMES.items() if k != "radius"})
@dataclass(frozen=True)
class Box:
    """A solid cuboid, yawed about z: centre ``(cx_m, cy_m)``, heights ``z_min_m ..
    z_max_m``, full side lengths ``sx_m``, ``sy_m`` (world frame, metres)."""

    cx_m: float
    cy_m: float
    z_min_m: float
    z_max_m: float
    sx_m: float
    sy_m: float
    yaw_rad: float = 0.0
    name: str = ""

    def corners_xy(self) -> np.ndarray:
        """Footprint corners, shape (4, 2), counter-clockwise, world frame."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        hx, hy = self.sx_m / 2, self.sy_m / 2
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.cx_m, self.cy_m])

    @property
    def radius_xy(self) -> float:
        """Radius of the footprint's bounding circle, metres."""
        return math.hypot(self.sx_m, self.sy_m) / 2


@renamed_fields({k: v for k, v in _SHAPE_RENAMES.items() if k not in ("sx", "sy")})
@dataclass(frozen=True)
class Cylinder:
    """A solid vertical cylinder: axis at ``(cx_m, cy_m)``, ``radius_m``, heights
    ``z_min_m .. z_max_m`` (world frame, metres)."""

    cx_m: float
    cy_m: float
    radius_m: float
    z_min_m: float
    z_max_m: float
    name: str = ""

    @property
    def radius_xy(self) -> float:
        return self.radius_m


@renamed_fields({k: v for k, v in _SHAPE_RENAMES.items() if k in ("cx", "cy", "sx", "sy")})
@dataclass(frozen=True)
class Hole:
    """A rectangular drop in the floor: no floor inside, a bottom at ``-depth_m``; centre
    ``(cx_m, cy_m)``, full side lengths ``sx_m``, ``sy_m`` (world frame, metres)."""

    cx_m: float
    cy_m: float
    sx_m: float
    sy_m: float
    depth_m: float
    yaw_rad: float = 0.0
    name: str = ""

    def corners_xy(self) -> np.ndarray:
        """Corners of the hole, shape (4, 2), counter-clockwise, world frame."""
        return Box(self.cx_m, self.cy_m, -self.depth_m, 0.0, self.sx_m, self.sy_m,
                   self.yaw_rad).corners_xy()

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where the world points ``(x, y)`` lie over the hole."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = np.asarray(x) - self.cx_m, np.asarray(y) - self.cy_m
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        return (np.abs(lx) < self.sx_m / 2) & (np.abs(ly) < self.sy_m / 2)


Primitive = Box | Cylinder


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene file (e.g. a table) and the primitives it expanded into."""

    name: str
    kind: str
    primitives: tuple[int, ...]
    holes: tuple[int, ...] = ()


@dataclass(frozen=True)
class Scene:
    """A loaded scene.

    Attributes
    ----------
    name, description : str
    primitives : tuple of Box | Cylinder
        Solid primitives; ``primitives[i].name`` is ``"<object>/<part>"``.
    holes : tuple of Hole
    objects : tuple of SceneObject
    bounds : (xmin, ymin, xmax, ymax)
        Extent of the world (for maps and plots), metres.
    start : (x, y, yaw_rad)
        Suggested robot start pose.
    source : str
        The YAML text the scene was parsed from.
    """

    name: str
    description: str
    primitives: tuple[Primitive, ...]
    holes: tuple[Hole, ...]
    objects: tuple[SceneObject, ...]
    bounds: tuple[float, float, float, float]
    start: tuple[float, float, float]
    source: str = field(default="", repr=False, compare=False)

    # -------------------------------------------------------------- arrays for kernels
    @cached_property
    def prim_array(self) -> np.ndarray:
        """Primitives as rows ``(type, cx, cy, z_min, z_max, hx, hy, yaw, r)``, (P, 9) float64."""
        rows = []
        for p in self.primitives:
            if isinstance(p, Box):
                rows.append((TYPE_BOX, p.cx_m, p.cy_m, p.z_min_m, p.z_max_m, p.sx_m / 2,
                             p.sy_m / 2, p.yaw_rad, p.radius_xy))
            else:
                rows.append((TYPE_CYL, p.cx_m, p.cy_m, p.z_min_m, p.z_max_m, p.radius_m,
                             p.radius_m, 0.0, p.radius_m))
        a = np.array(rows, dtype=np.float64).reshape(-1, 9)
        a.setflags(write=False)
        return a

    @cached_property
    def hole_array(self) -> np.ndarray:
        """Holes as rows ``(cx, cy, hx, hy, yaw, depth)``, (K, 6) float64."""
        a = np.array([(h.cx_m, h.cy_m, h.sx_m / 2, h.sy_m / 2, h.yaw_rad, h.depth_m)
                      for h in self.holes], dtype=np.float64).reshape(-1, 6)
        a.setflags(write=False)
        return a

    @cached_property
    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.primitives)

    @cached_property
    def object_index(self) -> np.ndarray:
        """Index into :attr:`objects` of every primitive, shape (P,), int64."""
        out = np.full(len(self.primitives), -1, dtype=np.int64)
        for i, o in enumerate(self.objects):
            out[list(o.primitives)] = i
        return out

    def object_of_part(self, part: int) -> str:
        """Object name of primitive ``part`` ("floor" for -2, "hole" for -3, "" for none)."""
        if part == -2:
            return "floor"
        if part == -3:
            return "hole"
        if part < 0:
            return ""
        return self.objects[int(self.object_index[part])].name

    def object(self, name: str) -> SceneObject:
        """The object ``name`` (SceneError when the scene has none)."""
        for o in self.objects:
            if o.name == name:
                return o
        raise SceneError(f"scene {self.name!r} has no object {name!r}")

    def primitives_in_band(self, z_lo: float, z_hi: float) -> list[int]:
        """Indices of primitives that reach into the height band ``(z_lo, z_hi)``."""
        return [i for i, p in enumerate(self.primitives) if p.z_min_m < z_hi and p.z_max_m > z_lo]

    def outline(self) -> list[tuple[str, np.ndarray]]:
        """Footprint outlines for plotting: (part name, (N, 2) polygon) per primitive."""
        out = []
        for p in self.primitives:
            if isinstance(p, Box):
                out.append((p.name, p.corners_xy()))
            else:
                a = np.linspace(0, 2 * math.pi, 25)
                out.append((p.name, np.stack([p.cx_m + p.radius_m * np.cos(a),
                                              p.cy_m + p.radius_m * np.sin(a)], axis=1)))
        return out


# ====================================================================== loading
def _scenes_dir() -> Path:
    return Path(str(resources.files("depthnav.sim") / "scenes"))


def list_scenes() -> list[str]:
    """Names of the scenes shipped with depthnav (sorted)."""
    return sorted(p.stem for p in _scenes_dir().glob("*.yaml"))


def scene_path(name_or_path: str | Path) -> Path:
    """Path of a shipped scene name, or the given file path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise SceneError(f"scene file {p} not found")
        return p
    cand = _scenes_dir() / f"{name_or_path}.yaml"
    if not cand.is_file():
        raise SceneError(
            f"unknown scene {str(name_or_path)!r}; shipped scenes: {', '.join(list_scenes())}"
        )
    return cand


def load_scene(name_or_path: str | Path) -> Scene:
    """Load a shipped scene by name (``"table_room"``) or a scene YAML file by path."""
    path = scene_path(name_or_path)
    try:
        text = read_text_file(path, "scene file")  # regular file, bounded, UTF-8
    except InputError as err:
        raise SceneError(str(err)) from None
    return parse_scene(text, default_name=path.stem)


def parse_scene(text: str | Mapping[str, Any], default_name: str = "scene") -> Scene:
    """Parse a scene from YAML ``text`` or an already-loaded mapping (named ``default_name``
    when it has no name); raises SceneError."""
    if isinstance(text, str):
        try:
            doc = load_yaml_text(text, "scene")  # alias-safe
        except InputError as err:
            raise SceneError(str(err)) from None
        source = text
    else:
        doc = dict(text)
        source = yaml.safe_dump(doc, sort_keys=False)
    if not isinstance(doc, Mapping):
        raise SceneError("a scene file must be a mapping with an 'objects' list")
    _check_keys("scene", doc, {"name", "description", "objects", "bounds", "start"})
    name = str(doc.get("name", default_name))
    objs = doc.get("objects") or []
    if not isinstance(objs, list):
        raise SceneError("scene 'objects' must be a list")
    b = _Builder()
    for i, spec in enumerate(objs):
        if not isinstance(spec, Mapping):
            raise SceneError(f"objects[{i}] must be a mapping with a 'kind', got {spec!r}")
        kind = spec.get("kind")
        if kind not in OBJECT_KINDS:
            raise SceneError(
                f"objects[{i}]: unknown kind {kind!r}; known kinds: {', '.join(OBJECT_KINDS)}"
            )
        oname = str(spec.get("name", f"{kind}{i}"))
        if any(o.name == oname for o in b.objects):
            raise SceneError(f"objects[{i}]: duplicate object name {oname!r}")
        where = f"objects[{i}] ({kind} {oname!r})"
        fn, allowed = OBJECT_KINDS[kind]
        _check_keys(where, spec, allowed | {"kind", "name"})
        b.begin(oname, kind)
        fn(b, _Args(where, spec))
        b.end()
    if not b.primitives and not b.holes:
        raise SceneError("scene has no objects")
    start = doc.get("start") or {}
    if not isinstance(start, Mapping):
        raise SceneError("scene 'start' must be a mapping {x, y, yaw_deg}")
    _check_keys("start", start, {"x", "y", "yaw_deg"})
    sa = _Args("start", start)
    start_pose = (sa.num("x", 0.0), sa.num("y", 0.0), math.radians(sa.num("yaw_deg", 0.0)))
    if "bounds" in doc:
        bb = doc["bounds"]
        if not (isinstance(bb, list) and len(bb) == 4):
            raise SceneError(f"scene 'bounds' must be [xmin, ymin, xmax, ymax], got {bb!r}")
        bounds = tuple(_finite("bounds", v) for v in bb)
        if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
            raise SceneError(f"scene 'bounds' must have xmin < xmax and ymin < ymax, got {bb!r}")
    else:
        pts = [np.array([[start_pose[0], start_pose[1]]])]
        for p in b.primitives:
            r = p.radius_xy
            pts.append(np.array([[p.cx_m - r, p.cy_m - r], [p.cx_m + r, p.cy_m + r]]))
        for h in b.holes:
            pts.append(h.corners_xy())
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0) - 0.5, allp.max(axis=0) + 0.5
        bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    return Scene(
        name=name,
        description=str(doc.get("description", "")),
        primitives=tuple(b.primitives),
        holes=tuple(b.holes),
        objects=tuple(b.objects),
        bounds=bounds,  # type: ignore[arg-type]
        start=start_pose,
        source=source,
    )


# ====================================================================== builders
def _finite(where: str, v: Any) -> float:
    if isinstance(v, bool):
        raise SceneError(f"{where} must be a number, got {v!r}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise SceneError(f"{where} must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise SceneError(f"{where} must be finite, got {v!r}")
    return f


def _check_keys(where: str, spec: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise SceneError(
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
            f"allowed: {', '.join(sorted(allowed))}"
        )


class _Args:
    """Typed access to one object's YAML mapping with SceneError messages."""

    def __init__(self, where: str, spec: Mapping[str, Any]) -> None:
        self.where = where
        self.spec = spec

    def num(self, key: str, default: float | None = None) -> float:
        if key not in self.spec:
            if default is None:
                raise SceneError(f"{self.where}: missing '{key}'")
            return float(default)
        return _finite(f"{self.where}: '{key}'", self.spec[key])

    def pos(self, key: str, default: float | None = None, allow_zero: bool = False) -> float:
        v = self.num(key, default)
        if v < 0 or (v == 0 and not allow_zero):
            rel = ">= 0" if allow_zero else "> 0"
            raise SceneError(f"{self.where}: '{key}' must be {rel}, got {v:g}")
        return v

    def vec(self, key: str, n: int, default: tuple[float, ...] | None = None,
            positive: bool = False) -> tuple[float, ...]:
        if key not in self.spec:
            if default is None:
                raise SceneError(f"{self.where}: missing '{key}' ({n} numbers)")
            return default
        v = self.spec[key]
        if not isinstance(v, list | tuple) or len(v) != n:
            raise SceneError(f"{self.where}: '{key}' must be a list of {n} numbers, got {v!r}")
        out = tuple(_finite(f"{self.where}: '{key}'", x) for x in v)
        if positive and any(x <= 0 for x in out):
            raise SceneError(f"{self.where}: '{key}' must be > 0 (sizes), got {list(out)}")
        return out

    def yaw(self) -> float:
        return math.radians(self.num("yaw_deg", 0.0))


class _Builder:
    def __init__(self) -> None:
        self.primitives: list[Primitive] = []
        self.holes: list[Hole] = []
        self.objects: list[SceneObject] = []
        self._name = ""
        self._kind = ""
        self._p0 = 0
        self._h0 = 0

    def begin(self, name: str, kind: str) -> None:
        self._name, self._kind = name, kind
        self._p0, self._h0 = len(self.primitives), len(self.holes)

    def end(self) -> None:
        self.objects.append(SceneObject(
            self._name, self._kind, tuple(range(self._p0, len(self.primitives))),
            tuple(range(self._h0, len(self.holes)))))

    # local (object) frame -> world
    def box(self, part: str, origin: tuple[float, float, float], lx: float, ly: float,
            z0: float, z1: float, sx: float, sy: float, dyaw: float = 0.0) -> None:
        x0, y0, yaw = origin
        c, s = math.cos(yaw), math.sin(yaw)
        if sx <= 0 or sy <= 0 or z1 <= z0:
            raise SceneError(f"object {self._name!r}: part {part!r} has a non-positive size")
        self.primitives.append(Box(x0 + c * lx - s * ly, y0 + s * lx + c * ly, z0, z1, sx, sy,
                                   _wrap(yaw + dyaw), f"{self._name}/{part}"))

    def cyl(self, part: str, origin: tuple[float, float, float], lx: float, ly: float,
            r: float, z0: float, z1: float) -> None:
        x0, y0, yaw = origin
        c, s = math.cos(yaw), math.sin(yaw)
        if r <= 0 or z1 <= z0:
            raise SceneError(f"object {self._name!r}: part {part!r} has a non-positive size")
        self.primitives.append(Cylinder(x0 + c * lx - s * ly, y0 + s * lx + c * ly, r, z0, z1,
                                        f"{self._name}/{part}"))

    def hole(self, part: str, origin: tuple[float, float, float], lx: float, ly: float,
             sx: float, sy: float, depth: float) -> None:
        x0, y0, yaw = origin
        c, s = math.cos(yaw), math.sin(yaw)
        self.holes.append(Hole(x0 + c * lx - s * ly, y0 + s * lx + c * ly, sx, sy, depth,
                               _wrap(yaw), f"{self._name}/{part}"))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _origin(a: _Args) -> tuple[float, float, float]:
    cx, cy = a.vec("center", 2)
    return (cx, cy, a.yaw())


def _k_box(b: _Builder, a: _Args) -> None:
    sx, sy, sz = a.vec("size", 3, positive=True)
    z = a.num("z", 0.0)
    b.box("box", _origin(a), 0, 0, z, z + sz, sx, sy)


def _k_cylinder(b: _Builder, a: _Args) -> None:
    r = a.pos("radius")
    z = a.num("z", 0.0)
    b.cyl("cylinder", _origin(a), 0, 0, r, z, z + a.pos("height"))


def _wall_segment(b: _Builder, part: str, p0: np.ndarray, p1: np.ndarray, t: float,
                  z0: float, z1: float, extend: bool) -> None:
    d = p1 - p0
    length = float(np.hypot(*d))
    if length <= 1e-9:
        return
    yaw = math.atan2(d[1], d[0])
    mid = (p0 + p1) / 2
    b.box(part, (float(mid[0]), float(mid[1]), yaw), 0, 0, z0, z1,
          length + (t if extend else 0.0), t)


def _k_wall(b: _Builder, a: _Args) -> None:
    p0, p1 = np.array(a.vec("from", 2)), np.array(a.vec("to", 2))
    if np.hypot(*(p1 - p0)) <= 0:
        raise SceneError(f"{a.where}: 'from' and 'to' must differ")
    _wall_segment(b, "wall", p0, p1, a.pos("thickness", 0.1), a.num("z", 0.0),
                  a.num("z", 0.0) + a.pos("height", 2.5), extend=True)


def _k_doorway(b: _Builder, a: _Args) -> None:
    p0, p1 = np.array(a.vec("from", 2)), np.array(a.vec("to", 2))
    length = float(np.hypot(*(p1 - p0)))
    if length <= 0:
        raise SceneError(f"{a.where}: 'from' and 'to' must differ")
    t, h = a.pos("thickness", 0.1), a.pos("height", 2.5)
    w, dh = a.pos("door_width", 0.9), a.pos("door_height", 2.0)
    at = a.num("door_at", length / 2)
    if not (w / 2 <= at <= length - w / 2):
        raise SceneError(
            f"{a.where}: the door (door_at {at:g} +- {w / 2:g}) must lie within the wall "
            f"(length {length:g})"
        )
    if dh > h:
        raise SceneError(f"{a.where}: door_height {dh:g} exceeds the wall height {h:g}")
    u = (p1 - p0) / length
    d0, d1 = p0 + u * (at - w / 2), p0 + u * (at + w / 2)
    _wall_segment(b, "wall_a", p0 - u * t / 2, d0, t, 0.0, h, extend=False)
    _wall_segment(b, "wall_b", d1, p1 + u * t / 2, t, 0.0, h, extend=False)
    if dh < h:
        _wall_segment(b, "lintel", d0, d1, t, dh, h, extend=False)


def _k_room(b: _Builder, a: _Args) -> None:
    x0, y0 = a.vec("min", 2)
    x1, y1 = a.vec("max", 2)
    if not (x0 < x1 and y0 < y1):
        raise SceneError(f"{a.where}: 'min' must be below 'max' in x and y")
    t, h = a.pos("thickness", 0.1), a.pos("height", 2.5)
    corners = [np.array(c, dtype=float) for c in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    for i, part in enumerate(("wall_south", "wall_east", "wall_north", "wall_west")):
        _wall_segment(b, part, corners[i], corners[(i + 1) % 4], t, 0.0, h, extend=True)


def _k_table(b: _Builder, a: _Args) -> None:
    o = _origin(a)
    sx, sy = a.vec("size", 2, positive=True)
    h = a.pos("height", 0.75)
    tt = a.pos("top_thickness", 0.04)
    leg = a.pos("leg_size", 0.05)
    inset = a.pos("leg_inset", 0.03, allow_zero=True)
    if tt >= h or 2 * (leg + inset) > min(sx, sy):
        raise SceneError(f"{a.where}: top_thickness/leg_size/leg_inset do not fit the table")
    b.box("top", o, 0, 0, h - tt, h, sx, sy)
    ex, ey = sx / 2 - inset - leg / 2, sy / 2 - inset - leg / 2
    for tag, lx, ly in (("fl", ex, ey), ("fr", ex, -ey), ("bl", -ex, ey), ("br", -ex, -ey)):
        b.box(f"leg_{tag}", o, lx, ly, 0.0, h - tt, leg, leg)


def _k_desk(b: _Builder, a: _Args) -> None:
    """Top, two full-depth side panels and a modesty panel at the back (local -x)."""
    o = _origin(a)
    sx, sy = a.vec("size", 2, positive=True)
    h = a.pos("height", 0.73)
    tt = a.pos("top_thickness", 0.03)
    pt = a.pos("panel_thickness", 0.03)
    if tt >= h or 2 * pt >= sy:
        raise SceneError(f"{a.where}: top_thickness/panel_thickness do not fit the desk")
    b.box("top", o, 0, 0, h - tt, h, sx, sy)
    for tag, side in (("left", 1), ("right", -1)):
        b.box(f"panel_{tag}", o, 0, side * (sy / 2 - pt / 2), 0.0, h - tt, sx, pt)
    b.box("modesty", o, -sx / 2 + pt / 2, 0, h * 0.4, h - tt, pt, sy - 2 * pt)


def _k_chair(b: _Builder, a: _Args) -> None:
    """Seat, back (at local -x) and four cylindrical legs; the sitter faces local +x."""
    o = _origin(a)
    sx, sy = a.vec("seat_size", 2, (0.45, 0.45), positive=True)
    sh = a.pos("seat_height", 0.45)
    st = a.pos("seat_thickness", 0.05)
    bh = a.pos("back_height", 0.9)
    bt = a.pos("back_thickness", 0.04)
    r = a.pos("leg_radius", 0.015)
    if st >= sh or bh <= sh or 2 * r > min(sx, sy) / 2:
        raise SceneError(f"{a.where}: seat/back/leg sizes do not fit the chair")
    b.box("seat", o, 0, 0, sh - st, sh, sx, sy)
    b.box("back", o, -sx / 2 + bt / 2, 0, sh, bh, bt, sy)
    ex, ey = sx / 2 - r, sy / 2 - r
    for tag, lx, ly in (("fl", ex, ey), ("fr", ex, -ey), ("bl", -ex, ey), ("br", -ex, -ey)):
        b.cyl(f"leg_{tag}", o, lx, ly, r, 0.0, sh - st)


def _k_bed(b: _Builder, a: _Args) -> None:
    """Hospital bed: mattress, frame, head/foot boards, four castor posts; head at local -x."""
    o = _origin(a)
    sx, sy = a.vec("size", 2, (2.1, 0.95), positive=True)
    h = a.pos("height", 0.6)
    mt = a.pos("mattress_thickness", 0.16)
    ft = a.pos("frame_thickness", 0.08)
    r = a.pos("leg_radius", 0.04)
    hb = a.pos("headboard_height", 1.0)
    if mt + ft >= h or hb <= h or 2 * r > min(sx, sy) / 2:
        raise SceneError(f"{a.where}: mattress/frame/leg sizes do not fit the bed")
    b.box("mattress", o, 0, 0, h - mt, h, sx - 0.1, sy)
    b.box("frame", o, 0, 0, h - mt - ft, h - mt, sx, sy)
    b.box("headboard", o, -sx / 2 + 0.025, 0, h - mt - ft, hb, 0.05, sy)
    b.box("footboard", o, sx / 2 - 0.025, 0, h - mt - ft, h + 0.2, 0.05, sy)
    ex, ey = sx / 2 - r - 0.05, sy / 2 - r - 0.02
    for tag, lx, ly in (("fl", ex, ey), ("fr", ex, -ey), ("bl", -ex, ey), ("br", -ex, -ey)):
        b.cyl(f"leg_{tag}", o, lx, ly, r, 0.0, h - mt - ft)


def _k_threshold(b: _Builder, a: _Args) -> None:
    sx, sy = a.vec("size", 2, positive=True)
    b.box("bump", _origin(a), 0, 0, 0.0, a.pos("height", 0.02), sx, sy)


def _k_shelf(b: _Builder, a: _Args) -> None:
    """Boards at given heights between two side panels, from z (>= 0: an overhang) to height."""
    o = _origin(a)
    sx, sy = a.vec("size", 2, positive=True)
    z0 = a.pos("z", 0.0, allow_zero=True)
    h = a.pos("height", 1.8)
    bt = a.pos("board_thickness", 0.02)
    boards = a.spec.get("boards", [0.4, 0.8, 1.2, 1.6])
    if not isinstance(boards, list) or not boards:
        raise SceneError(f"{a.where}: 'boards' must be a non-empty list of heights")
    if h <= z0:
        raise SceneError(f"{a.where}: height must be above z")
    for i, bz in enumerate(boards):
        zb = _finite(f"{a.where}: 'boards'", bz)
        if not (z0 + bt <= zb <= h):
            raise SceneError(f"{a.where}: board height {zb:g} outside [z + thickness, height]")
        b.box(f"board{i}", o, 0, 0, zb - bt, zb, sx, sy)
    for tag, side in (("left", 1), ("right", -1)):
        b.box(f"side_{tag}", o, 0, side * (sy / 2 - bt / 2), z0, h, sx, bt)


def _k_hole(b: _Builder, a: _Args) -> None:
    sx, sy = a.vec("size", 2, positive=True)
    b.hole("hole", _origin(a), 0, 0, sx, sy, a.pos("depth", 1.0))


def _k_stairs_down(b: _Builder, a: _Args) -> None:
    """Stairs going down in local +x from ``center`` (the middle of the top edge)."""
    o = _origin(a)
    w = a.pos("width", 1.0)
    n = int(a.pos("steps", 4))
    if n != a.num("steps", 4) or n > 50:
        raise SceneError(f"{a.where}: 'steps' must be an integer in [1, 50]")
    rise, run = a.pos("rise", 0.17), a.pos("run", 0.28)
    landing = a.pos("landing", 1.0)
    depth = n * rise
    length = n * run + landing
    b.hole("well", o, length / 2, 0, length, w, depth)
    for i in range(1, n):
        b.box(f"step{i}", o, (i - 0.5) * run, 0, -depth, -i * rise, run, w)


#: kind -> (builder, allowed keys)
OBJECT_KINDS: dict[str, tuple[Callable[[_Builder, _Args], None], set[str]]] = {
    "box": (_k_box, {"center", "size", "z", "yaw_deg"}),
    "cylinder": (_k_cylinder, {"center", "radius", "height", "z"}),
    "wall": (_k_wall, {"from", "to", "thickness", "height", "z"}),
    "doorway": (_k_doorway, {"from", "to", "thickness", "height", "door_at", "door_width",
                             "door_height"}),
    "room": (_k_room, {"min", "max", "thickness", "height"}),
    "table": (_k_table, {"center", "size", "height", "top_thickness", "leg_size", "leg_inset",
                         "yaw_deg"}),
    "desk": (_k_desk, {"center", "size", "height", "top_thickness", "panel_thickness",
                       "yaw_deg"}),
    "chair": (_k_chair, {"center", "yaw_deg", "seat_size", "seat_height", "seat_thickness",
                         "back_height", "back_thickness", "leg_radius"}),
    "bed": (_k_bed, {"center", "size", "height", "mattress_thickness", "frame_thickness",
                     "leg_radius", "headboard_height", "yaw_deg"}),
    "threshold": (_k_threshold, {"center", "size", "height", "yaw_deg"}),
    "shelf": (_k_shelf, {"center", "size", "z", "height", "board_thickness", "boards",
                         "yaw_deg"}),
    "hole": (_k_hole, {"center", "size", "depth", "yaw_deg"}),
    "stairs_down": (_k_stairs_down, {"center", "width", "steps", "rise", "run", "landing",
                                     "yaw_deg"}),
}
