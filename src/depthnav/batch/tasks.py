"""The task registry of ``depthnav batch``: what one input becomes.

A :class:`BatchTask` names its output files (``output_names``) and runs on one input
(``run(input, work_dir, name, options) -> row``), writing its outputs into ``work_dir`` under
their final names; the engine moves them into place.  The row holds the summary fields the
task knows (:data:`depthnav.batch.summary.COLUMNS`).  Each task calls the same library
functions as its single command, with the same options, so its outputs are the single
command's, byte for byte:

========== ====================================== ==========================================
task       single command                         outputs per input ``NAME``
========== ====================================== ==========================================
scan       ``depthnav scan IN -o NAME.mcap``      ``NAME.mcap`` (``.bag``/``.db3``: --format)
calibrate  ``depthnav calibrate IN --out ...``    ``NAME.mount.yaml`` (status ok only) and
                                                  ``NAME.calib.csv`` (the estimate per frame)
cliff      ``depthnav cliff FRAME -o NAME.json``  ``NAME.cliff.json`` (an image file) or
                                                  ``NAME.cliff.csv`` (per frame of a stream)
localize   ``depthnav localize BAG -o NAME.tum``  ``NAME.tum`` (one pose per filter output)
map        ``depthnav map IN -o NAME.yaml         ``NAME.yaml`` + ``NAME.pgm`` (map_server),
           --trajectory NAME.tum``                ``NAME.tum`` (a pose per scan) and
                                                  ``NAME.png`` (unless --no-picture)
========== ====================================== ==========================================

Adding a task: write ``run`` and ``output_names`` for one input, put one :class:`BatchTask`
in :data:`TASKS`, and one entry in ``depthnav.cli.batch.COMMANDS`` that builds the options
object from the single command's parsed arguments.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from depthnav.batch.errors import BatchError
from depthnav.core.errors import InputError

__all__ = [
    "BatchTask",
    "CalibrateOptions",
    "CliffOptions",
    "MapOptions",
    "ScanOptions",
    "TASKS",
    "get_task",
]


@dataclass(frozen=True)
class BatchTask:
    """One entry of the registry.

    run : (input path, work folder, output stem, options) -> summary row (dict)
    output_names : (output stem, options) -> every file name ``run`` may write
    """

    name: str
    run: Callable[[Path, Path, str, Any], dict[str, Any]]
    output_names: Callable[[str, Any], tuple[str, ...]]
    description: str = ""


# ---------------------------------------------------------------------------------- scan


@dataclass(frozen=True)
class ScanOptions:
    """``depthnav scan``'s settings for a bag / folder (see :func:`convert_source`)."""

    scan_config: Any
    mount: Any = None
    auto_calibrate: bool = False
    prior: Any = None
    calibration: Any = None
    cliff: Any = None
    camera: Any = None
    topic: str | None = None
    depth_scale: float | None = None
    out_topic: str = "/scan_depth"
    copy_topics: bool = False
    view: bool = False
    skip_bad: bool = False
    extension: str = ".mcap"


class _TrackerFactory:
    """``camera -> FloorTracker`` with a fixed prior and config (picklable)."""

    def __init__(self, prior: Any, config: Any) -> None:
        self.prior, self.config = prior, config

    def __call__(self, camera: Any) -> Any:
        from depthnav.perception.floor_tracker import FloorTracker  # lazy: worker-side

        return FloorTracker(camera, self.prior, self.config)


def _mount_row(m: Any) -> dict[str, Any]:
    if m is None:
        return {}
    return {"height_m": m.height_m, "tilt_deg": m.tilt_deg, "roll_deg": m.roll_deg}


def _scan_names(name: str, o: ScanOptions) -> tuple[str, ...]:
    return (f"{name}{o.extension}",)


def _scan_run(path: Path, work: Path, name: str, o: ScanOptions) -> dict[str, Any]:
    from depthnav.apps.convert import convert_source  # lazy: worker-side, keeps the driver light
    from depthnav.io.sources import open_depth_source  # lazy: worker-side, keeps the driver light

    out = work / _scan_names(name, o)[0]
    with open_depth_source(path, topic=o.topic, depth_scale=o.depth_scale, camera=o.camera,
                           skip_bad=o.skip_bad) as src:
        calibrator = _TrackerFactory(o.prior, o.calibration) if o.auto_calibrate else None
        rep = convert_source(
            src, out, scan_config=o.scan_config, mount=None if o.auto_calibrate else o.mount,
            calibrator=calibrator, out_topic=o.out_topic, copy_topics=o.copy_topics,
            cliff=o.cliff, view=o.view, force=False, skip_bad=o.skip_bad, progress=False)
    if rep.frames_converted == 0:
        raise InputError(f"no frame was converted ({'; '.join(rep.warnings) or 'empty'})")
    row: dict[str, Any] = {"frames": rep.frames_converted, "frames_read": rep.frames_read,
                           "frames_skipped": rep.frames_skipped}
    row.update(_mount_row(rep.last_mount))
    if o.cliff is not None:
        row["cliff_points"] = rep.cliff_points
    return row


# ----------------------------------------------------------------------------- calibrate


@dataclass(frozen=True)
class CalibrateOptions:
    """``depthnav calibrate``'s settings for a stream (bag, folder)."""

    prior: Any
    config: Any
    window: int = 100
    method: str = "mean"
    seed: int = 0
    camera: Any = None
    topic: str | None = None
    depth_scale: float | None = None


CALIB_COLUMNS = ("index", "stamp_ns", "status", "height_m", "tilt_deg", "roll_deg",
                 "tracked_height_m", "tracked_tilt_deg", "tracked_roll_deg", "source", "jump")


def _calibrate_names(name: str, o: CalibrateOptions) -> tuple[str, ...]:
    return (f"{name}.mount.yaml", f"{name}.calib.csv")


def _f(v: float, digits: int = 6) -> str:
    return "" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def _calibrate_run(path: Path, work: Path, name: str, o: CalibrateOptions) -> dict[str, Any]:
    from depthnav.io.atomic import atomic_write_text  # lazy: worker-side, keeps the driver light
    from depthnav.io.params import save_mount_yaml  # lazy: worker-side, keeps the driver light
    from depthnav.io.sources import open_depth_source  # lazy: worker-side, keeps the driver light
    from depthnav.perception.floor_stream import track_floor  # lazy: worker-side
    from depthnav.perception.floor_tracker import TrackerConfig  # lazy: worker-side

    tcfg = TrackerConfig(window=o.window, method=o.method)
    lines = [",".join(CALIB_COLUMNS)]
    last = None
    n = used = jumps = 0
    stamps: list[int] = []
    with open_depth_source([path], topic=o.topic, depth_scale=o.depth_scale, camera=o.camera,
                           skip_bad=True) as src:
        if src.count == 1 and src.kind == "files":
            raise InputError("one image file: use 'depthnav calibrate FRAME' (batch "
                             "calibrate tracks streams: bags and folders)")
        for f, est in track_floor(src, o.camera, o.prior, o.config, tcfg, seed=o.seed):
            n += 1
            used += bool(est.frame_used)
            jumps += bool(est.jump)
            r, m = est.frame, est.mount
            if f.stamp_ns is not None:
                stamps.append(int(f.stamp_ns))
            raw = ((r.height_m, math.degrees(r.tilt_rad), math.degrees(r.roll_rad))
                   if r.has_estimate else (math.nan,) * 3)
            tr = ((m.height_m, m.tilt_deg, m.roll_deg)
                  if m is not None and est.source == "tracked" else (math.nan,) * 3)
            lines.append(",".join([str(f.index), "" if f.stamp_ns is None else str(f.stamp_ns),
                                   r.status, *(_f(v) for v in raw), *(_f(v) for v in tr),
                                   est.source, str(int(bool(est.jump)))]))
            last = est
        problems = list(src.problems)
    if last is None:
        raise InputError("; ".join(problems) or "no readable depth frame")
    row: dict[str, Any] = {"frames": n, "frames_used": used,
                           "start_ns": min(stamps) if stamps else None,
                           "end_ns": max(stamps) if stamps else None}
    atomic_write_text(work / f"{name}.calib.csv", "\n".join(lines) + "\n")
    if last.source != "tracked":
        raise InputError("no estimate: no frame had a usable floor")
    m = last.mount
    assert m is not None  # a tracked estimate has a mount
    save_mount_yaml(work / f"{name}.mount.yaml", m,
                    std={"height_m": last.height_std_m, "tilt_rad": last.tilt_std_rad,
                         "roll_rad": last.roll_std_rad})
    row.update(_mount_row(m))
    row.update({"height_std_m": last.height_std_m,
                "tilt_std_deg": math.degrees(last.tilt_std_rad),
                "roll_std_deg": math.degrees(last.roll_std_rad),
                "jumps": jumps})
    return row


# --------------------------------------------------------------------------------- cliff


@dataclass(frozen=True)
class CliffOptions:
    """``depthnav cliff``'s settings: camera, mount and detector config."""

    mount: Any
    config: Any
    camera: Any = None
    depth_scale: float | None = None
    topic: str | None = None


def _cliff_names(name: str, o: CliffOptions) -> tuple[str, ...]:
    return (f"{name}.cliff.json", f"{name}.cliff.csv")


def _cliff_run(path: Path, work: Path, name: str, o: CliffOptions) -> dict[str, Any]:
    from depthnav.io.atomic import atomic_write_text  # lazy: worker-side, keeps the driver light
    from depthnav.io.cliff_files import write_cliff_points  # lazy: worker-side
    from depthnav.io.sources import open_depth_source  # lazy: worker-side, keeps the driver light
    from depthnav.perception.cliff import CliffDetector  # lazy: worker-side, keeps the driver light

    detectors: dict[Any, Any] = {}
    rows = ["index,stamp_ns,cliff_pixels,blocks,nearest_m"]
    frames = with_cliff = pixels = 0
    nearest = math.inf
    single = path.is_file() and path.suffix.lower() in (".png", ".npy", ".pgm", ".tif",
                                                        ".tiff")
    stamps: list[int] = []
    with open_depth_source([path], topic=o.topic, depth_scale=o.depth_scale, camera=o.camera,
                           skip_bad=not single) as src:
        for f in src:
            cam = f.camera or o.camera
            if cam is None:
                raise InputError("--camera-info is needed for image files (bags carry "
                                 "their own)")
            det = detectors.get(cam)
            if det is None:
                det = detectors[cam] = CliffDetector(cam, o.mount, o.config)
            res = det.detect(f.depth, depth_scale=o.depth_scale if single else f.depth_scale)
            frames += 1
            pixels += len(res)
            with_cliff += len(res) > 0
            if len(res):
                nearest = min(nearest, res.nearest_m)
            if f.stamp_ns is not None:
                stamps.append(int(f.stamp_ns))
            if single:
                write_cliff_points(work / f"{name}.cliff.json", res)
            else:
                rows.append(f"{f.index},{'' if f.stamp_ns is None else f.stamp_ns},{len(res)},"
                            f"{res.n_blocks},{_f(res.nearest_m, 4) if len(res) else ''}")
    if frames == 0:
        raise InputError("no readable depth frame")
    if not single:
        atomic_write_text(work / f"{name}.cliff.csv", "\n".join(rows) + "\n")
    return {"frames": frames, "cliff_frames": with_cliff, "cliff_points": pixels,
            "cliff_nearest_m": nearest if math.isfinite(nearest) else None,
            "start_ns": min(stamps) if stamps else None,
            "end_ns": max(stamps) if stamps else None}


# ------------------------------------------------------------------------------ localize


def _localize_names(name: str, o: Any) -> tuple[str, ...]:
    return (f"{name}.tum",)


def _stamp_range(stamps_s: Any) -> dict[str, Any]:
    if len(stamps_s) == 0:
        return {}
    return {"start_ns": int(round(float(min(stamps_s)) * 1e9)),
            "end_ns": int(round(float(max(stamps_s)) * 1e9)),
            "recording_s": float(max(stamps_s)) - float(min(stamps_s))}


def _localize_run(path: Path, work: Path, name: str, o: Any) -> dict[str, Any]:
    """``o``: the command's LocalizeRequest (:func:`depthnav.cli.localize.request_from_args`)
    with a placeholder bag; this input's bag goes in here."""
    from dataclasses import replace

    from depthnav.apps.localize import localize_bag  # lazy: worker-side
    from depthnav.io.trajectory import write_tum  # lazy: worker-side, keeps the driver light

    res = localize_bag(replace(o, bag=path))
    write_tum(work / _localize_names(name, o)[0], res.trajectory)
    row: dict[str, Any] = {"frames": len(res.trajectory), "filter": o.filter}
    row.update(_stamp_range(res.trajectory.stamps_s))
    return row


# ----------------------------------------------------------------------------------- map


@dataclass(frozen=True)
class MapOptions:
    """``depthnav map``'s settings: the SLAM config, topics, odometry source, picture."""

    config: Any
    scan_topic: str | None = None
    odom_topic: str | None = None
    use_tf: bool = False
    no_odometry: bool = False
    picture: bool = True


def _map_names(name: str, o: MapOptions) -> tuple[str, ...]:
    return (f"{name}.yaml", f"{name}.pgm", f"{name}.tum",
            *((f"{name}.png",) if o.picture else ()))


def _map_run(path: Path, work: Path, name: str, o: MapOptions) -> dict[str, Any]:
    from depthnav.apps.mapping import map_input, write_outputs  # lazy: worker-side

    kw: dict[str, Any] = dict(scan_topic=o.scan_topic, odom_topic=o.odom_topic,
                              use_tf=o.use_tf, no_odometry=o.no_odometry)
    result = map_input(path, o.config, **kw)  # a bag or a simulator run folder
    write_outputs(result, work / f"{name}.yaml", trajectory=work / f"{name}.tum",
                  picture=work / f"{name}.png" if o.picture else None)
    s = result.slam
    row: dict[str, Any] = {"frames": result.scans, "keyframes": len(s.keyframes),
                           "loop_closures": s.loop_closures}
    row.update(_stamp_range(s.stamps_s))
    row["recording_s"] = result.duration_s
    return row


TASKS: dict[str, BatchTask] = {
    "scan": BatchTask("scan", _scan_run, _scan_names,
                      "depth stream -> bag of LaserScans (depthnav scan)"),
    "calibrate": BatchTask("calibrate", _calibrate_run, _calibrate_names,
                           "floor calibration over the stream (depthnav calibrate)"),
    "cliff": BatchTask("cliff", _cliff_run, _cliff_names,
                       "negative obstacles per frame (depthnav cliff)"),
    "localize": BatchTask("localize", _localize_run, _localize_names,
                          "bag -> TUM trajectory of a filter (depthnav localize)"),
    "map": BatchTask("map", _map_run, _map_names,
                     "log -> map, trajectory, picture by 2D SLAM (depthnav map)"),
}


def get_task(name: str) -> BatchTask:
    """The registered task ``name``; BatchError naming the known ones otherwise."""
    try:
        return TASKS[name]
    except KeyError:
        raise BatchError(f"unknown batch task {name!r}; known: {', '.join(TASKS)}") from None
